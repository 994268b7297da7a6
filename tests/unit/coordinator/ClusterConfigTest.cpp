/// @brief The cluster file: the shipped localhost config parses; bad input is one line naming
/// the file and the field.
#include "lightbox/coordinator/ClusterConfig.h"

#include <gtest/gtest.h>

#include <filesystem>

using namespace lightbox::coordinator;
namespace fs = std::filesystem;

namespace {

const fs::path kConfig = LIGHTBOX_CONFIG_DIR;

std::string valid(const std::string& extra = "", const std::string& drop = "") {
    std::string fields[] = {
        R"("name": "t")",
        R"("server": {"listen": "0.0.0.0", "port": 6000, "data_dir": "stores"})",
        R"("display": "../displays/holovizio-96.json")",
        R"("tls": {"cert": "s.crt", "key": "s.key", "ca": "/etc/ca.crt", "require_client_cert": true})",
        R"("token_file": "token")",
    };
    std::string s = "{";
    bool first = true;
    for (auto& f : fields) {
        if (!drop.empty() && f.rfind("\"" + drop + "\"", 0) == 0) continue;
        s += (first ? "" : ", ") + f;
        first = false;
    }
    if (!extra.empty()) s += ", " + extra;
    return s + "}";
}

/// Parses text and returns the error message (fails the test when it parses).
std::string errorOf(const std::string& text) {
    try {
        parseClusterConfigText(text, "bad.json", "/base");
    } catch (const ConfigError& e) {
        return e.what();
    }
    ADD_FAILURE() << "parsed: " << text;
    return {};
}

}  // namespace

TEST(ClusterConfig, ShippedLocalhostConfigParses) {
    const auto c = loadClusterConfig(kConfig / "clusters/localhost.json");
    EXPECT_EQ(c.name, "localhost");
    EXPECT_EQ(c.listenAddress, "127.0.0.1");
    EXPECT_EQ(c.port, 50051);
    EXPECT_TRUE(fs::equivalent(c.displayFile, kConfig / "displays/holovizio-96.json"));
    EXPECT_EQ(c.heartbeatInterval.count(), 250);
    EXPECT_EQ(c.deadAfter.count(), 750);
    EXPECT_EQ(c.expectedNodes, 2);
    EXPECT_EQ(c.rebalance.policy, RebalancePolicy::Measured);
    EXPECT_EQ(c.tls.certFile.filename(), "server.pem");  // deploy/make-dev-ca.sh names it so
    EXPECT_FALSE(c.tls.requireClientCert);
}

TEST(ClusterConfig, DefaultsAndRelativePaths) {
    const auto c = parseClusterConfigText(valid(), "t.json", "/etc/lightbox/clusters");
    EXPECT_EQ(c.listenAddress, "0.0.0.0");
    EXPECT_EQ(c.port, 6000);
    EXPECT_EQ(c.dataDir, fs::path("/etc/lightbox/clusters/stores"));
    EXPECT_EQ(c.displayFile, fs::path("/etc/lightbox/displays/holovizio-96.json"));
    EXPECT_EQ(c.tls.caFile, fs::path("/etc/ca.crt"));
    EXPECT_TRUE(c.tls.requireClientCert);
    EXPECT_EQ(c.heartbeatInterval.count(), 250);
    EXPECT_EQ(c.deadAfter.count(), 750);
    EXPECT_EQ(c.stallAfter.count(), 0);
    EXPECT_EQ(c.expectedNodes, 1);
    EXPECT_EQ(c.maxPendingEpochs, 4);
    EXPECT_EQ(c.rebalance.policy, RebalancePolicy::Measured);
    const auto s = parseClusterConfigText(valid(R"("rebalance": {"policy": "static"})"), "t", "/");
    EXPECT_EQ(s.rebalance.policy, RebalancePolicy::Static);
}

TEST(ClusterConfig, BadInputIsOneLineNamingFileAndField) {
    struct Case {
        std::string text, mentions;
    };
    const Case cases[] = {
        {"{ \"name\": ", "not valid JSON"},
        {"[1, 2]", "must be a JSON object"},
        {valid("", "name"), "name is missing"},
        {valid("", "tls"), "tls is missing"},
        {valid("", "token_file"), "token_file is missing"},
        {valid(R"("heartbeat_ms": 10)"), "heartbeat_ms is not a known field"},
        {valid(R"("heartbeat_interval_ms": "fast")"), "heartbeat_interval_ms must be an integer"},
        {valid(R"("heartbeat_interval_ms": 500, "dead_after_ms": 400)"),
         "dead_after_ms must exceed heartbeat_interval_ms"},
        {valid(R"("expected_nodes": 0)"), "expected_nodes must be in [1, 4096]"},
        {valid(R"("rebalance": {"policy": "random"})"), "rebalance.policy must be"},
        {valid(R"("rebalance": {"hysteresis": 1.5})"), "rebalance.hysteresis must be in [0, 1)"},
        {valid(R"("rebalance": {"smoothing": 0})"), "rebalance.smoothing must be in (0, 1]"},
        {valid(R"("stall_after_ms": 100)"), "stall_after_ms must be 0 (off)"},
        {R"({"name": "t", "server": {"port": 70000, "data_dir": "d"}})", "server.port must be in"},
        {R"({"name": "t", "server": {"data_dir": ""}})", "server.data_dir must not be empty"},
        {R"({"name": "t", "server": {"data_dir": "d"}, "display": "x", "tls": {"cert": "c", "key": "k"}})",
         "tls.ca is missing"},
        {R"({"name": "t", "server": {"data_dir": "d"}, "display": "x", "tls": {"cert": "c", "key": "k",
            "ca": "a", "require_client_cert": 1}})",
         "tls.require_client_cert must be true or false"},
    };
    for (const auto& c : cases) {
        const std::string msg = errorOf(c.text);
        EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
        EXPECT_EQ(msg.rfind("bad.json: ", 0), 0u) << msg;
        EXPECT_NE(msg.find(c.mentions), std::string::npos) << msg << "  (wanted: " << c.mentions << ")";
    }
}

TEST(ClusterConfig, MissingFileIsOneLine) {
    try {
        loadClusterConfig("/nonexistent/cluster.json");
        FAIL() << "loaded a missing file";
    } catch (const ConfigError& e) {
        const std::string msg = e.what();
        EXPECT_EQ(msg, "/nonexistent/cluster.json: cannot open the cluster file");
    }
}
