#include "app/ServerControl.h"

#include "lightbox/brick/StoreMetadata.h"
#include "lightbox/web/Errors.h"

#include <algorithm>
#include <fstream>
#include <sstream>

namespace lightbox::server {

namespace fs = std::filesystem;

namespace {

const char* kindName(compose::OutputKind k) {
    switch (k) {
    case compose::OutputKind::Dvi: return "dvi";
    case compose::OutputKind::Quilt: return "quilt";
    case compose::OutputKind::Image: return "image";
    }
    return "image";
}

nlohmann::json readJsonFile(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    if (!in) return nlohmann::json();
    return nlohmann::json::parse(in, nullptr, false);
}

}  // namespace

ServerControl::ServerControl(ServerControlOptions options, bricks::BrickLibrary& library,
                             coordinator::Coordinator& coordinator, SceneDriver& scenes,
                             sinks::LatestFrameSink& latest, IngestJobs& ingest)
    : o_(std::move(options)), library_(library), coord_(coordinator), scenes_(scenes),
      latest_(latest), ingest_(ingest) {}

nlohmann::json ServerControl::usableMetadata(const std::string& id) {
    for (const auto& d : library_.list(false))
        if (d.id == id) {
            if (d.status != "ok") throw web::ConflictError("dataset " + id + " cannot be read: " + d.status);
            return nlohmann::json::parse(library_.metadataJson(id));
        }
    throw web::NotFoundError("no dataset " + id);
}

nlohmann::json ServerControl::listDatasets() {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& d : library_.list(true)) {
        nlohmann::json row = {{"id", d.id},
                              {"status", d.status},
                              {"dims", d.dims},
                              {"spacing", d.spacing},
                              {"dtype", d.scalarType},
                              {"levels", d.levels},
                              {"bytes", d.storedBytes}};
        if (d.status == "ok") {
            const auto m = brick::metadataFromJson(nlohmann::json::parse(library_.metadataJson(d.id)));
            row["modality"] = m.modality;
            row["description"] = m.description;
            row["has_labels"] = m.hasLabels;
        }
        out.push_back(std::move(row));
    }
    return out;
}

nlohmann::json ServerControl::datasetInfo(const std::string& id, bool withPatient) {
    const auto m = brick::metadataFromJson(usableMetadata(id));
    const auto& g = m.geometry;
    const auto c = g.voxelToPatient({(g.dims[0] - 1) / 2.0, (g.dims[1] - 1) / 2.0, (g.dims[2] - 1) / 2.0});
    double lo = m.realValue(m.storedMin), hi = m.realValue(m.storedMax);
    if (lo > hi) std::swap(lo, hi);
    nlohmann::json labels = nlohmann::json::array();
    for (const auto& l : m.labels)
        labels.push_back({{"value", l.id}, {"name", l.name}, {"color", {l.rgb[0], l.rgb[1], l.rgb[2]}}});
    nlohmann::json j = {{"id", id},
                        {"dims", g.dims},
                        {"spacing", g.spacing},
                        {"origin", g.origin},
                        {"direction", g.direction},
                        {"center", {c[0], c[1], c[2]}},
                        {"extent_mm", {g.dims[0] * g.spacing[0], g.dims[1] * g.spacing[1], g.dims[2] * g.spacing[2]}},
                        {"value_range", {lo, hi}},
                        {"units", m.units},
                        {"modality", m.modality},
                        {"description", m.description},
                        {"has_gradient", m.hasGradient},
                        {"has_labels", m.hasLabels},
                        {"labels", labels}};
    if (withPatient) {
        // Written by lightbox-ingest --patient-info; never part of the store the nodes get.
        const auto p = readJsonFile(library_.dataDir() / (id + ".patient.json"));
        if (p.is_object()) {
            nlohmann::json patient;
            for (const char* k : {"name", "id", "birth_date", "sex", "study_date", "study_description",
                                  "accession", "series_description"})
                if (p.contains(k) && p[k].is_string()) patient[k] = p[k];
            j["patient"] = patient;
        }
    }
    return j;
}

nlohmann::json ServerControl::histogram(const std::string& id) {
    const auto m = brick::metadataFromJson(usableMetadata(id));
    return {{"min", m.histogramMin}, {"max", m.histogramMax}, {"bins", m.histogram}, {"units", m.units}};
}

nlohmann::json ServerControl::presets() {
    nlohmann::json out = nlohmann::json::array();
    std::error_code ec;
    if (o_.presetsDir.empty() || !fs::is_directory(o_.presetsDir, ec)) return out;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(o_.presetsDir, ec))
        if (e.path().extension() == ".json") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
        auto j = readJsonFile(f);
        if (!j.is_object()) continue;
        j["name"] = f.stem().string();
        out.push_back(std::move(j));
    }
    return out;
}

std::uint64_t ServerControl::submitScene(const std::string& datasetId, const nlohmann::json& scene) {
    const auto m = brick::metadataFromJson(usableMetadata(datasetId));
    if (scene.value("mode", "") == "labels" && !m.hasLabels)
        throw web::BadRequestError("dataset " + datasetId + " has no label channel");
    return scenes_.submit(datasetId, scene);
}

std::uint64_t ServerControl::currentEpoch() { return scenes_.latestEpoch(); }

nlohmann::json ServerControl::sceneState() { return scenes_.state(); }

nlohmann::json ServerControl::outputs() {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& name : latest_.names()) {
        const auto f = latest_.latest(name);
        if (!f) continue;
        out.push_back({{"name", name},
                       {"kind", name == "viewer" ? "viewer" : kindName(f->spec.kind)},
                       {"width", f->spec.width},
                       {"height", f->spec.height},
                       {"epoch", f->epoch}});
    }
    return out;
}

std::optional<web::PreviewJpeg> ServerControl::previewJpeg(const std::string& output) {
    // The epoch first: a frame that lands in between makes the header understate, never claim
    // an epoch the bytes do not show yet.
    const auto f = latest_.latest(output);
    if (!f) return std::nullopt;
    const auto bytes = latest_.jpeg(output, 85);
    if (!bytes) return std::nullopt;
    return web::PreviewJpeg{*bytes, f->epoch};
}

nlohmann::json ServerControl::nodeTable() {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& r : coord_.nodeTable())
        out.push_back({{"id", r.id},
                       {"name", r.name},
                       {"state", std::string(coordinator::nodeStateName(r.state))},
                       {"projectors", r.images},
                       {"tile_ms", r.meanTileMs},
                       {"working_set_bytes", r.residentBytes},
                       {"working_set_bricks", r.residentBricks},
                       {"gpu", r.glRenderer},
                       {"hardware_gpu", r.hardwareGpu},
                       {"heartbeat_age_ms", r.heartbeatAge.count()},
                       {"tiles", r.tilesAccepted},
                       {"last_epoch", r.lastEpochDone},
                       {"reason", r.reason},
                       {"credential", r.credential}});
    return out;
}

void ServerControl::drainNode(const std::string& id) {
    try {
        coord_.drain(id);
    } catch (const std::invalid_argument&) {
        throw web::NotFoundError("no node " + id);
    }
}

void ServerControl::removeNode(const std::string& id) {
    try {
        coord_.remove(id);
    } catch (const std::invalid_argument&) {
        throw web::NotFoundError("no node " + id);
    }
}

void ServerControl::deleteDataset(const std::string& id) {
    bool listed = false;
    for (const auto& d : library_.list(true)) listed = listed || d.id == id;
    if (!listed) throw web::NotFoundError("no dataset " + id);
    const auto state = scenes_.state();
    if (state["dataset"].is_string() && state["dataset"].get<std::string>() == id)
        throw web::ConflictError("dataset " + id + " is on the display: show another one first");
    std::error_code ec;
    if (!fs::remove(library_.dataDir() / (id + ".lbx"), ec) || ec)
        throw std::runtime_error("cannot remove the store of " + id + ": " + ec.message());
    fs::remove(library_.dataDir() / (id + ".patient.json"), ec);
    library_.rescan();
}

nlohmann::json ServerControl::verifyDataset(const std::string& id) {
    bool listed = false;
    for (const auto& d : library_.list(false)) listed = listed || d.id == id;
    if (!listed) throw web::NotFoundError("no dataset " + id);
    const auto r = runChild({o_.ingestBinary.string(), "verify", (library_.dataDir() / (id + ".lbx")).string()}, 900);
    nlohmann::json j = nlohmann::json::parse(r.out, nullptr, false);
    if (j.is_discarded() || !j.is_object()) j = nlohmann::json::object();
    j["ok"] = r.exitCode == 0;
    if (r.exitCode != 0) {
        // One line per problem from verify; the page shows the first few.
        std::vector<std::string> problems;
        std::istringstream lines(r.err);
        for (std::string line; std::getline(lines, line) && problems.size() < 20;)
            if (!line.empty()) problems.push_back(line);
        j["details"] = problems;
    }
    return j;
}

std::string ServerControl::startFolderIngest(const fs::path& folder) { return ingest_.startFolder(folder); }

nlohmann::json ServerControl::pacsQuery(const nlohmann::json& query) { return ingest_.pacsQuery(query); }

std::string ServerControl::startPacsIngest(const std::string& studyUid, const std::string& seriesUid) {
    return ingest_.startPacs(studyUid, seriesUid);
}

nlohmann::json ServerControl::ingestProgress(const std::string& job) { return ingest_.progress(job); }

nlohmann::json ServerControl::inputStatus() {
    std::lock_guard lock(inputMutex_);
    if (!inputStatus_) return {{"spacemouse", nullptr}};
    return {{"spacemouse", inputStatus_()}};
}

}  // namespace lightbox::server
