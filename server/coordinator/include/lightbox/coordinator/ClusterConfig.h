/// @brief The cluster file (config/clusters/*.json): where the server listens, what it serves,
/// its credentials, heartbeat deadlines and the rebalance policy. Schema: server/coordinator/README.md.
#pragma once

#include "lightbox/display/DisplayModel.h"

#include <nlohmann/json_fwd.hpp>

#include <chrono>
#include <filesystem>
#include <string>

namespace lightbox::coordinator {

/// A cluster file that cannot be used: one line naming the file and the field.
using ConfigError = display::ConfigError;

struct TlsConfig {
    std::filesystem::path certFile, keyFile;  ///< the server's certificate chain and key (PEM)
    std::filesystem::path caFile;             ///< CA that signs node certificates (PEM)
    bool requireClientCert = false;           ///< mTLS: nodes must present a certificate
};

enum class RebalancePolicy {
    Static,    ///< equal contiguous ranges, always
    Measured,  ///< ranges proportional to each node's measured speed, with hysteresis
};

struct RebalanceConfig {
    RebalancePolicy policy = RebalancePolicy::Measured;
    /// A new split is adopted only when it predicts a frame at least this fraction faster.
    double hysteresis = 0.1;
    int minSamples = 4;      ///< tiles a node must have rendered before its time counts
    double smoothing = 0.3;  ///< weight of the newest epoch's mean tile time in the running mean
};

struct ClusterConfig {
    std::string name;
    std::string listenAddress = "127.0.0.1";
    int port = 50051;
    std::filesystem::path dataDir;      ///< brick stores the server serves
    std::filesystem::path displayFile;  ///< config/displays/*.json
    TlsConfig tls;
    std::filesystem::path tokenFile;    ///< bearer token nodes must present to register
    std::chrono::milliseconds heartbeatInterval{250};
    std::chrono::milliseconds deadAfter{750};  ///< a node silent this long is dead
    /// A node holding work that sends no tile for this long is hung (0: never).
    std::chrono::milliseconds stallAfter{0};
    int expectedNodes = 1;  ///< nodes that must be active before the first epoch is sent out
    int maxPendingEpochs = 4;  ///< incomplete epochs kept; the oldest beyond this is abandoned
    RebalanceConfig rebalance;
};

/// Relative paths in the file are resolved against baseDir (loadClusterConfig: the file's folder).
ClusterConfig parseClusterConfig(const nlohmann::json& j, const std::string& source,
                                 const std::filesystem::path& baseDir);
ClusterConfig parseClusterConfigText(const std::string& text, const std::string& source,
                                     const std::filesystem::path& baseDir);
ClusterConfig loadClusterConfig(const std::filesystem::path& path);

}  // namespace lightbox::coordinator
