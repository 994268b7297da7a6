/// @brief Recorded SpaceMouse report files: one report a line, `<seconds> <hex bytes>`.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

namespace lightbox::input {

/// One report as the device sent it, `seconds` after the recording began.
struct RecordedReport {
    double seconds = 0.0;
    std::vector<std::uint8_t> bytes;
};

/// The file format (text, UTF-8): blank lines and lines starting with '#' are comments; every
/// other line is a non-negative, non-decreasing time in seconds, whitespace, then the report's
/// bytes in hex (pairs, optionally separated by spaces), e.g. `0.016 01 5e 01 00 00 00 00`.
struct ReportRecording {
    std::vector<RecordedReport> reports;

    /// Throws ConfigError `<source>:<line>: <reason>` on a malformed line.
    static ReportRecording parse(std::string_view text, const std::string& sourceName);
    static ReportRecording load(const std::filesystem::path& path);
    static std::string formatLine(const RecordedReport& report);
    std::string serialize() const;
};

/// Appends reports to a recording file as they arrive (thread-safe, flushed per line).
class ReportRecorder {
public:
    /// Throws ConfigError when the file cannot be created.
    explicit ReportRecorder(const std::filesystem::path& path);
    void write(double seconds, const std::vector<std::uint8_t>& bytes);

private:
    std::mutex mutex_;
    std::ofstream out_;
};

}  // namespace lightbox::input
