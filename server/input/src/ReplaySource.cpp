/// @brief Replay of recorded SpaceMouse reports through the MotionSource decode path.
#include "lightbox/input/ReplaySource.h"

#include "lightbox/input/MotionMapper.h"

#include <condition_variable>
#include <spdlog/spdlog.h>

namespace lightbox::input {
namespace {

class SteadyReplayClock final : public ReplayClock {
public:
    Duration now() override
    {
        return std::chrono::duration_cast<Duration>(
            std::chrono::steady_clock::now().time_since_epoch());
    }

    bool waitUntil(Duration deadline, std::stop_token stop) override
    {
        std::unique_lock lock(mutex_);
        const std::chrono::steady_clock::time_point until(
            std::chrono::duration_cast<std::chrono::steady_clock::duration>(deadline));
        return !cv_.wait_until(lock, stop, until, [] { return false; }) &&
               !stop.stop_requested();
    }

private:
    std::mutex mutex_;
    std::condition_variable_any cv_;
};

}  // namespace

std::shared_ptr<ReplayClock> steadyReplayClock()
{
    return std::make_shared<SteadyReplayClock>();
}

ReplaySource::ReplaySource(ReportRecording recording, std::string name, Options options)
    : recording_(std::move(recording)), name_(std::move(name)), options_(std::move(options))
{
    if (!(options_.speed > 0.0)) throw ConfigError("replay " + name_ + ": speed must be > 0");
    if (!options_.clock) {
        options_.clock = steadyReplayClock();
        steadyClock_ = true;
    }
}

ReplaySource::ReplaySource(ReportRecording recording, std::string name)
    : ReplaySource(std::move(recording), std::move(name), Options{})
{
}

std::unique_ptr<ReplaySource> ReplaySource::fromFile(const std::filesystem::path& path,
                                                     Options options)
{
    return std::make_unique<ReplaySource>(ReportRecording::load(path),
                                          path.filename().string(), std::move(options));
}

ReplaySource::~ReplaySource()
{
    stop();
}

void ReplaySource::start(Callback callback)
{
    stop();
    setCallback(std::move(callback));
    {
        std::lock_guard lock(finishMutex_);
        done_ = false;
    }
    updateStatus([&](SourceStatus& s) {
        s.running = true;
        s.connected = true;
        s.deviceName = "replay: " + name_;
        s.detail = "playing";
        ++s.connects;
    });
    thread_ = std::jthread([this](std::stop_token stop) { run(stop); });
}

void ReplaySource::stop()
{
    if (thread_.joinable()) {
        thread_.request_stop();
        thread_.join();
    }
}

void ReplaySource::waitFinished()
{
    std::unique_lock lock(finishMutex_);
    finished_.wait(lock, [&] { return done_; });
}

void ReplaySource::run(std::stop_token stop)
{
    const char* detail = "finished";
    try {
        do {
            const auto origin = options_.clock->now();
            // On the steady clock each report says when the recording puts it, so that a late
            // wake-up (a busy machine) does not hold the state before it for longer.
            std::optional<std::chrono::steady_clock::time_point> at;
            for (const auto& report : recording_.reports) {
                const auto offset = std::chrono::duration_cast<ReplayClock::Duration>(
                    std::chrono::duration<double>(report.seconds / options_.speed));
                if (!options_.clock->waitUntil(origin + offset, stop)) {
                    at.reset();  // stopped: the last state held until now
                    break;
                }
                if (steadyClock_)
                    at = std::chrono::steady_clock::time_point(
                        std::chrono::duration_cast<std::chrono::steady_clock::duration>(origin +
                                                                                        offset));
                deliver(report.bytes, at);
            }
            // The recording ends (at its last report) or is stopped: the puck is let go,
            // whatever its last report said.
            deliverRest(at);
        } while (options_.loop && !stop.stop_requested() && !recording_.reports.empty());
        if (stop.stop_requested()) detail = "stopped";
    } catch (const std::exception& e) {
        // Only a callback can throw here; the replay must not take the server down.
        spdlog::error("SpaceMouse replay {}: {}", name_, e.what());
        detail = "stopped: callback failed";
    } catch (...) {
        spdlog::error("SpaceMouse replay {}: unknown exception", name_);
        detail = "stopped: callback failed";
    }
    updateStatus([&](SourceStatus& s) {
        s.running = false;
        s.connected = false;
        s.detail = detail;
    });
    std::lock_guard lock(finishMutex_);
    done_ = true;
    finished_.notify_all();
}

}  // namespace lightbox::input
