/// @brief Dead zone, sensitivity, axis mapping and time integration of the SpaceMouse motion
/// mapper against closed-form values; the config file and its one-line errors.
#include "lightbox/input/MotionMapper.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>

namespace lightbox::input {
namespace {

MotionConfig testConfig()
{
    MotionConfig c;
    c.fullScale = 350.0;
    c.deadZone = 0.1;
    c.translateMmPerSecond = 100.0;
    c.rotateDegPerSecond = 60.0;
    c.maxStepSeconds = 0.1;
    return c;
}

TEST(MotionMapper, DeadZoneAndRescaling)
{
    const MotionMapper m(testConfig());
    EXPECT_EQ(m.shape(0), 0.0);
    EXPECT_EQ(m.shape(30), 0.0);
    EXPECT_EQ(m.shape(35), 0.0);    // exactly the edge: 35 / 350 = 0.1
    EXPECT_EQ(m.shape(-35), 0.0);
    EXPECT_DOUBLE_EQ(m.shape(350), 1.0);
    EXPECT_DOUBLE_EQ(m.shape(-350), -1.0);
    EXPECT_DOUBLE_EQ(m.shape(700), 1.0);  // beyond full scale: clamped
    EXPECT_DOUBLE_EQ(m.shape(175), (0.5 - 0.1) / 0.9);
    EXPECT_DOUBLE_EQ(m.shape(-70), -(0.2 - 0.1) / 0.9);
}

TEST(MotionMapper, SensitivitySignAndIntegration)
{
    auto config = testConfig();
    config.translation[2].sensitivity = 0.5;
    config.translation[2].sign = -1.0;
    config.rotation[1].sensitivity = 2.0;
    const MotionMapper m(config);
    MotionState s;
    s.translation = {175, 0, -350};
    s.rotation = {0, 350, 20};  // rz inside the dead zone

    const auto rate = m.rate(s);
    EXPECT_DOUBLE_EQ(rate.translateMm[0], 100.0 * 0.4 / 0.9);
    EXPECT_EQ(rate.translateMm[1], 0.0);
    EXPECT_DOUBLE_EQ(rate.translateMm[2], -1.0 * 0.5 * 100.0 * -1.0);
    EXPECT_DOUBLE_EQ(rate.rotateDeg[1], 2.0 * 60.0);
    EXPECT_EQ(rate.rotateDeg[2], 0.0);

    const auto d = m.step(s, 0.05);
    EXPECT_DOUBLE_EQ(d.translateMm[0], 100.0 * 0.4 / 0.9 * 0.05);
    EXPECT_DOUBLE_EQ(d.translateMm[2], 50.0 * 0.05);
    EXPECT_DOUBLE_EQ(d.rotateDeg[1], 120.0 * 0.05);

    // A stall of half a second integrates as max_step_s, not as a jump.
    EXPECT_DOUBLE_EQ(m.step(s, 0.5).translateMm[2], 50.0 * 0.1);
    EXPECT_TRUE(m.step(s, -1.0).isZero());
    EXPECT_TRUE(m.step(MotionState{}, 0.05).isZero());
}

TEST(MotionMapper, AxisRemapping)
{
    auto config = testConfig();
    config.translation[1] = {2, -1.0, 1.0};  // world y from device z, inverted
    config.rotation[0] = {2, 1.0, 1.0};      // world rx from device rz
    const MotionMapper m(config);
    MotionState s;
    s.translation = {0, 0, 350};
    s.rotation = {0, 0, -350};
    const auto rate = m.rate(s);
    EXPECT_DOUBLE_EQ(rate.translateMm[1], -100.0);
    EXPECT_DOUBLE_EQ(rate.translateMm[2], 100.0);  // world z still from device z
    EXPECT_DOUBLE_EQ(rate.rotateDeg[0], -60.0);
}

TEST(MotionMapper, AdvanceIntegratesElapsedTime)
{
    MotionMapper m(testConfig());
    MotionState s;
    s.translation = {350, 0, 0};
    const auto t0 = std::chrono::steady_clock::time_point(std::chrono::seconds(100));
    EXPECT_TRUE(m.advance(s, t0).isZero());  // first call starts the clock
    EXPECT_DOUBLE_EQ(m.advance(s, t0 + std::chrono::milliseconds(20)).translateMm[0], 2.0);
    EXPECT_DOUBLE_EQ(m.advance(s, t0 + std::chrono::milliseconds(50)).translateMm[0], 3.0);
    m.setRotationEnabled(false);
    s.rotation = {350, 350, 350};
    const auto d = m.advance(s, t0 + std::chrono::milliseconds(60));
    EXPECT_DOUBLE_EQ(d.translateMm[0], 1.0);
    EXPECT_EQ(d.rotateDeg, (std::array<double, 3>{0, 0, 0}));
}

std::array<double, 3> transform(const std::array<double, 16>& m, std::array<double, 3> p)
{
    std::array<double, 3> out{};
    for (int i = 0; i < 3; ++i) {
        out[i] = m[i * 4] * p[0] + m[i * 4 + 1] * p[1] + m[i * 4 + 2] * p[2] + m[i * 4 + 3];
    }
    return out;
}

void expectNear(std::array<double, 3> a, std::array<double, 3> b)
{
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(a[i], b[i], 1e-12) << "component " << i;
}

TEST(MotionMapper, DeltaMatrixRotatesAboutPivotThenTranslates)
{
    MotionDelta d;
    d.rotateDeg = {0, 0, 90};
    d.translateMm = {1, 2, 3};
    const auto m = deltaMatrix(d, {10, 0, 0});
    // (20,0,0) is 10 mm right of the pivot; a quarter turn about z puts it 10 mm above it.
    expectNear(transform(m, {20, 0, 0}), {11, 12, 3});
    expectNear(transform(m, {10, 0, 0}), {11, 2, 3});  // the pivot only translates
    EXPECT_EQ(m[12], 0.0);
    EXPECT_EQ(m[15], 1.0);

    // x first, then z: (0,1,0) -> Rx(90) -> (0,0,1), which Rz leaves alone.
    MotionDelta xz;
    xz.rotateDeg = {90, 0, 90};
    const auto r = deltaMatrix(xz, {0, 0, 0});
    expectNear(transform(r, {0, 1, 0}), {0, 0, 1});
    expectNear(transform(r, {1, 0, 0}), {0, 1, 0});

    // applyDelta composes in world space: model first, then the delta.
    std::array<double, 16> model = {2, 0, 0, 5, 0, 2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1};
    const auto next = applyDelta(model, d, {10, 0, 0});
    expectNear(transform(next, {7.5, 0, 0}), transform(m, {20, 0, 0}));
}

TEST(MotionMapper, ButtonPressesBecomeActions)
{
    auto config = testConfig();
    config.buttons = {{0, ButtonAction::ResetView}, {1, ButtonAction::NextPreset},
                      {5, ButtonAction::None}};
    const MotionMapper m(config);
    EXPECT_EQ(m.pressedActions(0, 0b11),
              (std::vector<ButtonAction>{ButtonAction::ResetView, ButtonAction::NextPreset}));
    EXPECT_EQ(m.pressedActions(0b01, 0b11), (std::vector<ButtonAction>{ButtonAction::NextPreset}));
    EXPECT_TRUE(m.pressedActions(0b11, 0b00).empty());  // releases do nothing
    EXPECT_TRUE(m.pressedActions(0, 0b100100).empty()); // unmapped and "none"
}

TEST(MotionConfig, DefaultFileParses)
{
    const std::string path = std::string(LIGHTBOX_CONFIG_DIR) + "/input/spacemouse.json";
    const auto config = loadMotionConfig(path);
    std::ifstream in(path);
    const auto json = nlohmann::json::parse(in);
    EXPECT_EQ(config.deadZone, json["dead_zone"].get<double>());
    EXPECT_EQ(config.fullScale, json["full_scale"].get<double>());
    EXPECT_EQ(config.translateMmPerSecond, json["translate_mm_per_s"].get<double>());
    EXPECT_EQ(config.translation[1].source, 2);  // "from": "z"
    EXPECT_EQ(config.translation[1].sign, json["translation"]["y"]["sign"].get<double>());
    EXPECT_EQ(config.rotation[2].source, 1);     // "from": "ry"
    EXPECT_EQ(config.buttons.at(0), ButtonAction::ResetView);
    EXPECT_EQ(config.buttons.at(1), ButtonAction::NextPreset);
}

void expectError(const std::string& text, const std::string& fragment)
{
    try {
        parseMotionConfig(text, "mouse.json");
        ADD_FAILURE() << "accepted: " << text;
    } catch (const ConfigError& e) {
        const std::string what = e.what();
        EXPECT_EQ(what.find('\n'), std::string::npos) << what;
        EXPECT_EQ(what.rfind("mouse.json: ", 0), 0u) << what;
        EXPECT_NE(what.find(fragment), std::string::npos) << what;
    }
}

TEST(MotionConfig, ErrorsAreOneLine)
{
    expectError(R"({"dead_zone": 1.5})", "dead_zone must be in [0, 0.95], got 1.5");
    expectError(R"({"dead_zon": 0.1})", "dead_zon is not a known key");
    expectError(R"({"full_scale": 0})", "full_scale must be in (0, ");
    expectError(R"({"full_scale": "big"})", "full_scale must be a number");
    expectError(R"({"translation": {"y": {"from": "q"}}})",
                "translation.y.from must be one of x, y, z, got \"q\"");
    expectError(R"({"rotation": {"x": {"from": "x"}}})", "rotation.x.from must be one of rx");
    expectError(R"({"rotation": {"w": {}}})", "rotation.w is not a known key");
    expectError(R"({"translation": {"x": {"sign": 2}}})", "translation.x.sign must be 1 or -1");
    expectError(R"({"translation": {"x": {"sensitivity": -1}}})",
                "translation.x.sensitivity must be in [0, 100]");
    expectError(R"({"buttons": {"a": "reset_view"}})", "buttons.a must be a button index");
    expectError(R"({"buttons": {"64": "reset_view"}})", "buttons.64 must be a button index");
    expectError(R"({"buttons": {"0": "explode"}})", "buttons.0 is not an action");
    expectError(R"({"buttons": {"0": 3}})", "buttons.0 must be a string");
    expectError(R"([1, 2])", "(top level) must be an object");
    expectError("{\"dead_zone\": 0.1,\n", "invalid JSON");
    try {
        loadMotionConfig("/nonexistent/spacemouse.json");
        ADD_FAILURE();
    } catch (const ConfigError& e) {
        EXPECT_STREQ(e.what(), "/nonexistent/spacemouse.json: cannot be read");
    }
}

}  // namespace
}  // namespace lightbox::input
