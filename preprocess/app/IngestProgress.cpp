#include "app/IngestProgress.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <unistd.h>

namespace lightbox::ingest {

IngestProgress::IngestProgress(ProgressStyle style) : style_(style) {
    if (style_ == ProgressStyle::Auto) style_ = ::isatty(2) ? ProgressStyle::Bar : ProgressStyle::None;
}

void IngestProgress::stage(const std::string& name, std::int64_t done, std::int64_t total) {
    const auto now = std::chrono::steady_clock::now();
    const bool final = done >= total;
    if (!final && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    const double seconds = std::chrono::duration<double>(now - start_).count();
    if (style_ == ProgressStyle::Json) {
        std::printf("%s\n", nlohmann::json({{"event", "progress"},
                                            {"stage", name},
                                            {"done", done},
                                            {"total", total},
                                            {"seconds", seconds}})
                                .dump()
                                .c_str());
        std::fflush(stdout);
    } else if (style_ == ProgressStyle::Bar) {
        const int width = 40;
        const double f = total > 0 ? static_cast<double>(done) / static_cast<double>(total) : 1.0;
        const int fill = static_cast<int>(f * width);
        std::fprintf(stderr, "\r%-8s [%s%s] %3d%%  %lld/%lld  %.1fs", name.c_str(),
                     std::string(static_cast<std::size_t>(fill), '#').c_str(),
                     std::string(static_cast<std::size_t>(width - fill), '.').c_str(),
                     static_cast<int>(f * 100), static_cast<long long>(done),
                     static_cast<long long>(total), seconds);
        if (final) std::fprintf(stderr, "\n");
    }
}

void IngestProgress::build(const octree::BuildProgress& p) {
    stage("build", p.slicesRead, p.slicesTotal);
}

void IngestProgress::finish(const std::string& json) {
    if (style_ == ProgressStyle::Json) {
        std::printf("%s\n", json.c_str());
        std::fflush(stdout);
    }
}

}  // namespace lightbox::ingest
