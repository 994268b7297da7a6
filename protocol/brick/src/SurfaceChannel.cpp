#include "lightbox/brick/SurfaceChannel.h"

#include <algorithm>
#include <cstring>
#include <string>

namespace lightbox::brick {

std::span<const std::int8_t> SurfaceBlobView::plane(std::uint32_t id) const {
    const auto it = std::lower_bound(labels.begin(), labels.end(), id);
    if (it == labels.end() || *it != id) return {};
    return planes.subspan(static_cast<std::size_t>(it - labels.begin()) * voxels, voxels);
}

std::size_t surfaceLabelCountForSize(std::uint64_t rawSize, std::size_t voxels) {
    // The header is shorter than one plane for every allowed count, so the count is the quotient.
    const std::uint64_t k = voxels ? rawSize / voxels : 0;
    if (k == 0 || k > kMaxSurfaceLabelsPerBrick ||
        surfaceBlobHeaderSize(k) + k * voxels != rawSize)
        throw StoreError("surface blob of " + std::to_string(rawSize) +
                         " bytes does not hold planes of " + std::to_string(voxels) + " samples");
    return static_cast<std::size_t>(k);
}

SurfaceBlobView viewSurfaceBlob(std::span<const std::byte> raw, std::size_t voxels) {
    const std::size_t k = surfaceLabelCountForSize(raw.size(), voxels);
    std::uint16_t count = 0;
    std::memcpy(&count, raw.data(), 2);
    if (count != k) throw StoreError("surface blob's label count disagrees with its size");
    SurfaceBlobView v;
    v.voxels = voxels;
    v.labels.resize(k);
    std::memcpy(v.labels.data(), raw.data() + 2, 2 * k);
    for (std::size_t i = 0; i < k; ++i)
        if (v.labels[i] == 0 || (i > 0 && v.labels[i] <= v.labels[i - 1]))
            throw StoreError("surface blob's label ids are not ascending non-zero ids");
    const std::size_t h = surfaceBlobHeaderSize(k);
    v.planes = {reinterpret_cast<const std::int8_t*>(raw.data() + h), k * voxels};
    return v;
}

std::vector<std::byte> packSurfaceBlob(std::span<const std::uint16_t> labels,
                                       std::span<const std::int8_t> planes, std::size_t voxels) {
    const std::size_t k = labels.size();
    if (k == 0 || k > kMaxSurfaceLabelsPerBrick || planes.size() != k * voxels)
        throw StoreError("surface blob needs 1 to " + std::to_string(kMaxSurfaceLabelsPerBrick) +
                         " labels with one plane each");
    const std::size_t h = surfaceBlobHeaderSize(k);
    std::vector<std::byte> out(h + planes.size(), std::byte{0});
    const auto count = static_cast<std::uint16_t>(k);
    std::memcpy(out.data(), &count, 2);
    std::memcpy(out.data() + 2, labels.data(), 2 * k);
    std::memcpy(out.data() + h, planes.data(), planes.size());
    return out;
}

}  // namespace lightbox::brick
