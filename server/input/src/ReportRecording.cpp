/// @brief Reading and writing recorded SpaceMouse report files.
#include "lightbox/input/ReportRecording.h"

#include "lightbox/input/MotionMapper.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace lightbox::input {
namespace {

int hexDigit(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

bool isSpace(char c)
{
    return c == ' ' || c == '\t' || c == '\r';
}

}  // namespace

ReportRecording ReportRecording::parse(std::string_view text, const std::string& sourceName)
{
    ReportRecording recording;
    std::size_t lineNumber = 0;
    double previous = 0.0;
    while (!text.empty()) {
        const auto end = text.find('\n');
        std::string_view line = text.substr(0, end);
        text = end == std::string_view::npos ? std::string_view{} : text.substr(end + 1);
        ++lineNumber;
        const auto fail = [&](const std::string& reason) {
            throw ConfigError(sourceName + ":" + std::to_string(lineNumber) + ": " + reason);
        };
        while (!line.empty() && isSpace(line.front())) line.remove_prefix(1);
        while (!line.empty() && isSpace(line.back())) line.remove_suffix(1);
        if (line.empty() || line.front() == '#') continue;

        RecordedReport report;
        const auto [ptr, ec] = std::from_chars(line.data(), line.data() + line.size(),
                                               report.seconds);
        if (ec != std::errc{} || !std::isfinite(report.seconds)) {
            fail("expected a time in seconds at the start of the line");
        }
        if (report.seconds < 0.0) fail("negative time");
        if (report.seconds < previous) fail("time goes backwards");
        previous = report.seconds;
        std::string_view rest = line.substr(static_cast<std::size_t>(ptr - line.data()));
        if (rest.empty() || !isSpace(rest.front())) fail("expected whitespace after the time");
        std::size_t i = 0;
        while (i < rest.size()) {
            if (isSpace(rest[i])) {
                ++i;
                continue;
            }
            if (i + 1 >= rest.size() || hexDigit(rest[i]) < 0 || hexDigit(rest[i + 1]) < 0) {
                fail("report bytes must be hex pairs, got \"" + std::string(rest.substr(i)) +
                     "\"");
            }
            report.bytes.push_back(
                static_cast<std::uint8_t>(hexDigit(rest[i]) * 16 + hexDigit(rest[i + 1])));
            i += 2;
        }
        if (report.bytes.empty()) fail("no report bytes");
        if (report.bytes.size() > 64) fail("more than 64 bytes in one report");
        recording.reports.push_back(std::move(report));
    }
    return recording;
}

ReportRecording ReportRecording::load(const std::filesystem::path& path)
{
    std::ifstream in(path, std::ios::binary);
    if (!in) throw ConfigError(path.string() + ": cannot be read");
    std::ostringstream text;
    text << in.rdbuf();
    return parse(text.str(), path.string());
}

std::string ReportRecording::formatLine(const RecordedReport& report)
{
    char time[32];
    std::snprintf(time, sizeof time, "%.6f", report.seconds);
    std::string line = time;
    for (const auto byte : report.bytes) {
        char hex[4];
        std::snprintf(hex, sizeof hex, " %02x", byte);
        line += hex;
    }
    return line;
}

std::string ReportRecording::serialize() const
{
    std::string text = "# lightbox SpaceMouse recording: <seconds> <report bytes in hex>\n";
    for (const auto& report : reports) text += formatLine(report) + "\n";
    return text;
}

ReportRecorder::ReportRecorder(const std::filesystem::path& path) : out_(path, std::ios::trunc)
{
    if (!out_) throw ConfigError(path.string() + ": cannot be created");
    out_ << "# lightbox SpaceMouse recording: <seconds> <report bytes in hex>\n" << std::flush;
}

void ReportRecorder::write(double seconds, const std::vector<std::uint8_t>& bytes)
{
    std::lock_guard lock(mutex_);
    out_ << ReportRecording::formatLine({seconds, bytes}) << '\n' << std::flush;
}

}  // namespace lightbox::input
