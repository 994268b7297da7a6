/// @brief OpenVDB import checked against the analytic signed distance of a level-set sphere.
#include "TestData.h"
#include "VolumeTestUtil.h"
#include "volume/VolumeFiles.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetSphere.h>

#include <cmath>

using namespace lightbox;
namespace fs = std::filesystem;

namespace {

struct VdbScratch {
    fs::path dir = test::scratchDir("vdb");
    VdbScratch() { openvdb::initialize(); }
    ~VdbScratch() { fs::remove_all(dir); }
};

}  // namespace

TEST(VdbVolume, LevelSetSphereMatchesAnalyticDistance) {
    VdbScratch s;
    const float radius = 10.0f, voxel = 0.5f, halfWidth = 3.0f;
    const openvdb::Vec3f centre(2.0f, -3.0f, 5.5f);
    auto sphere =
        openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(radius, centre, voxel, halfWidth);
    sphere->setName("sphere");
    // A second, non-float grid first in the file: the reader must skip it.
    auto mask = openvdb::BoolGrid::create(false);
    mask->setName("mask");
    mask->tree().setValue(openvdb::Coord(0, 0, 0), true);
    openvdb::io::File((s.dir / "sphere.vdb").string()).write({mask, sphere});

    auto src = volume::openVolumeFile(s.dir / "sphere.vdb");
    const auto& info = src->info();
    const auto& g = info.geometry;
    EXPECT_EQ(info.scalarType, brick::ScalarType::Float32);
    EXPECT_EQ(info.sourceFormat, "vdb");
    for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(g.spacing[a], voxel, 1e-9);
        EXPECT_NEAR(g.direction[a * 3 + a], 1.0, 1e-12);
        // The narrow band spans the sphere plus about halfWidth voxels either side.
        const double extent = g.dims[a] * voxel;
        EXPECT_GT(extent, 2 * radius);
        EXPECT_LT(extent, 2 * radius + 2 * (halfWidth + 2) * voxel);
    }
    const double background = halfWidth * voxel;
    const std::size_t slice = std::size_t(g.dims[0] * g.dims[1]);
    std::vector<float> slab(slice * 4);
    std::size_t band = 0, outside = 0;
    for (std::int64_t z0 = 0; z0 < g.dims[2]; z0 += 4) {
        const std::int64_t n = std::min<std::int64_t>(4, g.dims[2] - z0);
        src->readSlices(z0, n, slab.data());
        for (std::int64_t k = 0; k < n; ++k)
            for (std::int64_t j = 0; j < g.dims[1]; ++j)
                for (std::int64_t i = 0; i < g.dims[0]; ++i) {
                    const auto p = g.voxelToPatient({double(i), double(j), double(z0 + k)});
                    const double d = std::sqrt((p[0] - centre[0]) * (p[0] - centre[0]) +
                                               (p[1] - centre[1]) * (p[1] - centre[1]) +
                                               (p[2] - centre[2]) * (p[2] - centre[2])) -
                                     radius;
                    const float v = slab[std::size_t(k) * slice + std::size_t(j * g.dims[0] + i)];
                    if (std::abs(d) < (halfWidth - 1) * voxel) {
                        ASSERT_NEAR(v, d, 0.05 * voxel) << i << "," << j << "," << z0 + k;
                        ++band;
                    } else if (std::abs(d) > (halfWidth + 1) * voxel) {
                        ASSERT_NEAR(std::abs(v), background, 1e-5);
                        ASSERT_EQ(v < 0, d < 0);
                        ++outside;
                    }
                }
    }
    EXPECT_GT(band, 10000u);
    EXPECT_GT(outside, 1000u);
}

TEST(VdbVolume, NamedGridAndRefusals) {
    VdbScratch s;
    auto a = openvdb::FloatGrid::create(0.0f);
    a->setName("a");
    a->tree().setValue(openvdb::Coord(1, 2, 3), 1.0f);
    auto b = openvdb::FloatGrid::create(0.0f);
    b->setName("b");
    b->setTransform(openvdb::math::Transform::createLinearTransform(2.0));
    b->tree().setValue(openvdb::Coord(-4, 5, 6), 7.0f);
    b->tree().setValue(openvdb::Coord(-2, 5, 7), 9.0f);
    auto iv = openvdb::Int32Grid::create(0);
    iv->setName("ints");
    iv->tree().setValue(openvdb::Coord(0, 0, 0), 1);
    openvdb::io::File((s.dir / "two.vdb").string()).write({a, b, iv});

    auto src = volume::openVdbVolume(s.dir / "two.vdb", std::string("b"));
    const auto& g = src->info().geometry;
    EXPECT_EQ(g.dims, (brick::Index3{3, 1, 2}));
    EXPECT_LT(test::dist(g.origin, {-8, 10, 12}), 1e-12);  // world of index (-4,5,6), voxel 2
    EXPECT_EQ(g.spacing, (brick::Vec3d{2, 2, 2}));
    std::vector<float> all(6);
    src->readSlices(0, 2, all.data());
    EXPECT_EQ(all, (std::vector<float>{7, 0, 0, 0, 0, 9}));
    test::expectInputError([&] { volume::openVdbVolume(s.dir / "two.vdb", std::string("zz")); },
                           "no grid named \"zz\"");
    test::expectInputError([&] { volume::openVdbVolume(s.dir / "two.vdb", std::string("ints")); },
                           "not a float grid");
    test::writeText(s.dir / "junk.vdb", "this is not a vdb file at all");
    test::expectInputError([&] { volume::openVolumeFile(s.dir / "junk.vdb"); }, "junk.vdb");
}
