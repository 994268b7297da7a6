/// @brief SpaceMouse HID report decoding and the table of supported device models.
#include "lightbox/input/SpaceMouseReport.h"

#include <algorithm>

namespace lightbox::input {
namespace {

int int16At(std::span<const std::uint8_t> bytes, std::size_t offset)
{
    const auto value = static_cast<std::uint16_t>(bytes[offset] | (bytes[offset + 1] << 8));
    return static_cast<std::int16_t>(value);
}

std::array<int, 3> axesAt(std::span<const std::uint8_t> bytes, std::size_t offset)
{
    return {int16At(bytes, offset), int16At(bytes, offset + 2), int16At(bytes, offset + 4)};
}

constexpr std::uint16_t kLogitech = 0x046d;
constexpr std::uint16_t k3Dconnexion = 0x256f;

// Ids as published by 3Dconnexion and used by spacenavd; layouts from the devices' report
// descriptors (wireless-era models send one 13-byte report).
constexpr DeviceModel kModels[] = {
    {kLogitech, 0xc603, "SpaceMouse Plus XT USB", ReportLayout::Split},
    {kLogitech, 0xc605, "CadMan", ReportLayout::Split},
    {kLogitech, 0xc606, "SpaceMouse Classic USB", ReportLayout::Split},
    {kLogitech, 0xc621, "SpaceBall 5000", ReportLayout::Split},
    {kLogitech, 0xc623, "SpaceTraveler", ReportLayout::Split},
    {kLogitech, 0xc625, "SpacePilot", ReportLayout::Split},
    {kLogitech, 0xc626, "SpaceNavigator", ReportLayout::Split},
    {kLogitech, 0xc627, "SpaceExplorer", ReportLayout::Split},
    {kLogitech, 0xc628, "SpaceNavigator for Notebooks", ReportLayout::Split},
    {kLogitech, 0xc629, "SpacePilot Pro", ReportLayout::Split},
    {kLogitech, 0xc62b, "SpaceMouse Pro", ReportLayout::Split},
    {k3Dconnexion, 0xc62e, "SpaceMouse Wireless (cable)", ReportLayout::Single},
    {k3Dconnexion, 0xc62f, "SpaceMouse Wireless (receiver)", ReportLayout::Single},
    {k3Dconnexion, 0xc631, "SpaceMouse Pro Wireless (cable)", ReportLayout::Single},
    {k3Dconnexion, 0xc632, "SpaceMouse Pro Wireless (receiver)", ReportLayout::Single},
    {k3Dconnexion, 0xc633, "SpaceMouse Enterprise", ReportLayout::Single},
    {k3Dconnexion, 0xc635, "SpaceMouse Compact", ReportLayout::Split},
    {k3Dconnexion, 0xc652, "3Dconnexion Universal Receiver", ReportLayout::Single},
};

}  // namespace

std::string_view toString(ReportKind kind)
{
    switch (kind) {
    case ReportKind::Translation: return "translation";
    case ReportKind::Rotation: return "rotation";
    case ReportKind::Motion: return "motion";
    case ReportKind::Buttons: return "buttons";
    }
    return "?";
}

std::string_view toString(RejectReason reason)
{
    switch (reason) {
    case RejectReason::Empty: return "empty report";
    case RejectReason::UnknownId: return "unknown report id";
    case RejectReason::BadLength: return "bad length for its report id";
    }
    return "?";
}

SpaceMouseReport::Result SpaceMouseReport::decode(std::span<const std::uint8_t> bytes)
{
    Result result;
    if (bytes.empty()) {
        result.reason = RejectReason::Empty;
        return result;
    }
    SpaceMouseReport report;
    switch (bytes[0]) {
    case 1:
        if (bytes.size() == 7) {
            report.kind = ReportKind::Translation;
            report.translation = axesAt(bytes, 1);
        } else if (bytes.size() == 13) {
            report.kind = ReportKind::Motion;
            report.translation = axesAt(bytes, 1);
            report.rotation = axesAt(bytes, 7);
        } else {
            result.reason = RejectReason::BadLength;
            return result;
        }
        break;
    case 2:
        if (bytes.size() != 7) {
            result.reason = RejectReason::BadLength;
            return result;
        }
        report.kind = ReportKind::Rotation;
        report.rotation = axesAt(bytes, 1);
        break;
    case 3: {
        // 1 byte (SpaceNavigator sends 2: "03 01 00") up to 8 bytes of bitmask (Enterprise: 31).
        if (bytes.size() < 2 || bytes.size() > 9) {
            result.reason = RejectReason::BadLength;
            return result;
        }
        std::uint64_t mask = 0;
        for (std::size_t i = 1; i < bytes.size(); ++i) {
            mask |= static_cast<std::uint64_t>(bytes[i]) << (8 * (i - 1));
        }
        report.kind = ReportKind::Buttons;
        report.buttons = mask;
        break;
    }
    default:
        result.reason = RejectReason::UnknownId;
        return result;
    }
    result.report = report;
    return result;
}

std::span<const DeviceModel> supportedDevices()
{
    return kModels;
}

const DeviceModel* findDeviceModel(std::uint16_t vendorId, std::uint16_t productId)
{
    const auto* it = std::find_if(std::begin(kModels), std::end(kModels), [&](const auto& m) {
        return m.vendorId == vendorId && m.productId == productId;
    });
    return it == std::end(kModels) ? nullptr : it;
}

SpaceMouseReport::Result ReportDecoder::feed(std::span<const std::uint8_t> bytes)
{
    auto result = SpaceMouseReport::decode(bytes);
    if (!result) {
        if (result.reason == RejectReason::UnknownId) {
            ++counters_.unknownId;
        } else {
            ++counters_.badLength;
        }
        return result;
    }
    ++counters_.accepted;
    const auto& report = *result.report;
    if (report.translation) state_.translation = *report.translation;
    if (report.rotation) state_.rotation = *report.rotation;
    if (report.buttons) state_.buttons = *report.buttons;
    return result;
}

}  // namespace lightbox::input
