/// @brief Opens a brick store by mmap, validates its structure and decodes bricks at random.
#pragma once

#include "lightbox/brick/BlobCodec.h"
#include "lightbox/brick/BrickFormat.h"
#include "lightbox/brick/StoreMetadata.h"

#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <unordered_map>
#include <vector>

namespace lightbox::brick {

class BrickStoreReader {
public:
    /// Maps the file and validates header, metadata, node table and octree links.
    /// Blob checksums are checked when a blob is decoded (or by verify). Throws StoreError.
    explicit BrickStoreReader(const std::filesystem::path& path);
    /// Same checks over bytes already in memory (the fuzzer's entry point); not copied.
    explicit BrickStoreReader(std::span<const std::byte> bytes);
    ~BrickStoreReader();
    BrickStoreReader(const BrickStoreReader&) = delete;
    BrickStoreReader& operator=(const BrickStoreReader&) = delete;

    const StoreMetadata& metadata() const { return metadata_; }
    const OctreeLayout& layout() const { return layout_; }
    const FileHeader& header() const { return header_; }
    std::span<const NodeRecord> nodes() const { return nodes_; }
    std::uint32_t rootIndex() const { return 0; }

    std::optional<std::uint32_t> findNode(int level, std::uint32_t bx, std::uint32_t by,
                                          std::uint32_t bz) const;
    /// The stored (compressed) bytes of a channel, as a server streams them.
    std::span<const std::byte> storedBytes(std::uint32_t node, Channel channel) const;
    /// Decodes into out, which must hold rawSize bytes. Throws StoreError on a bad checksum.
    void decode(std::uint32_t node, Channel channel, std::span<std::byte> out) const;
    std::vector<std::byte> decode(std::uint32_t node, Channel channel) const;

    std::uint64_t fileSize() const { return bytes_.size(); }

private:
    void validate();

    std::span<const std::byte> bytes_;
    void* mapping_ = nullptr;
    std::size_t mappingSize_ = 0;
    FileHeader header_{};
    StoreMetadata metadata_;
    OctreeLayout layout_;
    std::vector<NodeRecord> nodes_;
    std::unordered_map<std::uint64_t, std::uint32_t> index_;  // (level, morton) -> node
};

/// Element size of a channel for a store's scalar type.
std::size_t channelElementSize(const StoreMetadata& m, Channel channel);

}  // namespace lightbox::brick
