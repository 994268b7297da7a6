/// @brief Decoding of 3Dconnexion SpaceMouse-class HID input reports into a 6-DoF state.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace lightbox::input {

/// The puck's deflection in device counts (about +-350 at full deflection on most models) and
/// the buttons held down (bit i = button i), as the device reports them, before any mapping.
struct MotionState {
    std::array<int, 3> translation{};  ///< x, y, z
    std::array<int, 3> rotation{};     ///< rx, ry, rz
    std::uint64_t buttons = 0;

    bool operator==(const MotionState&) const = default;
};

/// What one accepted report carried.
enum class ReportKind {
    Translation,  ///< id 1, 7 bytes: x, y, z (split layout)
    Rotation,     ///< id 2, 7 bytes: rx, ry, rz (split layout)
    Motion,       ///< id 1, 13 bytes: x, y, z, rx, ry, rz (single-report layout)
    Buttons,      ///< id 3, 2 to 9 bytes: little-endian button bitmask
};

/// Why a report was refused.
enum class RejectReason { Empty, UnknownId, BadLength };

std::string_view toString(ReportKind kind);
std::string_view toString(RejectReason reason);

/// One decoded report: which fields it carries (the others are absent and keep their last value
/// in a ReportDecoder).
struct SpaceMouseReport {
    ReportKind kind = ReportKind::Translation;
    std::optional<std::array<int, 3>> translation;
    std::optional<std::array<int, 3>> rotation;
    std::optional<std::uint64_t> buttons;

    /// Decodes one interrupt-IN report (its first byte is the report id). Axes are int16
    /// little-endian. Returns the reason instead when the id is unknown or the length does not
    /// match the id; never reads past `bytes`.
    struct Result;
    static Result decode(std::span<const std::uint8_t> bytes);
};

struct SpaceMouseReport::Result {
    std::optional<SpaceMouseReport> report;
    RejectReason reason = RejectReason::Empty;  ///< meaningful when `report` is empty
    explicit operator bool() const { return report.has_value(); }
};

/// Device models this module opens, by USB vendor and product id.
enum class ReportLayout {
    Split,   ///< translation (id 1, 7 bytes) and rotation (id 2, 7 bytes) in separate reports
    Single,  ///< both in one 13-byte report id 1
};

struct DeviceModel {
    std::uint16_t vendorId;
    std::uint16_t productId;
    std::string_view name;
    ReportLayout layout;  ///< what the model usually sends; the decoder accepts either
};

/// The table of supported models (see README.md).
std::span<const DeviceModel> supportedDevices();
/// The model for a vendor/product id pair, or nullptr when it is not supported.
const DeviceModel* findDeviceModel(std::uint16_t vendorId, std::uint16_t productId);

/// Accumulates reports into the current MotionState and counts what it accepted and refused.
class ReportDecoder {
public:
    struct Counters {
        std::uint64_t accepted = 0;
        std::uint64_t unknownId = 0;
        std::uint64_t badLength = 0;  ///< includes empty reports
        std::uint64_t rejected() const { return unknownId + badLength; }
    };

    /// Applies one report; returns the decode result (the state is unchanged when refused).
    SpaceMouseReport::Result feed(std::span<const std::uint8_t> bytes);
    const MotionState& state() const { return state_; }
    const Counters& counters() const { return counters_; }
    /// Back to rest (a device that went away must not leave the model drifting).
    void resetState() { state_ = MotionState{}; }

private:
    MotionState state_;
    Counters counters_;
};

}  // namespace lightbox::input
