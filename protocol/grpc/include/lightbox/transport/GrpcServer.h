/// @brief lightbox-server's gRPC endpoint: catalog, brick service and coordinator on one TLS
/// port, every call authenticated by a bearer token.
#pragma once

#include "lightbox/cluster/BrickTransport.h"
#include "lightbox/cluster/Coordination.h"
#include "lightbox/transport/GrpcOptions.h"

#include <cstdint>
#include <memory>

namespace lightbox::transport {

struct GrpcServerStats {
    std::uint64_t refusedCalls = 0;   ///< calls without the right token
    std::uint64_t brickRequests = 0;  ///< fetch and cancel messages received
    std::uint64_t blobsSent = 0;
    std::uint64_t blobBytesSent = 0;
    std::uint64_t blobsCancelled = 0;  ///< queued keys dropped by a cancellation
    /// Streams ended with RESOURCE_EXHAUSTED: a queue past its bound (kMaxQueuedBlobKeys,
    /// kMaxQueuedWorkOrders) or a dataset id past kMaxDatasetIdBytes.
    std::uint64_t streamsOverBound = 0;
    std::uint64_t queuedKeysPeak = 0;        ///< most blob keys one stream had queued
    std::uint64_t workOrdersQueuedPeak = 0;  ///< most work orders one node had waiting
};

class GrpcServer {
public:
    /// Starts serving at once. A null catalog or coordinator leaves that service out (its
    /// calls get UNIMPLEMENTED). Both must outlive the server. Throws TransportError on
    /// unreadable credentials or a port that cannot be bound.
    GrpcServer(const GrpcServerOptions& options, cluster::BrickCatalog* catalog,
               cluster::CoordinatorService* coordinator);
    ~GrpcServer();  ///< shutdown()
    GrpcServer(const GrpcServer&) = delete;
    GrpcServer& operator=(const GrpcServer&) = delete;

    /// The bound port (useful with port 0).
    int port() const;
    /// Ends open streams (work streams close, so nodes see the server going) and stops.
    void shutdown();
    /// Blocks until shutdown() (from another thread or a signal handler's thread).
    void wait();
    GrpcServerStats stats() const;

    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
};

}  // namespace lightbox::transport
