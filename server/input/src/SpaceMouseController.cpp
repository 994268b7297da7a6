/// @brief Piecewise-in-time integration of SpaceMouse updates and button actions for polling.
#include "lightbox/input/SpaceMouseController.h"

#include "lightbox/input/ReplaySource.h"
#include "lightbox/input/SpaceMouseDevice.h"

#include <algorithm>

namespace lightbox::input {

SpaceMouseController::SpaceMouseController(std::unique_ptr<MotionSource> source,
                                           MotionConfig config, Now now)
    : source_(std::move(source)),
      now_(now ? std::move(now) : Now([] { return Clock::now(); })),
      mapper_(std::move(config))
{
}

SpaceMouseController::~SpaceMouseController()
{
    stop();
}

std::unique_ptr<MotionSource> SpaceMouseController::makeSource(
    const std::filesystem::path& replayPath, bool loopReplay,
    const std::filesystem::path& recordPath)
{
    if (replayPath.empty()) {
        SpaceMouseDevice::Options options;
        options.recordPath = recordPath;
        return std::make_unique<SpaceMouseDevice>(options);
    }
    ReplaySource::Options options;
    options.loop = loopReplay;
    return ReplaySource::fromFile(replayPath, options);
}

void SpaceMouseController::start()
{
    {
        std::lock_guard lock(mutex_);
        state_ = MotionState{};
        since_ = now_();
        pending_ = MotionDelta{};
        actions_.clear();
    }
    source_->start([this](const MotionUpdate& update) { onUpdate(update); });
}

void SpaceMouseController::stop()
{
    source_->stop();
}

void SpaceMouseController::accumulate(Clock::time_point until)
{
    if (!since_) {
        since_ = until;
        return;
    }
    const double seconds = std::chrono::duration<double>(until - *since_).count();
    const auto d = mapper_.step(state_, seconds);
    for (int i = 0; i < 3; ++i) {
        pending_.translateMm[i] += d.translateMm[i];
        pending_.rotateDeg[i] += d.rotateDeg[i];
    }
    since_ = until;
}

void SpaceMouseController::retract(Clock::time_point to)
{
    const double seconds = std::chrono::duration<double>(*since_ - to).count();
    const auto d = mapper_.step(state_, seconds);
    for (int i = 0; i < 3; ++i) {
        pending_.translateMm[i] -= d.translateMm[i];
        pending_.rotateDeg[i] -= d.rotateDeg[i];
    }
    since_ = to;
}

void SpaceMouseController::onUpdate(const MotionUpdate& update)
{
    std::lock_guard lock(mutex_);
    // A report that knows when it happened ends the last state there, even when it arrives
    // late and a poll has already integrated past it (then the surplus is taken back).
    const Clock::time_point now = now_();
    if (update.at && since_ && *update.at < *since_)
        retract(*update.at);
    else
        accumulate(update.at ? std::min(*update.at, now) : now);
    for (const auto action : mapper_.pressedActions(0, update.pressed)) {
        if (action == ButtonAction::ToggleRotation) {
            mapper_.setRotationEnabled(!mapper_.rotationEnabled());
        }
        actions_.push_back(action);
    }
    state_ = update.state;
}

SpaceMouseController::Tick SpaceMouseController::poll()
{
    std::lock_guard lock(mutex_);
    accumulate(now_());
    Tick tick{pending_, std::move(actions_)};
    pending_ = MotionDelta{};
    actions_.clear();
    return tick;
}

bool SpaceMouseController::rotationEnabled() const
{
    std::lock_guard lock(mutex_);
    return mapper_.rotationEnabled();
}

}  // namespace lightbox::input
