/// @brief lightbox-server's run: brick library + coordinator + gRPC server + composition/sinks.
#include "app/ServerRun.h"

#include "lightbox/bricks/BrickLibrary.h"
#include "lightbox/compose/FrameComposer.h"
#include "lightbox/coordinator/ClusterConfig.h"
#include "lightbox/coordinator/Coordinator.h"
#include "lightbox/display/DisplayModel.h"
#include "lightbox/sinks/GlfwWindowSink.h"
#include "lightbox/sinks/LatestFrameSink.h"
#include "lightbox/sinks/PngDirectorySink.h"
#include "lightbox/transport/GrpcServer.h"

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

void writeAtomically(const fs::path& path, const std::string& text) {
    const fs::path tmp = path.string() + ".tmp-" + std::to_string(::getpid());
    {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        out << text;
        if (!out.flush()) throw std::runtime_error("cannot write " + path.string());
    }
    fs::rename(tmp, path);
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
    coordinator::Coordinator coord(
        coordinator::CoordinatorOptions::from(cfg),
        [&](std::shared_ptr<const coordinator::Frame> f) {
            try {
                const auto outputs = composer.compose(f->epoch, f->tiles);
                if (png) png->present(outputs);
                latest->present(outputs);
                if (windows) windows->present(outputs);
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
    if (!o.portFile.empty()) writeAtomically(o.portFile, std::to_string(grpc->port()) + "\n");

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
        writeAtomically(o.statsFile, report.dump(2) + "\n");
    };
    const auto finish = [&] {
        grpc->shutdown();
        grpc.reset();
        coord.shutdown();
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
