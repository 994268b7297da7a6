/// @brief lightbox-node: renders a brick store onto a display model, standalone (no server).
#include "app/ClusterNode.h"
#include "app/HugePages.h"
#include "app/RenderCommand.h"
#include "gl/HeadlessEglPlatform.h"
#include "lightbox/transport/GrpcClients.h"
#include "lightbox/transport/MallocTuning.h"
#include "lightbox/transport/RemoteStore.h"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>

using namespace lightbox;

namespace {

std::atomic<bool> interrupted{false};
extern "C" void onSignal(int) {
    interrupted = true;
}

std::string oneLine(std::string s) {
    for (auto& c : s)
        if (c == '\n' || c == '\r') c = ' ';
    return s;
}

}  // namespace

int main(int argc, char** argv) {
    node::restartWithHugePagesIfUseful(argv);
    // stdout carries the summary; logs go to stderr.
    // Page faults of gRPC's message buffers otherwise dominate on VMs (2-4x, brick bench).
    transport::retainFreedMemory();
    spdlog::set_default_logger(spdlog::stderr_color_st("lightbox"));
    spdlog::set_level(spdlog::level::warn);
    // Stop between images and remove this run's files rather than leave a partial set.
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    CLI::App app{
        "lightbox-node: ray-casts Lightbox brick stores onto monitors, stereo pairs, "
        "light-field, lenticular and quilt displays"};
    app.set_version_flag("--version", "lightbox-node " LIGHTBOX_VERSION);
    app.require_subcommand(1, 1);
    bool verbose = false;
    app.add_flag("-v,--verbose", verbose, "Log progress to stderr");

    node::RenderOptions o;
    std::string presets;
    bool reference = false;
    auto* render = app.add_subcommand("render", "Render every image of a display to PNG (and PFM)");
    render->add_option("--store", o.store, "Brick store (lightbox-ingest output)")->required();
    render->add_option("--display", o.display, "Display description (config/displays/*.json)")
        ->required();
    render->add_option("--scene", o.scene, "Scene description (protocol/display/SCENE.md)")
        ->required();
    render->add_option("--out", o.out, "Output folder (created if missing)")->required();
    render->add_option("--images", o.images, "Images to render, e.g. 0,3,8-15 (default: all)");
    render->add_flag("--float", o.writeFloat, "Also write linear float32 .pfm images");
    render->add_flag("--reference", reference,
                     "Render with the CPU reference (level 0, double precision, no LOD)");
    render->add_option("--threads", o.threads, "CPU threads: reference workers, GPU decode "
                                               "workers (default: all cores)");
    std::uint64_t budgetMiB = o.gpu.poolBudgetBytes >> 20;
    render->add_option("--gpu-budget", budgetMiB,
                       "Most GPU memory for the brick pool, MiB (default 1024)")
        ->check(CLI::Range(std::uint64_t(1), std::uint64_t(1) << 20));
    render->add_flag("--full-quality", o.gpu.fullQuality,
                     "GPU: level 0 everywhere, no level of detail (what --reference renders)");
    render->add_option("--warm", o.warmRepeats,
                       "Render each batch N more times, bricks resident, and report the median "
                       "of those as images[].ms (benchmarks)")
        ->check(CLI::Range(0, 1000));
    auto* info = app.add_subcommand("info", "Print the headless GL context this machine gives");

    transport::GrpcClientOptions grpc;
    node::ClusterNodeOptions cn;
    std::string servePresets;
    std::uint64_t serveBudgetMiB = cn.poolBudgetBytes >> 20;
    auto* serve = app.add_subcommand(
        "serve", "Render for a lightbox-server: register, take projector/view assignments, "
                 "stream tiles back (reconnects until interrupted)");
    serve->add_option("--server", grpc.target, "The server's host:port (TLS)")->required();
    serve->add_option("--ca", grpc.caFile, "CA certificate the server's certificate is signed by")
        ->required()
        ->check(CLI::ExistingFile);
    serve->add_option("--token-file", grpc.tokenFile, "Bearer token for registration")
        ->required()
        ->check(CLI::ExistingFile);
    serve->add_option("--cert", grpc.certFile, "Client certificate (mTLS)")->check(CLI::ExistingFile);
    serve->add_option("--key", grpc.keyFile, "Client certificate's key (mTLS)")
        ->check(CLI::ExistingFile);
    serve->add_option("--server-name", grpc.serverNameOverride,
                      "Name to check the server certificate against (default: the host)");
    serve->add_option("--name", cn.name, "This node's name in the control page (default: host)");
    serve->add_option("--gpu-budget", serveBudgetMiB, "Most GPU memory for the brick pool, MiB")
        ->check(CLI::Range(std::uint64_t(1), std::uint64_t(1) << 20));
    serve->add_option("--threads", cn.decodeThreads, "Decode workers (default: all cores)");
    serve->add_option("--frame-budget-ms", cn.frameLoadBudgetMs,
                      "Most ms a frame waits for bricks beyond the coarse levels (default: the "
                      "converged image)");
    serve->add_option("--exit-after", cn.exitAfterEpochs,
                      "Leave after rendering this many epochs (tests, demos)");
    serve->add_option("--presets", servePresets, "Transfer-function presets folder");
    render->add_option("--presets", presets,
                       "Transfer-function presets folder (default: $LIGHTBOX_CONFIG_DIR/presets, "
                       "then the built-in config/presets)");

    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "lightbox-node: error: %s (see --help)\n", oneLine(e.what()).c_str());
        return 2;
    }
    if (verbose) spdlog::set_level(spdlog::level::info);
    try {
        if (*render) {
            if (reference) o.renderer = node::RendererChoice::Reference;
            o.gpu.poolBudgetBytes = budgetMiB << 20;
            if (!presets.empty()) o.presets = presets;
            o.interrupted = &interrupted;
            const auto stats = node::runRender(o);
            std::printf("wrote %zu images to %s (%s renderer, %.1f ms rendering)\n",
                        stats["images"].size(), o.out.c_str(),
                        stats["renderer"].get<std::string>().c_str(),
                        stats["total_ms"].get<double>());
        }
        if (*serve) {
            if (grpc.certFile.empty() != grpc.keyFile.empty())
                throw std::invalid_argument("--cert and --key go together");
            cn.poolBudgetBytes = serveBudgetMiB << 20;
            cn.presetDir = node::presetDirectory(
                servePresets.empty() ? std::nullopt
                                     : std::optional<std::filesystem::path>(servePresets));
            const auto connect = [&grpc] {
                node::ClusterConnection c;
                c.coordinator = std::make_unique<transport::GrpcCoordinatorClient>(grpc);
                auto bricks = std::make_shared<transport::GrpcBrickClient>(grpc);
                c.openStore = [bricks](const std::string& id) {
                    return transport::makeRemoteStore(*bricks, id);
                };
                return c;
            };
            const auto stats = node::runClusterNode(cn, connect, interrupted);
            std::printf("rendered %d epochs (%llu tiles) over %d connections\n",
                        stats.epochsRendered, static_cast<unsigned long long>(stats.tilesSent),
                        stats.connections);
        }
        if (*info) {
            const gl::HeadlessEglPlatform platform;
            std::printf("%s\n", gl::toJson(platform.capabilities()).dump(2).c_str());
        }
        return 0;
    } catch (const node::Interrupted& e) {
        std::fprintf(stderr, "lightbox-node: %s\n", e.what());
        return 130;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "lightbox-node: error: %s\n", oneLine(e.what()).c_str());
        return 1;
    }
}
