/// @brief Decoding of hand-written SpaceMouse report recordings against values worked out by
/// hand from their bytes.
#include "lightbox/input/ReportRecording.h"
#include "lightbox/input/SpaceMouseReport.h"

#include <gtest/gtest.h>

#include <vector>

namespace lightbox::input {
namespace {

ReportRecording recording(const std::string& name)
{
    return ReportRecording::load(std::string(LIGHTBOX_INPUT_TEST_DATA) + "/" + name);
}

struct Step {
    ReportKind kind;
    MotionState state;
};

std::vector<Step> decodeAll(const ReportRecording& rec, ReportDecoder& decoder)
{
    std::vector<Step> steps;
    for (const auto& r : rec.reports) {
        if (auto result = decoder.feed(r.bytes)) steps.push_back({result.report->kind,
                                                                  decoder.state()});
    }
    return steps;
}

MotionState motion(std::array<int, 3> t, std::array<int, 3> r, std::uint64_t b = 0)
{
    return {t, r, b};
}

TEST(SpaceMouseReport, SplitReportsPushingPlusX)
{
    ReportDecoder decoder;
    const auto steps = decodeAll(recording("navigator-push-x.rec"), decoder);
    // 0x0032 = 50, 0x00c8 = 200, 0xfffd = -3, 0x015e = 350, 0xfffa = -6, 0xffff = -1.
    const std::vector<MotionState> expected = {
        motion({0, 0, 0}, {0, 0, 0}),     motion({0, 0, 0}, {0, 0, 0}),
        motion({50, 0, 0}, {0, 0, 0}),    motion({50, 0, 0}, {0, 0, 0}),
        motion({200, -3, 0}, {0, 0, 0}),  motion({200, -3, 0}, {1, 0, 0}),
        motion({350, -6, 2}, {1, 0, 0}),  motion({350, -6, 2}, {0, -1, 0}),
        motion({0, 0, 0}, {0, -1, 0}),    motion({0, 0, 0}, {0, 0, 0}),
    };
    ASSERT_EQ(steps.size(), expected.size());
    for (std::size_t i = 0; i < steps.size(); ++i) {
        EXPECT_EQ(steps[i].state, expected[i]) << "report " << i;
        EXPECT_EQ(steps[i].kind, i % 2 == 0 ? ReportKind::Translation : ReportKind::Rotation);
    }
    EXPECT_EQ(decoder.counters().accepted, 10u);
    EXPECT_EQ(decoder.counters().rejected(), 0u);
}

TEST(SpaceMouseReport, SplitReportsTwistingRz)
{
    ReportDecoder decoder;
    const auto steps = decodeAll(recording("navigator-twist-rz.rec"), decoder);
    // 0xff9c = -100, 0xfea2 = -350, 0xfff6 = -10.
    const std::vector<std::array<int, 3>> expected = {
        {0, 0, -100}, {0, 0, -350}, {5, -10, -350}, {0, 0, 0}};
    ASSERT_EQ(steps.size(), expected.size());
    for (std::size_t i = 0; i < steps.size(); ++i) {
        EXPECT_EQ(steps[i].kind, ReportKind::Rotation);
        EXPECT_EQ(steps[i].state.rotation, expected[i]) << "report " << i;
        EXPECT_EQ(steps[i].state.translation, (std::array<int, 3>{0, 0, 0}));
    }
}

TEST(SpaceMouseReport, ButtonPresses)
{
    ReportDecoder decoder;
    const auto steps = decodeAll(recording("navigator-buttons.rec"), decoder);
    const std::vector<std::uint64_t> expected = {0b01, 0b00, 0b10, 0b11, 0b00};
    ASSERT_EQ(steps.size(), expected.size());
    for (std::size_t i = 0; i < steps.size(); ++i) {
        EXPECT_EQ(steps[i].kind, ReportKind::Buttons);
        EXPECT_EQ(steps[i].state.buttons, expected[i]) << "report " << i;
    }
}

TEST(SpaceMouseReport, SingleThirteenByteReport)
{
    ReportDecoder decoder;
    const auto rec = recording("wireless-single.rec");
    ASSERT_EQ(rec.reports.size(), 4u);
    auto first = decoder.feed(rec.reports[0].bytes);
    ASSERT_TRUE(first);
    EXPECT_EQ(first.report->kind, ReportKind::Motion);
    // 0x0010 = 16, 0xfff0 = -16, 0x012c = 300.
    EXPECT_EQ(decoder.state(), motion({16, -16, 0}, {0, 0, 300}));
    ASSERT_TRUE(decoder.feed(rec.reports[1].bytes));
    // The int16 extremes: 0x8000 = -32768, 0x7fff = 32767.
    EXPECT_EQ(decoder.state(), motion({-350, 350, -32768}, {32767, 1, 0}));
    auto battery = decoder.feed(rec.reports[2].bytes);
    EXPECT_FALSE(battery);
    EXPECT_EQ(battery.reason, RejectReason::UnknownId);
    ASSERT_TRUE(decoder.feed(rec.reports[3].bytes));
    EXPECT_EQ(decoder.state(), motion({-350, 350, -32768}, {32767, 1, 0}, 1));
    EXPECT_EQ(decoder.counters().accepted, 3u);
    EXPECT_EQ(decoder.counters().unknownId, 1u);
}

TEST(SpaceMouseReport, MalformedReportsAreRefusedAndCounted)
{
    ReportDecoder decoder;
    const auto rec = recording("malformed.rec");
    std::vector<RejectReason> reasons;
    for (const auto& r : rec.reports) {
        if (auto result = decoder.feed(r.bytes); !result) reasons.push_back(result.reason);
    }
    EXPECT_EQ(reasons, (std::vector<RejectReason>{RejectReason::BadLength, RejectReason::BadLength,
                                                  RejectReason::UnknownId, RejectReason::BadLength,
                                                  RejectReason::BadLength}));
    EXPECT_EQ(decoder.counters().badLength, 4u);
    EXPECT_EQ(decoder.counters().unknownId, 1u);
    EXPECT_EQ(decoder.counters().accepted, 1u);
    // Only the last, well-formed report changed the state.
    EXPECT_EQ(decoder.state(), motion({10, 20, 30}, {0, 0, 0}));

    const auto empty = SpaceMouseReport::decode({});
    EXPECT_FALSE(empty);
    EXPECT_EQ(empty.reason, RejectReason::Empty);
    // A button report longer than 8 bytes of mask does not fit the 64-bit state.
    const std::vector<std::uint8_t> longButtons(10, 0x03);
    EXPECT_EQ(SpaceMouseReport::decode(longButtons).reason, RejectReason::BadLength);
}

TEST(SpaceMouseReport, WideButtonMask)
{
    // SpaceMouse Enterprise style: 4 bytes of mask, buttons 0, 9 and 30.
    const std::vector<std::uint8_t> bytes = {0x03, 0x01, 0x02, 0x00, 0x40};
    const auto result = SpaceMouseReport::decode(bytes);
    ASSERT_TRUE(result);
    EXPECT_EQ(*result.report->buttons, (1ULL << 0) | (1ULL << 9) | (1ULL << 30));
}

TEST(SpaceMouseReport, SupportedDeviceTable)
{
    const auto* navigator = findDeviceModel(0x046d, 0xc626);
    ASSERT_NE(navigator, nullptr);
    EXPECT_EQ(navigator->name, "SpaceNavigator");
    ASSERT_NE(findDeviceModel(0x256f, 0xc62e), nullptr);
    EXPECT_EQ(findDeviceModel(0x256f, 0xc62e)->layout, ReportLayout::Single);
    EXPECT_EQ(findDeviceModel(0x046d, 0xc52b), nullptr);  // a Logitech Unifying receiver
    EXPECT_EQ(findDeviceModel(0x1234, 0xc626), nullptr);
    for (const auto& model : supportedDevices()) {
        EXPECT_TRUE(model.vendorId == 0x046d || model.vendorId == 0x256f);
        EXPECT_EQ(model.productId & 0xff00, 0xc600) << model.name;
        EXPECT_EQ(findDeviceModel(model.vendorId, model.productId), &model) << "duplicate id";
    }
}

}  // namespace
}  // namespace lightbox::input
