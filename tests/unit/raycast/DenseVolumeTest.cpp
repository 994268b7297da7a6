/// @brief Level 0 decoded from a real brick store equals the source voxels; trilinear sampling
/// reproduces linear fields exactly.
#include "MemoryVolume.h"
#include "TestData.h"

#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/raycast/DenseVolume.h"
#include "octree/OctreeBuilder.h"

#include <gtest/gtest.h>

using namespace lightbox;
using namespace lightbox::raycast;

TEST(DenseVolume, TrilinearIsExactOnLinearFieldsAndClampsToEdge) {
    DenseVolume v;
    v.geometry.dims = {5, 4, 3};
    for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 5; ++i) v.values.push_back(float(2 * i - 3 * j + 5 * k));
    for (Vec3 p : {Vec3{0.3, 1.7, 0.2}, Vec3{3.99, 0.01, 1.5}, Vec3{4, 3, 2}})
        EXPECT_NEAR(sampleTrilinear(v, p), 2 * p.x - 3 * p.y + 5 * p.z, 1e-5);
    // Outside: the nearest edge value, as CLAMP_TO_EDGE.
    EXPECT_NEAR(sampleTrilinear(v, {-0.5, 1, 1}), sampleTrilinear(v, {0, 1, 1}), 1e-12);
    EXPECT_NEAR(sampleTrilinear(v, {1e30, 1, 1}), sampleTrilinear(v, {4, 1, 1}), 1e-12);
    const Vec3 g = gradientVoxel(v, {2, 1.5, 1});
    EXPECT_NEAR(g.x, 2, 1e-5);
    EXPECT_NEAR(g.y, -3, 1e-5);
    EXPECT_NEAR(g.z, 5, 1e-5);
}

TEST(DenseVolume, Level0OfABrickStoreEqualsTheSource) {
    // Dims that are not multiples of the brick size, int16 with a rescale.
    volume::VolumeInfo info;
    info.geometry.dims = {37, 21, 19};
    info.geometry.spacing = {0.7, 0.9, 1.3};
    info.geometry.origin = {-5, 10, 3};
    info.scalarType = brick::ScalarType::Int16;
    info.rescaleSlope = 0.5;
    info.rescaleIntercept = -1000;
    info.sourceFormat = "memory";
    test::MemoryVolume source(info, [](int x, int y, int z) {
        return double((x * 37 + y * 101 + z * 7) % 3000) - 1200;
    });
    const auto dir = test::scratchDir("raycast-level0");
    const auto store = dir / "v.lbx";
    octree::OctreeBuildOptions options;
    options.brickSize = 16;
    options.gradients = false;
    options.threads = 2;
    octree::buildOctree(source, nullptr, store, options);
    const brick::BrickStoreReader reader(store);
    const DenseVolume v = loadLevel0(reader, false);
    EXPECT_EQ(v.geometry.dims, info.geometry.dims);
    EXPECT_EQ(v.geometry.spacing, info.geometry.spacing);
    std::size_t mismatches = 0;
    for (int z = 0; z < 19; ++z)
        for (int y = 0; y < 21; ++y)
            for (int x = 0; x < 37; ++x)
                if (v.at(x, y, z) != float(0.5 * source.at(x, y, z) - 1000)) ++mismatches;
    EXPECT_EQ(mismatches, 0u);
    std::filesystem::remove_all(dir);
}
