/// @brief The GPU brick pool: 3D texture atlases of decoded bricks, slot allocation, brick info.
#pragma once

#include "gl/GlObjects.h"
#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/loader/EmptySpaceCells.h"
#include "shaders/BrickPoolLayout.h"

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

namespace lightbox::gl {

struct BrickPoolOptions {
    std::array<int, 3> slotGrid{8, 8, 8};  ///< slots per atlas axis
    bool gradient = false;                 ///< hold channel 1 (shading, boundary enhancement)
    bool labels = false;                   ///< hold channel 2
};

/// How the scalar atlas holds a store's dtype. Normalised formats keep the atlas filterable
/// (integer textures cannot be sampled trilinearly); the decode is exact on texel centres:
/// stored = texel * decodeScale + decodeOffset.
///  - uint8   -> GL_R8,   scale 255
///  - uint16  -> GL_R16,  scale 65535
///  - int16   -> GL_R16 of (stored + 32768) (sign bit flipped on upload), scale 65535,
///               offset -32768; unlike R16_SNORM this keeps -32768 apart from -32767
///  - float32 -> GL_R32F, scale 1
struct ScalarAtlasFormat {
    GLenum internalFormat = 0, uploadFormat = 0, uploadType = 0;
    float decodeScale = 1, decodeOffset = 0;
};
ScalarAtlasFormat scalarAtlasFormat(brick::ScalarType type);

/// GPU bytes one slot takes in the atlases of a pool holding these channels.
std::uint64_t bytesPerSlot(const brick::StoreMetadata& metadata, bool gradient, bool labels);
/// The same plus its info record and visible-cell boxes: what a slot costs a budget.
std::uint64_t budgetBytesPerSlot(const brick::StoreMetadata& metadata, bool gradient, bool labels);

/// The slot grid with the most slots whose atlases and info buffer fit `budgetBytes`, with no
/// axis over `max3DTextureSize` texels (the most cubic of equals). Throws GlError when not even
/// one slot fits.
std::array<int, 3> slotGridForBudget(const brick::StoreMetadata& metadata, bool gradient,
                                     bool labels, std::uint64_t budgetBytes, int max3DTextureSize);

/// Fixed-capacity pool of brick slots in 3D texture atlases: scalar (format above), gradient
/// (GL_RGBA8_SNORM, the store's snorm8x4 unchanged) and label (GL_R16UI). Each slot holds the
/// (B+2)^3 samples of one brick, apron included. A std430 storage buffer (PoolHeader, then one
/// BrickInfo per slot) tells shaders where each brick lives; brick_pool.glsl reads it.
/// The pool never holds a brick on the CPU beyond one decode buffer per channel.
class BrickPool {
public:
    /// Throws GlError when the atlases would exceed GL_MAX_3D_TEXTURE_SIZE or GPU memory, or
    /// when a channel is asked for that the store does not have.
    BrickPool(const brick::StoreMetadata& metadata, const BrickPoolOptions& options);

    int capacity() const { return header_.slotGrid.w; }
    int freeSlotCount() const { return static_cast<int>(free_.size()); }
    int brickEdge() const { return edge_; }  ///< B + 2 samples
    /// A free slot, or nothing when the pool is full (the loader then evicts by priority).
    std::optional<int> allocate();
    /// Returns a slot to the free list and marks it free in the info buffer.
    void release(int slot);

    /// Decodes the channels this pool holds for `node` and uploads them into `slot`.
    void upload(int slot, const brick::BrickStoreReader& reader, std::uint32_t node);
    /// Uploads one decoded channel ((B+2)^3 samples of its element size, x fastest).
    void uploadChannel(int slot, brick::Channel channel, std::span<const std::byte> decoded);
    /// Records which brick a slot holds (upload() does this from the node record).
    void setBrickInfo(int slot, const layout::BrickInfo& info);
    /// The same from the store's record of `node`: brick, level, min/max, gradient scale.
    void setBrickInfo(int slot, const brick::NodeRecord& record, std::uint32_t node);

    /// Per octant, the box of cells of the brick in `slot` that may be visible
    /// (EmptySpaceCells); kept on the CPU until flushCellBoxes(). Uploading a slot's scalar or
    /// label channel resets its boxes to every cell until this is called for it.
    void setVisibleCellBoxes(int slot, const loader::OctantCellBoxes& boxes);
    /// The same from one box for the whole brick, cut to each octant.
    void setVisibleCellBox(int slot, const loader::CellBox& box);
    /// The box of an octant of the slot as the shader reads it (packed as LB_CELL_BOX_BINDING
    /// says).
    std::int32_t packedCellBox(int slot, int octant) const;
    /// Uploads the boxes when one changed since the last flush.
    void flushCellBoxes();
    const loader::CellLayout& cellLayout() const { return cells_; }

    /// Binds the atlases to their LB_*_ATLAS_UNIT units and the buffer to LB_BRICK_POOL_BINDING.
    void bind() const;

    const layout::PoolHeader& header() const { return header_; }
    const layout::BrickInfo& brickInfo(int slot) const { return infos_.at(checked(slot)); }
    /// The slot's first texel in the atlases.
    std::array<int, 3> slotOrigin(int slot) const;
    const Texture& scalarAtlas() const { return scalar_; }
    const Texture& gradientAtlas() const { return gradient_; }
    const Texture& labelAtlas() const { return labels_; }
    /// Bytes of GPU memory the atlases and the info buffer take.
    std::uint64_t gpuBytes() const;

private:
    std::size_t checked(int slot) const;
    loader::CellBox everyCell() const;
    void writeInfo(int slot);

    brick::ScalarType scalarType_;
    ScalarAtlasFormat scalarFormat_;
    int edge_ = 34;
    layout::PoolHeader header_{};
    std::vector<layout::BrickInfo> infos_;
    std::vector<int> free_;
    Texture scalar_, gradient_, labels_;
    Buffer infoBuffer_, cellBoxBuffer_;
    loader::CellLayout cells_;
    std::vector<std::int32_t> cellBoxes_;  ///< per slot and octant, as LB_CELL_BOX_BINDING says
    bool cellBoxesDirty_ = false;
    std::vector<std::byte> decodeScratch_, uploadScratch_;
};

}  // namespace lightbox::gl
