/// @brief Append-only audit trail of admin actions: JSON lines in <data>/audit.log, rotated at
/// a size bound, repeated refusals coalesced.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <string>

#include <nlohmann/json.hpp>

namespace lightbox::web {

struct AuditConfig {
    /// A line that would take audit.log past this starts a new file: audit.log becomes
    /// audit.log.1, .1 becomes .2, ..., and the oldest beyond keepFiles is removed.
    std::uintmax_t maxBytes = 16u << 20;
    int keepFiles = 4;
    /// recordCoalesced(): repeats of a key within this time of its last written line are
    /// counted, not written.
    std::chrono::seconds coalesceInterval{60};
};

/// One line per action: {"time": "2026-12-14T06:30:00.123Z", "user", "action", "result",
/// ...details}. Details are ids only (dataset, node, job, account names): callers never pass
/// patient names or IDs. Files are opened O_APPEND, mode 600, and each line is one write().
/// Thread-safe.
class AuditLog {
public:
    using ClockFn = std::function<std::chrono::steady_clock::time_point()>;
    explicit AuditLog(std::filesystem::path file, AuditConfig config = {},
                      ClockFn clock = std::chrono::steady_clock::now);
    /// Writes the counts still held by recordCoalesced().
    ~AuditLog();
    AuditLog(const AuditLog&) = delete;
    AuditLog& operator=(const AuditLog&) = delete;

    void record(const std::string& user, const std::string& action, const std::string& result,
                const nlohmann::json& details = nlohmann::json::object());
    /// For events an attacker can repeat at will (throttled logins from one address): the first
    /// of a key is written; repeats within coalesceInterval are only counted; the next line
    /// written for the key (a repeat after the interval, or the summary written once the
    /// interval has passed, at the latest when the log closes) carries "count": the events it
    /// stands for. So the counts of a key's lines add up to its events.
    void recordCoalesced(const std::string& key, const std::string& user,
                         const std::string& action, const std::string& result,
                         const nlohmann::json& details = nlohmann::json::object());
    const std::filesystem::path& file() const { return file_; }

private:
    struct Pending {
        std::chrono::steady_clock::time_point written;  ///< the key's last written line
        long held = 0;                                  ///< events since, not written
        nlohmann::json line;                            ///< the latest of them
    };
    nlohmann::json makeLine(const std::string& user, const std::string& action,
                            const std::string& result, const nlohmann::json& details) const;
    void writeLocked(const nlohmann::json& line);
    void flushDueLocked(std::chrono::steady_clock::time_point now, bool all);
    void openLocked();
    void rotateLocked();

    std::filesystem::path file_;
    AuditConfig config_;
    ClockFn clock_;
    int fd_ = -1;
    std::uintmax_t size_ = 0;
    std::map<std::string, Pending> pending_;
    std::mutex mutex_;
};

}  // namespace lightbox::web
