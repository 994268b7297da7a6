/// @brief lightbox-server: serves brick stores to the render nodes, coordinates them over gRPC
/// with TLS, and composes their tiles into the display's DVI frames, quilts or windows.
#include "app/ServerRun.h"
#include "lightbox/transport/GrpcClients.h"
#include "lightbox/transport/MallocTuning.h"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <string>

using namespace lightbox;

namespace {

std::atomic<bool> stopRequested{false};
extern "C" void onSignal(int) {
    stopRequested = true;
}

std::string oneLine(std::string s) {
    for (auto& c : s)
        if (c == '\n' || c == '\r') c = ' ';
    return s;
}

}  // namespace

int main(int argc, char** argv) {
    // Page faults of gRPC's message buffers otherwise dominate on VMs (2-4x, brick bench).
    transport::retainFreedMemory();
    spdlog::set_default_logger(spdlog::stderr_color_mt("lightbox-server"));
    spdlog::set_level(spdlog::level::warn);
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    std::signal(SIGPIPE, SIG_IGN);

    CLI::App app{"lightbox-server: brick service, render-cluster coordinator and display outputs"};
    app.set_version_flag("--version", "lightbox-server " LIGHTBOX_VERSION);
    app.require_subcommand(0, 1);
    bool verbose = false;
    app.add_flag("-v,--verbose", verbose, "Log progress to stderr");
    server::ServerRunOptions o;
    app.add_option("--cluster", o.clusterFile, "Cluster file (config/clusters/*.json)");
    std::string dataDir;
    app.add_option("--data-dir", dataDir, "Brick stores to serve (default: the cluster file's)");
    int port = -1, expected = -1;
    app.add_option("--port", port, "TLS port (default: the cluster file's; 0: a free one)")
        ->check(CLI::Range(0, 65535));
    app.add_option("--expect-nodes", expected, "Nodes to wait for before the first frame")
        ->check(CLI::Range(1, 1024));
    app.add_option("--scene", o.scene, "Render this scene (protocol/display/SCENE.md) and exit")
        ->check(CLI::ExistingFile);
    app.add_option("--dataset", o.dataset, "Dataset id (file stem) for --scene");
    app.add_option("--frames", o.frames, "Epochs of --scene to render one after another")
        ->check(CLI::Range(1, 100000));
    app.add_option("--out", o.out, "Write every output as PNG here (out/dvi-<channel>-<batch>.png)");
    app.add_flag("--windows", o.windows, "Show each DVI output in a fullscreen window (GLFW)");
    app.add_option("--node-wait", o.nodeWaitSeconds, "Seconds to wait for the nodes");
    app.add_option("--stats", o.statsFile, "Write a JSON report (frames, latency, bytes) on exit");
    app.add_option("--port-file", o.portFile, "Write the bound port here (with --port 0)");

    int webPort = -1;
    app.add_option("--web-port", webPort, "Serve the control page over HTTPS here (0: a free port)")
        ->check(CLI::Range(0, 65535));
    app.add_option("--web-host", o.webHost, "Address the control page listens on (default: the cluster file's listen address)");
    app.add_option("--web-port-file", o.webPortFile, "Write the bound web port here");
    app.add_option("--web-data", o.webData, "Accounts and audit log folder (default: the data folder)");
    app.add_option("--web-page", o.webPage, "The page's files (default: the source tree's server/web/page)")
        ->check(CLI::ExistingDirectory);
    app.add_option("--ingest-root", o.ingestRoots, "A server-side folder the page may ingest from")
        ->check(CLI::ExistingDirectory);
    std::string pacs;
    app.add_option("--pacs", pacs, "The PACS to query and retrieve from, HOST:PORT");
    app.add_option("--pacs-called-aet", o.pacsCalledAet, "The PACS's AE title");
    app.add_option("--pacs-aet", o.pacsAet, "Our AE title (default LIGHTBOX)");
    app.add_option("--pacs-method", o.pacsMethod, "get (C-GET, default) or move (C-MOVE)")
        ->check(CLI::IsMember({"get", "move"}));
    app.add_option("--admin-password-file", o.adminPasswordFile,
                   "When the admin account is created, also write its password here (mode 600)");
    app.add_option("--initial-scene", o.initialScene, "Show this scene once the nodes are there (with --web-port)")
        ->check(CLI::ExistingFile);
    app.add_option("--presets", o.presetsDir, "Transfer-function presets (default: config/presets)");
    app.add_option("--ingest-binary", o.ingestBinary, "lightbox-ingest (default: next to this program)");

    app.add_flag("--spacemouse", o.spaceMouse, "Steer the scene with a USB 3Dconnexion SpaceMouse (hot-plug)");
    app.add_option("--spacemouse-replay", o.spaceMouseReplay, "... or with a recording of one (lightbox-spacemouse record)")
        ->check(CLI::ExistingFile);
    app.add_option("--spacemouse-config", o.spaceMouseConfig, "Dead zone and sensitivity (default: config/input/spacemouse.json)")
        ->check(CLI::ExistingFile);

    transport::GrpcClientOptions health;
    auto* healthCmd = app.add_subcommand(
        "health", "Ask a running server's gRPC health service (Kubernetes probes); exit 0 if serving");
    healthCmd->add_option("--address", health.target, "host:port")->required();
    healthCmd->add_option("--ca", health.caFile, "CA of the server certificate")
        ->required()
        ->check(CLI::ExistingFile);
    healthCmd->add_option("--token-file", health.tokenFile, "Bearer token")
        ->required()
        ->check(CLI::ExistingFile);
    healthCmd->add_option("--cert", health.certFile, "Client certificate (a server with mTLS)")
        ->check(CLI::ExistingFile);
    healthCmd->add_option("--key", health.keyFile, "Its private key")->check(CLI::ExistingFile);

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        if (e.get_exit_code() == 0) return app.exit(e);
        std::fprintf(stderr, "lightbox-server: error: %s (see --help)\n", oneLine(e.what()).c_str());
        return 2;
    }
    if (verbose) spdlog::set_level(spdlog::level::info);
    try {
        if (*healthCmd) {
            health.callTimeout = std::chrono::milliseconds(3000);
            const bool ok = transport::checkHealth(health);
            std::printf("%s\n", ok ? "SERVING" : "NOT_SERVING");
            return ok ? 0 : 1;
        }
        if (o.clusterFile.empty()) throw std::invalid_argument("--cluster is required");
        if (!dataDir.empty()) o.dataDir = dataDir;
        if (port >= 0) o.port = port;
        if (expected > 0) o.expectedNodes = expected;
        if (webPort >= 0) o.webPort = webPort;
        if (!pacs.empty()) o.pacs = pacs;
        if ((o.spaceMouse || !o.spaceMouseReplay.empty()) && !o.webPort)
            throw std::invalid_argument("--spacemouse needs --web-port (the page shows what it steers)");
        if (!o.initialScene.empty() && !o.webPort)
            throw std::invalid_argument("--initial-scene needs --web-port");
        return server::runServer(o, stopRequested);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "lightbox-server: error: %s\n", oneLine(e.what()).c_str());
        return 1;
    }
}
