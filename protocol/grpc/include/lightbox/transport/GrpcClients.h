/// @brief A node's gRPC clients of lightbox-server: the coordinator and the brick service,
/// behind the plain-C++ interfaces of protocol/cluster.
#pragma once

#include "lightbox/cluster/BrickTransport.h"
#include "lightbox/cluster/Coordination.h"
#include "lightbox/transport/GrpcOptions.h"

#include <memory>

namespace lightbox::transport {

/// Reconnects by itself (backoff 100 ms to 2 s): after a TransportError, register again and
/// reopen the work stream. Thread safe.
class GrpcCoordinatorClient : public cluster::CoordinatorClient {
public:
    /// Reads the credentials; connects lazily. Throws TransportError on unreadable files.
    explicit GrpcCoordinatorClient(const GrpcClientOptions& options);
    ~GrpcCoordinatorClient() override;

    cluster::Registration registerNode(const cluster::NodeCapabilities& caps) override;
    void openWorkStream(const std::string& nodeId) override;
    std::optional<cluster::WorkOrder> nextWorkOrder(std::chrono::milliseconds timeout) override;
    /// Tiles go up one client stream, reopened after a failure.
    void sendTile(const cluster::RenderedTile& tile) override;
    void heartbeat(const cluster::Heartbeat& beat) override;

    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
};

/// One bidirectional blob stream shared by every thread, opened on first use and again after
/// a failure (the waiting fetches fail with TransportError). Thread safe.
class GrpcBrickClient : public cluster::BrickClient {
public:
    explicit GrpcBrickClient(const GrpcClientOptions& options);
    ~GrpcBrickClient() override;

    std::vector<cluster::DatasetInfo> listDatasets(bool rescan = false) override;
    std::string metadataJson(const std::string& datasetId) override;
    std::vector<std::byte> skeleton(const std::string& datasetId) override;
    void request(const std::string& datasetId, const std::vector<cluster::BlobKey>& keys,
                 int priority) override;
    void cancel(const std::string& datasetId, const std::vector<cluster::BlobKey>& keys) override;
    std::vector<std::byte> fetch(const std::string& datasetId, cluster::BlobKey key) override;

    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
};

/// grpc.health.v1 Check of `service` ("" = the whole server): true when SERVING. Throws
/// TransportError when the server is unreachable or refuses (for probes: exit code from it).
bool checkHealth(const GrpcClientOptions& options, const std::string& service = "");

}  // namespace lightbox::transport
