/// @brief Writes a brick store to a temporary file and publishes it atomically on commit.
#pragma once

#include "lightbox/brick/BlobCodec.h"
#include "lightbox/brick/BrickFormat.h"
#include "lightbox/brick/StoreMetadata.h"

#include <array>
#include <filesystem>
#include <sys/types.h>
#include <vector>

namespace lightbox::brick {

/// A store's file mode: owner and group (the service's) read it, nobody else; set exactly,
/// whatever the umask.
inline constexpr mode_t kStoreFileMode = 0640;

class BrickStoreWriter {
public:
    /// Creates `<finalPath>.tmp-<pid>-<random>` beside finalPath (O_EXCL | O_NOFOLLOW, mode
    /// kStoreFileMode); stale temporaries of dead ingests are removed.
    BrickStoreWriter(std::filesystem::path finalPath, int brickSize);
    ~BrickStoreWriter();  ///< removes the temporary file unless commit() succeeded
    BrickStoreWriter(const BrickStoreWriter&) = delete;
    BrickStoreWriter& operator=(const BrickStoreWriter&) = delete;

    /// Appends one node's blobs; the channel records' offsets are filled in here.
    void addNode(NodeRecord node, std::array<EncodedBlob, kChannelCount>&& blobs);

    /// Links the octree, writes node table, metadata and header, fsyncs and renames.
    void commit(const StoreMetadata& metadata);

    std::uint64_t bytesWritten() const { return offset_; }
    const std::filesystem::path& temporaryPath() const { return tmpPath_; }

private:
    void append(const void* data, std::size_t size);
    void flush();
    void writeAll(const std::byte* data, std::size_t size);

    std::filesystem::path finalPath_;
    std::filesystem::path tmpPath_;
    int fd_ = -1;
    int brickSize_;
    std::uint64_t offset_ = 0;        // logical end of file, including buffered bytes
    std::uint64_t writebackStart_ = 0;  // first byte not yet handed to writeback
    std::vector<std::byte> buffer_;   // coalesces small blobs into large writes
    std::vector<NodeRecord> nodes_;
    bool committed_ = false;
};

}  // namespace lightbox::brick
