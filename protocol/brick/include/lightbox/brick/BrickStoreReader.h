/// @brief Opens a brick store by mmap, validates its structure and decodes bricks at random.
#pragma once

#include "lightbox/brick/BlobCodec.h"
#include "lightbox/brick/BrickFormat.h"
#include "lightbox/brick/StoreMetadata.h"

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <unordered_map>
#include <vector>

namespace lightbox::brick {

/// Fetches the stored bytes of one blob from elsewhere (a node's brick client). Called from
/// decode workers concurrently; throws StoreError (or anything) when the blob cannot be had.
using BlobFetcher = std::function<std::vector<std::byte>(std::uint32_t node, Channel channel)>;

class BrickStoreReader {
public:
    /// Refetches of a remote blob whose checksum failed before decode() gives up.
    static constexpr int kRemoteAttempts = 3;

    /// Maps the file and validates header, metadata, node table and octree links.
    /// Blob checksums are checked when a blob is decoded (or by verify). Throws StoreError.
    explicit BrickStoreReader(const std::filesystem::path& path);
    /// Same checks over bytes already in memory (the fuzzer's entry point); not copied.
    explicit BrickStoreReader(std::span<const std::byte> bytes);
    /// A store whose blobs live elsewhere: `skeleton` is another reader's skeleton() (copied),
    /// validated like a file; decode() fetches each blob through `fetcher` and refetches one
    /// whose checksum fails (kRemoteAttempts in all), so a corrupted blob is never decoded.
    BrickStoreReader(std::span<const std::byte> skeleton, BlobFetcher fetcher);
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

    /// The label ids whose surface (the surface channel, FORMAT.md) has samples in this brick,
    /// ascending; empty where the store has no surfaces or none comes within the band here.
    /// Decodes the blob (checksum first); throws StoreError.
    std::vector<std::uint32_t> surfaceLabels(std::uint32_t node) const;
    /// The signed distance from each of the brick's (B+2)^3 samples (x fastest, apron included)
    /// to label `label`'s smoothed surface, in voxels of the brick's level, negative inside and
    /// clamped to +-kSurfaceBandVoxels. `out` must hold voxelsPerBrick() floats. Returns false,
    /// with every sample +kSurfaceBandVoxels (outside), where the brick holds none of the label.
    /// The surface is the zero crossing of the trilinear interpolation of these samples.
    /// Thread-safe like decode(); throws StoreError.
    bool labelSurface(std::uint32_t node, std::uint32_t label, std::span<float> out) const;

    /// The size of the store file (of the remote one for a remote reader).
    std::uint64_t fileSize() const { return header_.fileSize; }
    bool isRemote() const { return static_cast<bool>(fetcher_); }
    /// Header, node table and metadata: everything but the blobs, for a remote reader. An older
    /// store's "seriesUids" is left out (the header's metadata size and checksums follow).
    std::vector<std::byte> skeleton() const;
    /// Remote blobs refetched because their checksum failed (tests, logs).
    std::uint64_t refetchedBlobs() const { return refetched_.load(); }

private:
    /// Checks header, metadata and node table; `table` and `meta` point at their bytes, which
    /// for a file lie at the header's offsets and for a skeleton follow the header.
    void validate(std::uint64_t size, const std::byte* table, const std::byte* meta);
    void validateFile();

    std::span<const std::byte> bytes_;
    void* mapping_ = nullptr;
    std::size_t mappingSize_ = 0;
    FileHeader header_{};
    StoreMetadata metadata_;
    OctreeLayout layout_;
    std::vector<NodeRecord> nodes_;
    std::unordered_map<std::uint64_t, std::uint32_t> index_;  // (level, morton) -> node
    std::vector<std::byte> skeleton_;  // a remote reader's own copy
    BlobFetcher fetcher_;
    mutable std::atomic<std::uint64_t> refetched_{0};
};

/// Element size of a channel for a store's scalar type.
std::size_t channelElementSize(const StoreMetadata& m, Channel channel);

}  // namespace lightbox::brick
