/// @brief A small brick store (scalar, gradient and label channels) built in a test's scratch
/// folder, for the streamer and residency tests; 95 nodes over four levels.
#pragma once

#include "MemoryVolume.h"
#include "TestData.h"

#include "octree/OctreeBuilder.h"

#include <cmath>
#include <cstdint>
#include <filesystem>

namespace lightbox::test {

/// Builds `dir / name`: 70x60x50 int16 (smooth field plus hashed noise, a constant corner so
/// Constant blobs occur), labels in slabs, gradients, 16^3 bricks.
inline std::filesystem::path buildStreamTestStore(const std::filesystem::path& dir,
                                                  const std::string& name) {
    volume::VolumeInfo info;
    info.geometry.dims = {70, 60, 50};
    info.geometry.spacing = {0.8, 0.9, 1.5};
    info.geometry.origin = {-20, 10, 5};
    info.scalarType = brick::ScalarType::Int16;
    info.rescaleSlope = 1.0;
    info.rescaleIntercept = -1024.0;
    info.sourceFormat = "memory";
    MemoryVolume vol(info, [](int x, int y, int z) {
        if (x < 20 && y < 20 && z < 20) return 100.0;
        const std::uint32_t h = (std::uint32_t(x) * 73856093u) ^ (std::uint32_t(y) * 19349663u) ^
                                (std::uint32_t(z) * 83492791u);
        return 1000.0 + 500.0 * std::sin(0.2 * x) * std::cos(0.15 * y) + 40.0 * z +
               double(h % 64u);
    });
    MemoryLabels labels(
        info.geometry, [](int x, int y, int z) { return std::uint16_t(((x + y + z) / 17) % 4); },
        {{1, {"one", {255, 0, 0}}}, {2, {"two", {0, 255, 0}}}, {3, {"three", {0, 0, 255}}}});
    octree::OctreeBuildOptions opt;
    opt.brickSize = 16;
    opt.gradients = true;
    opt.threads = 2;
    const auto path = dir / name;
    octree::buildOctree(vol, &labels, path, opt);
    return path;
}

}  // namespace lightbox::test
