/// @brief SpaceMouse reading over libusb: device discovery, interface claim, interrupt-IN reads
/// and hot-plug, all on one reader thread that never throws.
#include "lightbox/input/SpaceMouseDevice.h"

#include "lightbox/input/MotionMapper.h"
#include "lightbox/input/ReportRecording.h"

#include <libusb.h>
#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <condition_variable>

namespace lightbox::input {
namespace {

std::string usbId(std::uint16_t vendor, std::uint16_t product)
{
    return fmt::format("{:04x}:{:04x}", vendor, product);
}

// Reads wait this long so that stop() and hot-plug are seen promptly.
constexpr unsigned kPollMs = 100;

}  // namespace

struct SpaceMouseDevice::Impl {
    libusb_context* ctx = nullptr;
    bool hasHotplug = false;
    libusb_hotplug_callback_handle hotplugHandle{};
    std::atomic<bool> plugEvent{true};

    libusb_device_handle* handle = nullptr;
    int interfaceNumber = -1;
    unsigned char endpoint = 0;
    int packetSize = 64;

    std::unique_ptr<ReportRecorder> recorder;
    std::chrono::steady_clock::time_point recordStart;
    std::string lastLogged;

    static int LIBUSB_CALL onHotplug(libusb_context*, libusb_device*, libusb_hotplug_event,
                                     void* user)
    {
        // Only a flag: libusb forbids synchronous calls on handles from inside the callback.
        static_cast<Impl*>(user)->plugEvent = true;
        return 0;
    }
};

SpaceMouseDevice::SpaceMouseDevice() : SpaceMouseDevice(Options{}) {}

SpaceMouseDevice::SpaceMouseDevice(Options options) : options_(std::move(options)) {}

SpaceMouseDevice::~SpaceMouseDevice()
{
    stop();
}

void SpaceMouseDevice::start(Callback callback)
{
    stop();
    setCallback(std::move(callback));
    auto impl = std::make_unique<Impl>();
    if (!options_.recordPath.empty()) {
        impl->recorder = std::make_unique<ReportRecorder>(options_.recordPath);
    }
    const int r = libusb_init(&impl->ctx);
    if (r != 0) {
        const auto detail = fmt::format("libusb unavailable: {}", libusb_error_name(r));
        spdlog::warn("SpaceMouse: {}", detail);
        updateStatus([&](SourceStatus& s) {
            s.running = false;
            s.connected = false;
            s.detail = detail;
        });
        return;
    }
    if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) {
        const int hr = libusb_hotplug_register_callback(
            impl->ctx,
            static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED |
                                              LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
            static_cast<libusb_hotplug_flag>(0), LIBUSB_HOTPLUG_MATCH_ANY,
            LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY, &Impl::onHotplug, impl.get(),
            &impl->hotplugHandle);
        impl->hasHotplug = hr == LIBUSB_SUCCESS;
    }
    impl->recordStart = std::chrono::steady_clock::now();
    impl_ = std::move(impl);
    updateStatus([&](SourceStatus& s) {
        s.running = true;
        s.connected = false;
        s.detail = "looking for a device";
    });
    thread_ = std::jthread([this](std::stop_token stop) {
        auto& d = *impl_;
        const auto setDetail = [&](const std::string& detail, bool connected,
                                   const std::string& name) {
            updateStatus([&](SourceStatus& s) {
                s.connected = connected;
                s.detail = detail;
                if (connected) {
                    s.deviceName = name;
                    ++s.connects;
                }
            });
            if (detail != d.lastLogged) {
                spdlog::info("SpaceMouse: {}", connected ? name + " connected" : detail);
                d.lastLogged = detail;
            }
        };
        const auto closeDevice = [&](const std::string& reason) {
            if (!d.handle) return;
            libusb_release_interface(d.handle, d.interfaceNumber);  // re-attaches the driver
            libusb_close(d.handle);
            d.handle = nullptr;
            deliverRest();
            setDetail(reason, false, {});
        };
        const auto tryOpen = [&] {
            libusb_device** list = nullptr;
            const ssize_t count = libusb_get_device_list(d.ctx, &list);
            if (count < 0) {
                setDetail(fmt::format("cannot list USB devices: {}",
                                      libusb_error_name(static_cast<int>(count))),
                          false, {});
                return;
            }
            std::string failure;
            for (ssize_t i = 0; i < count && !d.handle; ++i) {
                libusb_device* dev = list[i];
                libusb_device_descriptor desc{};
                if (libusb_get_device_descriptor(dev, &desc) != 0) continue;
                const DeviceModel* model = findDeviceModel(desc.idVendor, desc.idProduct);
                if (!model) continue;
                const auto label =
                    fmt::format("{} ({})", model->name, usbId(desc.idVendor, desc.idProduct));
                libusb_config_descriptor* config = nullptr;
                if (libusb_get_active_config_descriptor(dev, &config) != 0 &&
                    libusb_get_config_descriptor(dev, 0, &config) != 0) {
                    failure = "cannot read the configuration of " + label;
                    continue;
                }
                int iface = -1;
                unsigned char endpoint = 0;
                int packet = 64;
                for (int k = 0; k < config->bNumInterfaces && iface < 0; ++k) {
                    if (config->interface[k].num_altsetting < 1) continue;
                    const auto& alt = config->interface[k].altsetting[0];
                    if (alt.bInterfaceClass != LIBUSB_CLASS_HID) continue;
                    for (int e = 0; e < alt.bNumEndpoints; ++e) {
                        const auto& ep = alt.endpoint[e];
                        if ((ep.bEndpointAddress & LIBUSB_ENDPOINT_IN) &&
                            (ep.bmAttributes & 0x3) == LIBUSB_TRANSFER_TYPE_INTERRUPT) {
                            iface = alt.bInterfaceNumber;
                            endpoint = ep.bEndpointAddress;
                            packet = ep.wMaxPacketSize > 0 ? ep.wMaxPacketSize : 64;
                            break;
                        }
                    }
                }
                libusb_free_config_descriptor(config);
                if (iface < 0) {
                    failure = label + " has no HID interrupt-IN endpoint";
                    continue;
                }
                libusb_device_handle* h = nullptr;
                int r = libusb_open(dev, &h);
                if (r != 0) {
                    failure = fmt::format("cannot open {}: {}{}", label, libusb_error_name(r),
                                          r == LIBUSB_ERROR_ACCESS ? " (no udev rule?)" : "");
                    continue;
                }
                if (libusb_has_capability(LIBUSB_CAP_SUPPORTS_DETACH_KERNEL_DRIVER)) {
                    libusb_set_auto_detach_kernel_driver(h, 1);
                }
                r = libusb_claim_interface(h, iface);
                if (r == LIBUSB_ERROR_BUSY && libusb_kernel_driver_active(h, iface) == 1 &&
                    libusb_detach_kernel_driver(h, iface) == 0) {
                    r = libusb_claim_interface(h, iface);
                }
                if (r != 0) {
                    libusb_close(h);
                    failure = fmt::format("cannot claim {}: {}", label, libusb_error_name(r));
                    continue;
                }
                d.handle = h;
                d.interfaceNumber = iface;
                d.endpoint = endpoint;
                d.packetSize = std::min(packet, 64);
                setDetail("connected", true, label);
            }
            libusb_free_device_list(list, 1);
            if (!d.handle) setDetail(failure.empty() ? "no device" : failure, false, {});
        };

        std::mutex sleepMutex;
        std::condition_variable_any sleeper;
        auto nextScan = std::chrono::steady_clock::now();
        std::uint8_t buffer[64];
        try {
            while (!stop.stop_requested()) {
                const auto now = std::chrono::steady_clock::now();
                if (!d.handle) {
                    if (d.plugEvent.exchange(false) || now >= nextScan) {
                        tryOpen();
                        nextScan = now + options_.rescanInterval;
                    }
                    if (d.handle) continue;
                    if (d.hasHotplug) {
                        timeval tv{0, static_cast<long>(kPollMs) * 1000};
                        libusb_handle_events_timeout_completed(d.ctx, &tv, nullptr);
                    } else {
                        std::unique_lock lock(sleepMutex);
                        sleeper.wait_for(lock, stop, std::chrono::milliseconds(kPollMs),
                                         [] { return false; });
                    }
                    continue;
                }
                int got = 0;
                const int r = libusb_interrupt_transfer(d.handle, d.endpoint, buffer,
                                                        d.packetSize, &got, kPollMs);
                if ((r == 0 || r == LIBUSB_ERROR_TIMEOUT) && got > 0) {
                    std::span<const std::uint8_t> bytes(buffer, static_cast<std::size_t>(got));
                    if (d.recorder) {
                        d.recorder->write(std::chrono::duration<double>(
                                              std::chrono::steady_clock::now() - d.recordStart)
                                              .count(),
                                          {bytes.begin(), bytes.end()});
                    }
                    deliver(bytes);
                } else if (r == LIBUSB_ERROR_TIMEOUT || r == LIBUSB_ERROR_INTERRUPTED ||
                           r == 0) {
                    // Nothing this time (the puck at rest sends nothing).
                } else if (r == LIBUSB_ERROR_OVERFLOW) {
                    deliver({});  // counted as a malformed report
                } else {
                    closeDevice(fmt::format("disconnected: {}", libusb_error_name(r)));
                    nextScan = std::chrono::steady_clock::now();
                }
            }
            closeDevice("stopped");
        } catch (const std::exception& e) {
            spdlog::error("SpaceMouse reader stopped: {}", e.what());
            closeDevice(std::string("reader failed: ") + e.what());
        } catch (...) {
            spdlog::error("SpaceMouse reader stopped: unknown exception");
            closeDevice("reader failed");
        }
        updateStatus([&](SourceStatus& s) {
            s.running = false;
            s.connected = false;
        });
    });
}

void SpaceMouseDevice::stop()
{
    if (thread_.joinable()) {
        thread_.request_stop();
        thread_.join();
    }
    if (impl_) {
        if (impl_->hasHotplug) libusb_hotplug_deregister_callback(impl_->ctx, impl_->hotplugHandle);
        if (impl_->ctx) libusb_exit(impl_->ctx);
        impl_.reset();
    }
}

std::vector<FoundDevice> SpaceMouseDevice::enumerate(std::string* error)
{
    std::vector<FoundDevice> found;
    libusb_context* ctx = nullptr;
    if (const int r = libusb_init(&ctx); r != 0) {
        if (error) *error = fmt::format("libusb unavailable: {}", libusb_error_name(r));
        return found;
    }
    libusb_device** list = nullptr;
    const ssize_t count = libusb_get_device_list(ctx, &list);
    if (count < 0) {
        if (error) {
            *error = fmt::format("cannot list USB devices: {}",
                                 libusb_error_name(static_cast<int>(count)));
        }
    }
    for (ssize_t i = 0; i < count; ++i) {
        libusb_device_descriptor desc{};
        if (libusb_get_device_descriptor(list[i], &desc) != 0) continue;
        if (const auto* model = findDeviceModel(desc.idVendor, desc.idProduct)) {
            found.push_back({desc.idVendor, desc.idProduct, std::string(model->name),
                             libusb_get_bus_number(list[i]), libusb_get_device_address(list[i])});
        }
    }
    if (count >= 0) libusb_free_device_list(list, 1);
    libusb_exit(ctx);
    return found;
}

}  // namespace lightbox::input
