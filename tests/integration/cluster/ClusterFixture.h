/// @brief The cluster tests' fixture: a development CA, a small float32 store, a 16-projector
/// cut of the HoloVizio display, scenes, and lightbox-server / lightbox-node processes.
#pragma once

#include "Subprocess.h"
#include "TestData.h"
#include "lightbox/display/DisplayModel.h"
#include "lightbox/dvi/DviFrame.h"
#include "lightbox/sinks/PngDirectorySink.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <thread>
#include <vector>

namespace lightbox::test {

namespace fs = std::filesystem;
using json = nlohmann::json;

inline fs::path sourceDir() { return fs::path(LIGHTBOX_SOURCE_DIR); }
inline std::string bin(const char* name) { return (test::binDir() / name).string(); }

inline json readJson(const fs::path& p) {
    std::ifstream in(p);
    if (!in) return nullptr;
    json j = json::parse(in, nullptr, false);
    return j.is_discarded() ? json(nullptr) : j;
}

inline double wallMs() {
    return std::chrono::duration<double, std::milli>(
               std::chrono::system_clock::now().time_since_epoch())
        .count();
}

/// Max over RGB channels of |a - b| per pixel, and how many pixels differ at all.
struct ImageDiff {
    int maxAbs = 0;
    std::size_t differing = 0, pixels = 0;
};
inline ImageDiff rgbDiff(const dvi::Rgba8Image& a, const dvi::Rgba8Image& b) {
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

class Cluster : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = scratchDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_ / "data");
        const auto ca = runProcess(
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
        const auto r = runProcess({bin("lightbox-ingest"), raw.string(), "-o", store_.string(),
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

    Subprocess& start(const std::vector<std::string>& argv) {
        processes_.push_back(std::make_unique<Subprocess>(argv, dir_));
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
        const int p = waitForPortFile(portFile);
        EXPECT_GT(p, 0) << "the server did not start";
        return p;
    }

    /// The port a --port-file names, once it is written (up to 10 s); 0 if it never is.
    static int waitForPortFile(const fs::path& portFile) {
        for (int i = 0; i < 200 && !fs::exists(portFile); ++i)
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
        std::ifstream in(portFile);
        int p = 0;
        in >> p;
        return p;
    }

    /// verbose: -v, so that the node logs its registrations (tests wait for those lines).
    Subprocess& startNode(const std::string& name, int port,
                                std::vector<std::string> extra = {}, bool verbose = false) {
        std::vector<std::string> args{bin("lightbox-node")};
        if (verbose) args.push_back("-v");
        args.insert(args.end(), {"serve", "--server", "localhost:" + std::to_string(port), "--ca",
                                 (dir_ / "ca" / "ca.pem").string(), "--token-file",
                                 (dir_ / "ca" / "token").string(), "--name", name, "--threads", "1"});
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
        const auto r = runProcess({bin("lightbox-node"), "render", "--store", store_.string(),
                                         "--display", display_.string(), "--scene", scene.string(),
                                         "--out", standalone.string(), "--threads", "1"},
                                        dir_);
        ASSERT_EQ(r.exitCode, 0) << r.err;

        const fs::path dvi = dir_ / "dvi";
        const int port = startServer({"--scene", scene.string(), "--frames", "1", "--out",
                                      dvi.string(), "--stats", (dir_ / "stats.json").string()},
                                     2, 0, 3000);  // no failover here: a loaded CI machine must not trigger one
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
    std::vector<std::unique_ptr<Subprocess>> processes_;
    Subprocess* server_ = nullptr;
};

}  // namespace lightbox::test
