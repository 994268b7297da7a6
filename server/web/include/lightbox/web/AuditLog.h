/// @brief Append-only audit trail of admin actions: JSON lines in <data>/audit.log.
#pragma once

#include <filesystem>
#include <mutex>
#include <string>

#include <nlohmann/json.hpp>

namespace lightbox::web {

/// One line per action: {"time": "2026-12-14T06:30:00.123Z", "user", "action", "result",
/// ...details}. Details are ids only (dataset, node, job, account names): callers never pass
/// patient names or IDs. The file is opened O_APPEND, mode 600, and each line is one write().
class AuditLog {
public:
    explicit AuditLog(std::filesystem::path file);
    ~AuditLog();
    AuditLog(const AuditLog&) = delete;
    AuditLog& operator=(const AuditLog&) = delete;

    void record(const std::string& user, const std::string& action, const std::string& result,
                const nlohmann::json& details = nlohmann::json::object());
    const std::filesystem::path& file() const { return file_; }

private:
    std::filesystem::path file_;
    int fd_ = -1;
    std::mutex mutex_;
};

}  // namespace lightbox::web
