/// @brief Internal helpers of the gRPC transport: credentials from files, channels, status
/// mapping and message conversions.
#pragma once

#include "lightbox/cluster/BrickTransport.h"
#include "lightbox/cluster/Coordination.h"
#include "lightbox/transport/GrpcOptions.h"

#include "lightbox/catalog/v1/catalog.pb.h"
#include "lightbox/coordinator/v1/coordinator.pb.h"

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace lightbox::transport::detail {

inline constexpr const char* kAuthHeader = "authorization";
/// Initial metadata with which the server accepts a tile stream.
inline constexpr const char* kTilesReadyHeader = "lightbox-tiles-ready";

/// The whole file; throws TransportError naming it (never its content).
std::string readFile(const std::filesystem::path& path, const char* what);
/// The token file's first line without surrounding whitespace; throws when empty.
std::string readToken(const std::filesystem::path& path);

/// One token the server accepts; `name` binds it to one node ("": shared by any node).
struct NamedToken {
    std::string name, token;
};
/// The server's token file: one token per line, either `TOKEN` (shared) or `NAME TOKEN` (that
/// node's own); blank lines and lines starting with # are skipped. Throws TransportError (naming
/// the file and line, never a token) for an empty file, a malformed line or a repeated token.
std::vector<NamedToken> readTokenSet(const std::filesystem::path& path);
std::string oneLine(std::string s);
const char* codeName(grpc::StatusCode code);
/// "<what>: <CODE>: <message>", one line.
std::string describe(const char* what, const grpc::Status& status);
/// Throws NotFoundError for NOT_FOUND (when `notFound`), TransportError otherwise.
[[noreturn]] void throwStatus(const char* what, const grpc::Status& status, bool notFound);

/// A TLS channel with short reconnect backoff and keepalive (a hung server is noticed).
std::shared_ptr<grpc::Channel> makeChannel(const GrpcClientOptions& options);

/// Credentials read once per client.
struct ClientCredentials {
    explicit ClientCredentials(const GrpcClientOptions& options);
    std::string bearer;  ///< "Bearer <token>"
    std::shared_ptr<grpc::Channel> channel;
    std::chrono::milliseconds callTimeout;
    /// Adds the token and, when `deadline`, the call deadline.
    void prepare(grpc::ClientContext& ctx, bool deadline) const;
};

// Coordination.h <-> coordinator.v1
void toProto(const cluster::NodeCapabilities& in, coordinator::v1::NodeCapabilities& out);
cluster::NodeCapabilities fromProto(const coordinator::v1::NodeCapabilities& in);
void toProto(const cluster::WorkOrder& in, coordinator::v1::WorkOrder& out);
cluster::WorkOrder fromProto(const coordinator::v1::WorkOrder& in);
void toProto(const cluster::RenderedTile& in, coordinator::v1::RenderedTile& out);
cluster::RenderedTile fromProto(const coordinator::v1::RenderedTile& in);
void toProto(const cluster::Heartbeat& in, coordinator::v1::Heartbeat& out);
cluster::Heartbeat fromProto(const coordinator::v1::Heartbeat& in);
void toProto(const cluster::DatasetInfo& in, catalog::v1::DatasetInfo& out);
cluster::DatasetInfo fromProto(const catalog::v1::DatasetInfo& in);

}  // namespace lightbox::transport::detail
