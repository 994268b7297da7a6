#include "app/SceneDriver.h"

#include "lightbox/brick/AtomicFile.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace lightbox::server {

std::optional<std::string> centralViewerPreviewDisplay(const display::DisplayModel& d, int height) {
    if (d.kind != display::DisplayKind::LightField) return std::nullopt;
    const auto& lf = d.lightField;
    const double halfHeight = lf.screenHeightMm / 2;
    const double distance = lf.viewerDistanceMm;
    const int width = std::max(1, int(std::lround(height * lf.screenWidthMm / lf.screenHeightMm)));
    const double fov = 2 * std::atan(halfHeight / distance) * 180 / M_PI;
    const nlohmann::json j = {
        {"name", d.name + "-central-viewer"},
        {"description", "the central viewer's pinhole view of the screen (control-page preview)"},
        {"type", "mono"},
        {"width", width},
        {"height", height},
        {"camera",
         {{"type", "pinhole"},
          {"eye", {0.0, lf.viewerHeightMm, distance}},
          {"look_at", {0.0, 0.0, 0.0}},
          {"up", {0.0, 1.0, 0.0}},
          {"fov_y_deg", fov}}}};
    return j.dump();
}

nlohmann::json previewScene(nlohmann::json scene) {
    double step = 0.5;  // SCENE.md's default
    if (scene.contains("quality") && scene["quality"].contains("step_voxels") &&
        scene["quality"]["step_voxels"].is_number())
        step = scene["quality"]["step_voxels"].get<double>();
    scene["quality"]["step_voxels"] = std::max(step, kPreviewStepVoxels);
    return scene;
}

SceneDriver::SceneDriver(coordinator::Coordinator& coordinator, std::string displayJson,
                         const display::DisplayModel& display, std::filesystem::path stateFile)
    : coord_(coordinator), displayJson_(std::move(displayJson)), stateFile_(std::move(stateFile)) {
    previewJson_ = centralViewerPreviewDisplay(display);
    if (previewJson_) {
        previewModel_ = display::parseDisplayText(*previewJson_, "central viewer preview");
        refiner_ = std::thread([this] { refineLoop(); });
    }
    if (!stateFile_.empty()) saver_ = std::thread([this] { saveLoop(); });
}

SceneDriver::~SceneDriver() {
    {
        std::lock_guard lock(m_);
        stop_ = true;
    }
    cv_.notify_all();
    saveCv_.notify_all();
    if (refiner_.joinable()) refiner_.join();
    if (saver_.joinable()) saver_.join();  // writes what was not saved yet
}

std::optional<SavedScene> SceneDriver::loadSaved(const std::filesystem::path& stateFile) {
    std::ifstream in(stateFile, std::ios::binary);
    if (!in) return std::nullopt;
    std::ostringstream text;
    text << in.rdbuf();
    const auto j = nlohmann::json::parse(text.str(), nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("dataset") || !j["dataset"].is_string() ||
        !j.contains("scene") || !j["scene"].is_object())
        return std::nullopt;
    return SavedScene{j["dataset"].get<std::string>(), j["scene"]};
}

void SceneDriver::save(const std::string& dataset, const nlohmann::json& scene) const {
    try {
        brick::writeFileAtomically(stateFile_, nlohmann::json({{"dataset", dataset}, {"scene", scene}}).dump() + "\n",
                                   0600);
    } catch (const std::exception& e) {
        spdlog::error("the scene was not saved: {}", e.what());
    }
}

void SceneDriver::saveLoop() {
    // A dragged volume changes the scene 30 times a second: one write a second is enough
    // to come back where it was.
    constexpr auto kMinInterval = std::chrono::seconds(1);
    std::unique_lock lock(m_);
    for (;;) {
        saveCv_.wait(lock, [&] { return stop_ || unsaved_; });
        if (unsaved_) {
            unsaved_ = false;
            const std::string dataset = dataset_;
            const nlohmann::json scene = scene_;
            lock.unlock();
            save(dataset, scene);
            lock.lock();
        }
        if (stop_) {
            if (!unsaved_) return;
            continue;
        }
        saveCv_.wait_for(lock, kMinInterval, [&] { return stop_; });
    }
}

std::uint64_t SceneDriver::submit(const std::string& datasetId, const nlohmann::json& scene) {
    std::lock_guard lock(m_);
    // Under the lock: epochs and the driver's record of them stay in the same order.
    const std::uint64_t epoch =
        previewJson_ ? coord_.submit(datasetId, *previewJson_, previewScene(scene).dump(), /*measured=*/false)
                     : coord_.submit(datasetId, displayJson_, scene.dump());
    latest_ = epoch;
    dataset_ = datasetId;
    scene_ = scene;
    if (!stateFile_.empty()) {
        unsaved_ = true;
        saveCv_.notify_all();
    }
    if (previewJson_) {
        previewEpochs_.insert(epoch);
        while (previewEpochs_.size() > 256) previewEpochs_.erase(previewEpochs_.begin());
        refineFor_ = 0;
    }
    return epoch;
}

void SceneDriver::presented(std::uint64_t epoch) {
    std::lock_guard lock(m_);
    if (previewJson_ && epoch == latest_ && previewEpochs_.count(epoch)) {
        refineFor_ = epoch;
        cv_.notify_all();
    }
}

void SceneDriver::refineLoop() {
    std::unique_lock lock(m_);
    for (;;) {
        cv_.wait(lock, [&] { return stop_ || refineFor_ != 0; });
        if (stop_) return;
        if (refineFor_ != latest_) {  // a newer change came: its own preview comes first
            refineFor_ = 0;
            continue;
        }
        refineFor_ = 0;
        try {
            latest_ = coord_.submit(dataset_, displayJson_, scene_.dump());
        } catch (const std::exception& e) {
            spdlog::error("the full frame of the scene could not be submitted: {}", e.what());
        }
    }
}

bool SceneDriver::isPreview(std::uint64_t epoch) const {
    std::lock_guard lock(m_);
    return previewEpochs_.count(epoch) > 0;
}

std::uint64_t SceneDriver::latestEpoch() const {
    std::lock_guard lock(m_);
    return latest_;
}

nlohmann::json SceneDriver::state() const {
    std::lock_guard lock(m_);
    return {{"dataset", dataset_.empty() ? nlohmann::json() : nlohmann::json(dataset_)},
            {"scene", scene_},
            {"epoch", latest_}};
}

}  // namespace lightbox::server
