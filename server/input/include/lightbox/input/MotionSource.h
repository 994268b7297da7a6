/// @brief The interface shared by a SpaceMouse device and a replayed recording: raw reports go
/// through one decode path (ReportDecoder) and reach the same callback.
#pragma once

#include "lightbox/input/SpaceMouseReport.h"

#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <span>
#include <string>

namespace lightbox::input {

/// One accepted report and the state after it.
struct MotionUpdate {
    MotionState state;
    ReportKind kind = ReportKind::Translation;
    std::uint64_t pressed = 0;   ///< buttons that went down with this report
    std::uint64_t released = 0;  ///< buttons that went up with this report
    /// When the report happened on steady_clock, where the source knows better than its
    /// delivery (a replay on the steady clock: the time the recording puts it at).
    std::optional<std::chrono::steady_clock::time_point> at;
};

/// For the page: whether a device is there, which, and what the source last had to say.
struct SourceStatus {
    bool running = false;
    bool connected = false;
    std::string deviceName;  ///< e.g. "SpaceNavigator (046d:c626)" or "replay: push-x.rec"
    std::string detail;      ///< "no device", "cannot open ...: LIBUSB_ERROR_ACCESS", "finished"
    std::uint64_t accepted = 0;
    std::uint64_t rejected = 0;
    std::uint64_t connects = 0;  ///< devices picked up since start
};

class MotionSource {
public:
    /// Called on the source's own thread; must not call back into the source's start/stop.
    using Callback = std::function<void(const MotionUpdate&)>;

    virtual ~MotionSource() = default;
    /// Starts delivering; a source that is running is restarted. Never throws for a missing
    /// device: status() says why nothing arrives.
    virtual void start(Callback callback) = 0;
    /// Stops and joins the thread; idempotent.
    virtual void stop() = 0;
    virtual SourceStatus status() const;

protected:
    /// The one decode path: decodes `bytes`, updates counters, calls the callback when accepted.
    void deliver(std::span<const std::uint8_t> bytes,
                 std::optional<std::chrono::steady_clock::time_point> at = {});
    /// A device went away: the state returns to rest and, if it was not, a rest update is sent.
    void deliverRest(std::optional<std::chrono::steady_clock::time_point> at = {});
    void setCallback(Callback callback);
    void updateStatus(const std::function<void(SourceStatus&)>& change);

private:
    mutable std::mutex mutex_;
    Callback callback_;
    ReportDecoder decoder_;
    SourceStatus status_;
};

}  // namespace lightbox::input
