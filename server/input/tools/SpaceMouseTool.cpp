/// @brief lightbox-spacemouse: list supported devices, watch one (optionally recording its
/// reports), or replay a recording, printing the mapped motion, for setting up a 3D mouse.
#include "lightbox/input/ReplaySource.h"
#include "lightbox/input/SpaceMouseController.h"
#include "lightbox/input/SpaceMouseDevice.h"

#include <CLI/CLI.hpp>
#include <spdlog/fmt/fmt.h>

#include <csignal>
#include <cstdio>
#include <thread>

namespace {

volatile std::sig_atomic_t gStop = 0;

void onSignal(int)
{
    gStop = 1;
}

using namespace lightbox::input;

int watch(std::unique_ptr<MotionSource> source, const MotionConfig& config, double seconds,
          bool untilFinished)
{
    auto* replay = dynamic_cast<ReplaySource*>(source.get());
    SpaceMouseController mouse(std::move(source), config);
    mouse.start();
    std::string lastStatus;
    const auto end = std::chrono::steady_clock::now() +
                     std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                         std::chrono::duration<double>(seconds > 0 ? seconds : 1e9));
    while (!gStop && std::chrono::steady_clock::now() < end) {
        std::this_thread::sleep_for(std::chrono::milliseconds(33));
        const auto status = mouse.status();
        const auto line = fmt::format("{} {}{}", status.connected ? "connected" : "not connected",
                                      status.deviceName.empty() ? "" : status.deviceName + ": ",
                                      status.detail);
        if (line != lastStatus) {
            std::printf("status: %s\n", line.c_str());
            lastStatus = line;
        }
        const auto tick = mouse.poll();
        if (!tick.delta.isZero()) {
            const auto& t = tick.delta.translateMm;
            const auto& r = tick.delta.rotateDeg;
            std::printf("move mm %+8.3f %+8.3f %+8.3f  rotate deg %+8.3f %+8.3f %+8.3f\n", t[0],
                        t[1], t[2], r[0], r[1], r[2]);
        }
        for (const auto action : tick.actions) {
            std::printf("action: %s\n", std::string(toString(action)).c_str());
        }
        std::fflush(stdout);
        if (untilFinished && replay && !status.running) break;
    }
    mouse.stop();
    const auto status = mouse.status();
    std::printf("reports: %llu accepted, %llu rejected\n",
                static_cast<unsigned long long>(status.accepted),
                static_cast<unsigned long long>(status.rejected));
    return 0;
}

}  // namespace

int main(int argc, char** argv)
{
    CLI::App app{"SpaceMouse set-up: list devices, watch or record one, replay a recording"};
    app.require_subcommand(1);
    std::string configPath = "config/input/spacemouse.json";
    app.add_option("--config", configPath, "mapping config (config/input/spacemouse.json)");

    auto* list = app.add_subcommand("list", "supported devices on the bus");
    auto* watchCmd = app.add_subcommand("watch", "read the device and print the mapped motion");
    std::string recordPath;
    double seconds = 0;
    watchCmd->add_option("--record", recordPath, "also write every report to this file");
    watchCmd->add_option("--seconds", seconds, "stop after this long (default: until Ctrl-C)");
    auto* replayCmd = app.add_subcommand("replay", "play a recording and print the motion");
    std::string replayPath;
    double speed = 1.0;
    replayCmd->add_option("file", replayPath, "recording")->required();
    replayCmd->add_option("--speed", speed, "playback speed factor");
    CLI11_PARSE(app, argc, argv);

    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    try {
        if (*list) {
            std::string error;
            const auto found = SpaceMouseDevice::enumerate(&error);
            if (!error.empty()) std::printf("%s\n", error.c_str());
            if (found.empty() && error.empty()) std::printf("no device\n");
            for (const auto& d : found) {
                std::printf("%04x:%04x %s (bus %d, address %d)\n", d.vendorId, d.productId,
                            d.name.c_str(), d.bus, d.address);
            }
            return 0;
        }
        const auto config = loadMotionConfig(configPath);
        if (*watchCmd) {
            SpaceMouseDevice::Options options;
            options.recordPath = recordPath;
            return watch(std::make_unique<SpaceMouseDevice>(options), config, seconds, false);
        }
        ReplaySource::Options options;
        options.speed = speed;
        return watch(ReplaySource::fromFile(replayPath, options), config, 0, true);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "lightbox-spacemouse: %s\n", e.what());
        return 1;
    }
}
