/// @brief lightbox-server with lightbox-nodes as real processes over loopback TLS: equivalence
/// with the standalone renderer, kill -9 failover, server restart, and refused credentials.
#include "ClusterFixture.h"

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
using namespace lightbox::test;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using json = nlohmann::json;

namespace {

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


// The same renderer, the same 16-image batches and the converged working set: bit-exact.
TEST_F(Cluster, TwoNodesOnLoopbackEqualTheStandaloneRenderBitExact) {
    expectEqualToStandalone(dvrScene_, 0, 0.0);
}

// Grey modes travel as floats and take the frame's window on the server; the standalone
// writer maps doubles, so a value on a grey-level boundary may land one level apart.
TEST_F(Cluster, XrayTilesTakeTheFrameWindowLikeTheStandaloneWriter) {
    expectEqualToStandalone(xrayScene_, 1, 0.01);
}

TEST_F(Cluster, KilledNodeIsReplacedWithinAFrameOfTheDeadlineAndNoFrameMixesEpochs) {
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
    // The failover costs the deadline (400 ms) plus about one frame of the survivor's: the
    // first frame after the kill comes within 400 ms + 2 x the slowest later interval (the
    // survivor alone), whatever the machine's load makes a frame take. On an idle 2-core
    // machine that is well under the 2 s the display needs; the bound here is relative so that
    // a loaded CI machine (where one node's 16 images take over 2 s) tests the same thing.
    std::vector<double> after;
    std::uint64_t lastEpoch = 0;
    for (const auto& f : j["frames"]) {
        EXPECT_GT(f["epoch"].get<std::uint64_t>(), lastEpoch);  // in order, never repeated
        lastEpoch = f["epoch"];
        const double t = f["presented_unix_ms"];
        if (t >= killedAt) after.push_back(t);
    }
    ASSERT_GE(after.size(), 5u);
    double slowest = 0;
    for (std::size_t i = 1; i < after.size(); ++i) slowest = std::max(slowest, after[i] - after[i - 1]);
    EXPECT_LT(after[0] - killedAt, 400.0 + 2 * slowest)
        << "the first frame after the kill, against later intervals of up to " << slowest << " ms";
    ::testing::Test::RecordProperty("failover_ms", std::to_string(after[0] - killedAt));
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

// A node stalled past the deadline (SIGSTOP: a load spike, a swapping host) is declared dead
// and its images go to the other; once it runs again it registers anew and gets work, instead
// of taking the closed stream for a drain and leaving. Its new registration replaces its dead
// row: the table keeps one row per node, however often it flaps.
TEST_F(Cluster, StalledNodeDeclaredDeadRegistersAgainAndGetsWork) {
    const fs::path stats = dir_ / "stats.json";
    const int port = startServer({"--scene", dvrScene_.string(), "--frames", "40", "--stats",
                                  stats.string()},
                                 2);
    startNode("a", port);
    auto& b = startNode("b", port);
    // Events, not times: stop b once frames come, run it again once the server has declared
    // it dead (the report is rewritten after every frame, which a renders alone meanwhile).
    bool stopped = false, resumed = false;
    for (int i = 0; i < 6000 && !resumed && !server_->exited(); ++i) {
        const json j = readJson(stats);
        if (!stopped && j.is_object() && j["frames"].size() >= 3) {
            b.kill(SIGSTOP);
            stopped = true;
        } else if (stopped && j.is_object() && j["nodes_died"].get<int>() >= 1) {
            b.kill(SIGCONT);
            resumed = true;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ASSERT_TRUE(resumed) << "no frames before the stall, or b was never declared dead";
    const auto s = server_->wait();
    ASSERT_EQ(s.exitCode, 0) << s.err;
    EXPECT_FALSE(b.exited()) << "the stalled node left: " << b.wait().err;
    const json j = readJson(stats);
    ASSERT_TRUE(j.is_object());
    EXPECT_GE(j["nodes_died"].get<int>(), 1);
    int rowsB = 0, activeB = 0;
    for (const auto& n : j["nodes"]) {
        if (n["name"] != "b") continue;
        ++rowsB;
        if (n["state"] == 1 && n["tiles"].get<int>() > 0) ++activeB;
    }
    EXPECT_EQ(rowsB, 1) << "one row for b: " << j["nodes"].dump();
    EXPECT_EQ(activeB, 1) << "b registered again and rendered: " << j["nodes"].dump();
}

TEST_F(Cluster, NodesReconnectToARestartedServer) {
    const int port = startServer({}, 2);
    auto& first = *server_;
    auto& a = startNode("a", port, {}, true);
    auto& b = startNode("b", port, {"--exit-after", "1"}, true);
    // Both registered with the first server (their log says so), then it goes.
    ASSERT_TRUE(a.waitForErr("registered as")) << a.errSoFar();
    ASSERT_TRUE(b.waitForErr("registered as")) << b.errSoFar();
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
    // Refused (its log says so) and trying again (it logs the next attempt).
    ASSERT_TRUE(node.waitForErr("UNAUTHENTICATED")) << node.errSoFar();
    ASSERT_TRUE(node.waitForErr("reconnecting in")) << node.errSoFar();
    node.kill(SIGTERM);
    const auto rn = node.wait();
    EXPECT_NE(rn.err.find("UNAUTHENTICATED"), std::string::npos) << rn.err;
    EXPECT_EQ(rn.out.find("over 1 connections"), std::string::npos) << rn.out;
    server_->kill(SIGTERM);
    EXPECT_EQ(server_->wait().exitCode, 0);
}

}  // namespace
