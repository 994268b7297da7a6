/// @brief lightbox-server's run: brick library + coordinator + gRPC server + composition/sinks.
#include "app/ServerRun.h"

#include "app/IngestJobs.h"
#include "app/SceneDriver.h"
#include "app/ServerControl.h"
#include "app/SpaceMouseSteering.h"

#include "lightbox/brick/AtomicFile.h"

#include "lightbox/bricks/BrickLibrary.h"
#include "lightbox/compose/FrameComposer.h"
#include "lightbox/coordinator/ClusterConfig.h"
#include "lightbox/coordinator/Coordinator.h"
#include "lightbox/display/DisplayModel.h"
#include "lightbox/display/PresetDirectory.h"
#include "lightbox/sinks/GlfwWindowSink.h"
#include "lightbox/sinks/LatestFrameSink.h"
#include "lightbox/sinks/PngDirectorySink.h"
#include "lightbox/transport/GrpcServer.h"
#include "lightbox/web/WebServer.h"

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <unistd.h>

namespace lightbox::server {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

std::string readText(const fs::path& p, const char* what) {
    std::ifstream in(p, std::ios::binary);
    if (!in) throw std::runtime_error(std::string("cannot read the ") + what + " " + p.string());
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

void requireFile(const fs::path& p, const char* what) {
    std::error_code ec;
    if (!fs::is_regular_file(p, ec))
        throw std::runtime_error(std::string("the ") + what + " " + p.string() +
                                 " is missing (deploy/make-dev-ca.sh makes a development set)");
}

PacsSettings parsePacs(const ServerRunOptions& o) {
    PacsSettings p;
    const std::string& hp = *o.pacs;
    const auto colon = hp.rfind(':');
    if (colon == std::string::npos || colon == 0) throw std::runtime_error("--pacs wants HOST:PORT");
    p.host = hp.substr(0, colon);
    try {
        p.port = std::stoi(hp.substr(colon + 1));
    } catch (const std::exception&) {
        throw std::runtime_error("--pacs wants HOST:PORT");
    }
    if (p.port < 1 || p.port > 65535) throw std::runtime_error("--pacs port out of range");
    if (o.pacsCalledAet.empty()) throw std::runtime_error("--pacs needs --pacs-called-aet");
    p.calledAet = o.pacsCalledAet;
    p.callingAet = o.pacsAet;
    p.method = o.pacsMethod;
    return p;
}

double msBetween(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
}

/// What the frame consumer did, for the run's report and to wait for a frame on disk.
struct Presented {
    std::mutex m;
    std::condition_variable cv;
    std::uint64_t epoch = 0;
    nlohmann::json frames = nlohmann::json::array();
    std::uint64_t tileBytes = 0;
    int failures = 0;
};

}  // namespace

int runServer(const ServerRunOptions& o, const std::atomic<bool>& stop) {
    coordinator::ClusterConfig cfg = coordinator::loadClusterConfig(o.clusterFile);
    if (o.dataDir) cfg.dataDir = *o.dataDir;
    if (o.port) cfg.port = *o.port;
    if (o.expectedNodes) cfg.expectedNodes = *o.expectedNodes;
    requireFile(cfg.tls.certFile, "server certificate");
    requireFile(cfg.tls.keyFile, "server key");
    requireFile(cfg.tokenFile, "token file");
    if (cfg.tls.requireClientCert) requireFile(cfg.tls.caFile, "client CA");
    std::error_code ec;
    if (!fs::is_directory(cfg.dataDir, ec))
        throw std::runtime_error("the data folder " + cfg.dataDir.string() + " does not exist");

    const std::string displayText = readText(cfg.displayFile, "display");
    compose::FrameComposer composer(display::parseDisplayText(displayText, cfg.displayFile.string()));
    std::unique_ptr<sinks::PngDirectorySink> png;
    if (!o.out.empty()) {
        fs::create_directories(o.out);
        png = std::make_unique<sinks::PngDirectorySink>(o.out);
    }
    // The web preview's source (issue 5); kept current whether or not a page is open.
    auto latest = std::make_shared<sinks::LatestFrameSink>();
    std::unique_ptr<sinks::GlfwWindowSink> windows;
    if (o.windows) windows = std::make_unique<sinks::GlfwWindowSink>(composer.displayModel());

    bricks::BrickLibrary library(cfg.dataDir, 512ull << 20);
    Presented presented;
    // Set while the control page runs: its preview epochs go to the "viewer" output only.
    std::atomic<SceneDriver*> scenes{nullptr};
    std::unique_ptr<compose::FrameComposer> previewComposer;
    const bool monoDisplay = composer.displayModel().kind == display::DisplayKind::Mono ||
                             composer.displayModel().kind == display::DisplayKind::Stereo;
    coordinator::Coordinator coord(
        coordinator::CoordinatorOptions::from(cfg),
        [&](std::shared_ptr<const coordinator::Frame> f) {
            SceneDriver* driver = scenes.load();
            try {
                if (driver && previewComposer && driver->isPreview(f->epoch)) {
                    auto outputs = previewComposer->compose(f->epoch, f->tiles);
                    outputs.resize(1);
                    outputs[0].spec.name = "viewer";
                    latest->present(outputs);
                    driver->presented(f->epoch);
                    return;
                }
                auto outputs = composer.compose(f->epoch, f->tiles);
                if (png) png->present(outputs);
                if (windows) windows->present(outputs);
                if (monoDisplay && !outputs.empty()) {
                    // A monitor's own (left) view is the central viewer's image.
                    outputs.push_back(outputs.front());
                    outputs.back().spec.name = "viewer";
                }
                latest->present(outputs);
                if (driver) driver->presented(f->epoch);
                std::uint64_t bytes = 0;
                for (const auto& t : f->tiles) bytes += t.pixels.size();
                const auto now = Clock::now();
                std::lock_guard lock(presented.m);
                presented.epoch = std::max(presented.epoch, f->epoch);
                presented.tileBytes += bytes;
                presented.frames.push_back(
                    {{"epoch", f->epoch},
                     {"complete_ms", msBetween(f->submittedAt, f->completedAt)},
                     {"presented_ms", msBetween(f->submittedAt, now)},
                     {"presented_unix_ms",
                      std::chrono::duration<double, std::milli>(
                          std::chrono::system_clock::now().time_since_epoch())
                          .count()},
                     {"tile_bytes", bytes}});
                // A serving server runs for months: the report keeps the latest frames.
                if (presented.frames.size() > 1000) presented.frames.erase(presented.frames.begin());
            } catch (const std::exception& e) {
                spdlog::error("epoch {}: not presented: {}", f->epoch, e.what());
                std::lock_guard lock(presented.m);
                ++presented.failures;
            }
            presented.cv.notify_all();
        });

    transport::GrpcServerOptions so;
    so.listenAddress = cfg.listenAddress + ":" + std::to_string(cfg.port);
    so.certFile = cfg.tls.certFile;
    so.keyFile = cfg.tls.keyFile;
    if (cfg.tls.requireClientCert) so.clientCaFile = cfg.tls.caFile;
    so.tokenFile = cfg.tokenFile;
    auto grpc = std::make_unique<transport::GrpcServer>(so, &library, &coord);
    std::printf("lightbox-server: cluster %s listening on %s:%d (TLS), serving %s\n",
                cfg.name.c_str(), cfg.listenAddress.c_str(), grpc->port(), cfg.dataDir.c_str());
    std::fflush(stdout);
    if (!o.portFile.empty()) brick::writeFileAtomically(o.portFile, std::to_string(grpc->port()) + "\n");

    std::unique_ptr<SceneDriver> driver;
    std::unique_ptr<IngestJobs> jobs;
    std::unique_ptr<ServerControl> control;
    std::unique_ptr<web::WebServer> webServer;
    std::unique_ptr<SpaceMouseSteering> steering;
    std::thread initialSceneThread;
    if (o.webPort) {
        // What a restart must not lose: the scene on the display and the ingest jobs' outcomes
        // (sessions end with the process: users log in again).
        const fs::path webData = o.webData.empty() ? cfg.dataDir : o.webData;
        const fs::path sceneFile = webData / "current-scene.json";
        const std::optional<SavedScene> savedScene = SceneDriver::loadSaved(sceneFile);
        driver = std::make_unique<SceneDriver>(coord, displayText, composer.displayModel(), sceneFile);
        if (driver->previewDisplay())
            previewComposer = std::make_unique<compose::FrameComposer>(*driver->previewDisplay());
        scenes.store(driver.get());
        const fs::path exeDir = display::executableDir();
        IngestJobsOptions jo;
        jo.ingestBinary = o.ingestBinary.empty() ? exeDir / "lightbox-ingest" : o.ingestBinary;
        if (!fs::is_regular_file(jo.ingestBinary, ec))
            throw std::runtime_error("no lightbox-ingest at " + jo.ingestBinary.string() + " (--ingest-binary)");
        jo.dataDir = cfg.dataDir;
        if (o.pacs) jo.pacs = parsePacs(o);
        jo.onDatasetAdded = [&library](const std::string&) { library.rescan(); };
        jo.stateFile = webData / "ingest-jobs.json";
        jobs = std::make_unique<IngestJobs>(jo);
        ServerControlOptions co;
        co.presetsDir = display::findPresetDirectory(
            o.presetsDir.empty() ? std::nullopt : std::optional<fs::path>(o.presetsDir),
            LIGHTBOX_SOURCE_PRESET_DIR);
        co.ingestBinary = jo.ingestBinary;
        control = std::make_unique<ServerControl>(co, library, coord, *driver, *latest, *jobs);
        web::WebConfig wc;
        wc.host = o.webHost.empty() ? cfg.listenAddress : o.webHost;
        wc.port = *o.webPort;
        wc.certFile = cfg.tls.certFile;
        wc.keyFile = cfg.tls.keyFile;
        wc.dataDir = webData;
        wc.pageDir = o.webPage.empty() ? fs::path(LIGHTBOX_WEB_PAGE_DIR) : o.webPage;
        for (const auto& r : o.ingestRoots) {
            if (!fs::is_directory(r, ec)) throw std::runtime_error("--ingest-root " + r.string() + " is not a folder");
            wc.ingestRoots.push_back(fs::canonical(r));
        }
        webServer = std::make_unique<web::WebServer>(wc, *control);
        if (const auto pw = webServer->accounts().ensureAdmin()) {
            // Never to stdout, which a service manager keeps in its journal: a mode-600 file,
            // and the terminal when there is one.
            const fs::path pwFile =
                o.adminPasswordFile.empty() ? webData / "initial-admin-password" : o.adminPasswordFile;
            brick::writeFileAtomically(pwFile, *pw + "\n", 0600);
            std::printf("lightbox-server: the admin account was created; its password is in %s (mode 600)\n",
                        pwFile.c_str());
            if (::isatty(STDOUT_FILENO)) std::printf("lightbox-server: admin password: %s\n", pw->c_str());
            std::fflush(stdout);
        }
        if (o.spaceMouse || !o.spaceMouseReplay.empty()) {
            fs::path config = o.spaceMouseConfig;
            if (config.empty()) config = fs::path(LIGHTBOX_SOURCE_CONFIG_DIR) / "input" / "spacemouse.json";
            auto mouse = std::make_unique<input::SpaceMouseController>(
                input::SpaceMouseController::makeSource(o.spaceMouseReplay), input::loadMotionConfig(config));
            steering = std::make_unique<SpaceMouseSteering>(std::move(mouse), *driver, *control);
            control->setInputStatus([s = steering.get()] { return s->status(); });
        }
        webServer->start();
        std::printf("lightbox-server: control page at https://localhost:%d/\n", webServer->port());
        std::fflush(stdout);
        if (!o.webPortFile.empty())
            brick::writeFileAtomically(o.webPortFile, std::to_string(webServer->port()) + "\n");
        // The scene shown before a restart, if its dataset is still there; else --initial-scene.
        nlohmann::json scene;
        std::string dataset;
        if (savedScene)
            for (const auto& d : library.list(true))
                if (d.id == savedScene->dataset && d.status == "ok") {
                    scene = savedScene->scene;
                    dataset = d.id;
                }
        if (dataset.empty() && !o.initialScene.empty()) {
            scene = nlohmann::json::parse(readText(o.initialScene, "initial scene"), nullptr, false);
            if (scene.is_discarded()) throw std::runtime_error("the initial scene is not JSON");
            dataset = o.dataset;
            if (dataset.empty())
                for (const auto& d : library.list(true))
                    if (d.status == "ok") {
                        dataset = d.id;
                        break;
                    }
        }
        if (!dataset.empty())
            initialSceneThread = std::thread([&, scene, dataset] {
                const auto wait = std::chrono::milliseconds(long(o.nodeWaitSeconds * 1000));
                if (!coord.waitForActiveNodes(cfg.expectedNodes, wait)) coord.startNow();
                try {
                    if (!stop && driver->latestEpoch() == 0) control->submitScene(dataset, scene);
                } catch (const std::exception& e) {
                    spdlog::error("the initial scene was not shown: {}", e.what());
                }
            });
    }

    // The run's report, rewritten after every frame (tests follow a run through it).
    const auto writeReport = [&] {
        if (o.statsFile.empty()) return;
        const transport::GrpcServerStats ts = grpc->stats();
        const coordinator::CoordinatorStats cs = coord.stats();
        nlohmann::json nodes = nlohmann::json::array();
        for (const auto& r : coord.nodeTable())
            nodes.push_back({{"id", r.id},
                             {"name", r.name},
                             {"state", int(r.state)},
                             {"images", r.images},
                             {"mean_tile_ms", r.meanTileMs},
                             {"resident_bytes", r.residentBytes},
                             {"tiles", r.tilesAccepted},
                             {"gl_renderer", r.glRenderer}});
        std::lock_guard lock(presented.m);
        nlohmann::json report = {
            {"frames", presented.frames},
            {"tile_bytes", presented.tileBytes},
            {"blob_bytes_sent", ts.blobBytesSent},
            {"blobs_sent", ts.blobsSent},
            {"refused_calls", ts.refusedCalls},
            {"epochs_completed", cs.epochsCompleted},
            {"epochs_abandoned", cs.epochsAbandoned},
            {"tiles_received", cs.tilesReceived},
            {"tiles_dropped", cs.tilesDropped},
            {"reassigned_images", cs.reassignedImages},
            {"nodes_died", cs.nodesDied},
            {"nodes", nodes}};
        report["failures"] = presented.failures;
        if (steering) report["spacemouse_epochs"] = steering->epochsSubmitted();
        brick::writeFileAtomically(o.statsFile, report.dump(2) + "\n");
    };
    const auto finish = [&] {
        if (webServer) webServer->stop();
        if (control) control->setInputStatus({});
        steering.reset();
        if (initialSceneThread.joinable()) initialSceneThread.join();
        grpc->shutdown();
        grpc.reset();
        coord.shutdown();
        scenes.store(nullptr);
        webServer.reset();
        control.reset();
        jobs.reset();
        driver.reset();
    };
    try {
        if (!o.scene.empty()) {
            const std::string sceneText = readText(o.scene, "scene");
            std::string dataset = o.dataset;
            const auto datasets = library.list(true);
            if (dataset.empty()) {
                std::vector<std::string> ok;
                for (const auto& d : datasets)
                    if (d.status == "ok") ok.push_back(d.id);
                if (ok.size() != 1)
                    throw std::runtime_error("the data folder holds " + std::to_string(ok.size()) +
                                             " usable datasets: name one with --dataset");
                dataset = ok.front();
            } else {
                bool found = false;
                for (const auto& d : datasets) found = found || (d.id == dataset && d.status == "ok");
                if (!found) throw std::runtime_error("no usable dataset " + dataset);
            }
            const auto nodeWait = std::chrono::milliseconds(long(o.nodeWaitSeconds * 1000));
            if (!coord.waitForActiveNodes(cfg.expectedNodes, nodeWait))
                throw std::runtime_error("fewer than " + std::to_string(cfg.expectedNodes) +
                                         " nodes joined within " +
                                         std::to_string(int(o.nodeWaitSeconds)) + " s");
            for (int i = 0; i < o.frames && !stop; ++i) {
                const std::uint64_t epoch = coord.submit(dataset, displayText, sceneText);
                std::unique_lock lock(presented.m);
                const auto deadline =
                    Clock::now() + std::chrono::milliseconds(long(o.frameWaitSeconds * 1000));
                // Woken by every delivery; the short wait also notices `stop` from a signal.
                while (presented.epoch < epoch && presented.failures == 0 && !stop) {
                    if (Clock::now() >= deadline)
                        throw std::runtime_error("epoch " + std::to_string(epoch) +
                                                 " did not complete within " +
                                                 std::to_string(int(o.frameWaitSeconds)) + " s");
                    presented.cv.wait_for(lock, std::chrono::milliseconds(100));
                }
                if (presented.failures > 0)
                    throw std::runtime_error("a frame could not be presented (see the log)");
                lock.unlock();
                writeReport();
                std::printf("lightbox-server: frame %llu presented\n",
                            static_cast<unsigned long long>(epoch));
                std::fflush(stdout);
            }
        } else {
            while (!stop) std::this_thread::sleep_for(std::chrono::milliseconds(100));
        }
    } catch (...) {
        // The report of a failed run says how far it got.
        try {
            writeReport();
        } catch (const std::exception& e) {
            spdlog::warn("cannot write the report: {}", e.what());
        }
        finish();
        throw;
    }
    writeReport();
    finish();
    return 0;
}

}  // namespace lightbox::server
