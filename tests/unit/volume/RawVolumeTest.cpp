/// @brief Raw, Open SciVis and vtk.js imports against analytic content and independent gunzip.
#include "TestData.h"
#include "VolumeTestUtil.h"
#include "volume/VolumeFiles.h"

#include <nlohmann/json.hpp>
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <random>

using namespace lightbox;
using lightbox::test::expectInputError;
namespace fs = std::filesystem;

namespace {

// Analytic content: distinct per voxel and covering negative values.
std::int16_t f16(std::int64_t i, std::int64_t j, std::int64_t k) {
    return static_cast<std::int16_t>((i * 7 + j * 131 - k * 1009) % 30000);
}
float f32(std::int64_t i, std::int64_t j, std::int64_t k) {
    return static_cast<float>(std::sin(0.3 * i) * 100.0 + j * 0.25 - k * 3.5);
}

struct Scratch {
    fs::path dir = test::scratchDir("raw");
    ~Scratch() { fs::remove_all(dir); }
};

template <typename T, typename F>
std::vector<T> makeVolume(const brick::Index3& d, F f) {
    std::vector<T> v(std::size_t(d[0] * d[1] * d[2]));
    for (std::int64_t k = 0; k < d[2]; ++k)
        for (std::int64_t j = 0; j < d[1]; ++j)
            for (std::int64_t i = 0; i < d[0]; ++i)
                v[std::size_t((k * d[1] + j) * d[0] + i)] = f(i, j, k);
    return v;
}

template <typename T>
void expectSlabsMatch(volume::VolumeSource& src, const std::vector<T>& expected, int trials,
                      unsigned seed) {
    const auto& d = src.info().geometry.dims;
    ASSERT_EQ(brick::bytesPerVoxel(src.info().scalarType), sizeof(T));
    std::mt19937 rng(seed);
    const std::size_t slice = std::size_t(d[0] * d[1]);
    for (int t = 0; t < trials; ++t) {
        const std::int64_t z0 = std::uniform_int_distribution<std::int64_t>(0, d[2] - 1)(rng);
        const std::int64_t n = std::uniform_int_distribution<std::int64_t>(1, d[2] - z0)(rng);
        std::vector<T> got(slice * std::size_t(n));
        src.readSlices(z0, n, got.data());
        for (std::size_t v = 0; v < got.size(); ++v)
            ASSERT_EQ(got[v], expected[std::size_t(z0) * slice + v])
                << "z0=" << z0 << " n=" << n << " voxel " << v;
    }
}

}  // namespace

TEST(RawVolume, Int16WithDirectionStreamsRandomSlabs) {
    Scratch s;
    const brick::Index3 d{37, 23, 19};
    const auto data = makeVolume<std::int16_t>(d, f16);
    test::writeBytes(s.dir / "vol.raw", data.data(), data.size() * 2);
    // A rotation about z by 30 degrees, given with unnormalised columns scaled by 2.
    const double c = std::cos(M_PI / 6), sn = std::sin(M_PI / 6);
    nlohmann::json j = {{"dims", {37, 23, 19}},
                        {"spacing", {0.5, 0.75, 2.0}},
                        {"dtype", "int16"},
                        {"origin", {-10.0, 20.0, 30.5}},
                        {"direction", {2 * c, -2 * sn, 0, 2 * sn, 2 * c, 0, 0, 0, 2}}};
    test::writeText(s.dir / "vol.json", j.dump());
    auto src = volume::openRawVolume(s.dir / "vol.raw");
    const auto& info = src->info();
    EXPECT_EQ(info.scalarType, brick::ScalarType::Int16);
    EXPECT_EQ(info.geometry.dims, d);
    EXPECT_EQ(info.sourceFormat, "raw");
    // Centre of voxel (i,j,k) = origin + R * diag(s) * ijk, computed here by hand.
    for (auto ijk : {brick::Vec3d{0, 0, 0}, brick::Vec3d{36, 0, 0}, brick::Vec3d{5, 22, 18}}) {
        const double x = ijk[0] * 0.5, y = ijk[1] * 0.75, z = ijk[2] * 2.0;
        const brick::Vec3d want{-10.0 + c * x - sn * y, 20.0 + sn * x + c * y, 30.5 + z};
        EXPECT_LT(test::dist(info.geometry.voxelToPatient(ijk), want), 1e-9);
    }
    expectSlabsMatch(*src, data, 40, 1);
}

TEST(RawVolume, AllFourTypesRoundTrip) {
    Scratch s;
    const brick::Index3 d{16, 9, 7};
    auto sidecar = [&](const std::string& name, const std::string& dtype) {
        test::writeText(s.dir / (name + ".json"), nlohmann::json({{"dims", {16, 9, 7}},
                                                                  {"spacing", {1, 1, 1}},
                                                                  {"dtype", dtype},
                                                                  {"origin", {0, 0, 0}}})
                                                      .dump());
    };
    const auto u8 = makeVolume<std::uint8_t>(
        d, [](auto i, auto j, auto k) { return std::uint8_t(i + 16 * j + k); });
    const auto u16 = makeVolume<std::uint16_t>(
        d, [](auto i, auto j, auto k) { return std::uint16_t(60000 - i * j * k); });
    const auto fl = makeVolume<float>(d, f32);
    test::writeBytes(s.dir / "a.raw", u8.data(), u8.size());
    test::writeBytes(s.dir / "b.raw", u16.data(), u16.size() * 2);
    test::writeBytes(s.dir / "c.raw", fl.data(), fl.size() * 4);
    sidecar("a", "uint8");
    sidecar("b", "uint16");
    sidecar("c", "float32");
    auto a = volume::openVolumeFile(s.dir / "a.raw");
    auto b = volume::openVolumeFile(s.dir / "b.raw");
    auto cc = volume::openVolumeFile(s.dir / "c.raw");
    EXPECT_EQ(a->info().scalarType, brick::ScalarType::UInt8);
    EXPECT_EQ(b->info().scalarType, brick::ScalarType::UInt16);
    EXPECT_EQ(cc->info().scalarType, brick::ScalarType::Float32);
    expectSlabsMatch(*a, u8, 10, 2);
    expectSlabsMatch(*b, u16, 10, 3);
    expectSlabsMatch(*cc, fl, 10, 4);
}

TEST(RawVolume, GzipRawReadsForwardAndBackward) {
    Scratch s;
    const brick::Index3 d{31, 17, 23};
    const auto data = makeVolume<std::int16_t>(d, f16);
    gzFile gz = gzopen((s.dir / "g.raw.gz").c_str(), "wb");
    ASSERT_NE(gz, nullptr);
    ASSERT_EQ(gzwrite(gz, data.data(), unsigned(data.size() * 2)), int(data.size() * 2));
    gzclose(gz);
    test::writeText(s.dir / "g.json", nlohmann::json({{"dims", {31, 17, 23}},
                                                      {"spacing", {1, 1, 1}},
                                                      {"dtype", "int16"},
                                                      {"origin", {0, 0, 0}}})
                                          .dump());
    auto src = volume::openVolumeFile(s.dir / "g.raw.gz");
    expectSlabsMatch(*src, data, 30, 5);  // random order: both directions
}

TEST(RawVolume, SciVisNameAndNarrowestExactConversion) {
    Scratch s;
    const brick::Index3 d{5, 4, 3};
    // float64 with integral values in [0,255] -> uint8; with halves -> float32.
    const auto whole =
        makeVolume<double>(d, [](auto i, auto j, auto k) { return double(i * 10 + j + k * 50); });
    const auto halves = makeVolume<double>(d, [](auto i, auto j, auto k) { return i * 0.5 - j; });
    // int32 in [0, 60000] -> uint16; int32 spanning +-40000 -> float32; int8 -> int16.
    const auto i32u = makeVolume<std::int32_t>(
        d, [](auto i, auto j, auto k) { return std::int32_t(i * j * k * 2500); });
    const auto i32s = makeVolume<std::int32_t>(
        d, [](auto i, auto j, auto k) { return std::int32_t((i - 2) * 20000); });
    const auto i8 = makeVolume<std::int8_t>(
        d, [](auto i, auto j, auto k) { return std::int8_t(-100 + i * 40 + j); });
    test::writeBytes(s.dir / "w_5x4x3_float64.raw", whole.data(), whole.size() * 8);
    test::writeBytes(s.dir / "h_5x4x3_float64.raw", halves.data(), halves.size() * 8);
    test::writeBytes(s.dir / "u_5x4x3_int32.raw", i32u.data(), i32u.size() * 4);
    test::writeBytes(s.dir / "s_5x4x3_int32.raw", i32s.data(), i32s.size() * 4);
    test::writeBytes(s.dir / "e_5x4x3_int8.raw", i8.data(), i8.size());
    auto check = [&](const std::string& name, brick::ScalarType want, auto expectedTyped) {
        auto src = volume::openVolumeFile(s.dir / name);
        EXPECT_EQ(src->info().scalarType, want) << name;
        EXPECT_EQ(src->info().geometry.dims, d);
        EXPECT_EQ(src->info().geometry.spacing, (brick::Vec3d{1, 1, 1}));
        expectSlabsMatch(*src, expectedTyped, 5, 6);
    };
    auto cast = [](const auto& v, auto tag) {
        std::vector<decltype(tag)> out(v.begin(), v.end());
        return out;
    };
    check("w_5x4x3_float64.raw", brick::ScalarType::UInt8, cast(whole, std::uint8_t{}));
    check("h_5x4x3_float64.raw", brick::ScalarType::Float32, cast(halves, float{}));
    check("u_5x4x3_int32.raw", brick::ScalarType::UInt16, cast(i32u, std::uint16_t{}));
    check("s_5x4x3_int32.raw", brick::ScalarType::Float32, cast(i32s, float{}));
    check("e_5x4x3_int8.raw", brick::ScalarType::Int16, cast(i8, std::int16_t{}));
}

TEST(RawVolume, MalformedSidecarsAreRefusedOnOneLine) {
    Scratch s;
    const std::vector<std::int16_t> data(4 * 3 * 2, 7);
    test::writeBytes(s.dir / "v.raw", data.data(), data.size() * 2);
    auto withJson = [&](const std::string& json) {
        test::writeText(s.dir / "v.json", json);
        return [&] { volume::openRawVolume(s.dir / "v.raw"); };
    };
    const std::string good =
        R"({"dims":[4,3,2],"spacing":[1,1,1],"dtype":"int16","origin":[0,0,0]})";
    EXPECT_NO_THROW(withJson(good)());
    expectInputError([&] { volume::openRawVolume(s.dir / "missing.raw"); }, "missing.raw");
    fs::remove(s.dir / "v.json");
    expectInputError([&] { volume::openRawVolume(s.dir / "v.raw"); }, "no sidecar v.json");
    expectInputError(
        withJson(R"({"dims":[4,3,3],"spacing":[1,1,1],"dtype":"int16","origin":[0,0,0]})"),
        "holds 48 bytes but the header describes 72");
    expectInputError(
        withJson(R"({"dims":[4,3,2],"spacing":[1,1,1],"dtype":"int64","origin":[0,0,0]})"),
        "unknown dtype \"int64\"");
    expectInputError(
        withJson(R"({"dims":[4,-3,2],"spacing":[1,1,1],"dtype":"int16","origin":[0,0,0]})"),
        "positive integers");
    expectInputError(
        withJson(R"({"dims":[4,3,2],"spacing":[1,0,1],"dtype":"int16","origin":[0,0,0]})"),
        "spacing");
    expectInputError(
        withJson(R"({"dims":[4,3,2],"spacing":[1,1,-2],"dtype":"int16","origin":[0,0,0]})"),
        "spacing");
    expectInputError(withJson(R"({"dims":[4,3,2],"spacing":[1,1,1],"dtype":"int16")"),
                     "broken JSON");
    expectInputError(withJson(R"({"dims":[4,3,2],"spacing":[1,1,1],"dtype":"int16"})"),
                     "missing \"origin\"");
    expectInputError(
        withJson(R"({"dims":[4,3],"spacing":[1,1,1],"dtype":"int16","origin":[0,0,0]})"),
        "\"dims\"");
    expectInputError(
        withJson(
            R"({"dims":[4,3,2],"spacing":[1,1,1],"dtype":"int16","origin":[0,0,0],"direction":[1,0,0,0,1,0]})"),
        "direction");
    expectInputError(
        withJson(
            R"({"dims":[4,3,2],"spacing":[1,1,1],"dtype":"int16","origin":[0,0,0],"direction":[1,1,0,0,0,0,0,0,1]})"),
        "degenerate");
    // A file one byte short is refused at open, not at read.
    test::writeBytes(s.dir / "v.raw", data.data(), data.size() * 2 - 1);
    expectInputError(withJson(good), "holds 47 bytes");
}

TEST(RawVolume, EngineCtMatchesGunzip) {
    const fs::path file =
        test::dataDir() / "volumes/engine-ct/data/engine_256x256x128_uint8.raw.gz";
    auto src = volume::openVolumeFile(file);
    const auto& g = src->info().geometry;
    EXPECT_EQ(g.dims, (brick::Index3{256, 256, 128}));
    EXPECT_EQ(g.spacing, (brick::Vec3d{1, 1, 1}));
    EXPECT_EQ(src->info().scalarType, brick::ScalarType::UInt8);
    const auto raw = test::gunzipFile(file);
    ASSERT_EQ(raw.size(), 256u * 256 * 128);
    std::vector<std::uint8_t> expected(raw.begin(), raw.end());
    expectSlabsMatch(*src, expected, 12, 7);
    // Real content, not a blank volume.
    EXPECT_GT(*std::max_element(raw.begin(), raw.end()), 100);
}

namespace {

// The vtk.js conventions, read from the JSON here: extent -> dims, direction column by column.
void checkVtkJs(const fs::path& dir, brick::ScalarType type, double lo, double hi) {
    std::ifstream in(dir / "index.json");
    const auto j = nlohmann::json::parse(in);
    auto src = volume::openVolumeFile(dir);
    const auto& info = src->info();
    const auto& g = info.geometry;
    EXPECT_EQ(info.scalarType, type);
    for (int a = 0; a < 3; ++a) {
        EXPECT_EQ(g.dims[a], j["extent"][2 * a + 1].get<int>() - j["extent"][2 * a].get<int>() + 1);
        EXPECT_DOUBLE_EQ(g.spacing[a], j["spacing"][a].get<double>());
        EXPECT_DOUBLE_EQ(g.origin[a], j["origin"][a].get<double>());
    }
    std::array<double, 9> dir9{1, 0, 0, 0, 1, 0, 0, 0, 1};
    if (j.contains("direction"))
        for (int k = 0; k < 9; ++k) dir9[k] = j["direction"][k].get<double>();
    for (int c = 0; c < 3; ++c) {
        const double n = std::hypot(dir9[3 * c], dir9[3 * c + 1], dir9[3 * c + 2]);
        for (int r = 0; r < 3; ++r)
            EXPECT_NEAR(g.direction[r * 3 + c], dir9[3 * c + r] / n, 1e-12) << "axis " << c;
    }
    const auto& ref = j["pointData"]["arrays"][0]["data"]["ref"];
    const auto raw = test::gunzipFile(dir / ref["basepath"].get<std::string>() /
                                      (ref["id"].get<std::string>() + ".gz"));
    const std::size_t bpv = brick::bytesPerVoxel(type);
    ASSERT_EQ(raw.size(), std::size_t(g.voxelCount()) * bpv);
    std::vector<unsigned char> got(raw.size());
    // Two halves, second first, to exercise the gzip rewind.
    const std::int64_t half = g.dims[2] / 2;
    const std::size_t slice = std::size_t(g.dims[0] * g.dims[1]) * bpv;
    src->readSlices(half, g.dims[2] - half, got.data() + half * slice);
    src->readSlices(0, half, got.data());
    EXPECT_TRUE(got == raw);
    // The JSON's recorded value range.
    double mn = 1e300, mx = -1e300;
    for (std::size_t v = 0; v < got.size() / bpv; ++v) {
        double x = bpv == 1 ? got[v] : double(reinterpret_cast<const std::int16_t*>(got.data())[v]);
        mn = std::min(mn, x), mx = std::max(mx, x);
    }
    EXPECT_EQ(mn, lo);
    EXPECT_EQ(mx, hi);
}

}  // namespace

TEST(VtkJsVolume, Lidc2MatchesItsJson) {
    checkVtkJs(test::dataDir() / "volumes/vtkjs/volume/LIDC2.vti", brick::ScalarType::UInt8, 0,
               255);
}

TEST(VtkJsVolume, HeadsqMatchesItsJsonWithRotatedDirection) {
    checkVtkJs(test::dataDir() / "volumes/vtkjs/volume/headsq.vti", brick::ScalarType::Int16, 0,
               3926);
}

TEST(VtkJsVolume, BrokenIndexIsRefused) {
    Scratch s;
    expectInputError([&] { volume::openVolumeFile(s.dir); }, "no index.json");
    test::writeText(s.dir / "index.json",
                    R"({"vtkClass":"vtkImageData","pointData":{"arrays":[]}})");
    expectInputError([&] { volume::openVolumeFile(s.dir); }, "no point data array");
    test::writeText(s.dir / "index.json", R"({"vtkClass":"vtkPolyData"})");
    expectInputError([&] { volume::openVolumeFile(s.dir); }, "not a vtkImageData");
}
