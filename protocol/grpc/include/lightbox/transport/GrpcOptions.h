/// @brief TLS, token and timing options of the gRPC transport's server and clients.
#pragma once

#include <chrono>
#include <cstddef>
#include <filesystem>
#include <string>

namespace lightbox::transport {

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
    /// Largest message: a skeleton is 192 bytes per octree node (a 2048^3 volume: ~60 MB).
    std::size_t maxMessageBytes = 512u << 20;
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
    /// Largest message: a skeleton is 192 bytes per octree node (a 2048^3 volume: ~60 MB).
    std::size_t maxMessageBytes = 512u << 20;
};

}  // namespace lightbox::transport
