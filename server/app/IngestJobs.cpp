#include "app/IngestJobs.h"

#include "lightbox/web/Errors.h"

#include <spdlog/spdlog.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <ctime>
#include <fcntl.h>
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
    pid_t pid = -1;
    mutable std::mutex m;
    nlohmann::json progress;  ///< the latest JSON line
    bool done = false;
    std::string error;
};

IngestJobs::IngestJobs(IngestJobsOptions options) : o_(std::move(options)) {}

IngestJobs::~IngestJobs() {
    {
        std::lock_guard lock(mutex_);
        for (auto& [id, job] : jobs_) {
            std::lock_guard jl(job->m);
            if (!job->done && job->pid > 0) ::kill(job->pid, SIGTERM);
        }
    }
    for (auto& t : threads_)
        if (t.joinable()) t.join();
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
    job->kind = kind;
    job->dataset = newDatasetId();
    job->id = job->dataset;
    const fs::path store = o_.dataDir / (job->dataset + ".lbx");
    job->argv = {o_.ingestBinary.string()};
    job->argv.insert(job->argv.end(), args.begin(), args.end());
    job->argv.insert(job->argv.end(), {"-o", store.string(), "--progress", "json", "--patient-info",
                                       (o_.dataDir / (job->dataset + ".patient.json")).string()});
    jobs_[job->id] = job;
    threads_.emplace_back([this, job] { follow(job); });
    return job->id;
}

void IngestJobs::follow(std::shared_ptr<Job> job) {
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
    std::string error;
    if (rc != 0) {
        error = lastLine(err);
        if (error.empty()) error = "lightbox-ingest exited with status " + std::to_string(rc);
        // The job id only: errors may name folders, which may name patients.
        spdlog::warn("ingest job {} failed (status {})", job->id, rc);
    } else if (o_.onDatasetAdded) {
        try {
            o_.onDatasetAdded(job->dataset);
        } catch (const std::exception& e) {
            error = std::string("the new store could not be opened: ") + e.what();
        }
    }
    std::lock_guard l(job->m);
    job->done = true;
    job->error = error;
    job->pid = -1;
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
    nlohmann::json j = {{"job", job->id}, {"kind", job->kind}, {"done", job->done}};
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
