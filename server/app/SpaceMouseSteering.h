/// @brief The 3D mouse steering the shown scene: lightbox-server polls the SpaceMouse (or a
/// replayed recording) at ~30 Hz and turns its motion and buttons into scene epochs.
#pragma once

#include "app/SceneDriver.h"
#include "app/ServerControl.h"
#include "lightbox/input/SpaceMouseController.h"

#include <array>
#include <atomic>
#include <memory>
#include <string>
#include <thread>

namespace lightbox::server {

/// Row-major model matrices of the snap views, with the volume centre `c` (patient LPS mm) at
/// the world origin. AP: the viewer faces the patient's front, head up, patient left on the
/// viewer's right; lateral: the patient's left side towards the viewer; axial: seen from the
/// feet, anterior up (the radiological convention). Reset: patient axes as world axes.
std::array<double, 16> snapModel(input::ButtonAction view, const std::array<double, 3>& c);

class SpaceMouseSteering {
public:
    SpaceMouseSteering(std::unique_ptr<input::SpaceMouseController> mouse, SceneDriver& scenes,
                       ServerControl& control);
    ~SpaceMouseSteering();
    SpaceMouseSteering(const SpaceMouseSteering&) = delete;
    SpaceMouseSteering& operator=(const SpaceMouseSteering&) = delete;

    std::uint64_t epochsSubmitted() const { return epochs_; }
    /// {"connected", "device", "detail", "reports", "epochs"} for the page.
    nlohmann::json status() const;

private:
    void loop();
    void apply(const input::SpaceMouseController::Tick& tick);

    std::unique_ptr<input::SpaceMouseController> mouse_;
    SceneDriver& scenes_;
    ServerControl& control_;
    std::string centreOf_;  ///< the dataset centre_ belongs to (the steering thread's only)
    std::array<double, 3> centre_{};
    std::atomic<bool> stop_{false};
    std::atomic<std::uint64_t> epochs_{0};
    std::thread thread_;
};

}  // namespace lightbox::server
