/// @brief The GPU caster's CPU-side inputs: the transfer-function table against the function
/// it tabulates, and the packed parameter block against the render set-up.
#include "lightbox/raycast/CasterParams.h"
#include "lightbox/raycast/EndoscopeCamera.h"
#include "lightbox/raycast/PassComposition.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <numeric>
#include <random>

using namespace lightbox;
using namespace lightbox::raycast;
using namespace lightbox::gl::layout;

namespace {

const std::filesystem::path kPresets = std::filesystem::path(LIGHTBOX_CONFIG_DIR) / "presets";

// The raw row's entry a value reads, as the shader's tfAtTexel does (nearest texel).
Rgba tableAt(const TransferTable& t, int row, double value) {
    const float* c =
        &t.rgba[(std::size_t(row) * std::size_t(t.texels) + std::size_t(t.texelOf(value))) * 4];
    return {c[0], c[1], c[2], c[3]};
}

RenderSetup dvrSetup() {
    RenderSetup s;
    s.mode = display::RenderMode::Dvr;
    s.transferFunction = TransferFunction({{0, {0, 0, 0, 0}}, {1000, {1, 0.5, 0.25, 1}}});
    s.stepMm = 0.25;
    s.voxelMm = 0.5;
    s.earlyTermination = 0.98;
    s.shading = {0.3, 0.6, 0.2, 12};
    s.iso.value = 150;
    s.iso.color = {0.9, 0.8, 0.7};
    for (int i = 0; i < 16; ++i) s.worldToVoxel.m[std::size_t(i)] = 0.5 * i + 1;
    for (int i = 0; i < 16; ++i) s.axisGradientToWorld.m[std::size_t(i)] = -0.25 * i;
    s.clipPlanes = {{{1, 0, 0}, 5}, {{0, -1, 0}, 7}};
    return s;
}

}  // namespace

TEST(TransferTable, FewestTexelsThatHoldTheFunction) {
    // A ramp over the whole range: half a texel's change is 1 / 8190 at 4096 texels.
    EXPECT_EQ(transferTableTexels(TransferFunction({{0, {0, 0, 0, 0}}, {1000, {1, 1, 1, 1}}})),
              4096);
    // A full change over 4% of the range: 4096 texels give 163.8 texels for it (error 1/328),
    // 8192 give 327.6 (1/655, within 1/512).
    EXPECT_EQ(transferTableTexels(TransferFunction(
                  {{0, {0, 0, 0, 0}}, {40, {0, 0, 0, 1}}, {1000, {0, 0, 0, 1}}})),
              8192);
    // A step one unit wide over 3000 units: no table holds it.
    EXPECT_EQ(transferTableTexels(TransferFunction(
                  {{0, {0, 0, 0, 0}}, {1500, {0, 0, 0, 0}}, {1501, {1, 1, 1, 1}}, {3000, {1, 1, 1, 1}}})),
              0);
    // A single value: nothing to tabulate.
    EXPECT_EQ(transferTableTexels(TransferFunction(std::vector<display::TfPoint>{{7, {1, 1, 1, 1}}})), 0);
    EXPECT_TRUE(buildTransferTable(TransferFunction(std::vector<display::TfPoint>{{7, {1, 1, 1, 1}}}), 3, 0.5, 1).empty());
}

TEST(TransferTable, NearestReadStaysWithinTheStatedError) {
    for (const char* name : {"ct-soft-tissue", "ct-bone", "cta-vessels"}) {
        const TransferFunction tf = loadPreset(kPresets, name);
        const TransferTable t = buildTransferTable(tf, 4, 0.5, 1.0);
        if (t.empty()) continue;  // the caster scans the points instead
        ASSERT_EQ(t.rows, 5);
        ASSERT_EQ(t.rgba.size(), std::size_t(t.texels) * 4 * 5);
        const double v0 = tf.points().front().value, v1 = tf.points().back().value;
        std::mt19937 rng(11);
        std::uniform_real_distribution<double> u(v0, v1);
        double worst = 0;
        for (int i = 0; i < 20000; ++i) {
            const double v = u(rng);
            const Rgba want = tf.sample(v), got = tableAt(t, t.rows - 1, v);
            for (double e : {got.r - want.r, got.g - want.g, got.b - want.b, got.a - want.a})
                worst = std::max(worst, std::abs(e));
        }
        EXPECT_LE(worst, kTransferTableError + 1e-6) << name;
        // Below and above the points the ends hold.
        EXPECT_NEAR(tableAt(t, t.rows - 1, v0 - 1e4).a, tf.sample(v0).a, 1e-6) << name;
        EXPECT_NEAR(tableAt(t, t.rows - 1, v1 + 1e4).a, tf.sample(v1).a, 1e-6) << name;
    }
}

TEST(TransferTable, RowsHoldAlphaCorrectedForAFullStepPerLevel) {
    const TransferFunction tf({{0, {0, 0, 0, 0}}, {1000, {1, 0.5, 0.25, 0.8}}});
    const double step = 0.4, voxel = 0.8;
    const TransferTable t = buildTransferTable(tf, 3, step, voxel);
    ASSERT_EQ(t.texels, 4096);
    for (int i : {0, 1, 777, 2048, 4095}) {
        const double v = 1000.0 * i / 4095;
        const double a = tf.sample(v).a;
        for (int r = 0; r < 3; ++r) {
            const float* c = &t.rgba[(std::size_t(r) * 4096 + std::size_t(i)) * 4];
            EXPECT_NEAR(c[3], 1 - std::pow(1 - a, step * std::ldexp(1.0, r) / voxel), 1e-6);
            EXPECT_NEAR(c[0], tf.sample(v).r, 1e-6);
        }
        EXPECT_NEAR(t.rgba[(3 * 4096 + std::size_t(i)) * 4 + 3], a, 1e-6);  // the function
        EXPECT_EQ(t.texelOf(v), i);  // a texel centre reads itself
    }
}

TEST(CasterParams, TileStrideIsCoprimeAndSpreadsTheTiles) {
    for (int n : {1, 2, 7, 80, 96, 1024, 4096}) {
        const int s = workgroupTileStride(n);
        EXPECT_EQ(std::gcd(s, n), 1) << n;
        if (n > 2) {
            EXPECT_NEAR(double(s) / n, 0.618, 0.05) << n;
        }
    }
}

TEST(CasterParams, PackingPutsEverySetupFieldInItsNamedSlot) {
    const RenderSetup s = dvrSetup();
    display::DisplayModel d;
    d.kind = display::DisplayKind::Mono;
    d.mono.width = 320;
    d.mono.height = 240;
    const TransferTable t = buildTransferTable(s.transferFunction, 4, s.stepMm, s.voxelMm);
    const RaycastParams p = packRaycastParams(s, {512, 400, 275}, 32, d, t, 32);
    EXPECT_FLOAT_EQ(p.worldToVoxel[1].y, float(s.worldToVoxel.m[5]));
    EXPECT_FLOAT_EQ(p.worldToVoxel[2].w, float(s.worldToVoxel.m[11]));
    EXPECT_FLOAT_EQ(p.gradientToWorld[2].x, float(s.axisGradientToWorld.m[8]));
    EXPECT_EQ(p.clipPlaneCount, 2);
    EXPECT_FLOAT_EQ(p.clipPlanes[1].y, -1.f);
    EXPECT_FLOAT_EQ(p.clipPlanes[1].w, 7.f);
    EXPECT_EQ(p.dimX, 512);
    EXPECT_EQ(p.dimY, 400);
    EXPECT_EQ(p.dimZ, 275);
    EXPECT_EQ(p.brickSize, 32);
    EXPECT_EQ(p.tfPointCount, 2);
    EXPECT_EQ(p.imageWidth, 320);
    EXPECT_EQ(p.imageHeight, 240);
    EXPECT_EQ(p.tilesX, 10);
    EXPECT_EQ(p.tilesY, 8);
    EXPECT_EQ(p.tileStride, workgroupTileStride(80));
    EXPECT_EQ(p.imageCount, 0);
    EXPECT_FLOAT_EQ(p.stepMm, 0.25f);
    EXPECT_FLOAT_EQ(p.voxelMm, 0.5f);
    EXPECT_FLOAT_EQ(p.earlyTermination, 0.98f);
    EXPECT_FLOAT_EQ(p.isoValue, 150.f);
    EXPECT_FLOAT_EQ(p.isoColor.y, 0.8f);
    EXPECT_FLOAT_EQ(p.ambient, 0.3f);
    EXPECT_FLOAT_EQ(p.diffuse, 0.6f);
    EXPECT_FLOAT_EQ(p.specular, 0.2f);
    EXPECT_FLOAT_EQ(p.shininess, 12.f);
    // The opaque range, widened by float rounding: (0, 1000] has alpha > 0 up to +inf.
    EXPECT_LE(p.opaqueLo, 0.f);
    EXPECT_TRUE(std::isinf(p.opaqueHi));
    EXPECT_EQ(p.tfTableRows, 5);
    EXPECT_EQ(p.tfTableTexels, 4096);
    EXPECT_FLOAT_EQ(p.tfTableScale, float(t.scale));
    EXPECT_FLOAT_EQ(p.tfTableOffset, float(t.offset));
    EXPECT_EQ(p.lensViews, 0);

    RenderSetup many = s;
    many.clipPlanes.resize(LB_MAX_CLIP_PLANES + 1, {{1, 0, 0}, 0});
    EXPECT_THROW(packRaycastParams(many, {8, 8, 8}, 32, d, t, 32), std::invalid_argument);
}

TEST(CasterParams, LenticularOpticsAndPartialTiles) {
    display::DisplayModel d;
    d.kind = display::DisplayKind::Lenticular;
    d.lenticular.width = 100;
    d.lenticular.height = 33;
    d.lenticular.views = 9;
    d.lenticular.slant = 0.2;
    d.lenticular.offsetPx = 1.5;
    const RaycastParams p = packRaycastParams(dvrSetup(), {8, 8, 8}, 16, d, TransferTable{}, 16);
    EXPECT_EQ(p.tilesX, 7);
    EXPECT_EQ(p.tilesY, 3);
    EXPECT_EQ(p.lensViews, 9);
    EXPECT_FLOAT_EQ(p.lensPixelPitchMm, float(d.lenticular.pixelPitchMm));
    EXPECT_FLOAT_EQ(p.lensPitchMm, float(d.lenticular.lensPitchMm));
    EXPECT_FLOAT_EQ(p.lensGapMm, float(d.lenticular.gapMm));
    EXPECT_FLOAT_EQ(p.lensViewingDistanceMm, float(d.lenticular.viewingDistanceMm));
    EXPECT_FLOAT_EQ(p.lensSlant, 0.2f);
    EXPECT_FLOAT_EQ(p.lensOffsetPx, 1.5f);
    EXPECT_FLOAT_EQ(p.lensWidthPx, 100.f);
    EXPECT_FLOAT_EQ(p.lensHeightPx, 33.f);
    EXPECT_EQ(p.tfTableTexels, 0);  // no table: the caster scans the points
}

TEST(CasterParams, FlagsFollowFeaturesModeAndModulation) {
    RenderSetup s = dvrSetup();
    const TransferTable t = buildTransferTable(s.transferFunction, 2, s.stepMm, s.voxelMm);
    EXPECT_EQ(casterFlags(s, {}, t), LB_FLAG_TF_TABLE | LB_FLAG_TF_CORRECTED);
    EXPECT_EQ(casterFlags(s, {true, true, true}, t),
              LB_FLAG_STORED_GRADIENTS | LB_FLAG_SHADED | LB_FLAG_SKIP_CELLS | LB_FLAG_TF_TABLE |
                  LB_FLAG_TF_CORRECTED);
    EXPECT_EQ(casterFlags(s, {}, TransferTable{}), 0);  // no table: neither table flag
    s.boundaryEnhancement.enabled = true;  // alpha per sample: the table, uncorrected
    EXPECT_EQ(casterFlags(s, {}, t), LB_FLAG_BOUNDARY_ENHANCEMENT | LB_FLAG_TF_TABLE);
    s.boundaryEnhancement.enabled = false;
    s.viewDependentTransparency.enabled = true;
    EXPECT_EQ(casterFlags(s, {}, t), LB_FLAG_VIEW_DEPENDENT | LB_FLAG_TF_TABLE);
    s.viewDependentTransparency.enabled = false;
    s.mode = display::RenderMode::Mip;  // only DVR reads the table
    EXPECT_EQ(casterFlags(s, {false, false, false}, t), 0);
}

TEST(CasterParams, EndoscopeDisplayPacksTheLensOfTheSceneCamera) {
    display::DisplayModel d;
    d.name = "endoscope";
    d.kind = display::DisplayKind::Endoscope;
    d.endoscope.width = 200;
    d.endoscope.height = 160;
    display::Camera c;
    c.type = display::CameraType::Endoscope;
    c.eye = {1, 2, 3};
    c.lookAt = {1, 2, 50};
    c.up = {0, 1, 0};
    c.fovDeg = 120;
    c.viewAngleDeg = 30;
    c.distortion = {-0.3, 0.0};  // folds: g'(r) = 1 - 0.9 r^2 = 0 at r = 1.054
    c.nearMm = 4;
    RenderSetup s = dvrSetup();
    s.foreground.threshold = -450;
    const EndoscopeLens l = endoscopeLens(c, 200, 160);
    const RaycastParams p = packRaycastParams(s, {8, 8, 8}, 16, d, TransferTable{}, 16, &c);
    EXPECT_EQ(p.imageWidth, 200);
    EXPECT_EQ(p.imageHeight, 160);
    EXPECT_FLOAT_EQ(p.foregroundThreshold, -450.f);
    EXPECT_FLOAT_EQ(p.scopeEye.z, 3.f);
    EXPECT_FLOAT_EQ(p.scopeView.y, float(l.view.y));
    EXPECT_FLOAT_EQ(p.scopeRight.x, float(l.right.x));
    EXPECT_FLOAT_EQ(p.scopeUp.z, float(l.up.z));
    EXPECT_FLOAT_EQ(p.scopeTanHalfFov, float(std::tan(60 * std::numbers::pi / 180)));
    EXPECT_FLOAT_EQ(p.scopeK1, -0.3f);
    EXPECT_FLOAT_EQ(p.scopeRFold, float(l.rFold));
    EXPECT_FLOAT_EQ(p.scopeRhoMax, float(l.rhoMax));
    EXPECT_LT(p.scopeRhoMax, 1.f);  // the fold lies inside the image
    EXPECT_FLOAT_EQ(p.scopeNearMm, 4.f);
    EXPECT_FLOAT_EQ(p.scopeWidthPx, 200.f);
    c.distortion = {0.1, 0.0};  // never folds: 0 tells the shader so
    EXPECT_EQ(packRaycastParams(s, {8, 8, 8}, 16, d, TransferTable{}, 16, &c).scopeRFold, 0.f);
    EXPECT_THROW(packRaycastParams(s, {8, 8, 8}, 16, d, TransferTable{}, 16), std::invalid_argument);
}

TEST(PassComposition, NearerPassOverFartherPremultiplied) {
    RenderedImage a, b;
    a.width = b.width = 3;
    a.height = b.height = 1;
    a.pixels.resize(3);
    b.pixels.resize(3);
    // Pixel 0: b (half-transparent blue at 3 mm) in front of a (opaque red at 5 mm).
    a.pixels[0].color = {1, 0, 0, 1};
    a.pixels[0].depth = 5;
    a.pixels[0].hit = true;
    b.pixels[0].color = {0, 0, 0.5, 0.5};
    b.pixels[0].depth = 3;
    b.pixels[0].hit = true;
    // Pixel 1: only a hit; pixel 2: neither.
    a.pixels[1] = a.pixels[0];
    b.pixels[1].depth = -1;
    a.pixels[2].depth = b.pixels[2].depth = -1;
    const RenderedImage c = composeByDepth(a, b);
    EXPECT_DOUBLE_EQ(c.pixels[0].color.r, 0.5);
    EXPECT_DOUBLE_EQ(c.pixels[0].color.b, 0.5);
    EXPECT_DOUBLE_EQ(c.pixels[0].color.a, 1.0);
    EXPECT_DOUBLE_EQ(c.pixels[0].depth, 3);
    EXPECT_TRUE(c.pixels[0].hit);
    EXPECT_DOUBLE_EQ(c.pixels[1].color.r, 1);
    EXPECT_DOUBLE_EQ(c.pixels[1].depth, 5);
    EXPECT_FALSE(c.pixels[2].hit);
    EXPECT_DOUBLE_EQ(c.pixels[2].depth, -1);
    // Order does not matter where depths differ.
    EXPECT_DOUBLE_EQ(composeByDepth(b, a).pixels[0].color.r, 0.5);
    EXPECT_EQ(depthLimits(a), (std::vector<float>{5, 5, -1}));
    RenderedImage small = a;
    small.width = 2;
    small.pixels.resize(2);
    EXPECT_THROW(composeByDepth(a, small), std::invalid_argument);
}
