/// @brief Piecewise-linear transfer functions and the shipped presets.
#include "lightbox/raycast/TransferFunction.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using namespace lightbox;
using namespace lightbox::raycast;

namespace {
const std::filesystem::path kPresets = std::filesystem::path(LIGHTBOX_CONFIG_DIR) / "presets";
}

TEST(TransferFunction, PiecewiseLinearWithHeldEnds) {
    const TransferFunction tf({{0, {0, 0, 0, 0}}, {100, {1, 0.5, 0, 0.8}}, {200, {0, 1, 1, 0.2}}});
    EXPECT_DOUBLE_EQ(tf.sample(-50).a, 0);
    EXPECT_DOUBLE_EQ(tf.sample(50).r, 0.5);
    EXPECT_DOUBLE_EQ(tf.sample(50).a, 0.4);
    EXPECT_DOUBLE_EQ(tf.sample(100).g, 0.5);
    EXPECT_DOUBLE_EQ(tf.sample(150).b, 0.5);
    EXPECT_DOUBLE_EQ(tf.sample(150).a, 0.5);
    EXPECT_DOUBLE_EQ(tf.sample(1e9).a, 0.2);
    // NaN input yields the first point's colour, never NaN.
    const Rgba n = tf.sample(std::numeric_limits<double>::quiet_NaN());
    EXPECT_FALSE(std::isnan(n.a));
}

TEST(TransferFunction, OneValueSpikeIsAStepNotADivisionByZero) {
    const TransferFunction tf(
        {{99, {0, 0, 0, 0}}, {100, {0, 0, 0, 0}}, {100, {1, 1, 1, 1}}, {100, {1, 1, 1, 0}},
         {101, {0, 0, 0, 0}}});
    for (double v : {99.5, 99.999999, 100.0, 100.000001, 100.5}) {
        const Rgba c = tf.sample(v);
        EXPECT_TRUE(std::isfinite(c.a) && c.a >= 0 && c.a <= 1) << v;
    }
    EXPECT_DOUBLE_EQ(tf.sample(99.5).a, 0);
    EXPECT_DOUBLE_EQ(tf.sample(100.5).r, 0.5);
}

TEST(TransferFunction, OpaqueRange) {
    double lo, hi;
    TransferFunction({{0, {0, 0, 0, 0}}, {10, {0, 0, 0, 0.5}}, {20, {0, 0, 0, 0}}})
        .opaqueRange(lo, hi);
    EXPECT_DOUBLE_EQ(lo, 0);
    EXPECT_DOUBLE_EQ(hi, 20);
    TransferFunction({{0, {0, 0, 0, 0}}, {10, {0, 0, 0, 0}}}).opaqueRange(lo, hi);
    EXPECT_GT(lo, hi);
    TransferFunction({{0, {0, 0, 0, 0}}, {10, {0, 0, 0, 1}}}).opaqueRange(lo, hi);
    EXPECT_DOUBLE_EQ(lo, 0);
    EXPECT_TRUE(std::isinf(hi));
}

TEST(TransferFunction, PresetsLoadAndSeparateTheirTissues) {
    // CT in HU: air is transparent in every CT preset; dense bone is seen by ct-bone; contrast
    // blood (~300 HU) is the most opaque tissue of cta-vessels.
    for (const char* name : {"ct-bone", "ct-soft-tissue", "cta-vessels"}) {
        const TransferFunction tf = loadPreset(kPresets, name);
        EXPECT_DOUBLE_EQ(tf.sample(-1000).a, 0) << name;
    }
    const TransferFunction bone = loadPreset(kPresets, "ct-bone");
    EXPECT_DOUBLE_EQ(bone.sample(40).a, 0);  // soft tissue clear
    EXPECT_GT(bone.sample(1000).a, 0.5);
    const TransferFunction soft = loadPreset(kPresets, "ct-soft-tissue");
    EXPECT_GT(soft.sample(40).a, 0);
    EXPECT_LT(soft.sample(40).a, soft.sample(1000).a);
    const TransferFunction cta = loadPreset(kPresets, "cta-vessels");
    EXPECT_GT(cta.sample(350).a, cta.sample(1500).a);
    EXPECT_DOUBLE_EQ(cta.sample(40).a, 0);
    const TransferFunction mr = loadPreset(kPresets, "mr");
    EXPECT_DOUBLE_EQ(mr.sample(0).a, 0);
    EXPECT_GT(mr.sample(800).a, 0);

    display::TransferFunctionSpec spec;
    spec.preset = "ct-bone";
    EXPECT_EQ(resolveTransferFunction(spec, kPresets).points().size(), bone.points().size());
    spec.points = {{5, {1, 1, 1, 1}}};
    EXPECT_EQ(resolveTransferFunction(spec, kPresets).points().size(), 1u);
    EXPECT_THROW(loadPreset(kPresets, "no-such-preset"), display::ConfigError);
}
