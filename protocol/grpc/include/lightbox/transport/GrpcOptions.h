/// @brief TLS, token and timing options of the gRPC transport's server and clients, and the
/// bounds on every message and queue.
#pragma once

#include "lightbox/brick/BrickFormat.h"
#include "lightbox/brick/SurfaceChannel.h"

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <filesystem>
#include <string>

namespace lightbox::transport {

// ---------------------------------------------------------------- message bounds
// Each direction is limited to the largest message it really carries; gRPC refuses a larger
// one with RESOURCE_EXHAUSTED before any handler sees it.

/// Room for a message's fields besides its one large payload (ids, sizes, epochs).
inline constexpr std::size_t kMessageEnvelopeBytes = 64u << 10;
/// The largest image a node renders as one tile: a 4K UHD panel (3840 x 2160). Every pixel is
/// 4 bytes (RGBA8 or float32), so a tile is at most 31.6 MiB. Displays with larger images need
/// this raised (GrpcServerOptions::maxReceiveMessageBytes, GrpcClientOptions::maxSendMessageBytes).
inline constexpr std::size_t kMaxTileImagePixels = std::size_t{3840} * 2160;
/// Nodes to server: a RenderedTile is the largest (fetch requests, heartbeats and registrations
/// are a few hundred bytes; a fetch of every key of the largest store is 8 bytes per key).
inline constexpr std::size_t kMaxTileMessageBytes = kMaxTileImagePixels * 4 + kMessageEnvelopeBytes;
/// The largest stored blob: a surface blob of 256 labels' planes (brick::kMaxSurfaceBlobBytes,
/// 70 MiB), beyond a raw 64^3 brick with its apron at 4 bytes per sample (gradients).
inline constexpr std::size_t kMaxBlobBytes =
    std::max(std::size_t{66} * 66 * 66 * 4, brick::kMaxSurfaceBlobBytes);
/// Server to nodes: a skeleton is the largest (header, node table, metadata of the largest store
/// the format allows: 256 MiB); a BlobBatch is at most 1 MiB plus one blob; a work order is a scene.
inline constexpr std::size_t kMaxSkeletonMessageBytes =
    static_cast<std::size_t>(brick::kMaxSkeletonBytes) + kMessageEnvelopeBytes;

// ---------------------------------------------------------------- queue bounds

/// Blob keys one brick stream may have queued on the server (requested, not yet sent). A node
/// asks for one key per decode worker; a stream with more is ended with RESOURCE_EXHAUSTED.
inline constexpr std::size_t kMaxQueuedBlobKeys = 65536;
/// Longest dataset id a fetch may name (ids are file stems); a longer one ends the stream.
inline constexpr std::size_t kMaxDatasetIdBytes = 256;
/// Work orders queued for one node whose stream does not drain them: past this the node is
/// treated as dead (its stream ends; it registers again).
inline constexpr std::size_t kMaxQueuedWorkOrders = 256;
/// Concurrent calls on one connection (a node uses about five: work, tiles, bricks, unary calls).
inline constexpr int kMaxConcurrentStreamsPerConnection = 32;
/// Threads the server may run handlers on, all connections together: each open stream holds
/// one, so this bounds the streams of the whole cluster (about 50 nodes of five streams).
inline constexpr int kMaxServerThreads = 256;

/// lightbox-server's one port: catalog, brick service, coordinator and grpc.health.v1.
struct GrpcServerOptions {
    std::string listenAddress = "0.0.0.0:7443";  ///< host:port; port 0 picks a free one
    std::filesystem::path certFile;              ///< server certificate chain (PEM)
    std::filesystem::path keyFile;               ///< its private key (PEM)
    /// When set, mTLS: every client must present a certificate signed by this CA (PEM).
    std::filesystem::path clientCaFile;
    std::filesystem::path tokenFile;  ///< the bearer token every call must carry
    bool healthService = true;        ///< grpc.health.v1 (token required like every RPC)
    /// Open streams get this long to end on shutdown before they are cancelled.
    std::chrono::milliseconds shutdownGrace{500};
    /// Largest message from a node (a tile); larger ones are refused with RESOURCE_EXHAUSTED.
    std::size_t maxReceiveMessageBytes = kMaxTileMessageBytes;
    /// Largest message to a node (a skeleton).
    std::size_t maxSendMessageBytes = kMaxSkeletonMessageBytes;
};

/// A node's connection to lightbox-server.
struct GrpcClientOptions {
    std::string target = "localhost:7443";  ///< host:port, as the server certificate names it
    std::filesystem::path caFile;           ///< CA that signed the server certificate (PEM)
    std::filesystem::path certFile;         ///< client certificate for mTLS (optional, PEM)
    std::filesystem::path keyFile;          ///< its private key
    std::filesystem::path tokenFile;        ///< the bearer token
    /// Name checked against the server certificate instead of the target's host (optional).
    std::string serverNameOverride;
    /// Deadline of unary calls and of waiting for one blob.
    std::chrono::milliseconds callTimeout{5000};
    /// Largest message from the server (a skeleton).
    std::size_t maxReceiveMessageBytes = kMaxSkeletonMessageBytes;
    /// Largest message to the server (a tile).
    std::size_t maxSendMessageBytes = kMaxTileMessageBytes;
};

}  // namespace lightbox::transport
