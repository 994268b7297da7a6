/// @brief lightbox-server's control page listens where the cluster file (or --web-host) says:
/// with the cluster on loopback it is not reachable on the machine's other addresses.
#include "Subprocess.h"
#include "TestData.h"
#include "TlsTestClient.h"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace fs = std::filesystem;
using lightbox::test::Subprocess;
using lightbox::web::test::statusOf;
using lightbox::web::test::TlsOptions;
using lightbox::web::test::TlsTestClient;
using nlohmann::json;

namespace {

/// An IPv4 address of this machine outside 127.0.0.0/8, on an interface that is up.
std::string nonLoopbackAddress() {
    ifaddrs* list = nullptr;
    if (::getifaddrs(&list) != 0) return {};
    std::string found;
    for (ifaddrs* i = list; i && found.empty(); i = i->ifa_next) {
        if (!i->ifa_addr || i->ifa_addr->sa_family != AF_INET) continue;
        if (!(i->ifa_flags & IFF_UP) || (i->ifa_flags & IFF_LOOPBACK)) continue;
        const auto* a = reinterpret_cast<const sockaddr_in*>(i->ifa_addr);
        if ((ntohl(a->sin_addr.s_addr) >> 24) == 127) continue;
        char text[INET_ADDRSTRLEN];
        ::inet_ntop(AF_INET, &a->sin_addr, text, sizeof text);
        found = text;
    }
    ::freeifaddrs(list);
    return found;
}

/// Whether a TCP connection to address:port is accepted.
bool tcpConnects(const std::string& address, int port) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    ::inet_pton(AF_INET, address.c_str(), &a.sin_addr);
    const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    ::close(fd);
    return ok;
}

class WebListenTest : public ::testing::Test {
protected:
    void SetUp() override {
        dir = lightbox::test::scratchDir("web-listen");
        fs::create_directories(dir / "data");
        const std::string cmd = "bash '" + std::string(LIGHTBOX_SOURCE_DIR) +
                                "/deploy/make-dev-ca.sh' '" + (dir / "ca").string() + "' >/dev/null";
        ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
        std::ofstream(dir / "cluster.json")
            << json({{"name", "test"},
                     {"server", {{"listen", "127.0.0.1"}, {"port", 50051}, {"data_dir", "data"}}},
                     {"display", std::string(LIGHTBOX_SOURCE_DIR) + "/config/displays/mono-256.json"},
                     {"tls", {{"cert", "ca/server.pem"}, {"key", "ca/server.key"},
                              {"ca", "ca/ca.pem"}, {"require_client_cert", false}}},
                     {"token_file", "ca/token"},
                     {"expected_nodes", 1}})
                   .dump(2);
    }
    void TearDown() override {
        servers.clear();
        fs::remove_all(dir);
    }

    /// Starts lightbox-server with the page and returns the page's port once it is bound.
    int startServer(const std::vector<std::string>& extra) {
        const fs::path portFile = dir / ("web-port-" + std::to_string(servers.size()));
        std::vector<std::string> args{LIGHTBOX_SERVER_BINARY, "--cluster",
                                      (dir / "cluster.json").string(), "--port", "0",
                                      "--web-port", "0", "--web-port-file", portFile.string(),
                                      "--admin-password-file", (dir / "admin-password").string()};
        args.insert(args.end(), extra.begin(), extra.end());
        servers.push_back(std::make_unique<Subprocess>(args, dir));
        // The port file appears atomically once the page listens; or the server exits.
        while (!fs::exists(portFile) && !servers.back()->exited())
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        int port = 0;
        std::ifstream(portFile) >> port;
        if (port == 0 && servers.back()->exited())
            ADD_FAILURE() << "lightbox-server exited: " << servers.back()->wait().err;
        return port;
    }

    fs::path dir;
    std::vector<std::unique_ptr<Subprocess>> servers;
};

TEST_F(WebListenTest, ThePageListensOnTheClustersAddressOnly) {
    std::string other = nonLoopbackAddress();
    if (other.empty() && !std::getenv("LIGHTBOX_WEB_LISTEN_NETNS")) {
        // No other address here: run this test again in a network namespace of its own with a
        // veth pair, whose address is not loopback (unprivileged: a user namespace too).
        const std::string cmd =
            "LIGHTBOX_WEB_LISTEN_NETNS=1 unshare -rn sh -c 'ip link set lo up && "
            "ip link add lbweb0 type veth peer name lbweb1 && "
            "ip addr add 192.0.2.200/24 dev lbweb0 && ip link set lbweb0 up && "
            "ip link set lbweb1 up && exec \"$0\" --gtest_filter=WebListenTest.*' " +
            fs::read_symlink("/proc/self/exe").string();
        ASSERT_EQ(std::system(cmd.c_str()), 0) << "in a network namespace: " << cmd;
        return;
    }
    ASSERT_FALSE(other.empty()) << "no non-loopback IPv4 address, even in a namespace";

    const int port = startServer({});
    ASSERT_GT(port, 0) << "the server did not start";
    EXPECT_FALSE(tcpConnects(other, port)) << "the page answers on " << other;
    auto c = TlsTestClient::connect(port, {});
    ASSERT_TRUE(c) << "not on loopback either";
    ASSERT_TRUE(c->write("GET /api/me HTTP/1.1\r\nHost: localhost\r\n\r\n"));
    EXPECT_EQ(statusOf(c->readResponse()), 401);

    // The probe sees a page that does listen there: --web-host says where.
    const int open = startServer({"--web-host", other});
    ASSERT_GT(open, 0);
    TlsOptions there;
    there.host = other;
    auto d = TlsTestClient::connect(open, there);
    ASSERT_TRUE(d) << "--web-host " << other << " is not reachable on " << other;
    ASSERT_TRUE(d->write("GET /api/me HTTP/1.1\r\nHost: localhost\r\n\r\n"));
    EXPECT_EQ(statusOf(d->readResponse()), 401);
    EXPECT_FALSE(tcpConnects("127.0.0.1", open)) << "--web-host " << other << " also on loopback";
}

}  // namespace
