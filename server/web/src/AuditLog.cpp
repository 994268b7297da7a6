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

AuditLog::AuditLog(std::filesystem::path file) : file_(std::move(file)) {
    fd_ = ::open(file_.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0600);
    if (fd_ < 0)
        throw WebError(file_.string() +
                       ": cannot be opened for appending: " + std::strerror(errno));
}

AuditLog::~AuditLog() {
    if (fd_ >= 0) ::close(fd_);
}

void AuditLog::record(const std::string& user, const std::string& action, const std::string& result,
                      const nlohmann::json& details) {
    nlohmann::json line = {
        {"time", utcNow()}, {"user", user}, {"action", action}, {"result", result}};
    for (const auto& [k, v] : details.items()) line[k] = v;
    // replace: a bad byte in a user-supplied name must not make the audit line throw
    std::string text = line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
    std::lock_guard lock(mutex_);
    std::size_t done = 0;
    while (done < text.size()) {
        ssize_t n = ::write(fd_, text.data() + done, text.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0)
            throw WebError(file_.string() + ": audit write failed: " + std::strerror(errno));
        done += static_cast<std::size_t>(n);
    }
    ::fdatasync(fd_);
}

}  // namespace lightbox::web
