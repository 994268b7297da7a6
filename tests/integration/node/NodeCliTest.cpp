/// @brief lightbox-node end to end, as a process: the contract X-ray scene and MCOP projectors
/// against closed-form line integrals (through the PFM files), the 96-projector frame, bad input.
#include "BundledCt.h"
#include "Subprocess.h"
#include "TestData.h"
#include "lightbox/brick/BrickStoreReader.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numbers>
#include <cstring>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <thread>
#include <tuple>

namespace fs = std::filesystem;
using namespace lightbox;
using test::runProcess;

namespace {

using V3 = std::array<double, 3>;

V3 add(V3 a, V3 b) {
    return {a[0] + b[0], a[1] + b[1], a[2] + b[2]};
}
V3 sub(V3 a, V3 b) {
    return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
V3 mul(V3 a, double s) {
    return {a[0] * s, a[1] * s, a[2] * s};
}
double dotp(V3 a, V3 b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
V3 cross(V3 a, V3 b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
V3 unit(V3 a) {
    return mul(a, 1 / std::sqrt(dotp(a, a)));
}

/// An axis-aligned anisotropic Gaussian in patient mm.
struct Gaussian {
    V3 centre, sigma;
    double amplitude;

    double at(V3 p) const {
        double e = 0;
        for (int k = 0; k < 3; ++k) e += std::pow((p[k] - centre[k]) / sigma[k], 2);
        return amplitude * std::exp(-0.5 * e);
    }
    /// Integral over the whole line o + t d (d unit, t in mm): with u = (o - c) / sigma and
    /// w = d / sigma, A sqrt(2 pi) / |w| exp(-(|u|^2 - (u.w)^2 / |w|^2) / 2).
    double lineIntegral(V3 o, V3 d) const {
        double uu = 0, uw = 0, ww = 0;
        for (int k = 0; k < 3; ++k) {
            const double u = (o[k] - centre[k]) / sigma[k], w = d[k] / sigma[k];
            uu += u * u;
            uw += u * w;
            ww += w * w;
        }
        return amplitude * std::sqrt(2 * M_PI / ww) * std::exp(-0.5 * (uu - uw * uw / ww));
    }
};

/// Two blobs; the small one sits at +x, -y, so the contract camera (up = -y) sees it top right
/// and any flip or transpose of the image moves it.
const std::vector<Gaussian> kBlobs = {{{66, 60, 64}, {12, 16, 9}, 1000},
                                      {{92, 34, 58}, {7, 6, 6}, 700}};

double blobsIntegral(V3 o, V3 d) {
    double s = 0;
    for (const auto& g : kBlobs) s += g.lineIntegral(o, d);
    return s;
}

/// A PFM file read by the letter of the format: "Pf"/"PF", width, height, scale (< 0:
/// little-endian), one whitespace byte, then rows bottom to top. `values` are top row first.
struct Pfm {
    int width = 0, height = 0, channels = 0;
    double scale = 0;
    std::vector<float> values;
    float at(int x, int y, int c = 0) const {
        return values[(std::size_t(y) * width + x) * channels + c];
    }
};

Pfm readPfm(const fs::path& path) {
    std::ifstream f(path, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(f)), {});
    Pfm p;
    std::size_t pos = 0;
    auto token = [&] {
        while (pos < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[pos]))) ++pos;
        const std::size_t start = pos;
        while (pos < bytes.size() && !std::isspace(static_cast<unsigned char>(bytes[pos]))) ++pos;
        return bytes.substr(start, pos - start);
    };
    const std::string magic = token();
    if (magic != "Pf" && magic != "PF") throw std::runtime_error("bad PFM magic " + magic);
    p.channels = magic == "Pf" ? 1 : 3;
    p.width = std::stoi(token());
    p.height = std::stoi(token());
    p.scale = std::stod(token());
    ++pos;  // the single whitespace byte before the raster
    const std::size_t n = std::size_t(p.width) * p.height * p.channels;
    if (bytes.size() != pos + 4 * n)
        throw std::runtime_error("PFM raster is " + std::to_string(bytes.size() - pos) +
                                 " bytes, expected " + std::to_string(4 * n));
    const bool little = p.scale < 0;
    p.values.resize(n);
    for (int fileRow = 0; fileRow < p.height; ++fileRow)
        for (std::size_t k = 0; k < std::size_t(p.width) * p.channels; ++k) {
            const auto* b = reinterpret_cast<const unsigned char*>(bytes.data()) + pos +
                            4 * (std::size_t(fileRow) * p.width * p.channels + k);
            const std::uint32_t bits =
                little ? std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8 |
                             std::uint32_t(b[2]) << 16 | std::uint32_t(b[3]) << 24
                       : std::uint32_t(b[3]) | std::uint32_t(b[2]) << 8 |
                             std::uint32_t(b[1]) << 16 | std::uint32_t(b[0]) << 24;
            float v;
            std::memcpy(&v, &bits, 4);
            const int topRow = p.height - 1 - fileRow;
            p.values[std::size_t(topRow) * p.width * p.channels + k] = v;
        }
    return p;
}

/// Slab test against the volume box [lo, hi] (patient mm).
bool meetsBox(V3 o, V3 d, V3 lo, V3 hi) {
    double t0 = -1e300, t1 = 1e300;
    for (int k = 0; k < 3; ++k) {
        if (std::abs(d[k]) < 1e-15) {
            if (o[k] < lo[k] || o[k] > hi[k]) return false;
            continue;
        }
        double a = (lo[k] - o[k]) / d[k], b = (hi[k] - o[k]) / d[k];
        if (a > b) std::swap(a, b);
        t0 = std::max(t0, a);
        t1 = std::min(t1, b);
    }
    return t0 < t1;
}

fs::path sourceConfig() {
    return fs::path(LIGHTBOX_SOURCE_CONFIG_DIR);
}
std::string node() {
    return (test::binDir() / "lightbox-node").string();
}
std::string ingest() {
    return (test::binDir() / "lightbox-ingest").string();
}

std::set<std::string> filesIn(const fs::path& dir) {
    std::set<std::string> names;
    std::error_code ec;
    if (!fs::exists(dir, ec)) return names;
    for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
    return names;
}

/// Rendered PNG: 8-bit, 4 channels (OpenCV's BGRA order).
cv::Mat readPng(const fs::path& p) {
    cv::Mat m = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
    if (m.empty()) throw std::runtime_error("cannot read " + p.string());
    return m;
}

class NodeCli : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = test::scratchDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    }
    void TearDown() override { fs::remove_all(dir_); }

    /// A float32 raw volume with its sidecar (origin 0, identity direction), ingested.
    fs::path makeStore(const std::string& name, std::array<int, 3> dims, V3 spacing,
                       const std::function<double(V3)>& f) {
        const fs::path raw = dir_ / (name + ".raw");
        {
            std::ofstream out(raw, std::ios::binary);
            std::vector<float> slice(std::size_t(dims[0]) * dims[1]);
            for (int z = 0; z < dims[2]; ++z) {
                for (int y = 0; y < dims[1]; ++y)
                    for (int x = 0; x < dims[0]; ++x)
                        slice[std::size_t(y) * dims[0] + x] =
                            static_cast<float>(f({x * spacing[0], y * spacing[1], z * spacing[2]}));
                out.write(reinterpret_cast<const char*>(slice.data()),
                          std::streamsize(slice.size() * sizeof(float)));
            }
        }
        std::ofstream(dir_ / (name + ".json")) << nlohmann::json({{"dims", dims},
                                                                  {"spacing", spacing},
                                                                  {"origin", {0, 0, 0}},
                                                                  {"dtype", "float32"}})
                                                      .dump();
        const fs::path store = dir_ / (name + ".lbx");
        const auto r = runProcess({ingest(), raw.string(), "-o", store.string(), "--no-gradients",
                                   "--progress", "none", "--threads", "2"},
                                  dir_);
        EXPECT_EQ(r.exitCode, 0) << r.err;
        fs::remove(raw);
        return store;
    }

    fs::path blobStore() {
        // 0.5 mm in plane keeps trilinear interpolation error of the narrow blob near 0.4 %.
        return makeStore("blobs", {256, 256, 128}, {0.5, 0.5, 1.0}, [](V3 p) {
            double s = 0;
            for (const auto& g : kBlobs) s += g.at(p);
            return s;
        });
    }

    fs::path writeText(const std::string& name, const std::string& text) {
        const fs::path p = dir_ / name;
        std::ofstream(p) << text;
        return p;
    }

    test::ProcessResult render(const fs::path& store, const fs::path& display,
                               const fs::path& scene, const fs::path& out,
                               std::vector<std::string> extra = {}) {
        std::vector<std::string> args{node(),      "render",         "--store",   store.string(),
                                      "--display", display.string(), "--scene",   scene.string(),
                                      "--out",     out.string(),     "--threads", "2"};
        args.insert(args.end(), extra.begin(), extra.end());
        return runProcess(args, dir_);
    }

    fs::path dir_;
};

/// Every hit pixel's grey must be the PFM value through one window [lo, hi] taken over the
/// hit pixels of all images of the frame; misses are transparent black.
void expectGreyMapping(const std::vector<cv::Mat>& pngs, const std::vector<Pfm>& pfms) {
    double lo = 1e300, hi = -1e300;
    for (std::size_t k = 0; k < pngs.size(); ++k)
        for (int y = 0; y < pngs[k].rows; ++y)
            for (int x = 0; x < pngs[k].cols; ++x)
                if (pngs[k].at<cv::Vec4b>(y, x)[3] == 255) {
                    lo = std::min(lo, double(pfms[k].at(x, y)));
                    hi = std::max(hi, double(pfms[k].at(x, y)));
                }
    ASSERT_LT(lo, hi);
    int worst = 0;
    for (std::size_t k = 0; k < pngs.size(); ++k)
        for (int y = 0; y < pngs[k].rows; ++y)
            for (int x = 0; x < pngs[k].cols; ++x) {
                const cv::Vec4b c = pngs[k].at<cv::Vec4b>(y, x);
                if (c[3] == 0) {
                    EXPECT_EQ(c, cv::Vec4b(0, 0, 0, 0));
                    continue;
                }
                ASSERT_EQ(c[3], 255);
                ASSERT_TRUE(c[0] == c[1] && c[1] == c[2]);
                const double expect = 255 * (pfms[k].at(x, y) - lo) / (hi - lo);
                worst = std::max(worst, int(std::lround(std::abs(c[0] - expect) + 0.49)));
            }
    EXPECT_LE(worst, 1) << "grey differs from the frame window by " << worst << " levels";
}

TEST_F(NodeCli, ContractXraySceneMatchesTheClosedFormLineIntegral) {
    const fs::path store = blobStore();
    // The issue's contract scene, byte for byte.
    const fs::path scene = writeText(
        "scene.json",
        R"({"mode":"xray", "camera":{"type":"pinhole","eye":[64,64,-400],"look_at":[64,64,64],"up":[0,-1,0],"fov_y_deg":20}, "model":{"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}})");
    const fs::path out = dir_ / "out";
    const auto r = render(store, sourceConfig() / "displays/mono-256.json", scene, out,
                          {"--float", "--reference"});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(filesIn(out),
              (std::set<std::string>{"view-000.png", "view-000.pfm", "render-stats.json"}));

    const Pfm pfm = readPfm(out / "view-000.pfm");
    ASSERT_EQ(pfm.channels, 1);
    ASSERT_EQ(pfm.width, 256);
    ASSERT_EQ(pfm.height, 256);
    EXPECT_EQ(pfm.scale, -1.0);
    // A peer reader agrees on every value (OpenCV flips PFM rows to top-first too).
    const cv::Mat peer = cv::imread((out / "view-000.pfm").string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(peer.type(), CV_32FC1);
    for (int y = 0; y < 256; ++y)
        for (int x = 0; x < 256; ++x)
            ASSERT_EQ(peer.at<float>(y, x), pfm.at(x, y)) << x << "," << y;

    // The camera of SCENE.md, independently: right = forward x up, up' = right x forward.
    const V3 eye{64, 64, -400}, fwd = unit(sub(V3{64, 64, 64}, eye));
    const V3 right = unit(cross(fwd, V3{0, -1, 0})), up = cross(right, fwd);
    const double tanHalf = std::tan(10 * M_PI / 180);
    auto ray = [&](int i, int j) {
        const double px = ((i + 0.5) / 256 * 2 - 1) * tanHalf,
                     py = (1 - (j + 0.5) / 256 * 2) * tanHalf;
        return unit(add(fwd, add(mul(right, px), mul(up, py))));
    };
    std::vector<double> exact(256 * 256);
    double maxExact = 0;
    for (int j = 0; j < 256; ++j)
        for (int i = 0; i < 256; ++i) {
            exact[j * 256 + i] = blobsIntegral(eye, ray(i, j));
            maxExact = std::max(maxExact, exact[j * 256 + i]);
        }
    int significant = 0;
    double worst = 0;
    for (int j = 0; j < 256; ++j)
        for (int i = 0; i < 256; ++i) {
            const double e = exact[j * 256 + i];
            if (e <= 0.05 * maxExact) continue;
            ++significant;
            worst = std::max(worst, std::abs(pfm.at(i, j) - e) / e);
        }
    EXPECT_GT(significant, 3000);
    EXPECT_LT(worst, 0.01) << "worst relative error over " << significant << " pixels";
    // The small blob projects top right; the file's rows must put it there, not mirrored.
    const V3 toSmall = sub(kBlobs[1].centre, eye);
    const double depth = dotp(toSmall, fwd);
    const int ic = int((dotp(toSmall, right) / depth / tanHalf + 1) / 2 * 256);
    const int jc = int((1 - dotp(toSmall, up) / depth / tanHalf) / 2 * 256);
    ASSERT_GT(ic, 150);
    ASSERT_LT(jc, 100);
    EXPECT_GT(pfm.at(ic, jc), 5 * pfm.at(255 - ic, jc));
    EXPECT_GT(pfm.at(ic, jc), 5 * pfm.at(ic, 255 - jc));

    // PNG: hit exactly where the ray meets the volume box, grey through the image's range.
    const cv::Mat png = readPng(out / "view-000.png");
    ASSERT_EQ(png.type(), CV_8UC4);
    ASSERT_EQ(png.rows, 256);
    int boxMismatches = 0;
    for (int j = 0; j < 256; ++j)
        for (int i = 0; i < 256; ++i)
            boxMismatches +=
                meetsBox(eye, ray(i, j), {-0.25, -0.25, -0.5}, {127.75, 127.75, 127.5}) !=
                (png.at<cv::Vec4b>(j, i)[3] == 255);
    EXPECT_EQ(boxMismatches, 0);
    expectGreyMapping({png}, {pfm});

    std::ifstream sf(out / "render-stats.json");
    const auto stats = nlohmann::json::parse(sf);
    EXPECT_EQ(stats["renderer"], "reference");
    EXPECT_EQ(stats["display"], "mono-256");
    EXPECT_EQ(stats["mode"], "xray");
    ASSERT_EQ(stats["images"].size(), 1u);
    EXPECT_EQ(stats["images"][0]["image"], 0);
    EXPECT_GE(stats["images"][0]["ms"].get<double>(), 0.0);
    EXPECT_GE(stats["total_ms"].get<double>(), stats["images"][0]["ms"].get<double>());
}

TEST_F(NodeCli, LightFieldProjectorsMatchMcopLineIntegralsAndShareOneWindow) {
    const fs::path store = blobStore();
    // Volume centre at the screen centre: inside the display's +-100 mm depth range.
    const fs::path scene = writeText(
        "scene.json",
        R"({"mode":"xray","model":{"matrix":[1,0,0,-64, 0,1,0,-64, 0,0,1,-64, 0,0,0,1]}})");
    const fs::path display = sourceConfig() / "displays/holovizio-96.json";
    const fs::path out = dir_ / "out";
    const std::vector<int> ids{0, 47, 95};
    const auto r = render(store, display, scene, out, {"--float", "--images", "0,47,95"});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(filesIn(out),
              (std::set<std::string>{"projector-000.png", "projector-000.pfm", "projector-047.png",
                                     "projector-047.pfm", "projector-095.png", "projector-095.pfm",
                                     "render-stats.json"}));

    std::ifstream df(display);
    const auto dj = nlohmann::json::parse(df);
    const int w = dj["projector_width"], h = dj["projector_height"];
    const double vy = dj["viewer"]["height_mm"], vz = dj["viewer"]["distance_mm"];
    std::vector<cv::Mat> pngs;
    std::vector<Pfm> pfms;
    for (int p : ids) {
        SCOPED_TRACE(p);
        char stem[32];
        std::snprintf(stem, sizeof stem, "projector-%03d", p);
        pfms.push_back(readPfm(out / (std::string(stem) + ".pfm")));
        pngs.push_back(readPng(out / (std::string(stem) + ".png")));
        const Pfm& pfm = pfms.back();
        ASSERT_EQ(pfm.width, w);
        ASSERT_EQ(pfm.height, h);
        // SCENE.md's MCOP ray: S = E + R- .. R+ (v from the top), d = [(Sx-Ex)/Ez, (Sy-Vy)/Vz, -1].
        const auto& pj = dj["projectors"][p];
        const V3 e{pj["emitter"][0], pj["emitter"][1], pj["emitter"][2]};
        const double rx0 = pj["image_min"][0], ry0 = pj["image_min"][1];
        const double rx1 = pj["image_max"][0], ry1 = pj["image_max"][1];
        std::vector<double> exact(std::size_t(w) * h);
        double maxExact = 0;
        for (int j = 0; j < h; ++j)
            for (int i = 0; i < w; ++i) {
                const double u = (i + 0.5) / w, v = (j + 0.5) / h;
                const V3 s{e[0] + rx0 + u * (rx1 - rx0), e[1] + ry1 - v * (ry1 - ry0), 0};
                const V3 d = unit({(s[0] - e[0]) / e[2], (s[1] - vy) / vz, -1});
                // World to patient: the model translates by -64.
                exact[std::size_t(j) * w + i] = blobsIntegral(add(s, {64, 64, 64}), d);
                maxExact = std::max(maxExact, exact[std::size_t(j) * w + i]);
            }
        int significant = 0;
        double worst = 0;
        for (int j = 0; j < h; ++j)
            for (int i = 0; i < w; ++i) {
                const double ex = exact[std::size_t(j) * w + i];
                if (ex <= 0.05 * maxExact) continue;
                ++significant;
                worst = std::max(worst, std::abs(pfm.at(i, j) - ex) / ex);
            }
        EXPECT_GT(significant, 200);
        EXPECT_LT(worst, 0.01) << "worst relative error over " << significant << " pixels";
    }
    expectGreyMapping(pngs, pfms);
}

TEST_F(NodeCli, FullLightFieldFrameWritesExactly96ProjectorImages) {
    // A constant 48 mm cube: MIP is 7 wherever a ray meets it, so with no scene window the
    // frame's range is one value and greyWindow maps it to the middle grey (value +- 0.5).
    const fs::path store = makeStore("cube", {12, 12, 12}, {4, 4, 4}, [](V3) { return 7.0; });
    const fs::path scene = writeText(
        "scene.json",
        R"({"mode":"mip","model":{"matrix":[1,0,0,-22, 0,1,0,-22, 0,0,1,-22, 0,0,0,1]}})");
    const fs::path out = dir_ / "out";
    const auto r =
        render(store, sourceConfig() / "displays/holovizio-96.json", scene, out, {"--reference"});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    std::set<std::string> expected{"render-stats.json"};
    for (int p = 0; p < 96; ++p) {
        char name[32];
        std::snprintf(name, sizeof name, "projector-%03d.png", p);
        expected.insert(name);
    }
    ASSERT_EQ(filesIn(out), expected);
    for (int p = 0; p < 96; ++p) {
        char name[32];
        std::snprintf(name, sizeof name, "projector-%03d.png", p);
        SCOPED_TRACE(name);
        const cv::Mat png = readPng(out / name);
        ASSERT_EQ(png.cols, 320);
        ASSERT_EQ(png.rows, 240);
        int hits = 0, wrong = 0;
        for (int y = 0; y < png.rows; ++y)
            for (int x = 0; x < png.cols; ++x) {
                const cv::Vec4b c = png.at<cv::Vec4b>(y, x);
                if (c[3] == 0) continue;
                ++hits;
                wrong += c != cv::Vec4b(128, 128, 128, 255);
            }
        EXPECT_GT(hits, 100);
        EXPECT_EQ(wrong, 0);
    }
    std::ifstream sf(out / "render-stats.json");
    const auto stats = nlohmann::json::parse(sf);
    EXPECT_EQ(stats["display"], "holovizio-96");
    EXPECT_EQ(stats["mode"], "mip");
    ASSERT_EQ(stats["images"].size(), 96u);
    for (int p = 0; p < 96; ++p) EXPECT_EQ(stats["images"][p]["image"], p);
}

/// Pixels (x, y) hit in `a` but not at (w-1-x, y) in `b`, or the other way round.
int mirrorMismatches(const cv::Mat& a, const cv::Mat& b) {
    int n = 0;
    for (int y = 0; y < a.rows; ++y)
        for (int x = 0; x < a.cols; ++x)
            n += (a.at<cv::Vec4b>(y, x)[3] != 0) != (b.at<cv::Vec4b>(y, a.cols - 1 - x)[3] != 0);
    return n;
}

int hitsIn(const cv::Mat& m) {
    int n = 0;
    for (int y = 0; y < m.rows; ++y)
        for (int x = 0; x < m.cols; ++x) n += m.at<cv::Vec4b>(y, x)[3] != 0;
    return n;
}

TEST_F(NodeCli, StereoLenticularAndQuiltDisplaysWriteTheirNamedImages) {
    // A cube centred on the world origin: the display models are mirror-symmetric about x = 0,
    // so mirrored cameras must see mirrored silhouettes.
    const fs::path store = makeStore("cube", {12, 12, 12}, {4, 4, 4}, [](V3) { return 7.0; });
    const fs::path scene = writeText("scene.json", R"({"mode":"mip",
        "camera":{"eye":[0,0,600],"look_at":[0,0,0],"up":[0,1,0],"fov_y_deg":10},
        "model":{"matrix":[1,0,0,-22, 0,1,0,-22, 0,0,1,-22, 0,0,0,1]}})");
    {
        SCOPED_TRACE("stereo");
        const fs::path out = dir_ / "stereo";
        const auto r = render(store, sourceConfig() / "displays/stereo-1080p.json", scene, out,
                              {"--images", "1,0-1"});  // a range, a repeat, out of order
        ASSERT_EQ(r.exitCode, 0) << r.err;
        ASSERT_EQ(filesIn(out),
                  (std::set<std::string>{"view-000.png", "view-001.png", "render-stats.json"}));
        const cv::Mat left = readPng(out / "view-000.png"), right = readPng(out / "view-001.png");
        ASSERT_EQ(left.cols, 1920);
        ASSERT_EQ(left.rows, 1080);
        EXPECT_GT(hitsIn(left), 10000);
        EXPECT_LE(mirrorMismatches(left, right), hitsIn(left) / 1000);
        // The left eye sits at -x, so it sees the cube right of where the right eye does.
        double cl = 0, cr = 0;
        for (int y = 0; y < left.rows; ++y)
            for (int x = 0; x < left.cols; ++x) {
                cl += x * (left.at<cv::Vec4b>(y, x)[3] != 0);
                cr += x * (right.at<cv::Vec4b>(y, x)[3] != 0);
            }
        EXPECT_GT(cl / hitsIn(left), cr / hitsIn(right));
    }
    {
        SCOPED_TRACE("lenticular");
        const fs::path out = dir_ / "lenticular";
        const auto r = render(store, sourceConfig() / "displays/lenticular-9view.json", scene, out);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        ASSERT_EQ(filesIn(out), (std::set<std::string>{"panel-000.png", "render-stats.json"}));
        const cv::Mat panel = readPng(out / "panel-000.png");
        EXPECT_EQ(panel.cols, 2560);
        EXPECT_EQ(panel.rows, 1440);
        EXPECT_GT(hitsIn(panel), 10000);
    }
    {
        SCOPED_TRACE("quilt");
        const fs::path display = sourceConfig() / "displays/quilt-45.json";
        std::ifstream df(display);
        const auto q = nlohmann::json::parse(df);
        const int cols = q["columns"], rows = q["rows"], vw = q["view_width"],
                  vh = q["view_height"];
        const int last = int(q["views"]) - 1;
        const fs::path out = dir_ / "quilt";
        const auto r =
            render(store, display, scene, out, {"--images", "0," + std::to_string(last)});
        ASSERT_EQ(r.exitCode, 0) << r.err;
        ASSERT_EQ(filesIn(out), (std::set<std::string>{"quilt-000.png", "render-stats.json"}));
        const cv::Mat quilt = readPng(out / "quilt-000.png");
        ASSERT_EQ(quilt.cols, cols * vw);
        ASSERT_EQ(quilt.rows, rows * vh);
        // View 0 is the bottom-left tile, the last view the top-right one; nothing else drawn.
        const cv::Mat first = quilt(cv::Rect(0, (rows - 1) * vh, vw, vh));
        const cv::Mat lastTile = quilt(cv::Rect((cols - 1) * vw, 0, vw, vh));
        EXPECT_GT(hitsIn(first), 1000);
        EXPECT_EQ(hitsIn(quilt), hitsIn(first) + hitsIn(lastTile));
        // Views 0 and 44 are the outermost cameras, at -cone/2 and +cone/2: mirror images.
        EXPECT_LE(mirrorMismatches(first, lastTile), hitsIn(first) / 1000);
        EXPECT_GT(mirrorMismatches(first, first), 0) << "the test cube is not off-centre enough";
    }
}

TEST_F(NodeCli, ColourModesWriteRgbPfmAndPresetsFollowTheSearchOrder) {
    const fs::path store = makeStore("cube", {12, 12, 12}, {4, 4, 4}, [](V3) { return 7.0; });
    auto preset = [&](const fs::path& folder, std::array<double, 3> rgb) {
        fs::create_directories(folder);
        std::ofstream(folder / "test-colour.json")
            << nlohmann::json({{"name", "test-colour"},
                               {"points",
                                {{{"value", 0}, {"rgba", {rgb[0], rgb[1], rgb[2], 0.05}}},
                                 {{"value", 10}, {"rgba", {rgb[0], rgb[1], rgb[2], 0.05}}}}}});
    };
    const fs::path config = dir_ / "config";
    preset(config / "presets", {1, 0, 0});     // red through LIGHTBOX_CONFIG_DIR
    preset(dir_ / "flag-presets", {0, 0, 1});  // blue through --presets
    const fs::path scene = writeText("scene.json", R"({"mode":"dvr",
        "camera":{"eye":[0,0,600],"look_at":[0,0,0],"up":[0,1,0],"fov_y_deg":10},
        "transfer_function":{"preset":"test-colour"},
        "model":{"matrix":[1,0,0,-22, 0,1,0,-22, 0,0,1,-22, 0,0,0,1]}})");
    const fs::path mono = sourceConfig() / "displays/mono-256.json";
    auto run = [&](const fs::path& out, std::vector<std::string> extra) {
        std::vector<std::string> args{"env",       "LIGHTBOX_CONFIG_DIR=" + config.string(),
                                      node(),      "render",
                                      "--store",   store.string(),
                                      "--display", mono.string(),
                                      "--scene",   scene.string(),
                                      "--out",     out.string(),
                                      "--float"};
        args.insert(args.end(), extra.begin(), extra.end());
        return runProcess(args, dir_);
    };
    // Which channel is lit, in PFM order (R, G, B) and in the PNG (OpenCV's B, G, R, A).
    for (const auto& [name, extra, channel] :
         {std::tuple{"env", std::vector<std::string>{}, 0},
          std::tuple{"flag",
                     std::vector<std::string>{"--presets", (dir_ / "flag-presets").string()}, 2}}) {
        SCOPED_TRACE(name);
        const fs::path out = dir_ / name;
        const auto r = run(out, extra);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        const Pfm pfm = readPfm(out / "view-000.pfm");
        ASSERT_EQ(pfm.channels, 3);
        const cv::Mat peer = cv::imread((out / "view-000.pfm").string(), cv::IMREAD_UNCHANGED);
        ASSERT_EQ(peer.type(), CV_32FC3);  // OpenCV hands colour back as BGR
        const cv::Mat png = readPng(out / "view-000.png");
        int lit = 0, worst = 0;
        for (int y = 0; y < 256; ++y)
            for (int x = 0; x < 256; ++x) {
                const cv::Vec3f bgr = peer.at<cv::Vec3f>(y, x);
                const cv::Vec4b c = png.at<cv::Vec4b>(y, x);
                for (int k = 0; k < 3; ++k) {
                    ASSERT_EQ(bgr[2 - k], pfm.at(x, y, k));
                    if (k != channel) {
                        ASSERT_EQ(pfm.at(x, y, k), 0.0f);
                    }
                    const double expect = 255 * std::clamp(double(pfm.at(x, y, k)), 0.0, 1.0);
                    worst = std::max(worst, int(std::ceil(std::abs(c[2 - k] - expect) - 0.5)));
                }
                lit += pfm.at(x, y, channel) > 0.1f;
            }
        EXPECT_GT(lit, 500);
        EXPECT_LE(worst, 1);
    }
}

TEST_F(NodeCli, EndoscopyWritesViewAndDepthOfTheFirstHitInATube) {
    // A tube about x = y = 24 mm of radius 8 mm: air (-1000 .. -500) inside, tissue outside.
    const double radius = 8;
    const fs::path store = makeStore("tube", {48, 48, 48}, {1, 1, 1}, [&](V3 p) {
        return -500 + 100 * (std::hypot(p[0] - 24, p[1] - 24) - radius);
    });
    // A 70 degree scope on the axis looking at the wall (every lens ray meets it in the grid).
    const V3 eye{24.5, 23.5, 20};
    const fs::path scene = writeText("endoscopy.json", R"({"mode": "endoscopy",
        "camera": {"type": "endoscope", "eye": [24.5, 23.5, 20], "look_at": [24.5, 23.5, 30],
                   "up": [0, 1, 0], "fov_deg": 60, "view_angle_deg": 70,
                   "distortion": {"k1": -0.1, "k2": 0}},
        "foreground": {"threshold": -500}})");
    const fs::path display = sourceConfig() / "displays/endoscope-512.json";
    const fs::path out = dir_ / "endo";
    const auto r = render(store, display, scene, out, {"--reference", "--float"});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(filesIn(out), (std::set<std::string>{"view-000.png", "view-000.pfm",
                                                    "depth-000.pfm", "mpr-axial.png",
                                                    "mpr-coronal.png", "mpr-sagittal.png",
                                                    "render-stats.json"}));
    // The linked sections: 512 x 512 about the tip, read from the bricks they cross.
    for (const char* name : {"mpr-axial.png", "mpr-coronal.png", "mpr-sagittal.png"}) {
        const cv::Mat section = readPng(out / name);
        EXPECT_EQ(section.cols, 512) << name;
        EXPECT_EQ(section.rows, 512) << name;
    }
    const auto stats = nlohmann::json::parse(test::readFile(out / "render-stats.json"));
    EXPECT_GT(stats.at("mpr").at("bricks_read").get<int>(), 0);
    const Pfm depth = readPfm(out / "depth-000.pfm");
    const Pfm colour = readPfm(out / "view-000.pfm");
    const cv::Mat png = readPng(out / "view-000.png");
    ASSERT_EQ(depth.channels, 1);
    ASSERT_EQ(depth.width, 512);
    ASSERT_EQ(colour.channels, 3);
    // Outside the lens circle: black, opaque, depth -1. Inside: the wall, at a depth between
    // the nearest and farthest points of the wall a ray from the tip can meet.
    int inside = 0;
    for (int y = 0; y < 512; y += 3)
        for (int x = 0; x < 512; x += 3) {
            const double cx = x + 0.5 - 256, cy = y + 0.5 - 256;
            const cv::Vec4b c = png.at<cv::Vec4b>(y, x);
            ASSERT_EQ(c[3], 255);
            if (cx * cx + cy * cy > 256.0 * 256.0) {
                EXPECT_EQ(depth.at(x, y), -1.0f) << x << " " << y;
                EXPECT_EQ(c, cv::Vec4b(0, 0, 0, 255));
                continue;
            }
            ++inside;
            const double off = std::hypot(eye[0] - 24, eye[1] - 24);
            EXPECT_GE(depth.at(x, y), radius - off - 0.05) << x << " " << y;
            EXPECT_LE(depth.at(x, y), 3 * radius) << x << " " << y;
            EXPECT_GT(colour.at(x, y, 0), 0.05f);
        }
    EXPECT_GT(inside, 20000);
    // The image centre looks 70 degrees off the axis (+z) towards up (+y): it meets the wall
    // where the line from the tip along (0, sin 70, cos 70) reaches r = 8, closed form.
    const double s = std::sin(70 * std::numbers::pi / 180);
    const double dy = eye[1] - 24, dx = eye[0] - 24;
    const double t = (-dy * s + std::sqrt(dy * dy * s * s - s * s * (dx * dx + dy * dy - 64))) /
                     (s * s);
    const double centre = 0.25 * (depth.at(255, 255) + depth.at(256, 255) + depth.at(255, 256) +
                                  depth.at(256, 256));
    EXPECT_NEAR(centre, t, 0.1);  // the four centre pixels straddle the exact centre ray

    // The GPU caster writes the same files, and its depth is the reference's: the lens circle,
    // the first hit refined to the trilinear crossing.
    const auto gpu = render(store, display, scene, dir_ / "gpu", {"--float"});
    ASSERT_EQ(gpu.exitCode, 0) << gpu.err;
    EXPECT_EQ(filesIn(dir_ / "gpu"), filesIn(out));
    const Pfm gpuDepth = readPfm(dir_ / "gpu" / "depth-000.pfm");
    int compared = 0, off = 0;
    for (int y = 0; y < 512; y += 2)
        for (int x = 0; x < 512; x += 2) {
            ++compared;
            const float a = gpuDepth.at(x, y), b = depth.at(x, y);
            off += (a < 0) != (b < 0) || std::abs(a - b) > 0.05f;
        }
    EXPECT_LT(off, compared / 200) << off << " of " << compared;
    // The endoscope display and camera only go together.
    const fs::path pinhole = writeText("pinhole.json", R"({"mode": "endoscopy",
        "camera": {"eye": [24, 24, 20], "look_at": [24, 24, 30]}})");
    const auto bad = render(store, display, pinhole, dir_ / "bad", {"--reference"});
    EXPECT_NE(bad.exitCode, 0);
    EXPECT_NE(bad.err.find("needs a camera of type \"endoscope\""), std::string::npos) << bad.err;
    EXPECT_TRUE(filesIn(dir_ / "bad").empty());
    const auto mono = render(store, sourceConfig() / "displays/mono-256.json", scene,
                             dir_ / "mono", {"--reference"});
    EXPECT_NE(mono.exitCode, 0);
    EXPECT_NE(mono.err.find("an endoscope camera needs the endoscope display"), std::string::npos)
        << mono.err;
    // Background objects need the store's surface channel, which this store (no labels) lacks.
    const fs::path withBackground = writeText("background.json", R"({"mode": "endoscopy",
        "camera": {"type": "endoscope", "eye": [24.5, 23.5, 20], "look_at": [24.5, 23.5, 30]},
        "background": [{"label": 2}]})");
    const auto bg = render(store, display, withBackground, dir_ / "bg", {"--reference"});
    EXPECT_NE(bg.exitCode, 0);
    EXPECT_NE(bg.err.find("no surface channel"), std::string::npos) << bg.err;
    EXPECT_EQ(std::count(bg.err.begin(), bg.err.end(), '\n'), 1) << bg.err;
    EXPECT_TRUE(filesIn(dir_ / "bg").empty());
    // The GPU caster draws none yet: one line, no files.
    const auto bgGpu = render(store, display, withBackground, dir_ / "bg-gpu");
    EXPECT_NE(bgGpu.exitCode, 0);
    EXPECT_NE(bgGpu.err.find("--reference"), std::string::npos) << bgGpu.err;
    EXPECT_EQ(std::count(bgGpu.err.begin(), bgGpu.err.end(), '\n'), 1) << bgGpu.err;
    EXPECT_TRUE(filesIn(dir_ / "bg-gpu").empty());
}

TEST_F(NodeCli, EndoscopyShowsALabelledBallThroughTheTubeWall) {
    // The tube of the test above, and label 3: a ball of radius 5 mm in the tissue 14 mm from
    // the axis, where the 70 degree scope looks.
    const std::array<int, 3> dims{48, 48, 48};
    const fs::path labels = dir_ / "labels.raw";
    {
        std::ofstream out(labels, std::ios::binary);
        for (int z = 0; z < dims[2]; ++z)
            for (int y = 0; y < dims[1]; ++y)
                for (int x = 0; x < dims[0]; ++x) {
                    const std::uint16_t id = std::hypot(x - 24, y - 38, z - 23) <= 5 ? 3 : 0;
                    out.write(reinterpret_cast<const char*>(&id), 2);
                }
    }
    std::ofstream(dir_ / "labels.json") << nlohmann::json({{"dims", dims},
                                                           {"spacing", {1, 1, 1}},
                                                           {"origin", {0, 0, 0}},
                                                           {"dtype", "uint16"}})
                                               .dump();
    const fs::path raw = dir_ / "tube.raw";
    {
        std::ofstream out(raw, std::ios::binary);
        for (int z = 0; z < dims[2]; ++z)
            for (int y = 0; y < dims[1]; ++y)
                for (int x = 0; x < dims[0]; ++x) {
                    const float v = float(-500 + 100 * (std::hypot(x - 24, y - 24) - 8));
                    out.write(reinterpret_cast<const char*>(&v), 4);
                }
    }
    std::ofstream(dir_ / "tube.json") << nlohmann::json({{"dims", dims},
                                                         {"spacing", {1, 1, 1}},
                                                         {"origin", {0, 0, 0}},
                                                         {"dtype", "float32"}})
                                             .dump();
    const fs::path store = dir_ / "tube.lbx";
    const auto in = runProcess({ingest(), raw.string(), "-o", store.string(), "--labels",
                                labels.string(), "--no-gradients", "--progress", "none"},
                               dir_);
    ASSERT_EQ(in.exitCode, 0) << in.err;
    const std::string camera = R"("camera": {"type": "endoscope", "eye": [24.5, 23.5, 20],
        "look_at": [24.5, 23.5, 30], "up": [0, 1, 0], "fov_deg": 60, "view_angle_deg": 70},
        "shading": {"ambient": 1, "diffuse": 0, "specular": 0})";
    const fs::path plain = writeText("plain.json", "{\"mode\": \"endoscopy\", " + camera + "}");
    const fs::path fused = writeText(
        "fused.json", "{\"mode\": \"endoscopy\", " + camera +
                          R"(, "background": [{"label": 3, "color": [0, 1, 0]}]})");
    const fs::path display = sourceConfig() / "displays/endoscope-512.json";
    ASSERT_EQ(render(store, display, plain, dir_ / "plain", {"--reference", "--float"}).exitCode,
              0);
    const auto r = render(store, display, fused, dir_ / "fused", {"--reference", "--float"});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const Pfm d0 = readPfm(dir_ / "plain/depth-000.pfm"), d1 = readPfm(dir_ / "fused/depth-000.pfm");
    const Pfm c0 = readPfm(dir_ / "plain/view-000.pfm"), c1 = readPfm(dir_ / "fused/view-000.pfm");
    // The depth is the foreground's, whatever lies behind it; the ball tints the wall green
    // where it lies behind it (the image centre), and nowhere else changes.
    EXPECT_EQ(d0.values, d1.values);
    int tinted = 0;
    for (int y = 0; y < 512; ++y)
        for (int x = 0; x < 512; ++x) {
            const float dr = c1.at(x, y, 0) - c0.at(x, y, 0), dg = c1.at(x, y, 1) - c0.at(x, y, 1);
            if (dr == 0 && dg == 0) continue;
            ++tinted;
            // Flat shading: a * (0.86, 0.55, 0.5) + (1 - a) * (0, 1, 0), a in [0.25, 0.9].
            const double a = c1.at(x, y, 0) / 0.86;
            EXPECT_GE(a, 0.25 - 1e-6) << x << " " << y;
            EXPECT_LE(a, 0.9 + 1e-6) << x << " " << y;
            EXPECT_NEAR(c1.at(x, y, 1), a * 0.55 + (1 - a), 1e-5) << x << " " << y;
            EXPECT_LT(dr, 0);
            EXPECT_GT(dg, 0);
        }
    EXPECT_GT(tinted, 2000);
    EXPECT_LT(tinted, 150000);
    EXPECT_GT(c1.at(256, 256, 1) - c0.at(256, 256, 1), 0.05f);
    // A label the store has no surface for: one line, no files.
    const fs::path missing = writeText(
        "missing.json", "{\"mode\": \"endoscopy\", " + camera + R"(, "background": [{"label": 9}]})");
    const auto bad = render(store, display, missing, dir_ / "bad", {"--reference"});
    EXPECT_NE(bad.exitCode, 0);
    EXPECT_NE(bad.err.find("no surface for label 9"), std::string::npos) << bad.err;
    EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
    EXPECT_TRUE(filesIn(dir_ / "bad").empty());
}

TEST_F(NodeCli, ShippedEndoscopySceneLooksDownTheTracheaOfTheBundledCt) {
    test::ProcessResult in;
    const fs::path store = test::ingestBundledCt(dir_, {"--no-gradients"}, in);
    ASSERT_EQ(in.exitCode, 0) << in.err;
    const fs::path out = dir_ / "endo";
    const auto r = render(store, sourceConfig() / "displays/endoscope-512.json",
                          sourceConfig() / "scenes/ct-endoscopy.json", out,
                          {"--reference", "--float"});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const Pfm depth = readPfm(out / "depth-000.pfm");
    // The tip is in air well inside the lumen: every lens pixel meets the airway wall, none at
    // the tip (a tip in tissue would hit at depth 0) and none closer than 5 mm.
    std::vector<float> centre, rim;
    for (int y = 0; y < 512; ++y)
        for (int x = 0; x < 512; ++x) {
            const double rho = std::hypot(x + 0.5 - 256, y + 0.5 - 256) / 256;
            if (rho > 1) continue;
            ASSERT_GT(depth.at(x, y), 5.0f) << x << " " << y;
            if (rho < 0.1) centre.push_back(depth.at(x, y));
            if (rho > 0.9) rim.push_back(depth.at(x, y));
        }
    // Looking down the airway: the centre of the view sees far along it, the rim the near
    // wall.
    auto median = [](std::vector<float> v) {
        std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
        return v[v.size() / 2];
    };
    EXPECT_GT(median(centre), 40.0f);
    EXPECT_GT(median(centre), 2.5f * median(rim));
}

TEST_F(NodeCli, InterruptedRunRemovesItsImages) {
    const fs::path store = blobStore();
    const fs::path scene = writeText("scene.json", R"({"mode":"xray",
        "model":{"matrix":[1,0,0,-64, 0,1,0,-64, 0,0,1,-64, 0,0,0,1]}})");
    const fs::path out = dir_ / "out";
    test::Subprocess p({node(), "render", "--store", store.string(), "--display",
                        (sourceConfig() / "displays/holovizio-96.json").string(), "--scene",
                        scene.string(), "--out", out.string(), "--float", "--threads", "1"},
                       dir_);
    // Interrupt once the first projector's PFM is in place (grey PNGs wait for the frame's
    // window, so they come last).
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (!fs::exists(out / "projector-000.pfm") && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_TRUE(fs::exists(out / "projector-000.pfm")) << "the run never wrote an image";
    p.kill(SIGINT);
    const auto r = p.wait();
    EXPECT_EQ(r.exitCode, 130) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(out)) << "left: " << filesIn(out).size() << " files";
}

TEST_F(NodeCli, BadInputGivesOneErrorLineAndLeavesNoFiles) {
    const fs::path store = makeStore("small", {40, 36, 20}, {1, 1, 1}, [](V3 p) {
        return 100 + 50 * std::sin(p[0] * 0.3) * std::cos(p[1] * 0.2) + p[2];
    });
    const fs::path mono = sourceConfig() / "displays/mono-256.json";
    const fs::path good = writeText(
        "good.json", R"({"mode":"mip","camera":{"eye":[20,18,-300],"look_at":[20,18,10]}})");
    ASSERT_EQ(render(store, mono, good, dir_ / "sanity").exitCode, 0) << "the good case must work";

    const fs::path truncated = dir_ / "truncated.lbx";
    {
        std::ifstream in(store, std::ios::binary);
        std::string head(300, '\0');
        in.read(head.data(), std::streamsize(head.size()));
        std::ofstream(truncated, std::ios::binary) << head;
    }
    const fs::path corrupt = dir_ / "corrupt.lbx";
    fs::copy_file(store, corrupt);
    std::uint64_t offset = 0;
    {
        const brick::BrickStoreReader reader(corrupt);
        for (const auto& n : reader.nodes())
            if (n.level == 0 && n.channels[0].codec == brick::Codec::Zstd)
                offset = n.channels[0].offset + n.channels[0].storedSize / 2;
    }
    ASSERT_GT(offset, 0u);
    {
        std::fstream f(corrupt, std::ios::in | std::ios::out | std::ios::binary);
        f.seekg(std::streamoff(offset));
        const char old = char(f.get());
        f.seekp(std::streamoff(offset));
        f.put(char(old ^ 0x5a));
    }
    const fs::path notJson = writeText("broken-display.json", R"({"type": "mono", "width": 64,)");
    const fs::path unknownKey =
        writeText("typo-display.json", R"({"type": "mono", "width": 64, "heigth": 64})");
    const fs::path badMode = writeText("bad-mode.json", R"({"mode":"xrya","camera":{}})");
    const fs::path noCamera = writeText("no-camera.json", R"({"mode":"xray"})");
    const fs::path badPreset = writeText(
        "bad-preset.json", R"({"mode":"dvr","camera":{"eye":[20,18,-300],"look_at":[20,18,10]},
            "transfer_function":{"preset":"no-such-preset"}})");
    const fs::path aFile = writeText("a-file", "x");
    const fs::path labelsScene = writeText(
        "labels-scene.json",
        R"({"mode":"labels","camera":{"eye":[20,18,-300],"look_at":[20,18,10]}})");

    struct Case {
        std::string name;
        fs::path store, display, scene, out;
        std::vector<std::string> extra = {};
    };
    const std::vector<Case> cases = {
        {"missing store", dir_ / "nope.lbx", mono, good, dir_ / "o1"},
        {"truncated store", truncated, mono, good, dir_ / "o2"},
        {"corrupt blob", corrupt, mono, good, dir_ / "o3"},
        {"display not JSON", store, notJson, good, dir_ / "o4"},
        {"display with a typo", store, unknownKey, good, dir_ / "o5"},
        {"missing display", store, dir_ / "nope.json", good, dir_ / "o6"},
        {"scene with a bad mode", store, mono, badMode, dir_ / "o7"},
        {"mono display, no camera", store, mono, noCamera, dir_ / "o8"},
        {"output under a file", store, mono, good, aFile / "out"},
        {"output is a file", store, mono, good, aFile},
        {"image out of range", store, mono, good, dir_ / "o9", {"--images", "0-3"}},
        {"malformed image list", store, mono, good, dir_ / "o10", {"--images", "0,x"}},
        {"unknown preset", store, mono, badPreset, dir_ / "o11"},
        {"labels mode on a store without labels", store, mono, labelsScene, dir_ / "o13"},
        {"missing presets folder",
         store,
         mono,
         badPreset,
         dir_ / "o12",
         {"--presets", "/nonexistent"}},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.name);
        // Half the cases start from an existing empty folder, half from none.
        const bool folderCase = c.out.parent_path() == dir_ && c.out != aFile;
        const bool precreate = (&c - cases.data()) % 2 == 0 && folderCase;
        if (precreate) fs::create_directories(c.out);
        const auto before = filesIn(dir_);
        const auto r = render(c.store, c.display, c.scene, c.out, c.extra);
        EXPECT_NE(r.exitCode, 0);
        EXPECT_GT(r.exitCode, 0) << "killed by a signal";
        ASSERT_FALSE(r.err.empty());
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_EQ(r.err.back(), '\n');
        EXPECT_TRUE(r.err.starts_with("lightbox-node: error: ")) << r.err;
        EXPECT_TRUE(r.out.empty()) << r.out;
        if (folderCase) {
            EXPECT_TRUE(filesIn(c.out).empty()) << *filesIn(c.out).begin();
            EXPECT_EQ(fs::exists(c.out), precreate) << "a folder the run made was left behind";
        }
        EXPECT_EQ(filesIn(dir_), before) << "something was written beside the output folder";
        EXPECT_EQ(filesIn(aFile.parent_path()).count("out"), 0u);
    }
}

}  // namespace

TEST_F(NodeCli, RestartsWithHugePagesWhereTheKernelOnlyGivesThemOnRequest) {
    // llvmpipe's atlases are host memory; with THP in madvise mode the node re-executes itself
    // with glibc's hugetlb tunable so that they get huge pages. render-stats.json reports it.
    const fs::path store = blobStore();
    const fs::path scene = writeText(
        "scene.json",
        R"({"mode":"dvr", "camera":{"type":"pinhole","eye":[64,64,-400],"look_at":[64,64,64],"up":[0,-1,0],"fov_y_deg":20}, "model":{"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}, "transfer_function":{"points":[{"value":0,"rgba":[1,1,1,0]},{"value":0.5,"rgba":[1,0.8,0.6,0.2]}]}})");
    const auto run = [&](std::vector<std::string> env, const std::string& name) {
        const fs::path out = dir_ / name;
        std::vector<std::string> args{"/usr/bin/env", "-u", "GLIBC_TUNABLES", "-u",
                                      "LIGHTBOX_HUGE_PAGES"};
        args.insert(args.end(), env.begin(), env.end());
        for (const std::string a :
             {node(), std::string("render"), std::string("--store"), store.string(),
              std::string("--display"), (sourceConfig() / "displays/mono-256.json").string(),
              std::string("--scene"), scene.string(), std::string("--out"), out.string()})
            args.push_back(a);
        const auto r = runProcess(args, dir_);
        EXPECT_EQ(r.exitCode, 0) << r.err;
        std::ifstream sf(out / "render-stats.json");
        return nlohmann::json::parse(sf)["huge_pages"];
    };
    const auto plain = run({}, "plain");
    const std::string mode = plain["kernel_mode"];
    if (mode == "madvise") {
        EXPECT_TRUE(plain["malloc_hugetlb"]);
        EXPECT_EQ(plain["glibc_tunables"], "glibc.malloc.hugetlb=1");
        EXPECT_GT(plain["anon_huge_bytes"].get<std::uint64_t>(), 2u << 20);
    } else {
        EXPECT_FALSE(plain["malloc_hugetlb"]) << mode << ": nothing to ask for";
    }
    // Off by request; an explicit tunable, even 0, stays; other tunables are kept.
    const auto off = run({"LIGHTBOX_HUGE_PAGES=0"}, "off");
    EXPECT_FALSE(off["malloc_hugetlb"]);
    EXPECT_EQ(off["glibc_tunables"], "");
    const auto zero = run({"GLIBC_TUNABLES=glibc.malloc.hugetlb=0"}, "zero");
    EXPECT_FALSE(zero["malloc_hugetlb"]);
    EXPECT_EQ(zero["glibc_tunables"], "glibc.malloc.hugetlb=0");
    const auto other = run({"GLIBC_TUNABLES=glibc.malloc.trim_threshold=268435456"}, "other");
    EXPECT_EQ(other["glibc_tunables"],
              mode == "madvise" ? "glibc.malloc.trim_threshold=268435456:glibc.malloc.hugetlb=1"
                                : "glibc.malloc.trim_threshold=268435456");
}
