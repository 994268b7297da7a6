/// @brief The controller's piecewise integration and button actions between polls, with a
/// scripted source and an injected clock, against closed-form sums.
#include "lightbox/input/ReplaySource.h"
#include "lightbox/input/SpaceMouseController.h"
#include "lightbox/input/SpaceMouseDevice.h"

#include <gtest/gtest.h>

namespace lightbox::input {
namespace {

using Clock = SpaceMouseController::Clock;

/// Reports pushed by the test on its own thread, through the MotionSource decode path.
class ScriptedSource final : public MotionSource {
public:
    void start(Callback callback) override { setCallback(std::move(callback)); }
    void stop() override {}
    void push(std::vector<std::uint8_t> bytes) { deliver(bytes); }
    /// A report that says when it happened (as a replay on the steady clock does).
    void pushAt(std::vector<std::uint8_t> bytes, Clock::time_point at) { deliver(bytes, at); }
};

struct Fixture {
    Clock::time_point t{std::chrono::seconds(1000)};
    ScriptedSource* source = nullptr;
    std::unique_ptr<SpaceMouseController> controller;

    Fixture()
    {
        MotionConfig config;
        config.fullScale = 350;
        config.deadZone = 0.0;
        config.translateMmPerSecond = 100;
        config.rotateDegPerSecond = 90;
        config.maxStepSeconds = 1.0;
        config.buttons = {{0, ButtonAction::ResetView}, {1, ButtonAction::ToggleRotation}};
        auto scripted = std::make_unique<ScriptedSource>();
        source = scripted.get();
        controller = std::make_unique<SpaceMouseController>(std::move(scripted), config,
                                                            [this] { return t; });
        controller->start();
    }

    void at(double seconds) { t = Clock::time_point(std::chrono::seconds(1000)) +
                                  std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(seconds)); }
};

TEST(SpaceMouseController, IntegratesEachStretchAtItsOwnState)
{
    Fixture f;
    f.at(0.2);
    f.source->push({0x01, 0x5e, 0x01, 0, 0, 0, 0});  // x = 350: full scale
    f.at(0.5);
    f.source->push({0x01, 0xaf, 0x00, 0, 0, 0, 0});  // x = 175: half
    f.at(0.6);
    auto tick = f.controller->poll();
    // At rest 0..0.2, 100 mm/s for 0.3 s, 50 mm/s for 0.1 s.
    EXPECT_NEAR(tick.delta.translateMm[0], 30.0 + 5.0, 1e-9);
    EXPECT_EQ(tick.delta.translateMm[1], 0.0);
    EXPECT_TRUE(tick.actions.empty());
    f.at(0.8);
    EXPECT_NEAR(f.controller->poll().delta.translateMm[0], 10.0, 1e-9);
    f.source->push({0x01, 0, 0, 0, 0, 0, 0});
    f.at(1.8);
    EXPECT_TRUE(f.controller->poll().empty());
}

TEST(SpaceMouseController, AReportDeliveredLateEndsTheStateBeforeItWhenItHappened)
{
    // A replayed push of 0.3 s at full scale whose release arrives 0.25 s late, after a poll:
    // the motion is the recording's 30 mm, not the 55 mm the delivery times would give.
    Fixture f;
    const auto when = [](double seconds) {
        return Clock::time_point(std::chrono::seconds(1000)) +
               std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
    };
    f.at(0.2);
    f.source->pushAt({0x01, 0x5e, 0x01, 0, 0, 0, 0}, when(0.2));
    f.at(0.7);
    const double first = f.controller->poll().delta.translateMm[0];
    EXPECT_NEAR(first, 50.0, 1e-9);  // what had been held by then
    f.at(0.75);
    f.source->pushAt({0x01, 0, 0, 0, 0, 0, 0}, when(0.5));
    f.at(0.9);
    const double second = f.controller->poll().delta.translateMm[0];
    EXPECT_NEAR(first + second, 30.0, 1e-9);
    // A report without a time still ends the state when it arrives.
    f.source->push({0x01, 0x5e, 0x01, 0, 0, 0, 0});
    f.at(1.0);
    f.source->push({0x01, 0, 0, 0, 0, 0, 0});
    EXPECT_NEAR(f.controller->poll().delta.translateMm[0], 10.0, 1e-9);
}

TEST(SpaceMouseController, ButtonPressesBetweenPollsAreKeptAndToggleRotation)
{
    Fixture f;
    f.source->push({0x02, 0, 0, 0, 0, 0x5e, 0x01});  // rz = 350
    f.at(0.1);
    f.source->push({0x03, 0x01, 0x00});  // reset pressed and released before the poll
    f.source->push({0x03, 0x00, 0x00});
    f.at(0.2);
    auto tick = f.controller->poll();
    EXPECT_EQ(tick.actions, (std::vector<ButtonAction>{ButtonAction::ResetView}));
    EXPECT_NEAR(tick.delta.rotateDeg[2], 90.0 * 0.2, 1e-9);

    f.source->push({0x03, 0x02, 0x00});  // rotation off
    f.at(0.5);
    tick = f.controller->poll();
    EXPECT_EQ(tick.actions, (std::vector<ButtonAction>{ButtonAction::ToggleRotation}));
    EXPECT_EQ(tick.delta.rotateDeg[2], 0.0);
    EXPECT_FALSE(f.controller->rotationEnabled());
}

TEST(SpaceMouseController, MakeSourcePicksReplayOrDevice)
{
    const auto replay =
        SpaceMouseController::makeSource(std::string(LIGHTBOX_INPUT_TEST_DATA) +
                                         "/navigator-buttons.rec");
    EXPECT_NE(dynamic_cast<ReplaySource*>(replay.get()), nullptr);
    const auto device = SpaceMouseController::makeSource({});
    EXPECT_NE(dynamic_cast<SpaceMouseDevice*>(device.get()), nullptr);
    EXPECT_THROW(SpaceMouseController::makeSource("/nonexistent.rec"), ConfigError);
}

}  // namespace
}  // namespace lightbox::input
