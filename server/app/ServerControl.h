/// @brief lightbox-server's side of the control page: the web::ControlBackend over the brick
/// library, the coordinator (through the SceneDriver), the latest composed frames and the
/// ingest jobs.
#pragma once

#include "app/IngestJobs.h"
#include "app/SceneDriver.h"
#include "lightbox/bricks/BrickLibrary.h"
#include "lightbox/coordinator/Coordinator.h"
#include "lightbox/sinks/LatestFrameSink.h"
#include "lightbox/web/ControlBackend.h"

#include <filesystem>
#include <functional>
#include <mutex>

namespace lightbox::server {

struct ServerControlOptions {
    std::filesystem::path presetsDir;     ///< config/presets (empty: no presets)
    std::filesystem::path ingestBinary;   ///< lightbox-ingest, for verify
};

class ServerControl final : public web::ControlBackend {
public:
    ServerControl(ServerControlOptions options, bricks::BrickLibrary& library,
                  coordinator::Coordinator& coordinator, SceneDriver& scenes,
                  sinks::LatestFrameSink& latest, IngestJobs& ingest);

    nlohmann::json listDatasets() override;
    nlohmann::json datasetInfo(const std::string& id, bool withPatient) override;
    nlohmann::json histogram(const std::string& id) override;
    nlohmann::json presets() override;
    std::uint64_t submitScene(const std::string& datasetId, const nlohmann::json& scene) override;
    std::uint64_t currentEpoch() override;
    nlohmann::json sceneState() override;
    nlohmann::json outputs() override;
    std::optional<web::PreviewJpeg> previewJpeg(const std::string& output) override;
    nlohmann::json nodeTable() override;
    void drainNode(const std::string& id) override;
    void removeNode(const std::string& id) override;
    void deleteDataset(const std::string& id) override;
    nlohmann::json verifyDataset(const std::string& id) override;
    std::string startFolderIngest(const std::filesystem::path& folder) override;
    nlohmann::json pacsQuery(const nlohmann::json& query) override;
    std::string startPacsIngest(const std::string& studyUid, const std::string& seriesUid) override;
    nlohmann::json ingestProgress(const std::string& job) override;
    nlohmann::json inputStatus() override;

    /// Set once the 3D mouse runs (it steers through this backend, so it comes later).
    void setInputStatus(std::function<nlohmann::json()> status) {
        std::lock_guard lock(inputMutex_);
        inputStatus_ = std::move(status);
    }

private:
    /// The dataset's store metadata; web::NotFoundError unless it is listed with status ok.
    nlohmann::json usableMetadata(const std::string& id);

    ServerControlOptions o_;
    bricks::BrickLibrary& library_;
    coordinator::Coordinator& coord_;
    SceneDriver& scenes_;
    sinks::LatestFrameSink& latest_;
    IngestJobs& ingest_;
    std::mutex inputMutex_;
    std::function<nlohmann::json()> inputStatus_;
};

}  // namespace lightbox::server
