/// @brief The render subcommand: validation order, timing, output and render-stats.json.
#include "app/RenderCommand.h"
#include "lightbox/display/PresetDirectory.h"

#include "app/FrameWriter.h"
#include "app/MprSections.h"
#include "app/HugePages.h"
#include "app/ImageSelection.h"
#include "lightbox/brick/AtomicFile.h"

#include <spdlog/spdlog.h>

#include <fcntl.h>
#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <thread>

namespace fs = std::filesystem;

namespace lightbox::node {

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// CPU time of every thread of the process, ms.
double processCpuMs() {
    timespec ts{};
    ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

void requireCamera(const display::DisplayModel& d, const display::Scene& scene,
                   const fs::path& scenePath) {
    const bool needs = (d.kind == display::DisplayKind::Mono && !d.mono.camera) ||
                       d.kind == display::DisplayKind::Stereo ||
                       d.kind == display::DisplayKind::Endoscope;
    if (needs && !scene.camera)
        throw CommandError(scenePath.string() + ": no \"camera\", which the " +
                           std::string(display::displayKindName(d.kind)) + " display '" + d.name +
                           "' needs");
    // The lens model belongs to the endoscope display and only there.
    const bool endoscopeDisplay = d.kind == display::DisplayKind::Endoscope;
    const bool endoscopeCamera =
        scene.camera && scene.camera->type == display::CameraType::Endoscope;
    if (endoscopeDisplay && !endoscopeCamera)
        throw CommandError(scenePath.string() + ": the endoscope display '" + d.name +
                           "' needs a camera of type \"endoscope\"");
    if (endoscopeCamera && !endoscopeDisplay && needs)
        throw CommandError(scenePath.string() + ": an endoscope camera needs the endoscope " +
                           "display (config/displays/endoscope-512.json), not the " +
                           std::string(display::displayKindName(d.kind)) + " display '" +
                           d.name + "'");
}

/// Makes the output folder if need be and proves it writable with a probe file.
/// Returns whether this run created it.
bool prepareOutputDir(const fs::path& dir) {
    std::error_code ec;
    bool created = false;
    if (fs::exists(dir, ec)) {
        if (!fs::is_directory(dir, ec))
            throw CommandError("output folder " + dir.string() + " is not a folder");
    } else {
        created = fs::create_directories(dir, ec);
        if (ec)
            throw CommandError("cannot create output folder " + dir.string() + ": " + ec.message());
    }
    const fs::path probe = dir / (".lightbox-node-probe-" + std::to_string(::getpid()));
    const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
    if (fd < 0) {
        const std::string why = std::strerror(errno);
        if (created) fs::remove(dir, ec);
        throw CommandError("output folder " + dir.string() + " is not writable: " + why);
    }
    ::close(fd);
    fs::remove(probe, ec);
    return created;
}

}  // namespace

fs::path presetDirectory(const std::optional<fs::path>& flag) {
#ifdef LIGHTBOX_SOURCE_PRESET_DIR
    const fs::path source = LIGHTBOX_SOURCE_PRESET_DIR;
#else
    const fs::path source;
#endif
    try {
        return display::findPresetDirectory(flag, source);
    } catch (const display::ConfigError& e) {
        throw CommandError(e.what());
    }
}

nlohmann::json runRender(const RenderOptions& o) {
    // Everything that can be checked without writing is checked first.
    const display::DisplayModel d = display::loadDisplay(o.display);
    const display::Scene scene = display::loadScene(o.scene);
    requireCamera(d, scene, o.scene);
    std::vector<int> images;
    try {
        images = parseImageSelection(o.images, d.imageCount());
    } catch (const std::invalid_argument& e) {
        throw CommandError(e.what());
    }
    if (o.threads < 0) throw CommandError("--threads must be 0 (all cores) or more");
    std::error_code ec;
    if (!fs::exists(o.store, ec)) throw CommandError(o.store.string() + ": no such brick store");
    const brick::BrickStoreReader store(o.store);
    if (scene.mode == display::RenderMode::Labels && !store.metadata().hasLabels)
        throw CommandError(o.store.string() +
                           ": the scene's mode is labels but the store has no label channel "
                           "(ingest with --labels)");

    // The reference needs a preset only for DVR; the folder is handed on either way.
    const fs::path presets = presetDirectory(o.presets);
    raycast::TransferFunction tf;
    if (scene.mode == display::RenderMode::Dvr) {
        if (scene.transferFunction.points.empty() && presets.empty())
            throw CommandError(
                "no transfer-function presets folder found (give --presets DIR "
                "or set LIGHTBOX_CONFIG_DIR)");
        tf = raycast::resolveTransferFunction(scene.transferFunction, presets);
    }

    const bool createdDir = prepareOutputDir(o.out);
    FrameWriter writer(o.out, d, scene.mode, scene.window, o.writeFloat, images);
    try {
        const auto t0 = Clock::now();
        RenderInputs in{store, o.store, d, scene, tf, o.threads, presets, o.gpu};
        const std::unique_ptr<ImageRenderer> renderer = makeImageRenderer(o.renderer, in);
        const double setupMs = msSince(t0);

        nlohmann::json perImage = nlohmann::json::array();
        double renderMs = 0, writeMs = 0;
        const std::size_t batch = renderer->batchSize() > 0
                                      ? std::size_t(renderer->batchSize())
                                      : std::max<std::size_t>(1, images.size());
        for (std::size_t b = 0; b < images.size(); b += batch) {
            const std::vector<int> ids(
                images.begin() + std::ptrdiff_t(b),
                images.begin() + std::ptrdiff_t(std::min(images.size(), b + batch)));
            if (o.interrupted && *o.interrupted) throw Interrupted();
            const auto tr = Clock::now();
            const double cpu0 = processCpuMs();
            std::vector<raycast::RenderedImage> got = renderer->render(ids);
            double ms = msSince(tr), cpuMs = processCpuMs() - cpu0;
            const double coldMs = ms;
            if (o.warmRepeats > 0) {
                // Warm frames (bricks resident, programs compiled): report their median, as
                // benchmarks of other renderers time frames after a warm-up.
                std::vector<std::pair<double, double>> warm;
                for (int r = 0; r < o.warmRepeats; ++r) {
                    if (o.interrupted && *o.interrupted) throw Interrupted();
                    const auto tr2 = Clock::now();
                    const double c0 = processCpuMs();
                    got = renderer->render(ids);
                    warm.emplace_back(msSince(tr2), processCpuMs() - c0);
                }
                std::sort(warm.begin(), warm.end());
                ms = warm[warm.size() / 2].first;
                cpuMs = warm[warm.size() / 2].second;
            }
            renderMs += ms;
            if (got.size() != ids.size())
                throw std::runtime_error("renderer returned " + std::to_string(got.size()) +
                                         " images for " + std::to_string(ids.size()));
            const auto tw = Clock::now();
            for (std::size_t k = 0; k < ids.size(); ++k) {
                writer.add(ids[k], got[k]);
                const double n = double(ids.size());
                perImage.push_back({{"image", ids[k]},
                                    {"ms", ms / n},
                                    {"cpu_ms", cpuMs / n},
                                    {"cold_ms", coldMs / n}});
            }
            writeMs += msSince(tw);
            spdlog::info("rendered images {}..{} in {:.1f} ms", ids.front(), ids.back(), ms);
        }
        if (o.interrupted && *o.interrupted) throw Interrupted();
        const auto tw = Clock::now();
        writer.finish();
        writeMs += msSince(tw);
        // The endoscope view comes with its linked sections, from the same store and scene.
        nlohmann::json mpr;
        if (d.kind == display::DisplayKind::Endoscope) {
            try {
                mpr = writeMprSections(store, scene, o.out);
            } catch (const std::invalid_argument& e) {
                throw CommandError(e.what());
            }
        }

        const raycast::GreyWindow w = writer.greyWindow();
        nlohmann::json stats = {
            {"renderer", std::string(renderer->kind())},
            {"images", perImage},
            {"total_ms", renderMs},
            {"display", d.name},
            {"mode", std::string(display::renderModeName(scene.mode))},
            // Extensions beyond the contract.
            {"display_kind", std::string(display::displayKindName(d.kind))},
            {"image_width", d.imageWidth()},
            {"image_height", d.imageHeight()},
            {"setup_ms", setupMs},
            {"write_ms", writeMs},
            {"threads",
             o.threads > 0 ? o.threads : int(std::max(1u, std::thread::hardware_concurrency()))},
            {"files", writer.written().size() + 1 + (mpr.is_null() ? 0 : mpr["files"].size())},
        };
        if (!mpr.is_null()) stats["mpr"] = mpr;
        {
            const HugePageState hp = hugePageState();
            stats["huge_pages"] = {{"kernel_mode", hp.kernelMode},
                                   {"malloc_hugetlb", hp.mallocHugetlb},
                                   {"glibc_tunables", hp.glibcTunables},
                                   {"anon_huge_bytes", hp.anonHugeBytes}};
        }
        if (auto extra = renderer->details(); !extra.is_null()) {
            // Benchmarks read the frame's sample count at the top level.
            if (extra.contains("samples")) stats["samples"] = extra["samples"];
            stats["renderer_stats"] = extra;
        }
        if (scene.mode == display::RenderMode::Mip || scene.mode == display::RenderMode::Xray)
            stats["grey_window"] = {w.lo, w.hi};
        brick::writeFileAtomically(o.out / "render-stats.json", stats.dump(2) + "\n");
        return stats;
    } catch (...) {
        writer.discard();
        for (const char* name : {"mpr-axial.png", "mpr-coronal.png", "mpr-sagittal.png"})
            if (d.kind == display::DisplayKind::Endoscope) fs::remove(o.out / name, ec);
        if (createdDir) fs::remove(o.out, ec);  // only if empty
        throw;
    }
}

}  // namespace lightbox::node
