/// @brief Turns received C-STORE data into <SOPInstanceUID>.dcm files and keeps the tally.
#pragma once

#include <cstddef>
#include <filesystem>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace lightbox::pacs {

/// Shared by the C-GET receiver (caller's thread) and the C-MOVE storage SCP (its own
/// thread), hence the lock. Each instance is received into a hidden ".<uid>.partial" file and
/// renamed once complete and checked, so a reader of the folder never sees half a file.
class InstanceSink {
public:
    InstanceSink(std::filesystem::path folder, std::string studyUid,
                 std::optional<std::string> seriesUid);

    /// The temporary path to receive an instance into, or nothing (and a recorded error)
    /// when the peer's SOP Instance UID is unusable as a file name.
    std::optional<std::filesystem::path> beginInstance(const std::string& sopInstanceUid);

    /// Checks the received file (study and series must be the ones asked for), renames it to
    /// its final name and counts it. On failure the file is removed, the reason recorded, and
    /// false returned so the caller answers the C-STORE with an error status.
    bool commitInstance(const std::filesystem::path& partial, const std::string& sopInstanceUid);

    /// Drops a partial file after a failed receive.
    void discard(const std::filesystem::path& partial, const std::string& reason);

    std::size_t received() const;
    std::vector<std::string> seriesUids() const;
    /// The first recorded problem, empty if none.
    std::string firstError() const;
    std::size_t errorCount() const;

private:
    void recordError(const std::string& reason);

    const std::filesystem::path folder_;
    const std::string studyUid_;
    const std::optional<std::string> seriesUid_;
    mutable std::mutex mutex_;
    std::set<std::string> instances_;
    std::vector<std::string> seriesUids_;
    std::string firstError_;
    std::size_t errors_ = 0;
};

}  // namespace lightbox::pacs
