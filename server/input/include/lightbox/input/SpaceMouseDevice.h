/// @brief A SpaceMouse over libusb: finds a supported device, claims its HID interface and reads
/// interrupt-IN reports on its own thread; devices that leave or arrive are handled (hot-plug).
#pragma once

#include "lightbox/input/MotionSource.h"

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

namespace lightbox::input {

/// A supported device present on the bus (not opened).
struct FoundDevice {
    std::uint16_t vendorId = 0;
    std::uint16_t productId = 0;
    std::string name;  ///< the model name from the table
    int bus = 0;
    int address = 0;
};

class SpaceMouseDevice : public MotionSource {
public:
    struct Options {
        /// How often to look for a device when libusb has no hot-plug events (and, as a
        /// safety net, even when it does).
        std::chrono::milliseconds rescanInterval{1000};
        /// When set, every raw report read is appended here (ReportRecording format).
        std::filesystem::path recordPath;
    };

    SpaceMouseDevice();
    explicit SpaceMouseDevice(Options options);
    ~SpaceMouseDevice() override;

    /// Starts the reader thread. When libusb cannot be initialised the status says so and
    /// nothing is started. Throws ConfigError only when `recordPath` cannot be created.
    void start(Callback callback) override;
    void stop() override;

    /// The supported devices on the bus now; empty (never throws) when there are none or libusb
    /// cannot be initialised (then `error`, when given, says why).
    static std::vector<FoundDevice> enumerate(std::string* error = nullptr);

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    Options options_;
    std::jthread thread_;
};

}  // namespace lightbox::input
