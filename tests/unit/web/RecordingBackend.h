/// @brief A ControlBackend for tests: a fixed catalog, and a record of every call made.
#pragma once

#include "lightbox/web/ControlBackend.h"
#include "lightbox/web/Errors.h"

#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

namespace lightbox::web::test {

/// Datasets "ct1" and "mr2" (patient "DOE^JANE", id "PID-4711" on ct1), nodes "n1" and "n2",
/// outputs "viewer" and "dvi-0-0" (images) and "dvi-1-0" (none composed yet). Every method appends
/// "<name> <args>" to calls() before anything else.
class RecordingBackend : public ControlBackend {
public:
    static constexpr const char* kPatientName = "DOE^JANE";
    static constexpr const char* kPatientId = "PID-4711";

    std::vector<std::string> calls() const {
        std::lock_guard lock(mutex_);
        return calls_;
    }
    std::vector<std::pair<std::string, nlohmann::json>> submits() const {
        std::lock_guard lock(mutex_);
        return submits_;
    }
    std::vector<std::filesystem::path> ingests() const {
        std::lock_guard lock(mutex_);
        return ingests_;
    }

    nlohmann::json listDatasets() override {
        note("listDatasets");
        nlohmann::json out = nlohmann::json::array();
        for (const auto& d : datasets_)
            out.push_back({{"id", d}, {"modality", d == "ct1" ? "CT" : "MR"}});
        return out;
    }
    nlohmann::json datasetInfo(const std::string& id, bool withPatient) override {
        note("datasetInfo " + id + (withPatient ? " patient" : ""));
        need(id);
        nlohmann::json j = {{"id", id}, {"dims", {64, 64, 32}}};
        if (withPatient && id == "ct1") j["patient"] = {{"name", kPatientName}, {"id", kPatientId}};
        return j;
    }
    nlohmann::json histogram(const std::string& id) override {
        note("histogram " + id);
        need(id);
        return {{"min", -1024}, {"max", 3071}, {"bins", {1, 2, 3}}};
    }
    nlohmann::json presets() override {
        note("presets");
        return nlohmann::json::array({{{"name", "ct-bone"}}, {{"name", "ct-soft-tissue"}}});
    }
    std::uint64_t submitScene(const std::string& datasetId, const nlohmann::json& scene) override {
        note("submitScene " + datasetId);
        need(datasetId);
        std::lock_guard lock(mutex_);
        submits_.emplace_back(datasetId, scene);
        return ++epoch_;
    }
    std::uint64_t currentEpoch() override {
        note("currentEpoch");
        std::lock_guard lock(mutex_);
        return epoch_;
    }
    nlohmann::json sceneState() override {
        note("sceneState");
        std::lock_guard lock(mutex_);
        if (submits_.empty()) return {{"dataset", nullptr}, {"scene", nullptr}, {"epoch", epoch_}};
        return {{"dataset", submits_.back().first},
                {"scene", submits_.back().second},
                {"epoch", epoch_}};
    }
    nlohmann::json outputs() override {
        note("outputs");
        std::lock_guard lock(mutex_);
        return nlohmann::json::array({{{"name", "viewer"},
                                       {"kind", "viewer"},
                                       {"width", 640},
                                       {"height", 480},
                                       {"epoch", epoch_}},
                                      {{"name", "dvi-0-0"},
                                       {"kind", "dvi"},
                                       {"width", 1920},
                                       {"height", 1080},
                                       {"epoch", epoch_ - 1}},
                                      {{"name", "dvi-1-0"},
                                       {"kind", "dvi"},
                                       {"width", 1920},
                                       {"height", 1080},
                                       {"epoch", 0}}});
    }
    /// The bytes of an output's image: not a decodable JPEG, only its markers around the name.
    static std::string fakeJpeg(const std::string& output) {
        return "\xff\xd8\xff\xe0 " + output + " \xff\xd9";
    }
    std::optional<PreviewJpeg> previewJpeg(const std::string& output) override {
        note("previewJpeg " + output);
        if (output != "viewer" && output != "dvi-0-0") return std::nullopt;
        const std::string b = fakeJpeg(output);
        std::lock_guard lock(mutex_);
        return PreviewJpeg{std::make_shared<const std::vector<std::uint8_t>>(b.begin(), b.end()),
                           output == "viewer" ? epoch_ : epoch_ - 1};
    }
    nlohmann::json nodeTable() override {
        note("nodeTable");
        return nlohmann::json::array(
            {{{"id", "n1"}, {"state", "active"}}, {{"id", "n2"}, {"state", "active"}}});
    }
    void drainNode(const std::string& id) override {
        note("drainNode " + id);
        needNode(id);
    }
    void removeNode(const std::string& id) override {
        note("removeNode " + id);
        needNode(id);
    }
    void deleteDataset(const std::string& id) override {
        note("deleteDataset " + id);
        need(id);
        std::lock_guard lock(mutex_);
        datasets_.erase(id);
    }
    nlohmann::json verifyDataset(const std::string& id) override {
        note("verifyDataset " + id);
        need(id);
        return {{"ok", true}, {"bricks", 12}};
    }
    std::string startFolderIngest(const std::filesystem::path& folder) override {
        note("startFolderIngest " + folder.string());
        std::lock_guard lock(mutex_);
        ingests_.push_back(folder);
        return "job" + std::to_string(ingests_.size());
    }
    nlohmann::json pacsQuery(const nlohmann::json& query) override {
        note("pacsQuery " + query.dump());
        return nlohmann::json::array(
            {{{"study_uid", "1.2.3"}, {"series_uid", "1.2.3.4"}, {"patient", kPatientName}}});
    }
    std::string startPacsIngest(const std::string& studyUid,
                                const std::string& seriesUid) override {
        note("startPacsIngest " + studyUid + " " + seriesUid);
        return "job-pacs";
    }
    nlohmann::json ingestProgress(const std::string& job) override {
        note("ingestProgress " + job);
        if (job != "job1") throw NotFoundError("unknown ingest job '" + job + "'");
        return {{"done", false}, {"fraction", 0.5}};
    }

private:
    void note(const std::string& call) {
        std::lock_guard lock(mutex_);
        calls_.push_back(call);
    }
    void need(const std::string& id) {
        std::lock_guard lock(mutex_);
        if (!datasets_.count(id)) throw NotFoundError("unknown dataset '" + id + "'");
    }
    void needNode(const std::string& id) {
        if (id != "n1" && id != "n2") throw NotFoundError("unknown node '" + id + "'");
    }

    mutable std::mutex mutex_;
    std::vector<std::string> calls_;
    std::vector<std::pair<std::string, nlohmann::json>> submits_;
    std::vector<std::filesystem::path> ingests_;
    std::set<std::string> datasets_{"ct1", "mr2"};
    std::uint64_t epoch_ = 7;
};

}  // namespace lightbox::web::test
