#include "app/IngestJobs.h"

#include "lightbox/brick/AtomicFile.h"
#include "lightbox/web/Errors.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <ctime>
#include <fcntl.h>
#include <fstream>
#include <sstream>
#include <poll.h>
#include <regex>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

namespace lightbox::server {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

struct Spawned {
    pid_t pid = -1;
    int out = -1, err = -1;
};

/// fork + exec with stdout and stderr on pipes; the child dies with the server (PDEATHSIG).
Spawned spawn(const std::vector<std::string>& argv) {
    int outPipe[2], errPipe[2];
    if (::pipe2(outPipe, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
    if (::pipe2(errPipe, O_CLOEXEC) != 0) {
        ::close(outPipe[0]);
        ::close(outPipe[1]);
        throw std::runtime_error("pipe failed");
    }
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    const pid_t parent = ::getpid();
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (::getppid() != parent) ::_exit(127);
        ::dup2(outPipe[1], 1);
        ::dup2(errPipe[1], 2);
        const int devnull = ::open("/dev/null", O_RDONLY);
        if (devnull >= 0) ::dup2(devnull, 0);
        ::execv(args[0], args.data());
        ::_exit(127);
    }
    ::close(outPipe[1]);
    ::close(errPipe[1]);
    if (pid < 0) {
        ::close(outPipe[0]);
        ::close(errPipe[0]);
        throw std::runtime_error("fork failed");
    }
    return {pid, outPipe[0], errPipe[0]};
}

/// Reads both pipes until EOF, handing complete stdout lines to onLine; keeps stderr whole.
/// Returns false when the deadline passed first.
bool drain(const Spawned& s, const std::function<void(const std::string&)>& onLine,
           std::string& err, std::optional<Clock::time_point> deadline = std::nullopt) {
    std::string outBuf;
    bool outOpen = true, errOpen = true;
    char buf[8192];
    while (outOpen || errOpen) {
        pollfd fds[2] = {{outOpen ? s.out : -1, POLLIN, 0}, {errOpen ? s.err : -1, POLLIN, 0}};
        int timeoutMs = 500;
        if (deadline) {
            const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(*deadline - Clock::now());
            if (left.count() <= 0) return false;
            timeoutMs = int(std::min<long>(left.count(), 500));
        }
        if (::poll(fds, 2, timeoutMs) < 0 && errno != EINTR) break;
        for (int i = 0; i < 2; ++i) {
            if (!(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
            const ssize_t n = ::read(fds[i].fd, buf, sizeof buf);
            if (n <= 0) {
                (i == 0 ? outOpen : errOpen) = false;
                continue;
            }
            if (i == 1) {
                // Only the end matters (the error line); keep it bounded.
                err.append(buf, std::size_t(n));
                if (err.size() > 65536) err.erase(0, err.size() - 65536);
                continue;
            }
            outBuf.append(buf, std::size_t(n));
            for (std::size_t nl; (nl = outBuf.find('\n')) != std::string::npos;) {
                onLine(outBuf.substr(0, nl));
                outBuf.erase(0, nl + 1);
            }
        }
    }
    if (!outBuf.empty()) onLine(outBuf);
    return true;
}

int reap(pid_t pid) {
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

std::string lastLine(const std::string& text) {
    std::size_t end = text.find_last_not_of("\r\n ");
    if (end == std::string::npos) return {};
    const std::size_t start = text.rfind('\n', end);
    std::string line = text.substr(start == std::string::npos ? 0 : start + 1, end - (start == std::string::npos ? 0 : start + 1) + 1);
    // lightbox-ingest's own prefix says nothing to the page.
    for (const char* prefix : {"lightbox-ingest: error: ", "lightbox-ingest: "})
        if (line.rfind(prefix, 0) == 0) return line.substr(std::char_traits<char>::length(prefix));
    return line;
}

bool validUid(const std::string& uid) {
    static const std::regex re("[0-9]+(\\.[0-9]+)*");
    return !uid.empty() && uid.size() <= 64 && std::regex_match(uid, re);
}

}  // namespace

ChildResult runChild(const std::vector<std::string>& argv, double timeoutSeconds) {
    const Spawned s = spawn(argv);
    ChildResult r;
    const auto deadline = Clock::now() + std::chrono::milliseconds(long(timeoutSeconds * 1000));
    const bool finished = drain(s, [&](const std::string& line) { r.out += line + "\n"; }, r.err, deadline);
    if (!finished) {
        ::kill(s.pid, SIGKILL);
        r.timedOut = true;
    }
    ::close(s.out);
    ::close(s.err);
    r.exitCode = reap(s.pid);
    return r;
}

struct IngestJobs::Job {
    std::string id, kind, dataset;
    std::vector<std::string> argv;
    std::uint64_t seq = 0;  ///< start order
    pid_t pid = -1;
    mutable std::mutex m;
    nlohmann::json progress;  ///< the latest JSON line
    std::string state = "running";  ///< running, done, failed, interrupted
    bool done = false;
    std::string error;
    std::int64_t startedUnix = 0, finishedUnix = 0;
    std::thread thread;  ///< follow(); done is its last use of shared state
};

namespace {

std::int64_t unixNow() { return static_cast<std::int64_t>(std::time(nullptr)); }

constexpr const char* kInterrupted = "interrupted: the server stopped while it ran; start it again";

/// A patient sidecar whose store never appeared names a patient for nothing.
void removeOrphanSidecar(const fs::path& dataDir, const std::string& dataset) {
    std::error_code ec;
    if (!fs::exists(dataDir / (dataset + ".lbx"), ec))
        fs::remove(dataDir / (dataset + ".patient.json"), ec);
}

}  // namespace

IngestJobs::IngestJobs(IngestJobsOptions options) : o_(std::move(options)) {
    if (o_.maxRunning < 1 || o_.maxRetained < 0)
        throw std::invalid_argument("ingest jobs: maxRunning >= 1 and maxRetained >= 0");
    load();
}

IngestJobs::~IngestJobs() {
    std::vector<std::shared_ptr<Job>> all;
    {
        std::lock_guard lock(mutex_);
        stopping_ = true;
        for (auto& [id, job] : jobs_) {
            all.push_back(job);
            std::lock_guard jl(job->m);
            if (!job->done && job->pid > 0) ::kill(job->pid, SIGTERM);
        }
    }
    for (auto& job : all)
        if (job->thread.joinable()) job->thread.join();
}

void IngestJobs::load() {
    if (o_.stateFile.empty()) return;
    std::error_code ec;
    if (!fs::exists(o_.stateFile, ec)) return;
    std::ifstream in(o_.stateFile, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    const auto j = nlohmann::json::parse(text.str(), nullptr, false);
    if (!in || j.is_discarded() || !j.is_object() || !j.contains("jobs") || !j["jobs"].is_array())
        throw std::runtime_error("the ingest job file " + o_.stateFile.string() + " is not a job list");
    bool changed = false;
    for (const auto& r : j["jobs"]) {
        if (!r.is_object() || !r.contains("job") || !r["job"].is_string()) continue;
        auto job = std::make_shared<Job>();
        job->id = r["job"];
        job->kind = r.value("kind", "folder");
        job->dataset = r.value("dataset", job->id);
        job->state = r.value("state", "interrupted");
        job->error = r.value("error", "");
        if (r.contains("progress")) job->progress = r["progress"];
        job->startedUnix = r.value("started_unix", std::int64_t(0));
        job->finishedUnix = r.value("finished_unix", std::int64_t(0));
        if (job->state == "running") {
            // The server died while it ran: its child died with it (PDEATHSIG).
            job->state = "interrupted";
            job->error = kInterrupted;
            job->finishedUnix = unixNow();
            removeOrphanSidecar(o_.dataDir, job->dataset);
            changed = true;
        }
        job->done = true;
        job->seq = ++order_;
        jobs_[job->id] = job;
    }
    std::lock_guard lock(mutex_);
    prune();
    if (changed) save();
}

void IngestJobs::save() const {
    if (o_.stateFile.empty()) return;
    std::vector<std::shared_ptr<Job>> ordered;
    for (const auto& [id, job] : jobs_) ordered.push_back(job);
    std::sort(ordered.begin(), ordered.end(), [](const auto& a, const auto& b) { return a->seq < b->seq; });
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& job : ordered) {
        std::lock_guard l(job->m);
        // Never the argv: a folder's name may be a patient's.
        nlohmann::json r = {{"job", job->id},          {"kind", job->kind},
                            {"dataset", job->dataset}, {"state", job->state},
                            {"started_unix", job->startedUnix}};
        if (!job->error.empty()) r["error"] = job->error;
        if (!job->progress.is_null()) r["progress"] = job->progress;
        if (job->done) r["finished_unix"] = job->finishedUnix;
        rows.push_back(std::move(r));
    }
    try {
        brick::writeFileAtomically(o_.stateFile, nlohmann::json({{"jobs", rows}}).dump(1) + "\n", 0600);
    } catch (const std::exception& e) {
        spdlog::error("ingest jobs not saved: {}", e.what());
    }
}

void IngestJobs::prune() {
    std::vector<std::shared_ptr<Job>> finished;
    for (const auto& [id, job] : jobs_) {
        std::lock_guard l(job->m);
        if (job->done) finished.push_back(job);
    }
    for (auto& job : finished)
        if (job->thread.joinable()) job->thread.join();  // returned already: at once
    std::sort(finished.begin(), finished.end(), [](const auto& a, const auto& b) { return a->seq < b->seq; });
    const auto keep = static_cast<std::size_t>(o_.maxRetained);
    for (std::size_t i = 0; i + keep < finished.size(); ++i) jobs_.erase(finished[i]->id);
}

std::size_t IngestJobs::jobCount() const {
    std::lock_guard lock(mutex_);
    return jobs_.size();
}

std::size_t IngestJobs::runningCount() const {
    std::lock_guard lock(mutex_);
    std::size_t n = 0;
    for (const auto& [id, job] : jobs_) {
        std::lock_guard l(job->m);
        n += job->done ? 0 : 1;
    }
    return n;
}

std::string IngestJobs::newDatasetId() {
    // Neither folder names nor UIDs: both may identify the patient.
    const std::time_t now = std::time(nullptr);
    std::tm tm{};
    ::gmtime_r(&now, &tm);
    char stamp[32];
    std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &tm);
    for (;;) {
        const std::string id = std::string("study-") + stamp + "-" + std::to_string(++counter_);
        std::error_code ec;
        if (!fs::exists(o_.dataDir / (id + ".lbx"), ec) && jobs_.count(id) == 0) return id;
    }
}

std::string IngestJobs::startFolder(const fs::path& folder) {
    return start("folder", {folder.string()});
}

std::string IngestJobs::startPacs(const std::string& studyUid, const std::string& seriesUid) {
    if (!o_.pacs) throw web::BadRequestError("no PACS is configured (lightbox-server --pacs)");
    if (!validUid(studyUid)) throw web::BadRequestError("study_uid is not a DICOM UID");
    if (!seriesUid.empty() && !validUid(seriesUid))
        throw web::BadRequestError("series_uid is not a DICOM UID");
    const PacsSettings& p = *o_.pacs;
    std::vector<std::string> args = {"pacs", "--host", p.host, "--port", std::to_string(p.port),
                                     "--aet", p.callingAet, "--called-aet", p.calledAet,
                                     "--method", p.method, "--timeout", std::to_string(p.timeoutSeconds),
                                     "--study", studyUid};
    if (!seriesUid.empty()) args.insert(args.end(), {"--series", seriesUid});
    return start("pacs", std::move(args));
}

std::string IngestJobs::start(const std::string& kind, std::vector<std::string> args) {
    auto job = std::make_shared<Job>();
    std::lock_guard lock(mutex_);
    if (stopping_) throw web::ConflictError("the server is stopping");
    prune();
    std::size_t running = 0;
    for (const auto& [id, j] : jobs_) {
        std::lock_guard l(j->m);
        running += j->done ? 0 : 1;
    }
    if (running >= static_cast<std::size_t>(o_.maxRunning))
        throw web::ConflictError(std::to_string(running) +
                                 " ingest jobs are running (the most at once): start this one when one has finished");
    job->kind = kind;
    job->dataset = newDatasetId();
    job->id = job->dataset;
    job->seq = ++order_;
    job->startedUnix = unixNow();
    const fs::path store = o_.dataDir / (job->dataset + ".lbx");
    job->argv = {o_.ingestBinary.string()};
    job->argv.insert(job->argv.end(), args.begin(), args.end());
    job->argv.insert(job->argv.end(), {"-o", store.string(), "--progress", "json", "--patient-info",
                                       (o_.dataDir / (job->dataset + ".patient.json")).string()});
    jobs_[job->id] = job;
    save();
    std::lock_guard l(job->m);
    job->thread = std::thread([this, job] { follow(job); });
    return job->id;
}

void IngestJobs::follow(std::shared_ptr<Job> job) {
    {
        std::lock_guard l(job->m);  // start() has stored the thread
    }
    std::string err;
    int rc = -1;
    try {
        const Spawned s = spawn(job->argv);
        {
            std::lock_guard l(job->m);
            job->pid = s.pid;
        }
        drain(s, [&](const std::string& line) {
            const auto j = nlohmann::json::parse(line, nullptr, false);
            if (j.is_discarded() || !j.is_object()) return;
            std::lock_guard l(job->m);
            job->progress = j;
        }, err);
        ::close(s.out);
        ::close(s.err);
        rc = reap(s.pid);
    } catch (const std::exception& e) {
        err = e.what();
    }
    bool interrupted = false;
    {
        std::lock_guard lock(mutex_);
        interrupted = stopping_;
    }
    std::string error, state = "done";
    if (rc != 0) {
        state = interrupted ? "interrupted" : "failed";
        error = interrupted ? std::string(kInterrupted) : lastLine(err);
        if (error.empty()) error = "lightbox-ingest exited with status " + std::to_string(rc);
        // The job id only: errors may name folders, which may name patients.
        spdlog::warn("ingest job {} {} (status {})", job->id, state, rc);
        removeOrphanSidecar(o_.dataDir, job->dataset);
    } else if (o_.onDatasetAdded) {
        try {
            o_.onDatasetAdded(job->dataset);
        } catch (const std::exception& e) {
            state = "failed";
            error = std::string("the new store could not be opened: ") + e.what();
        }
    }
    // One step under both locks: a job seen done is saved and its thread touches nothing
    // after, so prune() may join it at once.
    std::lock_guard lock(mutex_);
    {
        std::lock_guard l(job->m);
        job->done = true;
        job->state = state;
        job->error = error;
        job->pid = -1;
        job->finishedUnix = unixNow();
    }
    save();
}

nlohmann::json IngestJobs::progress(const std::string& id) const {
    std::shared_ptr<Job> job;
    {
        std::lock_guard lock(mutex_);
        const auto it = jobs_.find(id);
        if (it == jobs_.end()) throw web::NotFoundError("no ingest job " + id);
        job = it->second;
    }
    std::lock_guard l(job->m);
    nlohmann::json j = {{"job", job->id}, {"kind", job->kind}, {"state", job->state}, {"done", job->done}};
    if (!job->progress.is_null()) j["progress"] = job->progress;
    if (job->done && job->error.empty()) j["dataset"] = job->dataset;
    if (!job->error.empty()) j["error"] = job->error;
    return j;
}

nlohmann::json IngestJobs::pacsQuery(const nlohmann::json& query) const {
    if (!o_.pacs) throw web::BadRequestError("no PACS is configured (lightbox-server --pacs)");
    const PacsSettings& p = *o_.pacs;
    std::vector<std::string> argv = {o_.ingestBinary.string(), "pacs-find", "--host", p.host,
                                     "--port", std::to_string(p.port), "--aet", p.callingAet,
                                     "--called-aet", p.calledAet, "--timeout",
                                     std::to_string(p.timeoutSeconds)};
    static const std::map<std::string, std::string> flags = {
        {"patient_id", "--patient-id"}, {"patient_name", "--patient-name"},
        {"study_uid", "--study"},       {"study_date", "--study-date"},
        {"modality", "--modality"}};
    for (const auto& [key, value] : query.items()) {
        if (key == "accession" && value.is_string() && !value.get<std::string>().empty())
            throw web::BadRequestError("querying by accession number is not supported yet");
        if (key == "accession") continue;
        const auto f = flags.find(key);
        if (f == flags.end()) throw web::BadRequestError("unknown query field " + key);
        if (!value.is_string()) throw web::BadRequestError(key + " must be a string");
        const std::string v = value.get<std::string>();
        if (v.size() > 64 || v.find_first_of("\\\n\r") != std::string::npos)
            throw web::BadRequestError(key + " is not a valid DICOM query value");
        if (!v.empty()) argv.insert(argv.end(), {f->second, v});
    }
    const ChildResult r = runChild(argv, p.timeoutSeconds + 10.0);
    if (r.timedOut) throw web::BadRequestError("the PACS did not answer in time");
    if (r.exitCode != 0) throw web::BadRequestError("PACS query failed: " + lastLine(r.err));
    const auto j = nlohmann::json::parse(r.out, nullptr, false);
    if (j.is_discarded() || !j.contains("results"))
        throw std::runtime_error("lightbox-ingest pacs-find answered no JSON");
    return j["results"];
}

}  // namespace lightbox::server
