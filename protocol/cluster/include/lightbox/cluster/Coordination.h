/// @brief The cluster's coordination contract in plain C++: what the server and its render nodes
/// say to each other, and the transport interfaces that carry it. gRPC stays behind these
/// interfaces (protocol/grpc); the coordinator (server/) and the node (rendernode/) see only this.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace lightbox::cluster {

/// A transport failure (peer gone, deadline, refused credentials): one line, no patient data.
class TransportError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// A call that names a node registered by another credential or over another connection: one
/// node cannot heartbeat, open a stream or send tiles as another (the transport answers
/// PERMISSION_DENIED; a node that gets it registers again).
class ForeignNodeError : public TransportError {
public:
    using TransportError::TransportError;
};

/// The server ended a node's work stream on purpose (WorkOrderSink::close: drain or removal),
/// as opposed to a failure or a server going away: the node should not register again at once.
class StreamClosedError : public TransportError {
public:
    using TransportError::TransportError;
};

/// What a node reports about itself when it registers.
struct NodeCapabilities {
    std::string name;                  ///< the node's own name (host name or --name)
    std::string glVendor, glRenderer, glVersion;
    std::string eglPlatform;           ///< "device" (EGL_EXT_platform_device) or "surfaceless"
    bool hardwareGpu = false;          ///< false for llvmpipe / software rasterisers
    std::uint64_t gpuPoolBudgetBytes = 0;  ///< brick pool budget the node will use
    std::uint64_t hostMemoryBytes = 0;
    int cpuThreads = 0;
};

/// Who makes a call, as the transport authenticated it. A node row is bound to the caller that
/// registered it: later calls for that node id must come from the same principal over the same
/// connection.
struct Caller {
    /// The credential's identity: a per-node token's name, else the client certificate's common
    /// name under mTLS, else "" (a token shared by every node, or an in-process caller).
    std::string principal;
    /// The transport connection the call came on (gRPC: the peer address and port); "" in-process.
    std::string connection;
};

struct Registration {
    std::string nodeId;  ///< unique for the server's lifetime; a reconnecting node gets a new one
    std::chrono::milliseconds heartbeatInterval{250};
};

/// One numbered, immutable frame request. Every change of dataset, display or scene is a new
/// epoch; epochs only grow. Display and scene travel as their JSON text (protocol/display).
struct SceneEpoch {
    std::uint64_t epoch = 0;
    std::string datasetId;
    std::string displayJson;
    std::string sceneJson;
};

/// The images (projectors, views) of the display one node renders for one epoch.
struct WorkOrder {
    SceneEpoch scene;
    std::vector<int> images;
};

enum class PixelFormat : std::uint8_t {
    Rgba8 = 0,     ///< display-mapped, 4 bytes per pixel, row 0 at the top
    Float32 = 1,   ///< linear values (X-ray integral, MIP maximum), 1 float per pixel
};

/// One rendered image of an epoch, sent from a node to the server.
struct RenderedTile {
    std::string nodeId;
    std::uint64_t epoch = 0;
    int image = 0;
    int width = 0, height = 0;
    PixelFormat format = PixelFormat::Rgba8;
    std::vector<std::byte> pixels;  ///< width * height * 4 bytes, row 0 at the top
    double renderMs = 0;            ///< the node's time for this image (for rebalancing)
};

/// Sent by a node every heartbeatInterval, also while it renders.
struct Heartbeat {
    std::string nodeId;
    std::uint64_t lastEpochDone = 0;
    double meanTileMs = 0;
    std::uint64_t residentBytes = 0;  ///< decoded bricks on the GPU
    int residentBricks = 0;
    bool busy = false;
};

/// Pushes work orders down one node's open stream (the transport implements it).
class WorkOrderSink {
public:
    virtual ~WorkOrderSink() = default;
    /// Queues the order for the node; false once the stream is closed.
    virtual bool push(const WorkOrder& order) = 0;
    /// Ends the stream: on purpose (drain, remove: the node leaves), or with `rejoin` when the
    /// node was declared dead (silent past a deadline): it should register again, since a
    /// stalled but living node would otherwise be lost for good.
    virtual void close(bool rejoin = false) = 0;
};

/// The server's side: the transport calls these (credentials already checked), from its own
/// threads, concurrently. The coordinator (server/coordinator) implements it. `caller` is who
/// the transport authenticated (empty for in-process callers); calls naming a node id that
/// `caller` did not register throw ForeignNodeError.
class CoordinatorService {
public:
    virtual ~CoordinatorService() = default;
    virtual Registration registerNode(const NodeCapabilities& caps, const Caller& caller = {}) = 0;
    /// The node opened its work stream; orders go through `sink` until workStreamClosed.
    virtual void workStreamOpened(const std::string& nodeId, std::shared_ptr<WorkOrderSink> sink,
                                  const Caller& caller = {}) = 0;
    /// The transport's stream for the node ended (only the transport calls it, for a stream
    /// it had opened with workStreamOpened).
    virtual void workStreamClosed(const std::string& nodeId) = 0;
    /// Throws TransportError for an unknown node id (the transport answers NOT_FOUND, and the
    /// node registers again).
    virtual void heartbeat(const Heartbeat& beat, const Caller& caller = {}) = 0;
    virtual void tileReceived(RenderedTile tile, const Caller& caller = {}) = 0;
};

/// The node's side of the same conversation (the transport implements it). Calls throw
/// TransportError when the server is unreachable or refuses.
class CoordinatorClient {
public:
    virtual ~CoordinatorClient() = default;
    virtual Registration registerNode(const NodeCapabilities& caps) = 0;
    /// Opens the work stream for this node id (after registerNode).
    virtual void openWorkStream(const std::string& nodeId) = 0;
    /// The next work order, or nullopt on timeout; throws TransportError when the stream ended
    /// (StreamClosedError when the server closed it on purpose).
    virtual std::optional<WorkOrder> nextWorkOrder(std::chrono::milliseconds timeout) = 0;
    virtual void sendTile(const RenderedTile& tile) = 0;
    virtual void heartbeat(const Heartbeat& beat) = 0;
};

}  // namespace lightbox::cluster
