/// @brief The reference renderer on real data (the public 'engine' CT) through a real brick
/// store, against brute-force sums and maxima of the raw voxels along axis-parallel rays.
#include "MemoryVolume.h"
#include "TestData.h"

#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/raycast/ReferenceRenderer.h"
#include "octree/OctreeBuilder.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>

using namespace lightbox;
using namespace lightbox::raycast;

namespace {

constexpr int kNx = 256, kNy = 256, kNz = 128;

std::vector<std::uint8_t> readEngine() {
    const auto path =
        test::dataDir() / "volumes/engine-ct/data/engine_256x256x128_uint8.raw.gz";
    gzFile f = gzopen(path.c_str(), "rb");
    if (!f) throw std::runtime_error("cannot open " + path.string());
    std::vector<std::uint8_t> raw(std::size_t(kNx) * kNy * kNz);
    const int n = gzread(f, raw.data(), unsigned(raw.size()));
    gzclose(f);
    if (n != int(raw.size())) throw std::runtime_error("short read of " + path.string());
    return raw;
}

}  // namespace

TEST(RealData, EngineCtThroughABrickStoreMatchesBruteForce) {
    const std::vector<std::uint8_t> raw = readEngine();
    auto at = [&](int x, int y, int z) {
        return raw[(std::size_t(z) * kNy + std::size_t(y)) * kNx + std::size_t(x)];
    };
    volume::VolumeInfo info;
    info.geometry.dims = {kNx, kNy, kNz};
    info.geometry.spacing = {1, 1, 1};
    info.scalarType = brick::ScalarType::UInt8;
    info.sourceFormat = "raw";
    test::MemoryVolume source(info, [&](int x, int y, int z) { return double(at(x, y, z)); });
    const auto dir = test::scratchDir("raycast-engine");
    octree::OctreeBuildOptions options;
    options.gradients = false;
    options.threads = 2;
    octree::buildOctree(source, nullptr, dir / "engine.lbx", options);
    const brick::BrickStoreReader reader(dir / "engine.lbx");
    const DenseVolume v = loadLevel0(reader, false);

    // Rays along the axes through voxel centres with a one-voxel step: the box is [-0.5, n-0.5]
    // so the midpoints land exactly on the voxel centres. X-ray is then sum(voxels) * 1 mm and
    // MIP the column's maximum, exactly.
    display::Scene scene;
    scene.mode = display::RenderMode::Xray;
    scene.quality.stepVoxels = 1.0;
    const RenderSetup xray = makeRenderSetup(scene, v.geometry, {}, nullptr);
    scene.mode = display::RenderMode::Mip;
    const RenderSetup mip = makeRenderSetup(scene, v.geometry, {}, nullptr);
    long nonZero = 0;
    for (int y = 0; y < kNy; y += 4)
        for (int x = 0; x < kNx; x += 4) {
            double sum = 0;
            for (int z = 0; z < kNz; ++z) sum += at(x, y, z);
            const Ray ray{{double(x), double(y), -10}, {0, 0, 1}, 0, kInfinity};
            const RayResult r = traceRay(xray, v, ray);
            ASSERT_NEAR(r.value, sum, 1e-6 * std::max(1.0, sum)) << x << "," << y;
            nonZero += sum > 0;
            // MIP along -y through voxel centres: the brute-force maximum of the column.
            int maxY = 0;
            for (int yy = 0; yy < kNy; ++yy) maxY = std::max<int>(maxY, at(x, yy, y / 2));
            const Ray across{{double(x), 300, double(y / 2)}, {0, -1, 0}, 0, kInfinity};
            EXPECT_DOUBLE_EQ(traceRay(mip, v, across).value, maxY) << x << "," << y / 2;
        }
    EXPECT_GT(nonZero, 1000);  // the engine fills much of the view
    std::filesystem::remove_all(dir);
}
