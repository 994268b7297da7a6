/// @brief Recording files (parse, errors, round trip) and replay timing with an injected clock.
#include "lightbox/input/MotionMapper.h"
#include "lightbox/input/ReplaySource.h"

#include "TestData.h"

#include <gtest/gtest.h>

#include <condition_variable>
#include <mutex>

namespace lightbox::input {
namespace {

using namespace std::chrono_literals;
using Duration = ReplayClock::Duration;

/// Time jumps to each deadline at once; deadlines past `blockAfter` wait for stop.
class FakeClock final : public ReplayClock {
public:
    explicit FakeClock(Duration start, Duration blockAfter = Duration::max())
        : now_(start), blockAfter_(blockAfter)
    {
    }

    Duration now() override
    {
        std::lock_guard lock(mutex_);
        return now_;
    }

    bool waitUntil(Duration deadline, std::stop_token stop) override
    {
        std::unique_lock lock(mutex_);
        deadlines_.push_back(deadline);
        if (deadline > blockAfter_) {
            blocked_ = true;
            cv_.notify_all();
            cv_.wait(lock, stop, [] { return false; });
            return false;
        }
        if (deadline > now_) now_ = deadline;
        return !stop.stop_requested();
    }

    void waitBlocked()
    {
        std::unique_lock lock(mutex_);
        cv_.wait(lock, [&] { return blocked_; });
    }

    std::vector<Duration> deadlines()
    {
        std::lock_guard lock(mutex_);
        return deadlines_;
    }

private:
    std::mutex mutex_;
    std::condition_variable_any cv_;
    Duration now_;
    Duration blockAfter_;
    bool blocked_ = false;
    std::vector<Duration> deadlines_;
};

std::string dataFile(const std::string& name)
{
    return std::string(LIGHTBOX_INPUT_TEST_DATA) + "/" + name;
}

TEST(ReportRecording, ParsesCommentsBlankLinesAndBothHexStyles)
{
    const auto rec = ReportRecording::parse("# header\n\n  0.5 0102ff\n0.75\t03 01 00  \n",
                                            "inline");
    ASSERT_EQ(rec.reports.size(), 2u);
    EXPECT_EQ(rec.reports[0].seconds, 0.5);
    EXPECT_EQ(rec.reports[0].bytes, (std::vector<std::uint8_t>{0x01, 0x02, 0xff}));
    EXPECT_EQ(rec.reports[1].seconds, 0.75);
    EXPECT_EQ(rec.reports[1].bytes, (std::vector<std::uint8_t>{0x03, 0x01, 0x00}));
}

TEST(ReportRecording, RoundTripsThroughTextAndRecorder)
{
    const auto original = ReportRecording::load(dataFile("navigator-push-x.rec"));
    const auto again = ReportRecording::parse(original.serialize(), "serialized");
    ASSERT_EQ(again.reports.size(), original.reports.size());
    for (std::size_t i = 0; i < original.reports.size(); ++i) {
        EXPECT_DOUBLE_EQ(again.reports[i].seconds, original.reports[i].seconds);
        EXPECT_EQ(again.reports[i].bytes, original.reports[i].bytes);
    }

    const auto dir = test::scratchDir("input-recorder");
    {
        ReportRecorder recorder(dir / "out.rec");
        recorder.write(0.25, {0x01, 0x5e, 0x01, 0, 0, 0, 0});
        recorder.write(1.5, {0x03, 0x02});
    }
    const auto written = ReportRecording::load(dir / "out.rec");
    ASSERT_EQ(written.reports.size(), 2u);
    EXPECT_EQ(written.reports[0].seconds, 0.25);
    EXPECT_EQ(written.reports[1].bytes, (std::vector<std::uint8_t>{0x03, 0x02}));
    std::filesystem::remove_all(dir);
}

void expectParseError(const std::string& text, const std::string& expected)
{
    try {
        ReportRecording::parse(text, "rec.txt");
        ADD_FAILURE() << "accepted: " << text;
    } catch (const ConfigError& e) {
        EXPECT_EQ(std::string(e.what()), expected);
    }
}

TEST(ReportRecording, MalformedLinesAreOneLineErrors)
{
    expectParseError("0.0 01 02\n0.1 0g\n",
                     "rec.txt:2: report bytes must be hex pairs, got \"0g\"");
    expectParseError("0.0 010\n", "rec.txt:1: report bytes must be hex pairs, got \"0\"");
    expectParseError("x 01\n", "rec.txt:1: expected a time in seconds at the start of the line");
    expectParseError("# c\n1.0 01\n0.5 01\n", "rec.txt:3: time goes backwards");
    expectParseError("-1 01\n", "rec.txt:1: negative time");
    expectParseError("0.5\n", "rec.txt:1: expected whitespace after the time");
    expectParseError("0.5   \n0.6 01", "rec.txt:1: expected whitespace after the time");
    expectParseError("0.5,01\n", "rec.txt:1: expected whitespace after the time");
    try {
        ReportRecording::load("/nonexistent/x.rec");
        ADD_FAILURE();
    } catch (const ConfigError& e) {
        EXPECT_STREQ(e.what(), "/nonexistent/x.rec: cannot be read");
    }
}

TEST(ReplaySource, DeliversAtRecordedTimesScaledBySpeed)
{
    const auto start = Duration(5s);
    auto clock = std::make_shared<FakeClock>(start);
    ReplaySource::Options options;
    options.speed = 2.0;
    options.clock = clock;
    auto source = ReplaySource::fromFile(dataFile("navigator-push-x.rec"), options);

    std::vector<Duration> times;
    std::vector<MotionUpdate> updates;
    source->start([&](const MotionUpdate& u) {
        times.push_back(clock->now());
        updates.push_back(u);
    });
    source->waitFinished();
    source->stop();

    const auto rec = ReportRecording::load(dataFile("navigator-push-x.rec"));
    // Every report, then the rest update at the end (the last state was already at rest: none).
    ASSERT_EQ(times.size(), rec.reports.size());
    for (std::size_t i = 0; i < times.size(); ++i) {
        const auto offset = std::chrono::duration<double>(rec.reports[i].seconds / 2);
        const auto expected = start + std::chrono::duration_cast<Duration>(offset);
        EXPECT_EQ(times[i], expected) << "report " << i;
    }
    // The same decode path as a device: the third report is x = 50.
    EXPECT_EQ(updates[2].state.translation, (std::array<int, 3>{50, 0, 0}));
    EXPECT_EQ(updates[6].state.translation, (std::array<int, 3>{350, -6, 2}));
    const auto status = source->status();
    EXPECT_FALSE(status.running);
    EXPECT_EQ(status.detail, "finished");
    EXPECT_EQ(status.deviceName, "replay: navigator-push-x.rec");
    EXPECT_EQ(status.accepted, rec.reports.size());
    EXPECT_EQ(status.rejected, 0u);
}

TEST(ReplaySource, ButtonEdgesAndRejectedReports)
{
    auto clock = std::make_shared<FakeClock>(Duration(0));
    ReplaySource::Options options;
    options.clock = clock;
    auto buttons = ReplaySource::fromFile(dataFile("navigator-buttons.rec"), options);
    std::vector<std::pair<std::uint64_t, std::uint64_t>> edges;
    buttons->start([&](const MotionUpdate& u) { edges.emplace_back(u.pressed, u.released); });
    buttons->waitFinished();
    buttons->stop();
    const std::vector<std::pair<std::uint64_t, std::uint64_t>> expected = {
        {0b01, 0}, {0, 0b01}, {0b10, 0}, {0b01, 0}, {0, 0b11}};
    EXPECT_EQ(edges, expected);

    auto malformed = ReplaySource::fromFile(dataFile("malformed.rec"), options);
    std::vector<MotionState> states;
    malformed->start([&](const MotionUpdate& u) { states.push_back(u.state); });
    malformed->waitFinished();
    malformed->stop();
    // The one good report (x,y,z = 10,20,30), then the rest update as the recording ends.
    ASSERT_EQ(states.size(), 2u);
    EXPECT_EQ(states[0].translation, (std::array<int, 3>{10, 20, 30}));
    EXPECT_EQ(states[1], MotionState{});
    EXPECT_EQ(malformed->status().rejected, 5u);
    EXPECT_EQ(malformed->status().accepted, 1u);
}

TEST(ReplaySource, StopInterruptsAWaitAndReturnsToRest)
{
    // Reports at 0 and 0.016 play; the one at 0.032 s waits until stop.
    auto clock = std::make_shared<FakeClock>(Duration(0), Duration(20ms));
    ReplaySource::Options options;
    options.clock = clock;
    auto source = ReplaySource::fromFile(dataFile("navigator-twist-rz.rec"), options);
    std::mutex mutex;
    std::vector<MotionState> states;
    source->start([&](const MotionUpdate& u) {
        std::lock_guard lock(mutex);
        states.push_back(u.state);
    });
    clock->waitBlocked();
    EXPECT_TRUE(source->status().running);
    EXPECT_TRUE(source->status().connected);
    source->stop();
    std::lock_guard lock(mutex);
    ASSERT_EQ(states.size(), 3u);
    EXPECT_EQ(states[1].rotation, (std::array<int, 3>{0, 0, -350}));
    EXPECT_EQ(states[2], MotionState{});  // stopped mid-twist: the model must not keep turning
    EXPECT_EQ(source->status().detail, "stopped");
    EXPECT_FALSE(source->status().connected);
}

TEST(ReplaySource, LoopsUntilStopped)
{
    // A clock that blocks once the replay reaches its third pass.
    auto clock = std::make_shared<FakeClock>(Duration(0), Duration(10s));
    ReplaySource::Options options;
    options.clock = clock;
    options.loop = true;
    const auto rec = ReportRecording::parse("0.0 03 01 00\n4.0 03 00 00\n", "loop");
    ReplaySource source(rec, "loop", options);
    std::atomic<int> updates{0};
    source.start([&](const MotionUpdate&) { ++updates; });
    clock->waitBlocked();
    source.stop();
    // Pass 1 origin 0 (deadlines 0, 4), pass 2 origin 4 (4, 8), pass 3 origin 8 (8, then 12
    // blocks): five reports, then the rest update on stop (button 0 was down).
    EXPECT_EQ(updates.load(), 6);
    const auto deadlines = clock->deadlines();
    ASSERT_EQ(deadlines.size(), 6u);
    EXPECT_EQ(deadlines[3], Duration(8s));
    EXPECT_EQ(deadlines[5], Duration(12s));
}

TEST(ReplaySource, RefusesANonPositiveSpeed)
{
    ReplaySource::Options options;
    options.speed = 0.0;
    EXPECT_THROW(ReplaySource(ReportRecording{}, "x", options), ConfigError);
}

}  // namespace
}  // namespace lightbox::input
