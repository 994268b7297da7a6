/// @brief The render node's cluster loop: register, take orders, render, send tiles, beat.
#include "app/ClusterNode.h"

#include "gl/HeadlessEglPlatform.h"
#include "gl/VolumeRenderer.h"
#include "lightbox/display/DisplayModel.h"
#include "lightbox/display/Scene.h"
#include "lightbox/raycast/ImageMapping.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>
#include <unistd.h>

namespace lightbox::node {

namespace {

using Clock = std::chrono::steady_clock;

cluster::NodeCapabilities capabilitiesOf(const gl::HeadlessEglPlatform& platform,
                                         const ClusterNodeOptions& o) {
    const gl::GlCapabilities& c = platform.capabilities();
    cluster::NodeCapabilities caps;
    caps.name = o.name;
    if (caps.name.empty()) {
        char host[256] = {};
        ::gethostname(host, sizeof host - 1);
        caps.name = host;
    }
    caps.glVendor = c.vendor;
    caps.glRenderer = c.renderer;
    caps.glVersion = c.version;
    caps.eglPlatform = c.eglPlatform;
    caps.hardwareGpu = !c.cpuRasterizer();
    caps.gpuPoolBudgetBytes = o.poolBudgetBytes;
    const long pages = ::sysconf(_SC_PHYS_PAGES), pageSize = ::sysconf(_SC_PAGE_SIZE);
    if (pages > 0 && pageSize > 0) caps.hostMemoryBytes = std::uint64_t(pages) * pageSize;
    caps.cpuThreads = int(std::max(1u, std::thread::hardware_concurrency()));
    return caps;
}

/// A later order for the same epoch adds images (the coordinator re-issues a dead node's);
/// a newer epoch replaces the order.
void mergeOrder(cluster::WorkOrder& into, cluster::WorkOrder next) {
    if (next.scene.epoch > into.scene.epoch) {
        into = std::move(next);
    } else if (next.scene.epoch == into.scene.epoch) {
        std::set<int> all(into.images.begin(), into.images.end());
        all.insert(next.images.begin(), next.images.end());
        into.images.assign(all.begin(), all.end());
    }
}

/// What the heartbeat thread reports, written by the render loop.
struct NodeStatus {
    std::mutex m;
    std::uint64_t lastEpochDone = 0;
    double meanTileMs = 0;
    std::uint64_t residentBytes = 0;
    int residentBricks = 0;
    bool busy = false;
};

}  // namespace

cluster::RenderedTile toTile(const raycast::RenderedImage& image, display::RenderMode mode,
                             const std::optional<display::WindowLevel>& window) {
    cluster::RenderedTile t;
    t.width = image.width;
    t.height = image.height;
    const std::size_t n = std::size_t(image.width) * std::size_t(image.height);
    t.pixels.resize(n * 4);
    const bool grey = mode == display::RenderMode::Mip || mode == display::RenderMode::Xray;
    if (grey && !window) {
        t.format = cluster::PixelFormat::Float32;
        for (std::size_t i = 0; i < n; ++i) {
            const raycast::RayResult& p = image.pixels[i];
            const float v = p.hit && std::isfinite(p.value) ? float(p.value)
                                                            : std::numeric_limits<float>::quiet_NaN();
            std::memcpy(t.pixels.data() + 4 * i, &v, 4);
        }
        return t;
    }
    t.format = cluster::PixelFormat::Rgba8;
    const raycast::GreyWindow w = grey ? raycast::greyWindow(image, window) : raycast::GreyWindow{};
    for (std::size_t i = 0; i < n; ++i) {
        const auto c = raycast::toRgba8(image.pixels[i], mode, w);
        std::memcpy(t.pixels.data() + 4 * i, c.data(), 4);
    }
    return t;
}

ClusterNodeStats runClusterNode(const ClusterNodeOptions& options,
                                const std::function<ClusterConnection()>& connect,
                                const std::atomic<bool>& interrupted) {
    const gl::HeadlessEglPlatform platform;
    const cluster::NodeCapabilities caps = capabilitiesOf(platform, options);
    spdlog::info("node {}: {}", caps.name, platform.capabilities().summary());
    gl::VolumeRendererOptions vo;
    vo.poolBudgetBytes = options.poolBudgetBytes;
    vo.decodeThreads = options.decodeThreads > 0
                           ? options.decodeThreads
                           : int(std::max(1u, std::thread::hardware_concurrency()));
    vo.presetDir = options.presetDir;
    vo.frameLoadBudgetMs = options.frameLoadBudgetMs;
    // A blob that fails its checksum was refetched by the remote store; if it still fails,
    // its ancestor stands in and the failure is logged, the frame goes on.
    vo.corruptBrickIsError = false;

    ClusterNodeStats stats;
    bool finished = false;  // exitAfterEpochs reached: leave when the server lets go
    std::uint64_t lastCountedEpoch = 0;
    auto backoff = options.initialBackoff;
    const auto sleepInterruptible = [&](std::chrono::milliseconds d) {
        const auto until = Clock::now() + d;
        while (!interrupted && Clock::now() < until)
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
    };

    while (!interrupted) {
        std::optional<ClusterConnection> conn;
        std::atomic<bool> lost{false}, stopBeat{false};
        NodeStatus status;
        std::string nodeId;
        std::thread beat;
        // Stops and joins the heartbeat thread on every way out of this connection.
        struct BeatGuard {
            std::atomic<bool>& stop;
            std::thread& thread;
            ~BeatGuard() {
                stop = true;
                if (thread.joinable()) thread.join();
            }
        } beatGuard{stopBeat, beat};
        try {
            conn = connect();
            const cluster::Registration reg = conn->coordinator->registerNode(caps);
            nodeId = reg.nodeId;
            conn->coordinator->openWorkStream(nodeId);
            ++stats.connections;
            backoff = options.initialBackoff;
            spdlog::info("node {}: registered as {}", caps.name, nodeId);
            const auto interval = std::max(reg.heartbeatInterval, std::chrono::milliseconds(10));
            beat = std::thread([&, interval] {
                while (!stopBeat && !lost) {
                    cluster::Heartbeat hb;
                    hb.nodeId = nodeId;
                    {
                        std::lock_guard lock(status.m);
                        hb.lastEpochDone = status.lastEpochDone;
                        hb.meanTileMs = status.meanTileMs;
                        hb.residentBytes = status.residentBytes;
                        hb.residentBricks = status.residentBricks;
                        hb.busy = status.busy;
                    }
                    try {
                        conn->coordinator->heartbeat(hb);
                    } catch (const std::exception& e) {
                        spdlog::warn("node {}: heartbeat failed: {}", caps.name, e.what());
                        lost = true;
                        break;
                    }
                    const auto until = Clock::now() + interval;
                    while (!stopBeat && Clock::now() < until)
                        std::this_thread::sleep_for(std::chrono::milliseconds(5));
                }
            });

            // The store and renderer belong to this connection: the store's blobs come
            // through its brick client.
            std::string datasetId;
            std::unique_ptr<brick::BrickStoreReader> store;
            std::unique_ptr<gl::VolumeRenderer> renderer;
            std::optional<cluster::WorkOrder> pending;
            double tileMsSum = 0;
            std::uint64_t tileCount = 0;
            while (!interrupted && !lost) {
                if (finished) {
                    // Only waiting for the stream's end; further orders are not ours to take.
                    if (conn->coordinator->nextWorkOrder(std::chrono::milliseconds(200)))
                        spdlog::info("node {}: finished; order ignored", caps.name);
                    continue;
                }
                std::optional<cluster::WorkOrder> order = std::move(pending);
                pending.reset();
                if (!order) order = conn->coordinator->nextWorkOrder(std::chrono::milliseconds(200));
                if (!order) continue;
                // Orders queued behind it: the newest epoch wins.
                while (auto next = conn->coordinator->nextWorkOrder(std::chrono::milliseconds(0))) {
                    if (next->scene.epoch > order->scene.epoch) ++stats.epochsSkipped;
                    mergeOrder(*order, std::move(*next));
                }
                const std::uint64_t epoch = order->scene.epoch;
                display::DisplayModel d;
                display::Scene scene;
                try {
                    d = display::parseDisplayText(order->scene.displayJson,
                                                  "epoch " + std::to_string(epoch) + " display");
                    scene = display::parseSceneText(order->scene.sceneJson,
                                                    "epoch " + std::to_string(epoch) + " scene");
                } catch (const std::exception& e) {
                    spdlog::error("node {}: epoch {} refused: {}", caps.name, epoch, e.what());
                    continue;
                }
                if (!store || order->scene.datasetId != datasetId) {
                    renderer.reset();
                    store = conn->openStore(order->scene.datasetId);
                    datasetId = order->scene.datasetId;
                    renderer = std::make_unique<gl::VolumeRenderer>(platform, *store, vo);
                }
                {
                    std::lock_guard lock(status.m);
                    status.busy = true;
                }
                // Batches of the standalone renderer's 16-image groups, so that the working
                // set (and so the image) of each projector is the standalone one.
                std::vector<int> todo = order->images;
                std::sort(todo.begin(), todo.end());
                bool superseded = false;
                while (!todo.empty() && !interrupted && !lost && !superseded) {
                    std::vector<int> batch;
                    const int group = todo.front() / 16;
                    while (!todo.empty() && todo.front() / 16 == group) {
                        batch.push_back(todo.front());
                        todo.erase(todo.begin());
                    }
                    // Orders that arrived meanwhile: a newer epoch abandons this one (it is
                    // asked between the renderer's dispatches, so a preview never waits for a
                    // whole batch); more images of this epoch join it.
                    const auto absorbQueued = [&] {
                        while (auto next =
                                   conn->coordinator->nextWorkOrder(std::chrono::milliseconds(0))) {
                            if (next->scene.epoch > epoch) {
                                if (pending) mergeOrder(*pending, std::move(*next));
                                else pending = std::move(next);
                            } else if (next->scene.epoch == epoch) {
                                for (int im : next->images)
                                    if (std::find(todo.begin(), todo.end(), im) == todo.end() &&
                                        std::find(batch.begin(), batch.end(), im) == batch.end())
                                        todo.push_back(im);
                                std::sort(todo.begin(), todo.end());
                            }
                        }
                        return pending.has_value();
                    };
                    const auto t0 = Clock::now();
                    const auto images = renderer->render(d, scene, batch, absorbQueued);
                    const double ms =
                        std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
                    for (std::size_t i = 0; i < images.size(); ++i) {
                        cluster::RenderedTile tile = toTile(images[i], scene.mode, scene.window);
                        tile.nodeId = nodeId;
                        tile.epoch = epoch;
                        tile.image = batch[i];
                        tile.renderMs = ms / double(images.size());
                        conn->coordinator->sendTile(tile);
                        ++stats.tilesSent;
                        tileMsSum += tile.renderMs;
                        ++tileCount;
                    }
                    {
                        std::lock_guard lock(status.m);
                        status.meanTileMs = tileMsSum / double(tileCount);
                        status.residentBytes = renderer->stats().residentBytes;
                        status.residentBricks = renderer->stats().residentNodes;
                    }
                    absorbQueued();
                    // Abandoned only if images were left: a finished epoch still counts.
                    superseded = pending.has_value() && (!todo.empty() || images.size() < batch.size());
                }
                {
                    std::lock_guard lock(status.m);
                    status.busy = false;
                    if (!superseded) status.lastEpochDone = epoch;
                }
                if (superseded) {
                    ++stats.epochsSkipped;
                    continue;
                }
                // Re-issued images of an epoch already rendered do not count as a new one.
                if (epoch > lastCountedEpoch) {
                    ++stats.epochsRendered;
                    lastCountedEpoch = epoch;
                }
                // Done: stay connected until the server ends the stream, so that every tile
                // sent is received (closing our side first could cut the tile stream).
                if (options.exitAfterEpochs > 0 && stats.epochsRendered >= options.exitAfterEpochs)
                    finished = true;
            }
        } catch (const cluster::StreamClosedError& e) {
            // Drained or removed on purpose: leave rather than register again.
            spdlog::warn("node {}: the server closed this node's work stream: {}", caps.name,
                         e.what());
            return stats;
        } catch (const cluster::TransportError& e) {
            if (finished) {
                spdlog::info("node {}: the server ended the stream; leaving", caps.name);
                return stats;
            }
            spdlog::warn("node {}: lost the server: {}", caps.name, e.what());
        } catch (const brick::StoreError& e) {
            spdlog::warn("node {}: store unavailable: {}", caps.name, e.what());
        }
        if (interrupted || finished) break;
        spdlog::info("node {}: reconnecting in {} ms", caps.name, backoff.count());
        sleepInterruptible(backoff);
        backoff = std::min(options.maxBackoff, backoff * 2);
    }
    return stats;
}

}  // namespace lightbox::node
