/// @brief Shared setup of the transport tests: development credentials made by
/// deploy/make-dev-ca.sh, small brick stores built by the octree builder, options for a
/// loopback TLS server and its clients.
#pragma once

#include "MemoryVolume.h"
#include "Subprocess.h"
#include "TestData.h"
#include "lightbox/transport/GrpcOptions.h"
#include "octree/OctreeBuilder.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace lightbox::test {

namespace fs = std::filesystem;

/// A credentials folder as make-dev-ca.sh writes it.
struct DevCredentials {
    fs::path dir;
    fs::path ca() const { return dir / "ca.pem"; }
    fs::path serverCert() const { return dir / "server.pem"; }
    fs::path serverKey() const { return dir / "server.key"; }
    fs::path nodeCert() const { return dir / "node.pem"; }
    fs::path nodeKey() const { return dir / "node.key"; }
    fs::path token() const { return dir / "token"; }
};

/// Runs the script into `dir` (once per folder and process), with `extra` arguments.
inline DevCredentials makeCredentials(const std::string& name,
                                      const std::vector<std::string>& extra = {}) {
    const fs::path dir =
        fs::temp_directory_path() / ("lightbox-test-ca-" + name + "-" + std::to_string(::getpid()));
    if (!fs::exists(dir / "token")) {
        lightbox::test::removeAtExit(dir);
        std::vector<std::string> argv{"/bin/bash",
                                      std::string(LIGHTBOX_SOURCE_DIR) + "/deploy/make-dev-ca.sh",
                                      dir.string()};
        argv.insert(argv.end(), extra.begin(), extra.end());
        const auto r = runProcess(argv);
        if (r.exitCode != 0) throw std::runtime_error("make-dev-ca.sh failed: " + r.err);
    }
    return {dir};
}

inline const DevCredentials& credentials() {
    static const DevCredentials c = makeCredentials("main");
    return c;
}

/// A second, unrelated CA (a client that trusts it must not trust the server).
inline const DevCredentials& otherCredentials() {
    static const DevCredentials c = makeCredentials("other");
    return c;
}

inline transport::GrpcServerOptions serverOptions(bool mtls = false) {
    const auto& c = credentials();
    transport::GrpcServerOptions o;
    o.listenAddress = "127.0.0.1:0";
    o.certFile = c.serverCert();
    o.keyFile = c.serverKey();
    o.tokenFile = c.token();
    if (mtls) o.clientCaFile = c.ca();
    o.shutdownGrace = std::chrono::milliseconds(200);
    return o;
}

inline transport::GrpcClientOptions clientOptions(int port, bool clientCert = false) {
    const auto& c = credentials();
    transport::GrpcClientOptions o;
    o.target = "localhost:" + std::to_string(port);
    o.caFile = c.ca();
    o.tokenFile = c.token();
    if (clientCert) {
        o.certFile = c.nodeCert();
        o.keyFile = c.nodeKey();
    }
    o.callTimeout = std::chrono::milliseconds(3000);
    return o;
}

inline void writeText(const fs::path& p, const std::string& text) {
    std::ofstream(p, std::ios::binary) << text;
}

/// A small int16 store with gradients: several levels, zstd and constant blobs.
inline fs::path buildStore(const fs::path& dir, const std::string& id,
                           brick::Index3 dims = {70, 45, 38}) {
    volume::VolumeInfo info;
    info.geometry.dims = dims;
    info.geometry.spacing = {0.8, 0.8, 1.5};
    info.scalarType = brick::ScalarType::Int16;
    info.sourceFormat = "memory";
    // Structure (a sphere and a ramp) and an empty corner, so both zstd and constant blobs.
    test::MemoryVolume vol(info, [](int x, int y, int z) {
        if (x < 20 && y < 20 && z < 20) return 0.0;
        const double r2 =
            (x - 35.0) * (x - 35.0) + (y - 22.0) * (y - 22.0) + (z - 19.0) * (z - 19.0);
        return (r2 < 200 ? 1200.0 : 0.0) + ((x * 7 + y * 3 + z * 5) % 41) - 300.0;
    });
    octree::OctreeBuildOptions opt;
    opt.brickSize = 16;
    opt.gradients = true;
    opt.threads = 2;
    const fs::path store = dir / (id + ".lbx");
    octree::buildOctree(vol, nullptr, store, opt);
    return store;
}

}  // namespace lightbox::test
