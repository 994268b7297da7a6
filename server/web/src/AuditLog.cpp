/// @brief AuditLog: one JSON line per admin action, appended with a single write().
#include "lightbox/web/AuditLog.h"

#include "lightbox/web/Errors.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>

namespace lightbox::web {

namespace {

std::string utcNow() {
    auto now = std::chrono::system_clock::now();
    auto t = std::chrono::system_clock::to_time_t(now);
    auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()) % 1000;
    std::tm tm{};
    gmtime_r(&t, &tm);
    char buf[64];
    std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                  tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                  static_cast<int>(ms.count()));
    return buf;
}

}  // namespace

AuditLog::AuditLog(std::filesystem::path file, AuditConfig config, ClockFn clock)
    : file_(std::move(file)), config_(config), clock_(std::move(clock)) {
    openLocked();
}

AuditLog::~AuditLog() {
    try {
        std::lock_guard lock(mutex_);
        flushDueLocked(clock_(), true);
    } catch (const std::exception&) {
        // the disk is gone: nothing more to record
    }
    if (fd_ >= 0) ::close(fd_);
}

void AuditLog::openLocked() {
    // Never through a link: appends must land in the log, not where a link points.
    fd_ = ::open(file_.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_NOFOLLOW | O_CLOEXEC, 0600);
    if (fd_ < 0)
        throw WebError(file_.string() +
                       ": cannot be opened for appending: " + std::strerror(errno));
    struct stat st {};
    size_ = ::fstat(fd_, &st) == 0 ? static_cast<std::uintmax_t>(st.st_size) : 0;
}

void AuditLog::rotateLocked() {
    ::close(fd_);
    fd_ = -1;
    auto numbered = [this](int k) { return std::filesystem::path(file_.string() + "." + std::to_string(k)); };
    std::error_code ec;
    if (config_.keepFiles <= 0) {
        std::filesystem::remove(file_, ec);
    } else {
        std::filesystem::remove(numbered(config_.keepFiles), ec);
        for (int k = config_.keepFiles - 1; k >= 1; --k)
            if (std::filesystem::exists(numbered(k), ec))
                std::filesystem::rename(numbered(k), numbered(k + 1), ec);
        std::filesystem::rename(file_, numbered(1), ec);
    }
    openLocked();
}

nlohmann::json AuditLog::makeLine(const std::string& user, const std::string& action,
                                  const std::string& result, const nlohmann::json& details) const {
    nlohmann::json line = {
        {"time", utcNow()}, {"user", user}, {"action", action}, {"result", result}};
    for (const auto& [k, v] : details.items()) line[k] = v;
    return line;
}

void AuditLog::writeLocked(const nlohmann::json& line) {
    // replace: a bad byte in a user-supplied name must not make the audit line throw
    std::string text = line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
    if (size_ > 0 && size_ + text.size() > config_.maxBytes) rotateLocked();
    std::size_t done = 0;
    while (done < text.size()) {
        ssize_t n = ::write(fd_, text.data() + done, text.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0)
            throw WebError(file_.string() + ": audit write failed: " + std::strerror(errno));
        done += static_cast<std::size_t>(n);
    }
    size_ += done;
    ::fdatasync(fd_);
}

void AuditLog::flushDueLocked(std::chrono::steady_clock::time_point now, bool all) {
    for (auto it = pending_.begin(); it != pending_.end();) {
        Pending& p = it->second;
        const bool due = all || now - p.written >= config_.coalesceInterval;
        if (due && p.held > 0) {
            p.line["count"] = p.held;
            writeLocked(p.line);
            p.written = now;
            p.held = 0;
            p.line = nullptr;
            ++it;
        } else if (due) {
            it = pending_.erase(it);
        } else {
            ++it;
        }
    }
}

void AuditLog::record(const std::string& user, const std::string& action, const std::string& result,
                      const nlohmann::json& details) {
    nlohmann::json line = makeLine(user, action, result, details);
    std::lock_guard lock(mutex_);
    flushDueLocked(clock_(), false);
    writeLocked(line);
}

void AuditLog::recordCoalesced(const std::string& key, const std::string& user,
                               const std::string& action, const std::string& result,
                               const nlohmann::json& details) {
    nlohmann::json line = makeLine(user, action, result, details);
    const auto now = clock_();
    std::lock_guard lock(mutex_);
    flushDueLocked(now, false);
    // Many keys at once (many addresses): write what is held rather than hold more.
    constexpr std::size_t kMaxKeys = 1024;
    if (pending_.size() >= kMaxKeys && !pending_.count(key)) {
        flushDueLocked(now, true);
        pending_.clear();
    }
    auto it = pending_.find(key);
    if (it == pending_.end()) {
        writeLocked(line);
        pending_[key] = Pending{now, 0, nullptr};
        return;
    }
    ++it->second.held;  // within the interval of its last written line
    it->second.line = std::move(line);
}

}  // namespace lightbox::web
