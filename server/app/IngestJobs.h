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
    /// The jobs and their outcomes, rewritten (mode 600) on every start and end, read back on
    /// construction; empty: kept in memory only.
    std::filesystem::path stateFile;
    /// Jobs running at once (each is one lightbox-ingest and one thread here); a start beyond
    /// it is refused with web::ConflictError.
    int maxRunning = 2;
    /// Finished jobs kept (in memory and in stateFile); the oldest finished go first.
    int maxRetained = 100;
};

/// Thread safe. Each job is one child process; its stdout is read line by line (the last JSON
/// object is the job's progress), its stderr keeps the last line (the error of a failed run).
/// A job is running, done, failed or interrupted (the server stopped or died while it ran: its
/// child was stopped, no store appeared). The destructor stops running children (SIGTERM),
/// waits for them and records them as interrupted; jobs found running in stateFile (a server
/// that died) are interrupted too, and a patient sidecar they left without a store is removed.
class IngestJobs {
public:
    /// Throws std::runtime_error for a stateFile that exists but cannot be read as one.
    explicit IngestJobs(IngestJobsOptions options);
    ~IngestJobs();
    IngestJobs(const IngestJobs&) = delete;
    IngestJobs& operator=(const IngestJobs&) = delete;

    /// Returns the job id. The folder must be canonical and allowed (the web server checks).
    /// Throws web::ConflictError when maxRunning jobs run.
    std::string startFolder(const std::filesystem::path& folder);
    /// Throws web::BadRequestError when no PACS is configured or a UID is malformed,
    /// web::ConflictError when maxRunning jobs run.
    std::string startPacs(const std::string& studyUid, const std::string& seriesUid);
    /// {"job","kind","state","done","dataset"?,"error"?,"progress"?}; web::NotFoundError if
    /// unknown (never started, or pruned).
    nlohmann::json progress(const std::string& job) const;
    /// One row per series (see lightbox-ingest pacs-find). Waits for the answer.
    nlohmann::json pacsQuery(const nlohmann::json& query) const;
    /// Jobs held now (running and retained), and those running.
    std::size_t jobCount() const;
    std::size_t runningCount() const;

private:
    struct Job;
    std::string start(const std::string& kind, std::vector<std::string> args);
    void follow(std::shared_ptr<Job> job);
    std::string newDatasetId();
    void load();
    /// Joins finished jobs' threads and drops the oldest finished beyond maxRetained (mutex_ held).
    void prune();
    /// Writes stateFile (mutex_ held).
    void save() const;

    IngestJobsOptions o_;
    mutable std::mutex mutex_;
    std::map<std::string, std::shared_ptr<Job>> jobs_;
    std::uint64_t counter_ = 0;
    std::uint64_t order_ = 0;   ///< start order, for pruning the oldest
    bool stopping_ = false;      ///< the destructor runs: ends are interruptions
};

/// Runs argv to the end with stdout and stderr captured; kills it after timeoutSeconds.
struct ChildResult {
    int exitCode = -1;  ///< -signal when killed by one
    std::string out, err;
    bool timedOut = false;
};
ChildResult runChild(const std::vector<std::string>& argv, double timeoutSeconds);

}  // namespace lightbox::server
