#include "app/SpaceMouseSteering.h"

#include <spdlog/spdlog.h>

#include <chrono>

namespace lightbox::server {

using input::ButtonAction;

std::array<double, 16> snapModel(ButtonAction view, const std::array<double, 3>& c) {
    // Rows of the rotation from patient LPS to world (x right, y up, z towards the viewer).
    std::array<double, 9> r{1, 0, 0, 0, 1, 0, 0, 0, 1};
    switch (view) {
    case ButtonAction::SnapAnterior: r = {1, 0, 0, 0, 0, 1, 0, -1, 0}; break;
    case ButtonAction::SnapLateral: r = {0, 1, 0, 0, 0, 1, 1, 0, 0}; break;
    case ButtonAction::SnapAxial: r = {1, 0, 0, 0, -1, 0, 0, 0, -1}; break;
    default: break;
    }
    std::array<double, 16> m{};
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) m[4 * i + j] = r[3 * i + j];
        m[4 * i + 3] = -(r[3 * i] * c[0] + r[3 * i + 1] * c[1] + r[3 * i + 2] * c[2]);
    }
    m[15] = 1;
    return m;
}

SpaceMouseSteering::SpaceMouseSteering(std::unique_ptr<input::SpaceMouseController> mouse,
                                       SceneDriver& scenes, ServerControl& control)
    : mouse_(std::move(mouse)), scenes_(scenes), control_(control) {
    thread_ = std::thread([this] { loop(); });
}

SpaceMouseSteering::~SpaceMouseSteering() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    mouse_->stop();  // also when never started
}

nlohmann::json SpaceMouseSteering::status() const {
    const auto s = mouse_->status();
    return {{"connected", s.connected},
            {"device", s.deviceName},
            {"detail", s.running || s.connected || !s.detail.empty() ? s.detail : "waiting for a scene"},
            {"reports", s.accepted},
            {"epochs", epochs_.load()}};
}

void SpaceMouseSteering::loop() {
    // ~30 Hz: motion integrates between polls, so a slower tick only coarsens the epochs.
    // The mouse starts with the first scene: motion with nothing shown would steer nothing.
    bool started = false;
    while (!stop_) {
        std::this_thread::sleep_for(std::chrono::milliseconds(33));
        if (!started) {
            if (scenes_.latestEpoch() == 0) continue;
            mouse_->start();
            started = true;
        }
        const auto tick = mouse_->poll();
        if (tick.empty()) continue;
        try {
            apply(tick);
        } catch (const std::exception& e) {
            spdlog::warn("3D mouse: scene not changed: {}", e.what());
        }
    }
}

void SpaceMouseSteering::apply(const input::SpaceMouseController::Tick& tick) {
    const auto state = scenes_.state();
    if (!state["dataset"].is_string()) return;  // nothing shown yet
    const std::string dataset = state["dataset"];
    nlohmann::json scene = state["scene"];
    // The centre is the dataset's, not the tick's: read it once per dataset, not 30 times a second.
    if (dataset != centreOf_) {
        centre_ = control_.datasetInfo(dataset, false)["center"].get<std::array<double, 3>>();
        centreOf_ = dataset;
    }
    const std::array<double, 3> centre = centre_;
    std::array<double, 16> model{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    if (scene.contains("model") && scene["model"].contains("matrix"))
        model = scene["model"]["matrix"].get<std::array<double, 16>>();
    bool changed = false;
    for (const ButtonAction a : tick.actions) {
        switch (a) {
        case ButtonAction::ResetView:
        case ButtonAction::SnapAnterior:
        case ButtonAction::SnapLateral:
        case ButtonAction::SnapAxial:
            model = snapModel(a, centre);
            changed = true;
            break;
        case ButtonAction::NextPreset:
        case ButtonAction::PreviousPreset: {
            const auto presets = control_.presets();
            if (presets.empty()) break;
            const std::string current =
                scene.contains("transfer_function") ? scene["transfer_function"].value("preset", "") : "";
            int at = -1;
            for (int i = 0; i < int(presets.size()); ++i)
                if (presets[i]["name"] == current) at = i;
            const int n = int(presets.size());
            const int next = a == ButtonAction::NextPreset ? (at + 1) % n : (at - 1 + n) % n;
            scene["mode"] = "dvr";
            scene["transfer_function"] = {{"preset", presets[next]["name"]}};
            changed = true;
            break;
        }
        default: break;
        }
    }
    if (!tick.delta.isZero()) {
        // About the volume's centre where it is now in the world.
        std::array<double, 3> pivot{};
        for (int i = 0; i < 3; ++i)
            pivot[i] = model[4 * i] * centre[0] + model[4 * i + 1] * centre[1] +
                       model[4 * i + 2] * centre[2] + model[4 * i + 3];
        model = input::applyDelta(model, tick.delta, pivot);
        changed = true;
    }
    if (!changed) return;
    scene["model"]["matrix"] = model;
    control_.submitScene(dataset, scene);
    ++epochs_;
}

}  // namespace lightbox::server
