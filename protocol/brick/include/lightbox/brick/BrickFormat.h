/// @brief On-disk layout of a brick store: header, node records, codecs. See FORMAT.md.
#pragma once

#include "lightbox/brick/VolumeGeometry.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <vector>

namespace lightbox::brick {

/// Any store that is malformed, truncated or fails a checksum. what() is one line.
class StoreError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

inline constexpr std::array<char, 8> kStoreMagic{'L', 'B', 'X', 'B', 'R', 'I', 'C', 'K'};
/// Version 2 added the surface channel (a fourth ChannelRecord per node). Readers open 1 and 2;
/// a version-1 reader refuses a version-2 file by its version field.
inline constexpr std::uint32_t kFormatVersion = 2;
inline constexpr std::uint32_t kOldestReadableVersion = 1;
inline constexpr std::uint32_t kApron = 1;
inline constexpr std::uint64_t kBlobAlignment = 8;
inline constexpr std::uint64_t kFirstBlobOffset = 4096;
/// Octree nodes a store may hold: a 3000^3 volume at the default 32^3 bricks (1500^3 at 16^3).
/// Bounds the skeleton a node receives and the reader's allocations.
inline constexpr std::uint64_t kMaxNodeCount = std::uint64_t{1} << 20;
/// Metadata bytes a store may hold (its JSON: geometry, histogram, label table).
inline constexpr std::uint64_t kMaxMetadataBytes = std::uint64_t{16} << 20;

enum class Channel : std::uint8_t { Scalar = 0, Gradient = 1, Label = 2, Surface = 3 };
inline constexpr int kChannelCount = 4;
/// Channels of a version-1 node record (scalar, gradient, label).
inline constexpr int kChannelCountV1 = 3;

enum class Codec : std::uint8_t {
    Absent = 0,    ///< the channel is not stored for this node
    Raw = 1,       ///< stored bytes are the (filtered) voxels
    Zstd = 2,      ///< one zstd frame of the (filtered) voxels
    Constant = 3,  ///< every voxel equals ChannelRecord::constant; no bytes stored
};

enum class Filter : std::uint8_t {
    None = 0,
    ByteShuffle = 1,  ///< byte planes split by element size before compression
};

/// Where one channel of one brick lives. 48 bytes, little-endian.
struct ChannelRecord {
    std::uint64_t offset = 0;      ///< from the start of the file
    std::uint32_t storedSize = 0;  ///< bytes at offset
    std::uint32_t rawSize = 0;     ///< decoded bytes: (B+2)^3 * elementSize
    Codec codec = Codec::Absent;
    Filter filter = Filter::None;
    std::uint8_t elementSize = 0;
    std::uint8_t reserved0 = 0;
    std::uint32_t reserved1 = 0;
    std::uint64_t checksum = 0;  ///< XXH3-64 of the stored bytes (of `constant` for Constant)
    std::array<std::uint8_t, 8> constant{};
    std::uint64_t reserved2 = 0;
};
static_assert(sizeof(ChannelRecord) == 48);

/// One octree node: a brick at (level, bx, by, bz). 240 bytes, little-endian (192 in version 1,
/// which lacks the last ChannelRecord).
struct NodeRecord {
    std::uint8_t level = 0;
    std::uint8_t childMask = 0;  ///< bit (dx | dy<<1 | dz<<2) set where that child exists
    std::uint16_t reserved0 = 0;
    std::array<std::uint32_t, 3> brick{0, 0, 0};  ///< brick coordinates at its level
    std::uint32_t firstChild = 0;  ///< index of the first existing child; children are contiguous
    std::uint32_t parent = 0;      ///< index of the parent; the root is its own parent
    double minValue = 0;           ///< stored (not rescaled) units, over the brick and its apron
    double maxValue = 0;
    float gradientMax = 0;  ///< largest gradient magnitude in real units per mm (scale of channel 1)
    std::uint32_t reserved1 = 0;
    std::array<ChannelRecord, kChannelCount> channels{};
};
static_assert(sizeof(NodeRecord) == 240);
inline constexpr std::uint32_t kNodeRecordSizeV1 = 192;
static_assert(offsetof(NodeRecord, channels) + kChannelCountV1 * sizeof(ChannelRecord) ==
              kNodeRecordSizeV1);

/// Fixed 128-byte header at offset 0. Written last, so a partial file never has the magic.
struct FileHeader {
    std::array<char, 8> magic{};
    std::uint32_t version = 0;
    std::uint32_t headerSize = 0;
    std::uint64_t fileSize = 0;
    std::uint64_t metadataOffset = 0;
    std::uint64_t metadataSize = 0;
    std::uint64_t metadataChecksum = 0;
    std::uint64_t nodeTableOffset = 0;
    std::uint64_t nodeCount = 0;
    std::uint64_t nodeTableChecksum = 0;
    std::uint32_t nodeRecordSize = 0;
    std::uint32_t brickSize = 0;
    std::array<std::uint8_t, 40> reserved{};
    std::uint64_t headerChecksum = 0;  ///< XXH3-64 of the 120 bytes before it
};
static_assert(sizeof(FileHeader) == 128);

/// The largest skeleton (header, node table, metadata) a valid store can have.
inline constexpr std::uint64_t kMaxSkeletonBytes =
    sizeof(FileHeader) + kMaxNodeCount * sizeof(NodeRecord) + kMaxMetadataBytes;

/// 64-bit Morton code of brick coordinates (21 bits each).
std::uint64_t mortonEncode(std::uint32_t x, std::uint32_t y, std::uint32_t z);

/// Per-level sizes of the octree: level 0 is full resolution, the last level is one brick.
struct LevelLayout {
    int level = 0;
    Index3 dims{};  ///< voxels at this level: ceil(dims0 / 2^level)
    Index3 grid{};  ///< bricks: ceil(dims / brickSize)
    std::int64_t brickCount() const { return grid[0] * grid[1] * grid[2]; }
};

class OctreeLayout {
public:
    OctreeLayout() = default;
    OctreeLayout(const Index3& dims0, int brickSize);
    int brickSize() const { return brickSize_; }
    int levelCount() const { return static_cast<int>(levels_.size()); }
    int topLevel() const { return levelCount() - 1; }
    const LevelLayout& level(int l) const { return levels_.at(static_cast<std::size_t>(l)); }
    /// Voxels per brick including the apron: (B+2)^3.
    std::size_t voxelsPerBrick() const;
    /// Geometry of a level: spacing * 2^L, origin at the centre of its first 2^L block.
    VolumeGeometry levelGeometry(const VolumeGeometry& g0, int l) const;

private:
    int brickSize_ = 32;
    std::vector<LevelLayout> levels_;
};

std::uint64_t checksum64(const void* data, std::size_t size);

}  // namespace lightbox::brick
