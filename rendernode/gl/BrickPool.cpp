/// @brief Brick pool atlases, slot allocation and uploads.
#include "gl/BrickPool.h"

#include "gl/GlError.h"

#include <algorithm>
#include <cstring>
#include <string>

namespace lightbox::gl {

using brick::Channel;
using brick::ScalarType;
using namespace layout;

ScalarAtlasFormat scalarAtlasFormat(ScalarType type) {
    switch (type) {
        case ScalarType::UInt8:
            return {GL_R8, GL_RED, GL_UNSIGNED_BYTE, 255.f, 0.f};
        case ScalarType::UInt16:
            return {GL_R16, GL_RED, GL_UNSIGNED_SHORT, 65535.f, 0.f};
        case ScalarType::Int16:
            return {GL_R16, GL_RED, GL_UNSIGNED_SHORT, 65535.f, -32768.f};
        case ScalarType::Float32:
            return {GL_R32F, GL_RED, GL_FLOAT, 1.f, 0.f};
    }
    throw GlError("brick pool: unknown scalar type");
}

std::uint64_t bytesPerSlot(const brick::StoreMetadata& m, bool gradient, bool labels) {
    const std::uint64_t edge = static_cast<std::uint64_t>(m.brickSize) + 2 * brick::kApron;
    const std::uint64_t perSample =
        brick::bytesPerVoxel(m.scalarType) + (gradient ? 4u : 0u) + (labels ? 2u : 0u);
    return edge * edge * edge * perSample;
}

std::uint64_t budgetBytesPerSlot(const brick::StoreMetadata& m, bool gradient, bool labels) {
    return bytesPerSlot(m, gradient, labels) + sizeof(layout::BrickInfo) +
           sizeof(std::int32_t) * LB_CELL_BOXES_PER_SLOT;
}

std::array<int, 3> slotGridForBudget(const brick::StoreMetadata& m, bool gradient, bool labels,
                                     std::uint64_t budgetBytes, int max3DTextureSize) {
    const std::uint64_t perSlot = budgetBytesPerSlot(m, gradient, labels);
    const std::uint64_t fixed = sizeof(layout::PoolHeader);
    const std::uint64_t n = budgetBytes > fixed ? (budgetBytes - fixed) / perSlot : 0;
    const int perAxis = max3DTextureSize / (m.brickSize + 2 * static_cast<int>(brick::kApron));
    if (n < 1 || perAxis < 1)
        throw GlError("brick pool: a budget of " + std::to_string(budgetBytes) +
                      " bytes holds no brick of " + std::to_string(perSlot) + " bytes");
    // At most 64^3 (gy, gz) pairs: exhaustive search is cheap and finds the true best grid.
    std::array<int, 3> best{1, 1, 1};
    std::uint64_t bestCount = 1;
    int bestSpread = 0;
    for (int gz = 1; gz <= perAxis && static_cast<std::uint64_t>(gz) <= n; ++gz)
        for (int gy = 1; gy <= perAxis && static_cast<std::uint64_t>(gy) * gz <= n; ++gy) {
            const auto gx = static_cast<int>(std::min<std::uint64_t>(
                static_cast<std::uint64_t>(perAxis), n / (static_cast<std::uint64_t>(gy) * gz)));
            const std::uint64_t count = static_cast<std::uint64_t>(gx) * gy * gz;
            const int spread = std::max({gx, gy, gz}) - std::min({gx, gy, gz});
            if (count > bestCount || (count == bestCount && spread < bestSpread)) {
                best = {gx, gy, gz};
                bestCount = count;
                bestSpread = spread;
            }
        }
    return best;
}

BrickPool::BrickPool(const brick::StoreMetadata& m, const BrickPoolOptions& o)
    : scalarType_(m.scalarType),
      scalarFormat_(scalarAtlasFormat(m.scalarType)),
      edge_(m.brickSize + 2 * static_cast<int>(brick::kApron)) {
    if (o.gradient && !m.hasGradient)
        throw GlError("brick pool: gradients asked for but the store has none");
    if (o.labels && !m.hasLabels)
        throw GlError("brick pool: labels asked for but the store has none");
    GLint maxSize = 0;
    glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &maxSize);
    std::array<int, 3> size{};
    for (int a = 0; a < 3; ++a) {
        if (o.slotGrid[a] < 1) throw GlError("brick pool: slot grid must be at least 1 per axis");
        size[a] = o.slotGrid[a] * edge_;
        if (size[a] > maxSize)
            throw GlError("brick pool: " + std::to_string(o.slotGrid[a]) + " slots of " +
                          std::to_string(edge_) + " samples exceed GL_MAX_3D_TEXTURE_SIZE " +
                          std::to_string(maxSize));
    }
    const int count = o.slotGrid[0] * o.slotGrid[1] * o.slotGrid[2];
    cells_ = loader::cellLayout(int(m.brickSize));
    header_.cells = {cells_.cellEdge, cells_.cellsPerEdge, 0, 0};
    header_.atlasSize = {size[0], size[1], size[2], edge_};
    header_.slotGrid = {o.slotGrid[0], o.slotGrid[1], o.slotGrid[2], count};
    header_.scalarDecode = {scalarFormat_.decodeScale, scalarFormat_.decodeOffset,
                            static_cast<float>(m.rescaleSlope),
                            static_cast<float>(m.rescaleIntercept)};

    scalar_ = Texture(GL_TEXTURE_3D, scalarFormat_.internalFormat, size);
    scalar_.setFilter(GL_LINEAR);
    if (o.gradient) {
        gradient_ = Texture(GL_TEXTURE_3D, GL_RGBA8_SNORM, size);
        gradient_.setFilter(GL_LINEAR);
    }
    if (o.labels) labels_ = Texture(GL_TEXTURE_3D, GL_R16UI, size);  // nearest: ids never blend

    infos_.resize(static_cast<std::size_t>(count));
    for (int s = 0; s < count; ++s) {
        const auto org = slotOrigin(s);
        infos_[static_cast<std::size_t>(s)] = {
            {org[0], org[1], org[2], LB_FREE_SLOT}, {0, 0, 0, 0}, {0, 0, 0, 0}};
    }
    std::vector<std::byte> init(sizeof(layout::PoolHeader) +
                                infos_.size() * sizeof(layout::BrickInfo));
    std::memcpy(init.data(), &header_, sizeof header_);
    std::memcpy(init.data() + sizeof header_, infos_.data(),
                infos_.size() * sizeof(layout::BrickInfo));
    infoBuffer_ = Buffer(init.size(), init.data());
    cellBoxes_.resize(std::size_t(count) * LB_CELL_BOXES_PER_SLOT);
    for (int s = 0; s < count; ++s)  // until told otherwise, every cell may be visible
        setVisibleCellBox(s, everyCell());
    cellBoxBuffer_ = Buffer(cellBoxes_.size() * sizeof(std::int32_t), cellBoxes_.data());
    cellBoxesDirty_ = false;
    // Hand out low slots first: they are contiguous in the atlas, which keeps small working
    // sets cache-friendly.
    for (int s = count - 1; s >= 0; --s) free_.push_back(s);
}

std::size_t BrickPool::checked(int slot) const {
    if (slot < 0 || slot >= capacity())
        throw GlError("brick pool: slot " + std::to_string(slot) + " out of range");
    return static_cast<std::size_t>(slot);
}

std::array<int, 3> BrickPool::slotOrigin(int slot) const {
    checked(slot);
    const int gx = header_.slotGrid.x, gy = header_.slotGrid.y;
    return {slot % gx * edge_, slot / gx % gy * edge_, slot / (gx * gy) * edge_};
}

std::optional<int> BrickPool::allocate() {
    if (free_.empty()) return std::nullopt;
    const int s = free_.back();
    free_.pop_back();
    return s;
}

void BrickPool::release(int slot) {
    auto& info = infos_.at(checked(slot));
    if (info.atlasOrigin.w == LB_FREE_SLOT &&
        std::find(free_.begin(), free_.end(), slot) != free_.end())
        throw GlError("brick pool: slot " + std::to_string(slot) + " released twice");
    info.atlasOrigin.w = LB_FREE_SLOT;
    writeInfo(slot);
    free_.push_back(slot);
}

void BrickPool::writeInfo(int slot) {
    const auto i = checked(slot);
    infoBuffer_.write(sizeof(layout::PoolHeader) + i * sizeof(layout::BrickInfo),
                      std::as_bytes(std::span(&infos_[i], 1)));
}

void BrickPool::setBrickInfo(int slot, const layout::BrickInfo& info) {
    const auto org = slotOrigin(slot);
    auto& dst = infos_.at(checked(slot));
    dst = info;
    // The slot decides where the samples are, whatever the caller wrote.
    dst.atlasOrigin.x = org[0];
    dst.atlasOrigin.y = org[1];
    dst.atlasOrigin.z = org[2];
    writeInfo(slot);
}

void BrickPool::uploadChannel(int slot, Channel channel, std::span<const std::byte> decoded) {
    const auto org = slotOrigin(slot);
    const std::size_t samples = static_cast<std::size_t>(edge_) * edge_ * edge_;
    const Texture* tex = nullptr;
    GLenum format = 0, type = 0;
    std::size_t element = 0;
    const void* pixels = decoded.data();
    switch (channel) {
        case Channel::Scalar:
            tex = &scalar_;
            format = scalarFormat_.uploadFormat;
            type = scalarFormat_.uploadType;
            element = brick::bytesPerVoxel(scalarType_);
            break;
        case Channel::Gradient:
            tex = &gradient_;
            format = GL_RGBA;
            type = GL_BYTE;
            element = 4;
            break;
        case Channel::Label:
            tex = &labels_;
            format = GL_RED_INTEGER;
            type = GL_UNSIGNED_SHORT;
            element = 2;
            break;
    }
    if (!tex->id())
        throw GlError("brick pool: channel " + std::to_string(static_cast<int>(channel)) +
                      " is not held by this pool");
    if (decoded.size() != samples * element)
        throw GlError("brick pool: channel blob of " + std::to_string(decoded.size()) +
                      " bytes, expected " + std::to_string(samples * element));
    if (channel == Channel::Scalar && scalarType_ == ScalarType::Int16) {
        // Flip the sign bit: two's complement to offset binary, so that R16 UNORM holds it.
        uploadScratch_.resize(decoded.size());
        for (std::size_t i = 0; i < samples; ++i) {
            std::uint16_t v;
            std::memcpy(&v, decoded.data() + 2 * i, 2);
            v ^= 0x8000u;
            std::memcpy(uploadScratch_.data() + 2 * i, &v, 2);
        }
        pixels = uploadScratch_.data();
    }
    // The slot's previous brick's box no longer holds (label-only pools upload no scalars).
    if (channel == Channel::Scalar || channel == Channel::Label) {
        setVisibleCellBox(slot, everyCell());
    }
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);  // rows of 34 one-byte samples are not 4-aligned
    glTextureSubImage3D(tex->id(), 0, org[0], org[1], org[2], edge_, edge_, edge_, format, type,
                        pixels);
    checkGlError("uploading a brick");
}

void BrickPool::upload(int slot, const brick::BrickStoreReader& reader, std::uint32_t node) {
    if (node >= reader.nodes().size())
        throw GlError("brick pool: node " + std::to_string(node) + " is not in the store");
    const auto& rec = reader.nodes()[node];
    const auto put = [&](Channel c) {
        decodeScratch_.resize(rec.channels[static_cast<int>(c)].rawSize);
        try {
            reader.decode(node, c, decodeScratch_);
        } catch (const std::exception& e) {
            throw GlError(std::string("brick pool: ") + e.what());
        }
        uploadChannel(slot, c, decodeScratch_);
    };
    put(Channel::Scalar);
    if (gradient_.id()) put(Channel::Gradient);
    if (labels_.id()) put(Channel::Label);
    setBrickInfo(slot, rec, node);
}

void BrickPool::setBrickInfo(int slot, const brick::NodeRecord& rec, std::uint32_t node) {
    setBrickInfo(
        slot, {{0, 0, 0, static_cast<std::int32_t>(node)},
               {static_cast<std::int32_t>(rec.brick[0]), static_cast<std::int32_t>(rec.brick[1]),
                static_cast<std::int32_t>(rec.brick[2]), rec.level},
               {static_cast<float>(rec.minValue), static_cast<float>(rec.maxValue), rec.gradientMax,
                0.f}});
}

loader::CellBox BrickPool::everyCell() const {
    loader::CellBox all;
    all.empty = false;
    all.hi.fill(cells_.cellsPerEdge - 1);
    return all;
}

void BrickPool::setVisibleCellBoxes(int slot, const loader::OctantCellBoxes& boxes) {
    const int C = cells_.cellsPerEdge;
    std::int32_t* packed = &cellBoxes_[checked(slot) * LB_CELL_BOXES_PER_SLOT];
    for (int o = 0; o < loader::kCellOctants; ++o) {
        const loader::CellBox& box = boxes[std::size_t(o)];
        for (std::size_t a = 0; a < 3; ++a) {
            const auto span = loader::octantCellSpan(cells_, (o >> a & 1) != 0);
            if (!box.empty && (box.lo[a] < span[0] || box.lo[a] > box.hi[a] || box.hi[a] > span[1]))
                throw GlError("brick pool: a cell box outside its octant of the brick's " +
                              std::to_string(C) + " cells per edge");
        }
        packed[o] = box.empty ? LB_NO_VISIBLE_CELL
                              : box.lo[0] | box.lo[1] << 4 | box.lo[2] << 8 | box.hi[0] << 12 |
                                    box.hi[1] << 16 | box.hi[2] << 20;
    }
    cellBoxesDirty_ = true;
}

void BrickPool::setVisibleCellBox(int slot, const loader::CellBox& box) {
    const int C = cells_.cellsPerEdge;
    for (std::size_t a = 0; a < 3; ++a)
        if (!box.empty && (box.lo[a] < 0 || box.lo[a] > box.hi[a] || box.hi[a] >= C))
            throw GlError("brick pool: a cell box outside the brick's " + std::to_string(C) +
                          " cells per edge");
    setVisibleCellBoxes(slot, loader::octantCellBoxes(box, cells_));
}

std::int32_t BrickPool::packedCellBox(int slot, int octant) const {
    if (octant < 0 || octant >= LB_CELL_BOXES_PER_SLOT)
        throw GlError("brick pool: no octant " + std::to_string(octant));
    return cellBoxes_[checked(slot) * LB_CELL_BOXES_PER_SLOT + std::size_t(octant)];
}

void BrickPool::flushCellBoxes() {
    if (!cellBoxesDirty_) return;
    cellBoxBuffer_.write(0, std::as_bytes(std::span(cellBoxes_)));
    cellBoxesDirty_ = false;
}

void BrickPool::bind() const {
    glBindTextureUnit(LB_SCALAR_ATLAS_UNIT, scalar_.id());
    if (gradient_.id()) glBindTextureUnit(LB_GRADIENT_ATLAS_UNIT, gradient_.id());
    if (labels_.id()) glBindTextureUnit(LB_LABEL_ATLAS_UNIT, labels_.id());
    infoBuffer_.bindBase(GL_SHADER_STORAGE_BUFFER, LB_BRICK_POOL_BINDING);
    cellBoxBuffer_.bindBase(GL_SHADER_STORAGE_BUFFER, LB_CELL_BOX_BINDING);
    checkGlError("binding the brick pool");
}

std::uint64_t BrickPool::gpuBytes() const {
    const std::uint64_t texels =
        static_cast<std::uint64_t>(header_.atlasSize.x) * header_.atlasSize.y * header_.atlasSize.z;
    const std::uint64_t perSample =
        brick::bytesPerVoxel(scalarType_) + (gradient_.id() ? 4u : 0u) + (labels_.id() ? 2u : 0u);
    return texels * perSample + infoBuffer_.size() + cellBoxBuffer_.size();
}

}  // namespace lightbox::gl
