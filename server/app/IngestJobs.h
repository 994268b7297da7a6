/// @brief lightbox-server's ingest jobs: `lightbox-ingest --progress json` subprocesses whose
/// progress lines the control page relays, plus PACS queries through `lightbox-ingest pacs-find`.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace lightbox::server {

struct PacsSettings {
    std::string host;
    int port = 104;
    std::string callingAet = "LIGHTBOX";
    std::string calledAet;
    std::string method = "get";  ///< get (C-GET) or move (C-MOVE)
    int timeoutSeconds = 20;
};

struct IngestJobsOptions {
    std::filesystem::path ingestBinary;  ///< lightbox-ingest
    std::filesystem::path dataDir;       ///< stores land here as <id>.lbx (+ <id>.patient.json)
    std::optional<PacsSettings> pacs;
    /// Called on the job's thread once a store is complete (the server rescans its library).
    std::function<void(const std::string& datasetId)> onDatasetAdded;
};

/// Thread safe. Each job is one child process; its stdout is read line by line (the last JSON
/// object is the job's progress), its stderr keeps the last line (the error of a failed run).
/// The destructor stops running children (SIGTERM) and waits for them.
class IngestJobs {
public:
    explicit IngestJobs(IngestJobsOptions options);
    ~IngestJobs();
    IngestJobs(const IngestJobs&) = delete;
    IngestJobs& operator=(const IngestJobs&) = delete;

    /// Returns the job id. The folder must be canonical and allowed (the web server checks).
    std::string startFolder(const std::filesystem::path& folder);
    /// Throws web::BadRequestError when no PACS is configured or a UID is malformed.
    std::string startPacs(const std::string& studyUid, const std::string& seriesUid);
    /// {"job","kind","done","dataset"?,"error"?,"progress"?}; web::NotFoundError if unknown.
    nlohmann::json progress(const std::string& job) const;
    /// One row per series (see lightbox-ingest pacs-find). Waits for the answer.
    nlohmann::json pacsQuery(const nlohmann::json& query) const;

private:
    struct Job;
    std::string start(const std::string& kind, std::vector<std::string> args);
    void follow(std::shared_ptr<Job> job);
    std::string newDatasetId();

    IngestJobsOptions o_;
    mutable std::mutex mutex_;
    std::map<std::string, std::shared_ptr<Job>> jobs_;
    std::vector<std::thread> threads_;
    std::uint64_t counter_ = 0;
};

/// Runs argv to the end with stdout and stderr captured; kills it after timeoutSeconds.
struct ChildResult {
    int exitCode = -1;  ///< -signal when killed by one
    std::string out, err;
    bool timedOut = false;
};
ChildResult runChild(const std::vector<std::string>& argv, double timeoutSeconds);

}  // namespace lightbox::server
