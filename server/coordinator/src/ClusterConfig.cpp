/// @brief Strict parsing of config/clusters/*.json: unknown fields, wrong types and inconsistent
/// deadlines are one-line ConfigErrors naming the file and the field.
#include "lightbox/coordinator/ClusterConfig.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <sstream>

namespace lightbox::coordinator {

namespace {

/// Typed access to one JSON object; every failure names source and dotted field path.
class Reader {
public:
    Reader(const nlohmann::json& j, std::string source, std::string path)
        : j_(j), source_(std::move(source)), path_(std::move(path)) {
        if (!j_.is_object())
            throw ConfigError(source_ + ": " + (path_.empty() ? std::string("document") : path_) +
                              " must be a JSON object");
    }

    [[noreturn]] void fail(const std::string& key, const std::string& reason) const {
        throw ConfigError(source_ + ": " + where(key) + " " + reason);
    }

    void allowOnly(std::initializer_list<const char*> allowed) const {
        for (const auto& item : j_.items()) {
            bool ok = false;
            for (const char* a : allowed) ok = ok || item.key() == a;
            if (!ok) fail(item.key(), "is not a known field");
        }
    }

    bool has(const char* key) const { return j_.contains(key); }

    Reader child(const char* key) const {
        if (!has(key)) fail(key, "is missing");
        if (!j_.at(key).is_object()) fail(key, "must be an object");
        return Reader(j_.at(key), source_, where(key));
    }

    std::string string(const char* key) const {
        if (!has(key)) fail(key, "is missing");
        const auto& v = j_.at(key);
        if (!v.is_string()) fail(key, "must be a string");
        auto s = v.get<std::string>();
        if (s.empty()) fail(key, "must not be empty");
        return s;
    }

    std::string string(const char* key, const std::string& fallback) const {
        return has(key) ? string(key) : fallback;
    }

    bool boolean(const char* key, bool fallback) const {
        if (!has(key)) return fallback;
        if (!j_.at(key).is_boolean()) fail(key, "must be true or false");
        return j_.at(key).get<bool>();
    }

    double number(const char* key, double fallback) const {
        if (!has(key)) return fallback;
        const auto& v = j_.at(key);
        if (!v.is_number()) fail(key, "must be a number");
        const double d = v.get<double>();
        if (!std::isfinite(d)) fail(key, "must be finite");
        return d;
    }

    long long integer(const char* key, long long fallback, long long lo, long long hi) const {
        if (!has(key)) return fallback;
        const auto& v = j_.at(key);
        if (!v.is_number_integer()) fail(key, "must be an integer");
        const long long n = v.get<long long>();
        if (n < lo || n > hi)
            fail(key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
        return n;
    }

    std::filesystem::path path(const char* key, const std::filesystem::path& base) const {
        const std::filesystem::path p = string(key);
        return (p.is_absolute() ? p : base / p).lexically_normal();
    }

private:
    std::string where(const std::string& key) const {
        return path_.empty() ? key : path_ + "." + key;
    }

    const nlohmann::json& j_;
    std::string source_, path_;
};

}  // namespace

ClusterConfig parseClusterConfig(const nlohmann::json& j, const std::string& source,
                                 const std::filesystem::path& baseDir) {
    const Reader r(j, source, "");
    r.allowOnly({"name", "description", "server", "display", "tls", "token_file",
                 "heartbeat_interval_ms", "dead_after_ms", "stall_after_ms", "expected_nodes",
                 "max_pending_epochs", "rebalance"});
    ClusterConfig c;
    c.name = r.string("name");

    const Reader server = r.child("server");
    server.allowOnly({"listen", "port", "data_dir"});
    c.listenAddress = server.string("listen", c.listenAddress);
    c.port = static_cast<int>(server.integer("port", c.port, 1, 65535));
    c.dataDir = server.path("data_dir", baseDir);

    c.displayFile = r.path("display", baseDir);

    const Reader tls = r.child("tls");
    tls.allowOnly({"cert", "key", "ca", "require_client_cert"});
    c.tls.certFile = tls.path("cert", baseDir);
    c.tls.keyFile = tls.path("key", baseDir);
    c.tls.caFile = tls.path("ca", baseDir);
    c.tls.requireClientCert = tls.boolean("require_client_cert", false);

    c.tokenFile = r.path("token_file", baseDir);

    constexpr long long kHour = 3600 * 1000;
    c.heartbeatInterval = std::chrono::milliseconds(r.integer("heartbeat_interval_ms", 250, 10, kHour));
    c.deadAfter = std::chrono::milliseconds(r.integer("dead_after_ms", 750, 20, kHour));
    // One late heartbeat must not kill a node: the deadline spans more than one interval.
    if (c.deadAfter <= c.heartbeatInterval)
        r.fail("dead_after_ms", "must exceed heartbeat_interval_ms (" +
                                    std::to_string(c.heartbeatInterval.count()) + ")");
    c.stallAfter = std::chrono::milliseconds(r.integer("stall_after_ms", 0, 0, kHour));
    if (c.stallAfter.count() != 0 && c.stallAfter <= c.heartbeatInterval)
        r.fail("stall_after_ms", "must be 0 (off) or exceed heartbeat_interval_ms");
    c.expectedNodes = static_cast<int>(r.integer("expected_nodes", 1, 1, 4096));
    c.maxPendingEpochs = static_cast<int>(r.integer("max_pending_epochs", 4, 1, 1024));

    if (r.has("rebalance")) {
        const Reader rb = r.child("rebalance");
        rb.allowOnly({"policy", "hysteresis", "min_samples", "smoothing"});
        const std::string policy = rb.string("policy", "measured");
        if (policy == "measured")
            c.rebalance.policy = RebalancePolicy::Measured;
        else if (policy == "static")
            c.rebalance.policy = RebalancePolicy::Static;
        else
            rb.fail("policy", "must be \"measured\" or \"static\", not \"" + policy + "\"");
        c.rebalance.hysteresis = rb.number("hysteresis", c.rebalance.hysteresis);
        if (!(c.rebalance.hysteresis >= 0 && c.rebalance.hysteresis < 1))
            rb.fail("hysteresis", "must be in [0, 1)");
        c.rebalance.minSamples =
            static_cast<int>(rb.integer("min_samples", c.rebalance.minSamples, 1, 1 << 20));
        c.rebalance.smoothing = rb.number("smoothing", c.rebalance.smoothing);
        if (!(c.rebalance.smoothing > 0 && c.rebalance.smoothing <= 1))
            rb.fail("smoothing", "must be in (0, 1]");
    }
    return c;
}

ClusterConfig parseClusterConfigText(const std::string& text, const std::string& source,
                                     const std::filesystem::path& baseDir) {
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
        // Syntax errors and out-of-range numbers; nlohmann's message is one line already:
        // keep only its byte position and reason.
        std::string what = e.what();
        if (auto at = what.find("parse error"); at != std::string::npos) what = what.substr(at);
        throw ConfigError(source + ": not valid JSON (" + what + ")");
    }
    return parseClusterConfig(j, source, baseDir);
}

ClusterConfig loadClusterConfig(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw ConfigError(path.string() + ": cannot open the cluster file");
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) throw ConfigError(path.string() + ": cannot read the cluster file");
    const auto base = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
    return parseClusterConfigText(text.str(), path.string(), base);
}

}  // namespace lightbox::coordinator
