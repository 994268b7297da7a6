/// @brief The decode path and status shared by every MotionSource.
#include "lightbox/input/MotionSource.h"

namespace lightbox::input {

SourceStatus MotionSource::status() const
{
    std::lock_guard lock(mutex_);
    SourceStatus out = status_;
    out.accepted = decoder_.counters().accepted;
    out.rejected = decoder_.counters().rejected();
    return out;
}

void MotionSource::deliver(std::span<const std::uint8_t> bytes,
                           std::optional<std::chrono::steady_clock::time_point> at)
{
    Callback callback;
    MotionUpdate update;
    update.at = at;
    {
        std::lock_guard lock(mutex_);
        const std::uint64_t before = decoder_.state().buttons;
        const auto result = decoder_.feed(bytes);
        if (!result || !callback_) return;
        update.state = decoder_.state();
        update.kind = result.report->kind;
        update.pressed = update.state.buttons & ~before;
        update.released = before & ~update.state.buttons;
        callback = callback_;
    }
    // Outside the lock: the callback may read status().
    callback(update);
}

void MotionSource::deliverRest(std::optional<std::chrono::steady_clock::time_point> at)
{
    Callback callback;
    MotionUpdate update;
    update.at = at;
    {
        std::lock_guard lock(mutex_);
        const MotionState before = decoder_.state();
        decoder_.resetState();
        if (before == MotionState{} || !callback_) return;
        update.state = MotionState{};
        update.kind = ReportKind::Motion;
        update.released = before.buttons;
        callback = callback_;
    }
    callback(update);
}

void MotionSource::setCallback(Callback callback)
{
    std::lock_guard lock(mutex_);
    callback_ = std::move(callback);
}

void MotionSource::updateStatus(const std::function<void(SourceStatus&)>& change)
{
    std::lock_guard lock(mutex_);
    change(status_);
}

}  // namespace lightbox::input
