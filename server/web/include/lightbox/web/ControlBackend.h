/// @brief What the control API asks of the rest of lightbox-server (coordinator, library,
/// sinks, ingestion). The lead backs it with the real modules; tests with a recorder.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace lightbox::web {

/// One composed output image as JPEG, and the scene epoch it shows. The bytes are shared so
/// that a backend can hand out its latest frame without copying it per request.
struct PreviewJpeg {
    std::shared_ptr<const std::vector<std::uint8_t>> bytes;
    std::uint64_t epoch = 0;
};

/// Every method may be called from several HTTP worker threads at once. Unknown ids throw
/// NotFoundError (answered 404), refused requests BadRequestError (400), conflicts
/// ConflictError (409); any other exception is a 500 whose message is NOT shown to the client
/// (it is logged), so messages of those may be technical but must not carry patient data.
/// The WebServer has already checked the session, the role and the request's shape; methods
/// are never called for a request that was refused.
class ControlBackend {
public:
    virtual ~ControlBackend() = default;

    /// [{"id", ...catalog fields without patient data}], answered as {"datasets": [...]}.
    virtual nlohmann::json listDatasets() = 0;
    /// One dataset's metadata. withPatient: include patient and study info (name, id, birth
    /// date, study date, description); the server asks for it for logged-in accounts only.
    virtual nlohmann::json datasetInfo(const std::string& id, bool withPatient) = 0;
    /// {"bins": [...], "min", "max", ...} over real values, for the transfer-function editor.
    virtual nlohmann::json histogram(const std::string& id) = 0;
    /// [{"name", "points": [...]}] from config/presets, answered as {"presets": [...]}.
    virtual nlohmann::json presets() = 0;
    /// Makes `scene` (already validated by display::parseScene) the scene of `datasetId` and
    /// returns the new scene epoch.
    virtual std::uint64_t submitScene(const std::string& datasetId,
                                      const nlohmann::json& scene) = 0;
    virtual std::uint64_t currentEpoch() = 0;
    /// {"dataset": id or null, "scene": {SCENE.md} or null, "epoch"}: the scene being shown,
    /// so that a page opened late (or a second tablet) starts from it.
    virtual nlohmann::json sceneState() = 0;
    /// [{"name", "kind", "width", "height", "epoch"}], answered as {"outputs": [...]} (an
    /// object that already is {"outputs": [...]} is answered as it is): "viewer" (kind "viewer",
    /// the central viewer's pinhole preview, rendered first for every scene change), DVI
    /// outputs "dvi-<channel>-<batch>" (kind "dvi"), a monitor's "view-000" (kind "image"),
    /// a quilt panel's "quilt-000" (kind "quilt").
    virtual nlohmann::json outputs() = 0;
    /// The latest composed image of an output (a name from outputs()) as JPEG bytes with the
    /// epoch it shows; nullopt (answered 404) when none was composed yet or the name is unknown.
    virtual std::optional<PreviewJpeg> previewJpeg(const std::string& output) = 0;
    /// [{"id", "state", "projectors", "tile_ms", "working_set_bytes", "gpu", ...}].
    virtual nlohmann::json nodeTable() = 0;
    virtual void drainNode(const std::string& id) = 0;
    virtual void removeNode(const std::string& id) = 0;
    virtual void deleteDataset(const std::string& id) = 0;
    /// Runs the library's integrity check; returns {"ok": bool, ...details}.
    virtual nlohmann::json verifyDataset(const std::string& id) = 0;
    /// Starts ingesting a folder (canonical, existing, inside an allowed root); returns a job id.
    virtual std::string startFolderIngest(const std::filesystem::path& folder) = 0;
    /// Queries the PACS: query has string fields among patient_id, patient_name, study_uid,
    /// study_date, modality, accession; returns [{"study_uid", "series_uid", ...}].
    virtual nlohmann::json pacsQuery(const nlohmann::json& query) = 0;
    /// Starts retrieving and ingesting one series from the PACS; returns a job id.
    virtual std::string startPacsIngest(const std::string& studyUid,
                                        const std::string& seriesUid) = 0;
    /// {"spacemouse": null} without a 3D mouse, else {"spacemouse": {"connected", "device",
    /// "detail", "epochs"}}: what the page shows next to the preview.
    virtual nlohmann::json inputStatus() { return {{"spacemouse", nullptr}}; }
    /// The job's latest `lightbox-ingest --progress json` state plus {"done": bool,
    /// "dataset": id once done, "error": once failed}.
    virtual nlohmann::json ingestProgress(const std::string& job) = 0;
};

}  // namespace lightbox::web
