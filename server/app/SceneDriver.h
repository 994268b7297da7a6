/// @brief Turns control-page scene changes into coordinator epochs. On a light field every
/// change is first rendered as a quick preview epoch (one pinhole image from the virtual
/// viewer's position); only once that preview is presented, and no newer change came, is the
/// full light-field epoch of the same scene submitted. Dragging therefore stays interactive
/// while the 96 projector images follow when the hand rests.
#pragma once

#include "lightbox/coordinator/Coordinator.h"
#include "lightbox/display/DisplayModel.h"

#include <nlohmann/json.hpp>

#include <condition_variable>
#include <filesystem>
#include <cstdint>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>

namespace lightbox::server {

/// The display JSON of the central viewer's preview: a pinhole image of the screen from the
/// light field's virtual viewer (Agus et al. 2008: height and distance), `height` pixels high with the
/// screen's aspect. nullopt for displays that are not light fields.
std::optional<std::string> centralViewerPreviewDisplay(const display::DisplayModel& d, int height = 240);

/// The preview's step: one voxel of the level sampled, at least. Half the samples of the
/// default 0.5 at 43.7 dB against the full-quality image (docs/benchmarks/render), for a
/// 320x240 JPEG that is gone by the next change; the light field keeps the scene's own step.
inline constexpr double kPreviewStepVoxels = 1.0;
nlohmann::json previewScene(nlohmann::json scene);

/// A scene the server showed, as SceneDriver saves it for the next start.
struct SavedScene {
    std::string dataset;
    nlohmann::json scene;
};

class SceneDriver {
public:
    /// With a stateFile, the newest submitted {dataset, scene} is written there (mode 600, whole
    /// or not at all) within about a second of each change and on destruction, so that a
    /// restarted server shows what was on the display.
    SceneDriver(coordinator::Coordinator& coordinator, std::string displayJson,
                const display::DisplayModel& display, std::filesystem::path stateFile = {});
    /// What a stateFile holds; nullopt when there is none or it is not a saved scene.
    static std::optional<SavedScene> loadSaved(const std::filesystem::path& stateFile);
    ~SceneDriver();
    SceneDriver(const SceneDriver&) = delete;
    SceneDriver& operator=(const SceneDriver&) = delete;

    /// Submits the scene (a light field: its preview epoch) and returns that epoch.
    std::uint64_t submit(const std::string& datasetId, const nlohmann::json& scene);
    /// Called by the frame consumer for every presented epoch.
    void presented(std::uint64_t epoch);

    bool isPreview(std::uint64_t epoch) const;
    const std::optional<display::DisplayModel>& previewDisplay() const { return previewModel_; }
    std::uint64_t latestEpoch() const;
    /// {"dataset", "scene", "epoch"} of the newest submission (nulls before the first).
    nlohmann::json state() const;

private:
    void refineLoop();
    void saveLoop();
    void save(const std::string& dataset, const nlohmann::json& scene) const;

    coordinator::Coordinator& coord_;
    const std::string displayJson_;
    std::optional<std::string> previewJson_;
    std::optional<display::DisplayModel> previewModel_;

    mutable std::mutex m_;
    std::condition_variable cv_;
    std::set<std::uint64_t> previewEpochs_;
    std::uint64_t latest_ = 0;          ///< newest epoch submitted through this driver
    std::uint64_t refineFor_ = 0;       ///< a preview epoch whose full frame is due
    std::string dataset_;
    nlohmann::json scene_;
    bool stop_ = false;
    std::thread refiner_;
    const std::filesystem::path stateFile_;
    bool unsaved_ = false;  ///< a submission not yet in stateFile_
    std::condition_variable saveCv_;
    std::thread saver_;
};

}  // namespace lightbox::server
