/// @brief The control page under hostile clients: bodies of every framing, slow heads,
/// connection floods from one address, weak TLS suites. Real HTTPS on loopback.
#include "lightbox/web/WebServer.h"

#include "RecordingBackend.h"
#include "TestData.h"
#include "TlsTestClient.h"

#include <csignal>
#include <cstdio>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>

namespace fs = std::filesystem;
using namespace lightbox::web;
using lightbox::web::test::RecordingBackend;
using lightbox::web::test::statusOf;
using lightbox::web::test::TlsOptions;
using lightbox::web::test::TlsTestClient;
using namespace std::chrono_literals;

namespace {

/// A field of /proc/self/status in KiB (VmRSS, VmHWM).
long procStatusKiB(const std::string& field) {
    std::ifstream in("/proc/self/status");
    for (std::string line; std::getline(in, line);)
        if (line.rfind(field + ":", 0) == 0) return std::stol(line.substr(field.size() + 1));
    return -1;
}

class HttpLimitsTest : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        std::signal(SIGPIPE, SIG_IGN);  // the clients write into connections the server ends
        caDir = lightbox::test::scratchDir("web-limits-ca");
        const std::string cmd = "bash '" + std::string(LIGHTBOX_SOURCE_DIR) +
                                "/deploy/make-dev-ca.sh' '" + caDir.string() + "' >/dev/null";
        ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    }
    static void TearDownTestSuite() { fs::remove_all(caDir); }

    void SetUp() override {
        dir = lightbox::test::scratchDir("web-limits");
        fs::create_directories(dir / "data");
        fs::create_directories(dir / "page");
        std::ofstream(dir / "page" / "index.html") << "<!doctype html><title>page</title>\n";
        config.host = "127.0.0.1";
        config.port = 0;
        config.certFile = caDir / "server.pem";
        config.keyFile = caDir / "server.key";
        config.dataDir = dir / "data";
        config.pageDir = dir / "page";
        config.hashCost = HashCost::minimum();
    }
    void TearDown() override {
        server.reset();
        fs::remove_all(dir);
    }
    void start() {
        server = std::make_unique<WebServer>(config, backend);
        server->accounts().createAccount("admin", "admin password", Role::Admin);
        server->start();
    }
    std::unique_ptr<TlsTestClient> connect(TlsOptions o = {}, std::string* error = nullptr) {
        return TlsTestClient::connect(server->port(), o, error);
    }
    /// GET / on a fresh connection, each read bounded by `bound`: the status, 0 if none.
    int getPage(std::chrono::milliseconds bound, const std::string& source = "") {
        TlsOptions o;
        o.ioTimeout = bound;
        o.source = source;
        auto c = connect(o);
        if (!c || !c->write("GET / HTTP/1.1\r\nHost: localhost\r\n\r\n")) return 0;
        return statusOf(c->readResponse());
    }

    static fs::path caDir;
    fs::path dir;
    WebConfig config;
    RecordingBackend backend;
    std::unique_ptr<WebServer> server;
};
fs::path HttpLimitsTest::caDir;

// Three endless chunked bodies and one announced 64 MiB body to /api/login, at once, without a
// session: each is refused with 413 after at most maxBodyBytes, and the whole process (server
// and clients) grows by less than 32 MiB at its peak. Reading them whole would take 192 MiB.
TEST_F(HttpLimitsTest, BodiesOfEveryFramingAreRefusedBeforeTheyAreRead) {
    start();
    const long before = procStatusKiB("VmRSS");
    ASSERT_GT(before, 0);
    constexpr std::size_t kBody = 64u << 20;
    const std::string chunk(64 * 1024, 'x');
    struct Outcome {
        int status = 0;
        std::size_t sent = 0;
    };
    std::vector<Outcome> outcomes(4);
    const std::string head =
        "POST /api/login HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n";
    auto attack = [&](int which) {
        auto c = connect();
        if (!c) return;
        Outcome& o = outcomes[which];
        if (which == 3) {  // the length announced up front
            c->write(head + "Content-Length: " + std::to_string(kBody) + "\r\n\r\n");
        } else {
            c->write(head + "Transfer-Encoding: chunked\r\n\r\n");
            if (which == 2) c->write("4000000\r\n");  // one 64 MiB chunk
        }
        while (o.sent < kBody && !c->readable()) {
            std::string piece = which < 2 ? "10000\r\n" + chunk + "\r\n" : chunk;
            if (!c->write(piece)) break;
            o.sent += chunk.size();
        }
        o.status = statusOf(c->readToEnd());
    };
    std::vector<std::thread> clients;
    for (int i = 0; i < 4; ++i) clients.emplace_back(attack, i);
    for (auto& t : clients) t.join();
    const long peak = procStatusKiB("VmHWM");
    std::printf("resident memory: %ld KiB before, peak %ld KiB\n", before, peak);
    for (int i = 0; i < 4; ++i) {
        std::printf("client %d: %zu KiB of body sent, answer %d\n", i, outcomes[i].sent >> 10,
                    outcomes[i].status);
        EXPECT_EQ(outcomes[i].status, 413) << "client " << i;
        EXPECT_LT(outcomes[i].sent, kBody / 4) << "client " << i << " sent most of its body";
    }
    EXPECT_LT(peak - before, 32 * 1024) << "peak RSS grew from " << before << " to " << peak
                                        << " KiB";
    // The server still answers, and no login was attempted.
    EXPECT_EQ(getPage(20s), 200);
    EXPECT_TRUE(backend.calls().empty());
}

// Eight clients that each send a header line every second hold their connections; the page
// is still answered at once, and each slow client is closed when its head deadline passes,
// however often it sends a line.
TEST_F(HttpLimitsTest, SlowClientsDoNotStarveThePageAndTheirHeadsHaveADeadline) {
    config.limits.headDeadline = 6s;
    start();
    constexpr int kSlow = 8;
    constexpr int kMaxLines = 40;  // 40 s of lines: far past the deadline
    std::atomic<int> connected{0};
    std::vector<int> lines(kSlow, 0);
    std::vector<std::chrono::steady_clock::duration> held(kSlow);
    std::vector<std::thread> slow;
    for (int i = 0; i < kSlow; ++i)
        slow.emplace_back([&, i] {
            auto c = connect();
            if (!c) return;
            const auto t0 = std::chrono::steady_clock::now();
            bool open = c->write("GET / HTTP/1.1\r\n");
            ++connected;
            while (open && lines[i] < kMaxLines) {
                std::this_thread::sleep_for(1s);  // the attacker's pace
                if (c->readable()) break;         // closed by the server
                open = c->write("X-Slow-" + std::to_string(lines[i]) + ": 1\r\n");
                ++lines[i];
            }
            c->readToEnd();
            held[i] = std::chrono::steady_clock::now() - t0;
        });
    while (connected < kSlow) std::this_thread::yield();
    // Bounded by the head deadline: a server that ran one worker per connection would be full.
    const auto asked = std::chrono::steady_clock::now();
    EXPECT_EQ(getPage(std::chrono::duration_cast<std::chrono::milliseconds>(
                  config.limits.headDeadline)),
              200);
    EXPECT_LT(std::chrono::steady_clock::now() - asked, config.limits.headDeadline);
    for (auto& t : slow) t.join();
    for (int i = 0; i < kSlow; ++i) {
        EXPECT_LT(lines[i], kMaxLines) << "slow client " << i << " was never closed";
        EXPECT_GE(held[i], config.limits.headDeadline - 1s) << "slow client " << i;
    }
}

// More connections from one address than the cap are closed at accept; other addresses and,
// once one closes, the same address are served again.
TEST_F(HttpLimitsTest, ConnectionsPerAddressAreCapped) {
    config.limits.maxConnectionsPerAddress = 4;
    start();
    TlsOptions from2;
    from2.source = "127.0.0.2";
    std::vector<std::unique_ptr<TlsTestClient>> held;
    for (int i = 0; i < 4; ++i) {
        std::string error;
        held.push_back(connect(from2, &error));
        ASSERT_TRUE(held.back()) << i << ": " << error;
    }
    std::string error;
    EXPECT_FALSE(connect(from2, &error)) << "a fifth connection from 127.0.0.2 was accepted";
    EXPECT_EQ(getPage(20s, "127.0.0.3"), 200);
    held.pop_back();
    while (server->connections() > 3) std::this_thread::yield();  // the server saw the close
    EXPECT_EQ(getPage(20s, "127.0.0.2"), 200);
}

// TLS 1.2 only with ECDHE and AEAD; nothing older, no RSA key exchange, no CBC/SHA-1 suites.
TEST_F(HttpLimitsTest, OnlyForwardSecretAeadSuitesAreAccepted) {
    start();
    std::string error;
    for (const char* weak : {"AES128-SHA", "ECDHE-RSA-AES128-SHA:ECDHE-ECDSA-AES128-SHA",
                             "AES128-GCM-SHA256", "AES256-SHA256"}) {
        TlsOptions o;
        o.maxVersion = TLS1_2_VERSION;
        o.cipherList = std::string(weak) + "@SECLEVEL=0";
        EXPECT_FALSE(connect(o, &error)) << weak << " was accepted";
    }
    TlsOptions old;
    old.maxVersion = TLS1_1_VERSION;
    old.cipherList = "DEFAULT@SECLEVEL=0";
    EXPECT_FALSE(connect(old, &error)) << "TLS 1.1 was accepted";

    TlsOptions tls12;
    tls12.maxVersion = TLS1_2_VERSION;
    auto c12 = connect(tls12, &error);
    ASSERT_TRUE(c12) << error;
    EXPECT_EQ(c12->version(), "TLSv1.2");
    EXPECT_EQ(c12->cipher().rfind("ECDHE-", 0), 0u) << c12->cipher();
    EXPECT_TRUE(c12->cipher().find("GCM") != std::string::npos ||
                c12->cipher().find("CHACHA20-POLY1305") != std::string::npos)
        << c12->cipher();
    auto c13 = connect({}, &error);
    ASSERT_TRUE(c13) << error;
    EXPECT_EQ(c13->version(), "TLSv1.3");
    EXPECT_TRUE(c13->write("GET / HTTP/1.1\r\nHost: localhost\r\n\r\n"));
    EXPECT_EQ(statusOf(c13->readResponse()), 200);
}

// The parsing path without sockets: refusals decided from the head alone.
TEST(HttpParse, HeadsAreCheckedBeforeAnyBody) {
    HttpLimits limits;
    limits.maxHeadBytes = 1024;
    limits.maxBodyBytes = 100;
    using O = HttpParseResult::Outcome;
    auto parse = [&](const std::string& s) { return parseHttpRequest(s, limits); };

    auto ok = parse("POST /api/x%2Fy?q=1 HTTP/1.1\r\nHost: a\r\nContent-Length: 2\r\n\r\n{}");
    ASSERT_EQ(ok.outcome, O::Request) << ok.message;
    EXPECT_EQ(ok.request.path, "/api/x/y");
    EXPECT_EQ(ok.request.body, "{}");
    EXPECT_EQ(ok.request.header("content-length"), "2");

    auto chunked = parse(
        "POST / HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: chunked\r\n\r\n2\r\nab\r\n0\r\n\r\n");
    ASSERT_EQ(chunked.outcome, O::Request);
    EXPECT_EQ(chunked.request.body, "ab");

    EXPECT_EQ(parse("POST / HTTP/1.1\r\nContent-Length: 101\r\n\r\n").status, 413);
    EXPECT_EQ(parse("POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n65\r\n").status, 413);
    EXPECT_EQ(parse("POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n" +
                    std::string("32\r\n") + std::string(50, 'a') + "\r\n32\r\n" +
                    std::string(50, 'a') + "\r\n1\r\na\r\n")
                  .status,
              413);
    EXPECT_EQ(parse("GET / HTTP/1.1\r\nX: " + std::string(2000, 'a') + "\r\n\r\n").status, 431);
    EXPECT_EQ(parse("POST / HTTP/1.1\r\nContent-Length: 1\r\nTransfer-Encoding: chunked\r\n\r\n")
                  .status,
              400);
    EXPECT_EQ(parse("POST / HTTP/1.1\r\nTransfer-Encoding: gzip\r\n\r\n").status, 501);
    EXPECT_EQ(parse("GET http://a/ HTTP/1.1\r\n\r\n").status, 400);
    EXPECT_EQ(parse("GET /%zz HTTP/1.1\r\n\r\n").status, 400);
    EXPECT_EQ(parse("GET /%00 HTTP/1.1\r\n\r\n").status, 400);
    EXPECT_EQ(parse("G@T / HTTP/1.1\r\n\r\n").status, 400);
    EXPECT_EQ(parse("GET / HTTP/1.1\r\nHost: a\r\n").outcome, O::Incomplete);
}

}  // namespace
