/// @brief The libusb device without a device attached (this machine has no USB bus): it
/// reports "no device" cleanly, keeps looking, and stops promptly.
#include "lightbox/input/SpaceMouseDevice.h"

#include <gtest/gtest.h>

#include <thread>

namespace lightbox::input {
namespace {

using namespace std::chrono_literals;

TEST(SpaceMouseDevice, WithoutADeviceReportsNoDevice)
{
    std::string error;
    const auto found = SpaceMouseDevice::enumerate(&error);
    EXPECT_TRUE(found.empty());

    SpaceMouseDevice::Options options;
    options.rescanInterval = 50ms;
    SpaceMouseDevice device(options);
    int updates = 0;
    device.start([&](const MotionUpdate&) { ++updates; });
    if (!error.empty()) {
        // libusb cannot start here: the status says so and nothing runs.
        EXPECT_EQ(error.rfind("libusb unavailable: ", 0), 0u) << error;
        EXPECT_EQ(device.status().detail, error);
        EXPECT_FALSE(device.status().running);
    } else {
        SourceStatus status;
        const auto deadline = std::chrono::steady_clock::now() + 20s;
        do {
            std::this_thread::sleep_for(10ms);
            status = device.status();
        } while (status.detail == "looking for a device" &&
                 std::chrono::steady_clock::now() < deadline);
        EXPECT_TRUE(status.running);
        EXPECT_FALSE(status.connected);
        EXPECT_EQ(status.detail, "no device");
        EXPECT_EQ(status.connects, 0u);
        // Several rescans later it is still running and still says so.
        std::this_thread::sleep_for(200ms);
        EXPECT_TRUE(device.status().running);
        EXPECT_EQ(device.status().detail, "no device");
    }
    device.stop();
    EXPECT_FALSE(device.status().running);
    EXPECT_EQ(updates, 0);
    device.stop();  // idempotent
}

TEST(SpaceMouseDevice, RestartsAfterStop)
{
    SpaceMouseDevice device;
    device.start([](const MotionUpdate&) {});
    device.stop();
    device.start([](const MotionUpdate&) {});
    device.stop();
    EXPECT_FALSE(device.status().running);
}

}  // namespace
}  // namespace lightbox::input
