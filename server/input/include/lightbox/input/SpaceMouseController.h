/// @brief Ties a MotionSource to a MotionMapper for the server: updates from the source's thread
/// are integrated piecewise in time, and a timer on the server side polls the change and the
/// button actions since its last poll.
#pragma once

#include "lightbox/input/MotionMapper.h"
#include "lightbox/input/MotionSource.h"

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

namespace lightbox::input {

class SpaceMouseController {
public:
    using Clock = std::chrono::steady_clock;
    using Now = std::function<Clock::time_point()>;

    /// `now` defaults to steady_clock::now (tests inject their own).
    SpaceMouseController(std::unique_ptr<MotionSource> source, MotionConfig config,
                         Now now = {});
    ~SpaceMouseController();

    /// A ReplaySource of `replayPath` when it is non-empty (throws ConfigError on a bad file),
    /// else a SpaceMouseDevice that, when `recordPath` is set, records what it reads there.
    static std::unique_ptr<MotionSource> makeSource(const std::filesystem::path& replayPath,
                                                    bool loopReplay = false,
                                                    const std::filesystem::path& recordPath = {});

    void start();
    void stop();

    struct Tick {
        MotionDelta delta;                  ///< world mm and degrees since the last poll
        std::vector<ButtonAction> actions;  ///< presses since the last poll, in order
        bool empty() const { return delta.isZero() && actions.empty(); }
    };
    /// The motion since the previous poll (or since start), each stretch integrated at the state
    /// that held during it. `toggle_rotation` is applied here and also reported.
    Tick poll();

    SourceStatus status() const { return source_->status(); }
    bool rotationEnabled() const;

private:
    void onUpdate(const MotionUpdate& update);
    void accumulate(Clock::time_point until);
    /// Takes back what the current state added after `to` (< since_): a report delivered late.
    void retract(Clock::time_point to);

    std::unique_ptr<MotionSource> source_;
    Now now_;
    mutable std::mutex mutex_;
    MotionMapper mapper_;
    MotionState state_;
    std::optional<Clock::time_point> since_;
    MotionDelta pending_;
    std::vector<ButtonAction> actions_;
};

}  // namespace lightbox::input
