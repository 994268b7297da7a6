/// @brief In-test render nodes for the coordinator: recording work-order sinks and threads that
/// answer orders with tiles after a delay, heartbeat, and can go silent or close their stream.
#pragma once

#include "lightbox/coordinator/Coordinator.h"

#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <fstream>
#include <functional>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace lightbox::coordinator::test {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

/// The 96-projector light field with tiny 16x12 projector images, so tiles stay small.
inline std::string smallLightFieldJson(int width = 16, int height = 12) {
    std::ifstream in(std::string(LIGHTBOX_CONFIG_DIR) + "/displays/holovizio-96.json");
    std::stringstream s;
    s << in.rdbuf();
    auto j = nlohmann::json::parse(s.str());
    j["projector_width"] = width;
    j["projector_height"] = height;
    return j.dump();
}

/// The pixel byte a node writes at offset i of (epoch, image): frames can be checked by content,
/// not only by the epoch label a tile carries.
inline std::byte patternByte(std::uint64_t epoch, int image, std::size_t i) {
    return std::byte(static_cast<unsigned char>((epoch * 131 + image * 17 + i * 7) & 0xff));
}

inline std::vector<std::byte> pattern(std::uint64_t epoch, int image, int w, int h) {
    std::vector<std::byte> px(static_cast<std::size_t>(w) * h * 4);
    for (std::size_t i = 0; i < px.size(); ++i) px[i] = patternByte(epoch, image, i);
    return px;
}

struct RecordedOrder {
    cluster::WorkOrder order;
    Clock::time_point at;
};

/// Records every order and forwards it to a listener (the fake node's queue).
class RecordingSink : public cluster::WorkOrderSink {
public:
    std::function<void(const cluster::WorkOrder&)> onPush;

    bool push(const cluster::WorkOrder& order) override {
        std::function<void(const cluster::WorkOrder&)> forward;
        {
            std::lock_guard lk(mu_);
            if (closed_) return false;
            orders_.push_back({order, Clock::now()});
            forward = onPush;
        }
        cv_.notify_all();
        if (forward) forward(order);
        return true;
    }
    void close(bool rejoin = false) override {
        {
            std::lock_guard lk(mu_);
            if (!closed_) rejoin_ = rejoin;
            closed_ = true;
        }
        cv_.notify_all();
    }
    bool closed() const {
        std::lock_guard lk(mu_);
        return closed_;
    }
    /// Closed with the request to register again (declared dead, not drained or removed).
    bool closedForRejoin() const {
        std::lock_guard lk(mu_);
        return closed_ && rejoin_;
    }
    std::vector<RecordedOrder> orders() const {
        std::lock_guard lk(mu_);
        return orders_;
    }
    /// Orders for one epoch, in arrival order.
    std::vector<RecordedOrder> ordersFor(std::uint64_t epoch) const {
        std::vector<RecordedOrder> out;
        for (auto& o : orders())
            if (o.order.scene.epoch == epoch) out.push_back(o);
        return out;
    }
    std::set<int> imagesFor(std::uint64_t epoch) const {
        std::set<int> s;
        for (auto& o : ordersFor(epoch)) s.insert(o.order.images.begin(), o.order.images.end());
        return s;
    }
    /// Waits until pred(orders) holds; false on timeout.
    bool waitUntil(const std::function<bool(const std::vector<RecordedOrder>&)>& pred,
                   std::chrono::milliseconds timeout) const {
        std::unique_lock lk(mu_);
        return cv_.wait_for(lk, timeout, [&] { return pred(orders_); });
    }
    bool waitClosed(std::chrono::milliseconds timeout) const {
        std::unique_lock lk(mu_);
        return cv_.wait_for(lk, timeout, [&] { return closed_; });
    }

private:
    mutable std::mutex mu_;
    mutable std::condition_variable cv_;
    std::vector<RecordedOrder> orders_;
    bool closed_ = false;
    bool rejoin_ = false;
};

/// A render node: renders each ordered image in tileMs (sleeping), reports that time, heartbeats
/// every interval. silence() makes it hang: no more heartbeats, no more tiles.
class FakeNode {
public:
    FakeNode(Coordinator& c, std::string name, double tileMs,
             std::chrono::milliseconds heartbeat = 20ms)
        : c_(c), name_(std::move(name)), tileMs_(tileMs), beatEvery_(heartbeat) {}
    ~FakeNode() { stop(); }

    /// Registers and opens the work stream.
    void start() {
        cluster::NodeCapabilities caps;
        caps.name = name_;
        caps.glRenderer = "fake " + name_;
        id_ = c_.registerNode(caps).nodeId;
        sink_ = std::make_shared<RecordingSink>();
        sink_->onPush = [this](const cluster::WorkOrder& o) {
            {
                std::lock_guard lk(mu_);
                queue_.push_back(o);
            }
            cv_.notify_all();
        };
        worker_ = std::thread([this] { work(); });
        beater_ = std::thread([this] { beat(); });
        c_.workStreamOpened(id_, sink_);
    }

    void stop() {
        {
            std::lock_guard lk(mu_);
            stop_ = true;
        }
        cv_.notify_all();
        if (worker_.joinable()) worker_.join();
        if (beater_.joinable()) beater_.join();
    }

    /// Hangs: stops heartbeating and rendering (a frozen process).
    void silence() { silent_ = true; }
    /// Goes silent by itself once it has sent `tiles` tiles of `epoch` (deterministic hang).
    void silenceAfter(std::uint64_t epoch, int tiles) {
        std::lock_guard lk(mu_);
        silenceEpoch_ = epoch;
        silenceTiles_ = tiles;
    }
    /// Hangs in the renderer only: heartbeats go on, tiles stop (a stuck GPU job).
    void stickRenderer() { stuck_ = true; }
    /// Render time per tile varies by +-jitter (fraction), alternating, in what it reports.
    void setJitter(double j) { jitter_ = j; }
    /// Random render time in [tileMs, tileMs * (1 + spread)) instead of a fixed one.
    void setSpread(double spread, unsigned seed) {
        spread_ = spread;
        rng_.seed(seed);
    }

    const std::string& id() const { return id_; }
    RecordingSink& sink() { return *sink_; }
    std::set<int> sentFor(std::uint64_t epoch) const {
        std::lock_guard lk(mu_);
        std::set<int> s;
        for (auto& [e, image] : sent_)
            if (e == epoch) s.insert(image);
        return s;
    }
    Clock::time_point lastBeat() const {
        std::lock_guard lk(mu_);
        return lastBeat_;
    }

private:
    void work() {
        for (;;) {
            cluster::WorkOrder order;
            {
                std::unique_lock lk(mu_);
                cv_.wait(lk, [&] { return stop_ || !queue_.empty(); });
                if (stop_) return;
                order = std::move(queue_.front());
                queue_.pop_front();
            }
            for (int image : order.images) {
                double ms = tileMs_;
                {
                    std::lock_guard lk(mu_);
                    if (spread_ > 0) ms *= 1 + spread_ * std::uniform_real_distribution<>(0, 1)(rng_);
                }
                std::this_thread::sleep_for(std::chrono::microseconds(static_cast<long>(ms * 1000)));
                if (reachedSilence(order.scene.epoch)) silent_ = true;
                if (silent_ || stuck_ || stopping()) break;
                cluster::RenderedTile t;
                t.nodeId = id_;
                t.epoch = order.scene.epoch;
                t.image = image;
                t.width = 16;
                t.height = 12;
                t.pixels = pattern(t.epoch, image, t.width, t.height);
                const double sign = (count_++ % 2) ? 1.0 : -1.0;
                t.renderMs = ms * (1 + sign * jitter_);
                {
                    std::lock_guard lk(mu_);
                    sent_.emplace_back(t.epoch, image);
                }
                c_.tileReceived(std::move(t));
            }
        }
    }

    void beat() {
        std::unique_lock lk(mu_);
        while (!stop_) {
            if (!silent_) {
                lastBeat_ = Clock::now();
                lk.unlock();
                cluster::Heartbeat hb;
                hb.nodeId = id_;
                hb.meanTileMs = tileMs_;
                try {
                    c_.heartbeat(hb);
                } catch (const cluster::TransportError&) {
                    // Declared dead: a real node would register again; this one stays out.
                }
                lk.lock();
            }
            cv_.wait_for(lk, beatEvery_, [&] { return stop_; });
        }
    }

    bool reachedSilence(std::uint64_t epoch) {
        std::lock_guard lk(mu_);
        if (epoch != silenceEpoch_ || silenceTiles_ < 0) return false;
        int n = 0;
        for (auto& [e, image] : sent_) n += e == epoch;
        return n >= silenceTiles_;
    }

    bool stopping() {
        std::lock_guard lk(mu_);
        return stop_;
    }

    Coordinator& c_;
    std::string name_, id_;
    double tileMs_;
    std::chrono::milliseconds beatEvery_;
    std::shared_ptr<RecordingSink> sink_;
    mutable std::mutex mu_;
    std::condition_variable cv_;
    std::deque<cluster::WorkOrder> queue_;
    std::vector<std::pair<std::uint64_t, int>> sent_;
    Clock::time_point lastBeat_{};
    bool stop_ = false;
    std::atomic<bool> silent_{false}, stuck_{false};
    double jitter_ = 0, spread_ = 0;
    std::mt19937 rng_{1};
    int count_ = 0;
    std::uint64_t silenceEpoch_ = 0;
    int silenceTiles_ = -1;
    std::thread worker_, beater_;
};

}  // namespace lightbox::coordinator::test
