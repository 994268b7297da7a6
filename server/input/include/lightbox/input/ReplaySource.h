/// @brief Plays a ReportRecording through the same decode path and callback as a device, at
/// the recorded times (scaled by a speed factor), with an injectable clock for tests.
#pragma once

#include "lightbox/input/MotionSource.h"
#include "lightbox/input/ReportRecording.h"

#include <chrono>
#include <condition_variable>
#include <memory>
#include <stop_token>
#include <string>
#include <thread>

namespace lightbox::input {

/// Time for the replay: `now` since an arbitrary origin, and an interruptible wait.
class ReplayClock {
public:
    using Duration = std::chrono::nanoseconds;
    virtual ~ReplayClock() = default;
    virtual Duration now() = 0;
    /// Returns at `deadline` or as soon as `stop` is requested (then false).
    virtual bool waitUntil(Duration deadline, std::stop_token stop) = 0;
};

/// steady_clock and a condition variable woken by the stop token.
std::shared_ptr<ReplayClock> steadyReplayClock();

class ReplaySource : public MotionSource {
public:
    struct Options {
        double speed = 1.0;  ///< > 0; 2 plays twice as fast
        bool loop = false;   ///< start again after the last report (a demo that never ends)
        std::shared_ptr<ReplayClock> clock;  ///< default: steadyReplayClock()
    };

    /// `name` is shown in status (e.g. the file name).
    ReplaySource(ReportRecording recording, std::string name, Options options);
    ReplaySource(ReportRecording recording, std::string name);
    /// Loads `path` (throws ConfigError on a malformed file).
    static std::unique_ptr<ReplaySource> fromFile(const std::filesystem::path& path,
                                                  Options options);
    ~ReplaySource() override;

    void start(Callback callback) override;
    void stop() override;
    /// Blocks until the recording has played to its end (never with `loop`) or stop().
    void waitFinished();

private:
    void run(std::stop_token stop);

    ReportRecording recording_;
    std::string name_;
    Options options_;
    bool steadyClock_ = false;  ///< the default clock: reports carry their recorded times
    std::mutex finishMutex_;
    std::condition_variable finished_;
    bool done_ = true;
    std::jthread thread_;
};

}  // namespace lightbox::input
