/// @brief lightbox-server with lightbox-nodes as real processes over loopback TLS: equivalence
/// with the standalone renderer, kill -9 failover, server restart, and refused credentials.
#include "Subprocess.h"
#include "TestData.h"
#include "lightbox/display/DisplayModel.h"
#include "lightbox/dvi/DviFrame.h"
#include "lightbox/sinks/PngDirectorySink.h"

#include <gtest/gtest.h>
#include <condition_variable>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <fstream>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <deque>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <thread>

using namespace lightbox;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using json = nlohmann::json;

namespace {

fs::path sourceDir() { return fs::path(LIGHTBOX_SOURCE_DIR); }
std::string bin(const char* name) { return (test::binDir() / name).string(); }

json readJson(const fs::path& p) {
    std::ifstream in(p);
    if (!in) return nullptr;
    json j = json::parse(in, nullptr, false);
    return j.is_discarded() ? json(nullptr) : j;
}

double wallMs() {
    return std::chrono::duration<double, std::milli>(
               std::chrono::system_clock::now().time_since_epoch())
        .count();
}

/// Max over RGB channels of |a - b| per pixel, and how many pixels differ at all.
struct ImageDiff {
    int maxAbs = 0;
    std::size_t differing = 0, pixels = 0;
};
ImageDiff rgbDiff(const dvi::Rgba8Image& a, const dvi::Rgba8Image& b) {
    ImageDiff d;
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    if (a.width != b.width || a.height != b.height) return {255, 1, 1};
    d.pixels = std::size_t(a.width) * a.height;
    for (std::size_t i = 0; i < d.pixels; ++i) {
        int m = 0;
        for (int c = 0; c < 3; ++c) m = std::max(m, std::abs(int(a.rgba[4 * i + c]) - b.rgba[4 * i + c]));
        d.maxAbs = std::max(d.maxAbs, m);
        if (m) ++d.differing;
    }
    return d;
}


/// A TCP relay on loopback that delays every chunk by `delayMs` plus jitter (order kept) and,
/// with probability `stallP` per chunk, holds it `stallMs` longer: what a lossy, slow link does
/// to a TCP stream (a lost segment shows as a retransmission stall). Stands in for tc netem,
/// whose qdisc this kernel does not build (sch_netem); see the test's note.
class ImpairedLink {
public:
    ImpairedLink(int targetPort, int delayMs, int jitterMs, double stallP, int stallMs)
        : target_(targetPort), delay_(delayMs), jitter_(jitterMs), stallP_(stallP), stall_(stallMs) {
        listen_ = ::socket(AF_INET, SOCK_STREAM, 0);
        int one = 1;
        ::setsockopt(listen_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        a.sin_port = 0;
        if (::bind(listen_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(listen_, 16) != 0)
            throw std::runtime_error("impaired link: cannot listen");
        socklen_t len = sizeof a;
        ::getsockname(listen_, reinterpret_cast<sockaddr*>(&a), &len);
        port_ = ntohs(a.sin_port);
        acceptor_ = std::thread([this] { acceptLoop(); });
    }
    ~ImpairedLink() {
        stop_ = true;
        ::shutdown(listen_, SHUT_RDWR);
        ::close(listen_);
        acceptor_.join();
        std::lock_guard lock(m_);
        for (int fd : fds_) ::shutdown(fd, SHUT_RDWR);
        for (auto& t : pumps_) t.join();
        for (int fd : fds_) ::close(fd);
    }
    int port() const { return port_; }
    std::uint64_t stalls() const { return stalls_; }
    std::uint64_t bytes() const { return bytes_; }

private:
    void acceptLoop() {
        while (!stop_) {
            const int client = ::accept(listen_, nullptr, nullptr);
            if (client < 0) return;
            const int upstream = ::socket(AF_INET, SOCK_STREAM, 0);
            sockaddr_in a{};
            a.sin_family = AF_INET;
            a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
            a.sin_port = htons(std::uint16_t(target_));
            if (::connect(upstream, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
                ::close(client);
                ::close(upstream);
                continue;
            }
            std::lock_guard lock(m_);
            fds_.push_back(client);
            fds_.push_back(upstream);
            pumps_.emplace_back([this, client, upstream] { pump(client, upstream); });
            pumps_.emplace_back([this, client, upstream] { pump(upstream, client); });
        }
    }
    /// Reads chunks as they come and writes each at its due time, in order.
    void pump(int from, int to) {
        std::mt19937 rng(std::random_device{}());
        std::uniform_int_distribution<int> jitter(-jitter_, jitter_);
        std::uniform_real_distribution<double> u(0, 1);
        std::mutex qm;
        std::condition_variable cv;
        std::deque<std::pair<Clock::time_point, std::vector<char>>> queue;
        bool eof = false;
        std::thread writer([&] {
            Clock::time_point last{};
            for (;;) {
                std::unique_lock lock(qm);
                cv.wait(lock, [&] { return eof || !queue.empty(); });
                if (queue.empty()) break;
                auto [due, chunk] = std::move(queue.front());
                queue.pop_front();
                lock.unlock();
                due = std::max(due, last);
                last = due;
                std::this_thread::sleep_until(due);
                std::size_t off = 0;
                while (off < chunk.size()) {
                    const ssize_t n = ::send(to, chunk.data() + off, chunk.size() - off, MSG_NOSIGNAL);
                    if (n <= 0) return;
                    off += std::size_t(n);
                }
                bytes_ += chunk.size();
            }
            ::shutdown(to, SHUT_WR);
        });
        std::vector<char> buf(1 << 16);
        for (;;) {
            const ssize_t n = ::recv(from, buf.data(), buf.size(), 0);
            if (n <= 0) break;
            auto due = Clock::now() + std::chrono::milliseconds(delay_ + jitter(rng));
            if (u(rng) < stallP_) {
                due += std::chrono::milliseconds(stall_);
                ++stalls_;
            }
            std::lock_guard lock(qm);
            queue.emplace_back(due, std::vector<char>(buf.begin(), buf.begin() + n));
            cv.notify_one();
        }
        {
            std::lock_guard lock(qm);
            eof = true;
        }
        cv.notify_one();
        writer.join();
    }

    int target_, delay_, jitter_;
    double stallP_;
    int stall_;
    int listen_ = -1, port_ = 0;
    std::atomic<bool> stop_{false};
    std::atomic<std::uint64_t> stalls_{0}, bytes_{0};
    std::thread acceptor_;
    std::mutex m_;
    std::vector<int> fds_;
    std::vector<std::thread> pumps_;
};

class Cluster : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = test::scratchDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_ / "data");
        const auto ca = test::runProcess(
            {(sourceDir() / "deploy" / "make-dev-ca.sh").string(), (dir_ / "ca").string()}, dir_);
        ASSERT_EQ(ca.exitCode, 0) << ca.err;
        makeStore();
        makeDisplay();
        writeScenes();
    }
    void TearDown() override {
        processes_.clear();  // kills what is still running
        fs::remove_all(dir_);
    }

    /// Gaussian blobs and a shell, float32, 96 x 80 x 64 voxels of 1.5 mm.
    void makeStore() {
        const int nx = 96, ny = 80, nz = 64;
        const fs::path raw = dir_ / "blobs.raw";
        {
            std::ofstream out(raw, std::ios::binary);
            std::vector<float> slice(std::size_t(nx) * ny);
            for (int z = 0; z < nz; ++z) {
                for (int y = 0; y < ny; ++y)
                    for (int x = 0; x < nx; ++x) {
                        const double px = x * 1.5 - 72, py = y * 1.5 - 60, pz = z * 1.5 - 48;
                        const double r = std::sqrt(px * px + py * py + pz * pz);
                        double v = 900 * std::exp(-((px - 20) * (px - 20) + py * py + pz * pz) / 200) +
                                   600 * std::exp(-((px + 25) * (px + 25) + (py - 15) * (py - 15) +
                                                    (pz - 10) * (pz - 10)) / 120) +
                                   400 * std::exp(-(r - 42) * (r - 42) / 8);
                        slice[std::size_t(y) * nx + x] = float(v);
                    }
                out.write(reinterpret_cast<const char*>(slice.data()),
                          std::streamsize(slice.size() * sizeof(float)));
            }
        }
        std::ofstream(dir_ / "blobs.json")
            << json({{"dims", {nx, ny, nz}}, {"spacing", {1.5, 1.5, 1.5}}, {"origin", {0, 0, 0}},
                     {"dtype", "float32"}})
                   .dump();
        store_ = dir_ / "data" / "blobs.lbx";
        const auto r = test::runProcess({bin("lightbox-ingest"), raw.string(), "-o", store_.string(),
                                         "--brick", "16", "--progress", "none", "--threads", "2"},
                                        dir_);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        fs::remove(raw);
    }

    /// 16 of the HoloVizio's projectors (every 6th), on one DVI output: a frame is quick to
    /// render on llvmpipe, so the failover deadlines of the issue are measurable here.
    void makeDisplay() {
        json d = readJson(sourceDir() / "config" / "displays" / "holovizio-96.json");
        ASSERT_TRUE(d.is_object());
        json projectors = json::array();
        for (std::size_t i = 0; i < d["projectors"].size(); i += 6) projectors.push_back(d["projectors"][i]);
        d["projectors"] = projectors;
        d["name"] = "holovizio-16";
        d["dvi"]["outputs"] = 1;
        display_ = dir_ / "holovizio-16.json";
        std::ofstream(display_) << d.dump(2);
        displayModel_ = display::loadDisplay(display_);
        ASSERT_EQ(displayModel_.imageCount(), 16);
    }

    void writeScenes() {
        const json model = {{"matrix", {1, 0, 0, -72, 0, 1, 0, -60, 0, 0, 1, -48, 0, 0, 0, 1}}};
        dvrScene_ = dir_ / "dvr.json";
        std::ofstream(dvrScene_) << json({{"mode", "dvr"},
                                          {"model", model},
                                          {"transfer_function",
                                           {{"points",
                                             {{{"value", 0}, {"rgba", {0, 0, 0, 0}}},
                                              {{"value", 150}, {"rgba", {0.9, 0.6, 0.3, 0.02}}},
                                              {{"value", 500}, {"rgba", {1.0, 0.9, 0.8, 0.2}}},
                                              {{"value", 1000}, {"rgba", {1, 1, 1, 0.6}}}}}}}})
                                        .dump();
        xrayScene_ = dir_ / "xray.json";
        std::ofstream(xrayScene_) << json({{"mode", "xray"}, {"model", model}}).dump();
    }

    fs::path clusterFile(int expectedNodes, int heartbeatMs = 100, int deadMs = 400) {
        const fs::path p = dir_ / "cluster.json";
        std::ofstream(p) << json({{"name", "test"},
                                  {"server", {{"listen", "127.0.0.1"}, {"port", 50051}, {"data_dir", "data"}}},
                                  {"display", display_.string()},
                                  {"tls", {{"cert", "ca/server.pem"}, {"key", "ca/server.key"},
                                           {"ca", "ca/ca.pem"}, {"require_client_cert", false}}},
                                  {"token_file", "ca/token"},
                                  {"heartbeat_interval_ms", heartbeatMs},
                                  {"dead_after_ms", deadMs},
                                  {"expected_nodes", expectedNodes}})
                                .dump(2);
        return p;
    }

    test::Subprocess& start(const std::vector<std::string>& argv) {
        processes_.push_back(std::make_unique<test::Subprocess>(argv, dir_));
        return *processes_.back();
    }

    /// Starts the server and returns its port (read from --port-file).
    int startServer(std::vector<std::string> extra, int expectedNodes, int port = 0,
                    int deadMs = 400) {
        const fs::path portFile = dir_ / "port";
        fs::remove(portFile);
        std::vector<std::string> args{bin("lightbox-server"), "--cluster",
                                      clusterFile(expectedNodes, 100, deadMs).string(), "--port",
                                      std::to_string(port), "--port-file", portFile.string()};
        args.insert(args.end(), extra.begin(), extra.end());
        server_ = &start(args);
        for (int i = 0; i < 200 && !fs::exists(portFile); ++i)
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
        std::ifstream in(portFile);
        int p = 0;
        in >> p;
        EXPECT_GT(p, 0) << "the server did not start";
        return p;
    }

    test::Subprocess& startNode(const std::string& name, int port,
                                std::vector<std::string> extra = {}) {
        std::vector<std::string> args{bin("lightbox-node"), "serve", "--server",
                                      "localhost:" + std::to_string(port), "--ca",
                                      (dir_ / "ca" / "ca.pem").string(), "--token-file",
                                      (dir_ / "ca" / "token").string(), "--name", name,
                                      "--threads", "1"};
        args.insert(args.end(), extra.begin(), extra.end());
        return start(args);
    }

    /// The projector images of the one DVI frame in `dir`, checked against its header.
    std::map<int, dvi::Rgba8Image> projectorsOfDvi(const fs::path& dir, std::uint64_t* epoch) {
        const auto frame =
            dvi::decodeDviFrame(sinks::readPng(dir / "dvi-0-0.png"), displayModel_.lightField.dvi);
        std::map<int, dvi::Rgba8Image> out;
        for (std::size_t t = 0; t < frame.tiles.size(); ++t)
            if (frame.header.projectors[t] != dvi::kEmptyTile)
                out[frame.header.projectors[t]] = frame.tiles[t];
        if (epoch) *epoch = frame.header.epoch;
        return out;
    }

    void expectEqualToStandalone(const fs::path& scene, int maxAbs, double maxFraction) {
        const fs::path standalone = dir_ / "standalone";
        const auto r = test::runProcess({bin("lightbox-node"), "render", "--store", store_.string(),
                                         "--display", display_.string(), "--scene", scene.string(),
                                         "--out", standalone.string(), "--threads", "1"},
                                        dir_);
        ASSERT_EQ(r.exitCode, 0) << r.err;

        const fs::path dvi = dir_ / "dvi";
        const int port = startServer({"--scene", scene.string(), "--frames", "1", "--out",
                                      dvi.string(), "--stats", (dir_ / "stats.json").string()},
                                     2);
        auto& a = startNode("a", port, {"--exit-after", "1"});
        auto& b = startNode("b", port, {"--exit-after", "1"});
        const auto s = server_->wait();
        ASSERT_EQ(s.exitCode, 0) << s.err;
        EXPECT_EQ(a.wait().exitCode, 0);
        EXPECT_EQ(b.wait().exitCode, 0);

        const json stats = readJson(dir_ / "stats.json");
        ASSERT_TRUE(stats.is_object());
        // Both nodes rendered: the split is 8 + 8.
        ASSERT_EQ(stats["nodes"].size(), 2u);
        for (const auto& n : stats["nodes"]) EXPECT_EQ(n["tiles"], 8) << n.dump();

        std::uint64_t epoch = 0;
        const auto projectors = projectorsOfDvi(dvi, &epoch);
        EXPECT_EQ(epoch, 1u);
        ASSERT_EQ(projectors.size(), 16u);
        for (const auto& [p, image] : projectors) {
            char name[32];
            std::snprintf(name, sizeof name, "projector-%03d.png", p);
            const auto d = rgbDiff(image, sinks::readPng(standalone / name));
            EXPECT_LE(d.maxAbs, maxAbs) << name;
            EXPECT_LE(double(d.differing), maxFraction * double(d.pixels)) << name;
        }
    }

    fs::path dir_, store_, display_, dvrScene_, xrayScene_;
    display::DisplayModel displayModel_;
    std::vector<std::unique_ptr<test::Subprocess>> processes_;
    test::Subprocess* server_ = nullptr;
};

// The same renderer, the same 16-image batches and the converged working set: bit-exact.
TEST_F(Cluster, TwoNodesOnLoopbackEqualTheStandaloneRenderBitExact) {
    expectEqualToStandalone(dvrScene_, 0, 0.0);
}

// Grey modes travel as floats and take the frame's window on the server; the standalone
// writer maps doubles, so a value on a grey-level boundary may land one level apart.
TEST_F(Cluster, XrayTilesTakeTheFrameWindowLikeTheStandaloneWriter) {
    expectEqualToStandalone(xrayScene_, 1, 0.01);
}

TEST_F(Cluster, KilledNodeIsReplacedWithinTwoSecondsAndNoFrameMixesEpochs) {
    const fs::path stats = dir_ / "stats.json";
    const fs::path out = dir_ / "dvi";
    const int port = startServer({"--scene", dvrScene_.string(), "--frames", "24", "--out",
                                  out.string(), "--stats", stats.string()},
                                 2);
    startNode("a", port);
    auto& b = startNode("b", port);
    // Kill b once a few frames are through (both nodes warm).
    double killedAt = 0;
    for (int i = 0; i < 1200; ++i) {
        const json j = readJson(stats);
        if (j.is_object() && j["frames"].size() >= 4) {
            b.kill(SIGKILL);
            killedAt = wallMs();
            break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ASSERT_GT(killedAt, 0) << "no frames before the kill";
    b.wait();
    const auto s = server_->wait();
    ASSERT_EQ(s.exitCode, 0) << s.err;
    const json j = readJson(stats);
    ASSERT_TRUE(j.is_object());
    EXPECT_EQ(j["failures"], 0);
    EXPECT_EQ(j["nodes_died"], 1);
    // The first frame presented after the kill, and every later one, came within 2 s.
    double previous = killedAt;
    int after = 0;
    std::uint64_t lastEpoch = 0;
    for (const auto& f : j["frames"]) {
        EXPECT_GT(f["epoch"].get<std::uint64_t>(), lastEpoch);  // in order, never repeated
        lastEpoch = f["epoch"];
        const double t = f["presented_unix_ms"];
        if (t < killedAt) continue;
        EXPECT_LT(t - previous, 2000.0) << "frame " << f["epoch"] << " after the kill";
        previous = t;
        ++after;
    }
    EXPECT_GE(after, 5);
    // The last set on disk is one epoch's: its header names it and every tile checks out.
    std::uint64_t epoch = 0;
    const auto projectors = projectorsOfDvi(out, &epoch);
    EXPECT_EQ(projectors.size(), 16u);
    EXPECT_EQ(epoch, lastEpoch);
}

// One node reaches the server over a slow, lossy link (40 +- 15 ms each way, 3% of chunks held
// 250 ms more; deadline 1.5 s): frames keep coming in epoch order, every set is one epoch's,
// and the slow node still renders its share. tc netem would do this in a network namespace, but this kernel has no
// sch_netem qdisc, so a userspace relay impairs the link at the TCP level instead.
TEST_F(Cluster, FramesStayCoherentWhenANodeIsBehindASlowLossyLink) {
    const fs::path stats = dir_ / "stats.json";
    const fs::path out = dir_ / "dvi";
    const int port = startServer({"--scene", dvrScene_.string(), "--frames", "6", "--out",
                                  out.string(), "--stats", stats.string()},
                                 2, 0, 1500);
    ImpairedLink link(port, 40, 15, 0.03, 250);
    auto& direct = startNode("direct", port);
    auto& impaired = startNode("impaired", link.port());
    const auto s = server_->wait();
    direct.kill(SIGTERM);
    impaired.kill(SIGTERM);
    EXPECT_EQ(direct.wait().exitCode, 0);
    EXPECT_EQ(impaired.wait().exitCode, 0);
    ASSERT_EQ(s.exitCode, 0) << s.err;
    const json j = readJson(stats);
    ASSERT_TRUE(j.is_object());
    EXPECT_EQ(j["failures"], 0);
    ASSERT_EQ(j["frames"].size(), 6u);
    std::uint64_t last = 0;
    for (const auto& f : j["frames"]) {
        EXPECT_EQ(f["epoch"].get<std::uint64_t>(), last + 1);
        last = f["epoch"];
    }
    bool impairedRendered = false;
    for (const auto& n : j["nodes"])
        if (n["name"] == "impaired") impairedRendered = n["tiles"].get<int>() > 0;
    EXPECT_TRUE(impairedRendered) << j["nodes"].dump();
    EXPECT_GT(link.bytes(), 0u);
    std::uint64_t epoch = 0;
    EXPECT_EQ(projectorsOfDvi(out, &epoch).size(), 16u);
    EXPECT_EQ(epoch, 6u);
}

TEST_F(Cluster, NodesReconnectToARestartedServer) {
    const int port = startServer({}, 2);
    auto& first = *server_;
    auto& a = startNode("a", port);
    auto& b = startNode("b", port, {"--exit-after", "1"});
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    first.kill(SIGTERM);
    EXPECT_EQ(first.wait().exitCode, 0);
    // A new server on the same port: the nodes find it with their backoff and render.
    const fs::path out = dir_ / "dvi";
    startServer({"--scene", dvrScene_.string(), "--frames", "1", "--out", out.string(),
                 "--node-wait", "30", "--stats", (dir_ / "stats.json").string()},
                2, port);
    const auto s = server_->wait();
    ASSERT_EQ(s.exitCode, 0) << s.err;
    EXPECT_EQ(b.wait().exitCode, 0);
    a.kill(SIGTERM);
    const auto ra = a.wait();
    EXPECT_EQ(ra.exitCode, 0) << ra.err;
    EXPECT_NE(ra.out.find("over 2 connections"), std::string::npos) << ra.out;
    std::uint64_t epoch = 0;
    EXPECT_EQ(projectorsOfDvi(out, &epoch).size(), 16u);
}

TEST_F(Cluster, WrongTokenIsRefusedAndHealthNeedsTheToken) {
    const int port = startServer({}, 1);
    const std::string addr = "localhost:" + std::to_string(port);
    const fs::path ca = dir_ / "ca" / "ca.pem";
    const auto ok = test::runProcess({bin("lightbox-server"), "health", "--address", addr, "--ca",
                                      ca.string(), "--token-file", (dir_ / "ca" / "token").string()},
                                     dir_);
    EXPECT_EQ(ok.exitCode, 0) << ok.err;
    std::ofstream(dir_ / "wrong-token") << "not-the-token\n";
    const auto refused = test::runProcess({bin("lightbox-server"), "health", "--address", addr,
                                           "--ca", ca.string(), "--token-file",
                                           (dir_ / "wrong-token").string()},
                                          dir_);
    EXPECT_NE(refused.exitCode, 0);
    // A node with the wrong token never registers: the server's report lists no node.
    auto& node = start({bin("lightbox-node"), "-v", "serve", "--server", addr, "--ca", ca.string(),
                        "--token-file", (dir_ / "wrong-token").string(), "--name", "intruder"});
    std::this_thread::sleep_for(std::chrono::milliseconds(2000));
    node.kill(SIGTERM);
    const auto rn = node.wait();
    EXPECT_NE(rn.err.find("UNAUTHENTICATED"), std::string::npos) << rn.err;
    EXPECT_EQ(rn.out.find("over 1 connections"), std::string::npos) << rn.out;
    server_->kill(SIGTERM);
    EXPECT_EQ(server_->wait().exitCode, 0);
}

}  // namespace
