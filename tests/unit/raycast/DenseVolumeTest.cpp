/// @brief Level 0 decoded from a real brick store equals the source voxels; trilinear sampling
/// reproduces linear fields exactly.
#include "MemoryVolume.h"
#include "TestData.h"

#include "lightbox/brick/BrickStoreReader.h"
#include "lightbox/raycast/DenseVolume.h"
#include "lightbox/raycast/ReferenceRenderer.h"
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

TEST(DenseVolume, LabelsOfABrickStoreRenderWithTheirTableColours) {
    volume::VolumeInfo info;
    info.geometry.dims = {20, 18, 17};
    info.scalarType = brick::ScalarType::UInt8;
    info.sourceFormat = "memory";
    test::MemoryVolume source(info, [](int x, int, int) { return double(x); });
    // Label 3 fills x >= 10, label 7 a small block inside it; 0 elsewhere.
    auto labelOf = [](int x, int y, int z) -> std::uint16_t {
        if (x >= 14 && y >= 5 && y < 9 && z >= 5 && z < 9) return 7;
        return x >= 10 ? 3 : 0;
    };
    volume::LabelTable table;
    table[3] = {"liver", {200, 100, 50}};
    table[7] = {"tumour", {0, 255, 0}};
    test::MemoryLabels labels(info.geometry, labelOf, table);
    const auto dir = test::scratchDir("raycast-labels");
    octree::OctreeBuildOptions options;
    options.brickSize = 16;
    options.gradients = false;
    options.threads = 1;
    octree::buildOctree(source, &labels, dir / "l.lbx", options);
    const brick::BrickStoreReader reader(dir / "l.lbx");
    const DenseVolume v = loadLevel0(reader, true);
    ASSERT_EQ(v.labels.size(), v.values.size());
    std::size_t mismatches = 0;
    for (int z = 0; z < 17; ++z)
        for (int y = 0; y < 18; ++y)
            for (int x = 0; x < 20; ++x) mismatches += v.labelAt(x, y, z) != labelOf(x, y, z);
    EXPECT_EQ(mismatches, 0u);

    display::Scene scene;
    scene.mode = display::RenderMode::Labels;
    const RenderSetup s =
        makeRenderSetup(scene, v.geometry, {}, nullptr, &reader.metadata().labels);
    // Along +x at y = z = 2 the first label met is 3, opaque: its table colour.
    RayResult r = traceRay(s, v, {{-5, 2, 2}, {1, 0, 0}, 0, kInfinity});
    EXPECT_NEAR(r.color.r, 200 / 255.0, 1e-3);
    EXPECT_NEAR(r.color.g, 100 / 255.0, 1e-3);
    // From the -x side at y = z = 6 the tumour (7) is met first: green.
    r = traceRay(s, v, {{30, 6, 6}, {-1, 0, 0}, 0, kInfinity});
    EXPECT_NEAR(r.color.g, 1, 1e-3);
    EXPECT_NEAR(r.color.r, 0, 1e-3);
    // A scene override hides the tumour: the liver shows through.
    scene.labels = {{7, {0, 1, 0, 1}, false}};
    const RenderSetup hidden =
        makeRenderSetup(scene, v.geometry, {}, nullptr, &reader.metadata().labels);
    r = traceRay(hidden, v, {{30, 6, 6}, {-1, 0, 0}, 0, kInfinity});
    EXPECT_NEAR(r.color.r, 200 / 255.0, 1e-3);
    std::filesystem::remove_all(dir);
}

TEST(DenseVolume, StoredGradientsShadeLikeTheAnalyticGradient) {
    // A linear field a . p in patient mm on a rotated, anisotropic grid, placed by a rotated
    // model: its world gradient is M^-T a = M a for a rotation M. The store's Sobel gradients,
    // decoded and mapped to world, must point the same way (quantised to about 0.5 degree).
    const Vec3 a{0.8, -0.3, 0.5};
    volume::VolumeInfo info;
    info.geometry.dims = {40, 36, 30};
    info.geometry.spacing = {0.7, 1.0, 1.4};
    info.geometry.origin = {-12, 4, 9};
    const double c = std::cos(0.4), s = std::sin(0.4);
    info.geometry.direction = {c, -s, 0, s, c, 0, 0, 0, 1};
    info.scalarType = brick::ScalarType::Float32;
    info.sourceFormat = "memory";
    test::MemoryVolume source(info, [&](int x, int y, int z) {
        const auto p = info.geometry.voxelToPatient({double(x), double(y), double(z)});
        return a.x * p[0] + a.y * p[1] + a.z * p[2];
    });
    const auto dir = test::scratchDir("raycast-gradients");
    octree::OctreeBuildOptions options;
    options.brickSize = 16;
    options.gradients = true;
    options.threads = 1;
    octree::buildOctree(source, nullptr, dir / "g.lbx", options);
    const brick::BrickStoreReader reader(dir / "g.lbx");
    const DenseVolume v = loadLevel0(reader, false, true);
    ASSERT_EQ(v.gradients.size(), v.values.size());

    display::Scene scene;
    scene.model.m = {0.6, 0, 0.8, 5, 0, 1, 0, -3, -0.8, 0, 0.6, 2, 0, 0, 0, 1};  // rotation
    const RenderSetup setup = makeRenderSetup(scene, v.geometry, {}, nullptr);
    const Vec3 expected = normalize(scene.model.transformVector(a));
    double worst = 0;
    for (Vec3 p : {Vec3{10, 10, 10}, Vec3{20.5, 17.25, 12.75}, Vec3{30, 25, 20}, Vec3{5, 30, 7}}) {
        const Vec3 g = setup.axisGradientToWorld.transformVector(sampleStoredGradient(v, p));
        const double angle = std::acos(std::min(1.0, dot(normalize(g), expected))) * 180 / M_PI;
        worst = std::max(worst, angle);
        EXPECT_NEAR(length(g), length(a), 0.1 * length(a));  // log magnitude within 9%
        // Central differences of the trilinear field, mapped with world -> voxel, agree too.
        const Vec3 gv = gradientVoxel(v, p);
        const auto& m = setup.worldToVoxel.m;
        const Vec3 gw{m[0] * gv.x + m[4] * gv.y + m[8] * gv.z,
                      m[1] * gv.x + m[5] * gv.y + m[9] * gv.z,
                      m[2] * gv.x + m[6] * gv.y + m[10] * gv.z};
        EXPECT_NEAR(dot(normalize(gw), expected), 1, 1e-9);
        EXPECT_NEAR(length(gw), length(a), 1e-4);
    }
    EXPECT_LT(worst, 1.0);

    // Through the renderer: an iso plane lit by the headlight has the closed-form Phong colour
    // c (ka + kd |n.d|) + ks |n.d|^shininess, with stored and with computed gradients.
    const auto pc = v.geometry.voxelToPatient({20, 18, 15});
    const Vec3 hitPoint = scene.model.transformPoint({pc[0], pc[1], pc[2]});
    scene.mode = display::RenderMode::Iso;
    scene.iso.value = a.x * pc[0] + a.y * pc[1] + a.z * pc[2];
    scene.quality.stepVoxels = 0.25;
    const Vec3 side = normalize(cross(expected, {0, 1, 0}));
    const Vec3 d = normalize(expected + side * 0.6);
    const Ray ray{hitPoint - d * 100, d, 0, kInfinity};
    const double ndl = std::abs(dot(expected, d));
    const auto& sh = scene.shading;
    const double colour = scene.iso.color[0] * (sh.ambient + sh.diffuse * ndl) +
                          sh.specular * std::pow(ndl, sh.shininess);
    for (bool stored : {true, false}) {
        RenderSetup iso = makeRenderSetup(scene, v.geometry, {}, nullptr);
        iso.storedGradients = stored;
        const RayResult r = traceRay(iso, v, ray);
        ASSERT_TRUE(r.hit);
        EXPECT_NEAR(r.depth, 100, 1e-3);
        EXPECT_NEAR(r.color.r, colour, stored ? 0.01 : 1e-6) << stored;
    }
    std::filesystem::remove_all(dir);
}
