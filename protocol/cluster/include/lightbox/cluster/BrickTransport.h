/// @brief The brick service's contract in plain C++: the catalog a server serves and the client
/// a node fetches blobs with. gRPC stays behind these interfaces (protocol/grpc).
#pragma once

#include "lightbox/cluster/Coordination.h"

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace lightbox::cluster {

/// An unknown dataset or blob key (the transport answers NOT_FOUND).
class NotFoundError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// One store the brick service serves. No patient data: the id is the file's stem.
struct DatasetInfo {
    std::string id;
    std::array<std::int64_t, 3> dims{0, 0, 0};
    std::array<double, 3> spacing{0, 0, 0};
    std::string scalarType;  ///< "uint8", "int16", "uint16", "float32"
    int levels = 0;
    std::uint64_t storedBytes = 0;  ///< the store file's size
    std::string status;             ///< "ok" or "error: <one line>"
};

/// One channel of one octree node; `channel` is a brick::Channel value (0 scalar, 1 gradient,
/// 2 label).
struct BlobKey {
    std::uint32_t node = 0;
    std::uint8_t channel = 0;
    friend bool operator==(const BlobKey&, const BlobKey&) = default;
};

/// Stored blob bytes shared between a cache and the replies that send them.
using SharedBlob = std::shared_ptr<const std::vector<std::byte>>;

/// What the brick service serves (server side; server/bricks BrickLibrary implements it).
/// Called from the transport's threads concurrently.
class BrickCatalog {
public:
    virtual ~BrickCatalog() = default;
    /// Every store, with its status; `rescan` looks at the data directory first.
    virtual std::vector<DatasetInfo> list(bool rescan) = 0;
    /// The store's metadata JSON. Throws NotFoundError (unknown or failed store).
    virtual std::string metadataJson(const std::string& datasetId) = 0;
    /// BrickStoreReader::skeleton() of the store. Throws NotFoundError.
    virtual std::vector<std::byte> skeleton(const std::string& datasetId) = 0;
    /// The blob's stored (compressed) bytes, never decoded. Throws NotFoundError.
    virtual SharedBlob storedBytes(const std::string& datasetId, BlobKey key) = 0;
};

/// A node's view of a brick service. Every call throws TransportError when the server is
/// unreachable, refuses, or does not answer within the client's deadline; safe to call from
/// many threads.
class BrickClient {
public:
    /// Priority of fetch()'s own request when the key was not requested before: a decode
    /// worker waits for it, so it goes ahead of prefetches.
    static constexpr int kDemandPriority = 1 << 20;

    virtual ~BrickClient() = default;
    virtual std::vector<DatasetInfo> listDatasets(bool rescan = false) = 0;
    virtual std::string metadataJson(const std::string& datasetId) = 0;
    virtual std::vector<std::byte> skeleton(const std::string& datasetId) = 0;
    /// Queues keys at `priority` (higher first) without waiting; take each with fetch() or
    /// drop it with cancel(), since arrived blobs are held until then.
    virtual void request(const std::string& datasetId, const std::vector<BlobKey>& keys,
                         int priority) = 0;
    /// Drops queued keys: the server does not send those not sent yet, and arrived ones are
    /// discarded. A fetch() waiting for a cancelled key throws TransportError.
    virtual void cancel(const std::string& datasetId, const std::vector<BlobKey>& keys) = 0;
    /// The blob's stored bytes, waiting for it (requesting it at kDemandPriority unless already
    /// requested). Throws NotFoundError for a key the server does not have.
    virtual std::vector<std::byte> fetch(const std::string& datasetId, BlobKey key) = 0;
};

}  // namespace lightbox::cluster
