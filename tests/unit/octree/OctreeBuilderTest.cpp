/// @brief The octree against brute-force references: voxels, aprons, LODs, gradients, labels.
#include "MemoryVolume.h"
#include "TestData.h"
#include "lightbox/brick/BrickStoreReader.h"
#include "octree/LevelDownsample.h"
#include "octree/OctreeBuilder.h"
#include "octree/SobelGradient.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <mutex>
#include <random>

using namespace lightbox;
using brick::Channel;
using brick::ScalarType;

namespace {

volume::VolumeInfo makeInfo(brick::Index3 dims, ScalarType t, brick::Vec3d spacing = {1, 1, 1}) {
    volume::VolumeInfo info;
    info.geometry.dims = dims;
    info.geometry.spacing = spacing;
    info.geometry.origin = {-10, 20, 30};
    info.scalarType = t;
    info.sourceFormat = "memory";
    return info;
}

/// A dense 3D array of doubles: the brute-force reference of one level.
struct Grid {
    brick::Index3 d;
    std::vector<double> v;
    double& at(std::int64_t x, std::int64_t y, std::int64_t z) { return v[(z * d[1] + y) * d[0] + x]; }
    double at(std::int64_t x, std::int64_t y, std::int64_t z) const {
        return v[(z * d[1] + y) * d[0] + x];
    }
};

Grid fromVolume(const test::MemoryVolume& vol) {
    Grid g{vol.info().geometry.dims, {}};
    g.v.resize(static_cast<std::size_t>(g.d[0] * g.d[1] * g.d[2]));
    for (int z = 0; z < g.d[2]; ++z)
        for (int y = 0; y < g.d[1]; ++y)
            for (int x = 0; x < g.d[0]; ++x) g.at(x, y, z) = vol.at(x, y, z);
    return g;
}

/// Mean of the existing voxels of each 2x2x2 block, rounded half up when integral.
Grid meanDown(const Grid& in, bool integral) {
    Grid o{{(in.d[0] + 1) / 2, (in.d[1] + 1) / 2, (in.d[2] + 1) / 2}, {}};
    o.v.resize(static_cast<std::size_t>(o.d[0] * o.d[1] * o.d[2]));
    for (int z = 0; z < o.d[2]; ++z)
        for (int y = 0; y < o.d[1]; ++y)
            for (int x = 0; x < o.d[0]; ++x) {
                double sum = 0;
                int n = 0;
                for (int c = 0; c < 8; ++c) {
                    const int xx = 2 * x + (c & 1), yy = 2 * y + (c >> 1 & 1), zz = 2 * z + (c >> 2);
                    if (xx < in.d[0] && yy < in.d[1] && zz < in.d[2]) {
                        sum += in.at(xx, yy, zz);
                        ++n;
                    }
                }
                o.at(x, y, z) = integral ? std::floor(sum / n + 0.5) : sum / n;
            }
    return o;
}

/// Majority with ties to the smallest id, by counting in a map.
Grid modeDown(const Grid& in) {
    Grid o{{(in.d[0] + 1) / 2, (in.d[1] + 1) / 2, (in.d[2] + 1) / 2}, {}};
    o.v.resize(static_cast<std::size_t>(o.d[0] * o.d[1] * o.d[2]));
    for (int z = 0; z < o.d[2]; ++z)
        for (int y = 0; y < o.d[1]; ++y)
            for (int x = 0; x < o.d[0]; ++x) {
                std::map<int, int> count;
                for (int c = 0; c < 8; ++c) {
                    const int xx = 2 * x + (c & 1), yy = 2 * y + (c >> 1 & 1), zz = 2 * z + (c >> 2);
                    if (xx < in.d[0] && yy < in.d[1] && zz < in.d[2]) ++count[int(in.at(xx, yy, zz))];
                }
                int best = -1, bestN = 0;
                for (auto [id, n] : count)
                    if (n > bestN) best = id, bestN = n;
                o.at(x, y, z) = best;
            }
    return o;
}

/// Reads voxel samples of a level back from the store, brick by brick, apron included.
class StoreSampler {
public:
    StoreSampler(const brick::BrickStoreReader& r, Channel c) : r_(r), c_(c) {}
    /// Sample at brick-local apron coordinates (0..B+1) of brick b at level l.
    double sample(int l, brick::Index3 b, int x, int y, int z) {
        const auto idx = r_.findNode(l, b[0], b[1], b[2]);
        if (!idx) throw std::runtime_error("missing brick");
        auto& data = cache_[*idx];
        if (data.empty()) data = r_.decode(*idx, c_);
        const int n = r_.layout().brickSize() + 2;
        const std::size_t i = (std::size_t(z) * n + y) * n + x;
        const auto& m = r_.metadata();
        if (c_ == Channel::Label) return reinterpret_cast<const std::uint16_t*>(data.data())[i];
        switch (m.scalarType) {
        case ScalarType::UInt8: return std::uint8_t(data[i]);
        case ScalarType::Int16: return reinterpret_cast<const std::int16_t*>(data.data())[i];
        case ScalarType::UInt16: return reinterpret_cast<const std::uint16_t*>(data.data())[i];
        case ScalarType::Float32: return reinterpret_cast<const float*>(data.data())[i];
        }
        return 0;
    }
    /// Voxel (x,y,z) of level l, read from the brick whose interior holds it.
    double voxel(int l, std::int64_t x, std::int64_t y, std::int64_t z) {
        const int B = r_.layout().brickSize();
        return sample(l, {x / B, y / B, z / B}, int(x % B) + 1, int(y % B) + 1, int(z % B) + 1);
    }
    const std::vector<std::byte>& raw(std::uint32_t idx) {
        auto& data = cache_[idx];
        if (data.empty()) data = r_.decode(idx, c_);
        return data;
    }

private:
    const brick::BrickStoreReader& r_;
    Channel c_;
    std::map<std::uint32_t, std::vector<std::byte>> cache_;
};

class OctreeTest : public ::testing::Test {
protected:
    void SetUp() override { dir_ = test::scratchDir("octree"); }
    void TearDown() override { std::filesystem::remove_all(dir_); }
    std::filesystem::path dir_;
};

TEST_F(OctreeTest, EveryLevelMatchesBruteForceMeanAndAprons) {
    for (auto type : {ScalarType::Int16, ScalarType::UInt8, ScalarType::UInt16, ScalarType::Float32}) {
        SCOPED_TRACE(std::string(brick::scalarTypeName(type)));
        std::mt19937 rng(7);
        std::uniform_int_distribution<int> noise(0, 60);
        // Odd dims, not multiples of the brick size, with structure and noise.
        test::MemoryVolume vol(makeInfo({45, 37, 29}, type), [&](int x, int y, int z) {
            double v = 100 + 2 * x - y + 3 * z + noise(rng);
            if (type == ScalarType::Int16) v -= 150;
            if (type == ScalarType::Float32) v *= 0.37;
            return v;
        });
        octree::OctreeBuildOptions opt;
        opt.brickSize = 16;
        opt.gradients = false;
        const auto store = dir_ / "vol.lbx";
        const auto summary = octree::buildOctree(vol, nullptr, store, opt);
        brick::BrickStoreReader r(store);
        ASSERT_EQ(r.layout().levelCount(), 3);  // 45 -> 23 -> 12 voxels: 3, 2, 1 bricks
        EXPECT_EQ(summary.bricks, 3 * 3 * 2 + 2 * 2 * 1 + 1);

        Grid level = fromVolume(vol);
        StoreSampler s(r, Channel::Scalar);
        const int B = 16;
        for (int l = 0; l < r.layout().levelCount(); ++l) {
            if (l > 0) level = meanDown(level, type != ScalarType::Float32);
            ASSERT_EQ(level.d, r.layout().level(l).dims);
            const auto& grid = r.layout().level(l).grid;
            for (std::uint32_t bz = 0; bz < grid[2]; ++bz)
                for (std::uint32_t by = 0; by < grid[1]; ++by)
                    for (std::uint32_t bx = 0; bx < grid[0]; ++bx)
                        // Every sample, apron included, is the clamped neighbour at this level.
                        for (int z = 0; z < B + 2; ++z)
                            for (int y = 0; y < B + 2; ++y)
                                for (int x = 0; x < B + 2; ++x) {
                                    auto cl = [](std::int64_t v, std::int64_t n) {
                                        return std::clamp<std::int64_t>(v, 0, n - 1);
                                    };
                                    const double expect =
                                        level.at(cl(std::int64_t{bx} * B - 1 + x, level.d[0]),
                                                 cl(std::int64_t{by} * B - 1 + y, level.d[1]),
                                                 cl(std::int64_t{bz} * B - 1 + z, level.d[2]));
                                    const double got = s.sample(l, {bx, by, bz}, x, y, z);
                                    if (type == ScalarType::Float32)
                                        ASSERT_NEAR(got, expect, 1e-3 * std::abs(expect) + 1e-4);
                                    else
                                        ASSERT_EQ(got, expect) << "level " << l << " brick " << bx
                                                               << "," << by << "," << bz;
                                }
        }
    }
}

TEST_F(OctreeTest, NeighbouringBricksAgreeOnSharedSamples) {
    test::MemoryVolume vol(makeInfo({70, 40, 50}, ScalarType::Int16),
                           [](int x, int y, int z) { return (x * 7 + y * 13 + z * 31) % 997 - 400; });
    octree::OctreeBuildOptions opt;
    opt.gradients = true;
    const auto store = dir_ / "apron.lbx";
    octree::buildOctree(vol, nullptr, store, opt);
    brick::BrickStoreReader r(store);
    const int B = 32;
    for (auto ch : {Channel::Scalar, Channel::Gradient}) {
        StoreSampler s(r, ch);
        for (int l = 0; l < r.layout().levelCount(); ++l) {
            const auto& grid = r.layout().level(l).grid;
            for (std::uint32_t bz = 0; bz < grid[2]; ++bz)
                for (std::uint32_t by = 0; by < grid[1]; ++by)
                    for (std::uint32_t bx = 0; bx + 1 < grid[0]; ++bx) {
                        // x faces: my apron at B+1 is my neighbour's interior 1, and vice versa.
                        const auto a = *r.findNode(l, bx, by, bz), b = *r.findNode(l, bx + 1, by, bz);
                        const auto& da = s.raw(a);
                        const auto& db = s.raw(b);
                        const std::size_t es = ch == Channel::Scalar ? 2 : 4, n = B + 2;
                        for (std::size_t z = 0; z < n; ++z)
                            for (std::size_t y = 0; y < n; ++y) {
                                const std::size_t ia = ((z * n + y) * n + B + 1) * es, ib = ((z * n + y) * n + 1) * es;
                                const auto ja = ((z * n + y) * n + B) * es, jb = ((z * n + y) * n + 0) * es;
                                ASSERT_EQ(0, std::memcmp(&da[ia], &db[ib], es));
                                ASSERT_EQ(0, std::memcmp(&da[ja], &db[jb], es));
                            }
                    }
        }
    }
}

TEST_F(OctreeTest, LinearRampGivesConstantGradientWithAnisotropicSpacing) {
    const brick::Vec3d spacing{0.7, 1.3, 2.5};
    const double a = 3.0, b = -2.0, c = 5.0;  // per voxel
    auto info = makeInfo({48, 40, 36}, ScalarType::Float32, spacing);
    info.rescaleSlope = 2.0;  // real = 2 * stored: gradients are in real units
    test::MemoryVolume vol(info, [&](int x, int y, int z) { return a * x + b * y + c * z; });
    octree::OctreeBuildOptions opt;
    opt.brickSize = 16;
    const auto store = dir_ / "ramp.lbx";
    octree::buildOctree(vol, nullptr, store, opt);
    brick::BrickStoreReader r(store);
    StoreSampler s(r, Channel::Gradient);
    for (int l = 0; l < 2; ++l) {
        const double scale = std::pow(2.0, l);
        // At level l one voxel spans 2^l voxels: same slope per mm.
        const brick::Vec3d expect{2 * a / spacing[0], 2 * b / spacing[1], 2 * c / spacing[2]};
        const double mag = std::sqrt(expect[0] * expect[0] + expect[1] * expect[1] + expect[2] * expect[2]);
        const auto& d = r.layout().level(l).dims;
        int checked = 0;
        for (std::int64_t z = 3; z < d[2] - 3; ++z)
            for (std::int64_t y = 3; y < d[1] - 3; ++y)
                for (std::int64_t x = 3; x < d[0] - 3; ++x) {
                    const int B = 16;
                    const auto idx = *r.findNode(l, x / B, y / B, z / B);
                    const auto& raw = s.raw(idx);
                    const std::size_t n = B + 2;
                    const std::size_t i = ((std::size_t(z % B + 1) * n + y % B + 1) * n + x % B + 1) * 4;
                    const auto g = octree::decodeGradient(reinterpret_cast<const std::int8_t*>(&raw[i]));
                    const double gm = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
                    // Log code, 4 steps per octave: within 2^(1/8) of the true magnitude.
                    ASSERT_NEAR(std::log2(gm / mag), 0.0, 0.126) << l;
                    // snorm8 direction: each unit component within 1/127.
                    for (int k = 0; k < 3; ++k) ASSERT_NEAR(g[k] / gm, expect[k] / mag, 1.0 / 127) << l;
                    ++checked;
                }
        EXPECT_GT(checked, 100) << scale;
    }
}

TEST_F(OctreeTest, SphereGivesRadialGradients) {
    const brick::Vec3d spacing{0.8, 0.8, 2.0};
    const double cx = 30, cy = 28, cz = 12;  // voxel centre
    test::MemoryVolume vol(makeInfo({60, 56, 24}, ScalarType::Float32, spacing), [&](int x, int y, int z) {
        const double dx = (x - cx) * spacing[0], dy = (y - cy) * spacing[1], dz = (z - cz) * spacing[2];
        return 1000.0 / (1.0 + std::exp((std::sqrt(dx * dx + dy * dy + dz * dz) - 15.0) / 2.0));
    });
    octree::OctreeBuildOptions opt;
    opt.brickSize = 16;
    const auto store = dir_ / "sphere.lbx";
    octree::buildOctree(vol, nullptr, store, opt);
    brick::BrickStoreReader r(store);
    StoreSampler s(r, Channel::Gradient);
    int checked = 0;
    double worst = 0;
    for (int z = 4; z < 20; ++z)
        for (int y = 4; y < 52; ++y)
            for (int x = 4; x < 56; ++x) {
                const double px = (x - cx) * spacing[0], py = (y - cy) * spacing[1], pz = (z - cz) * spacing[2];
                const double rr = std::sqrt(px * px + py * py + pz * pz);
                if (rr < 11 || rr > 19) continue;  // the shell where the gradient is strong
                const int B = 16;
                const auto idx = *r.findNode(0, x / B, y / B, z / B);
                const auto& raw = s.raw(idx);
                const std::size_t n = B + 2;
                const std::size_t i = ((std::size_t(z % B + 1) * n + y % B + 1) * n + x % B + 1) * 4;
                const auto g = octree::decodeGradient(reinterpret_cast<const std::int8_t*>(&raw[i]));
                const double gl = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
                ASSERT_GT(gl, 0);
                // Inward: the value falls with radius. 5x5x5 smoothing on 2 mm slices bends it a little.
                const double cosang = -(g[0] * px + g[1] * py + g[2] * pz) / (gl * rr);
                worst = std::max(worst, std::acos(std::min(1.0, cosang)) * 180 / M_PI);
                ++checked;
            }
    EXPECT_GT(checked, 1000);
    EXPECT_LT(worst, 6.0) << "degrees off radial";
    // Without honouring the 2.5x anisotropy the error would be tens of degrees: check a diagonal.
}

TEST_F(OctreeTest, LabelLodIsMajorityOfExistingLabels) {
    const brick::Index3 dims{37, 33, 21};
    auto info = makeInfo(dims, ScalarType::UInt8);
    test::MemoryVolume vol(info, [](int x, int y, int z) { return (x + y + z) % 200; });
    std::mt19937 rng(3);
    // Labels 0, 3, 7, 12 only: blobs plus noise, so ties and thin structures occur.
    const std::uint16_t ids[4] = {0, 3, 7, 12};
    std::uniform_int_distribution<int> pick(0, 3);
    test::MemoryLabels labels(info.geometry, [&](int x, int y, int z) -> std::uint16_t {
        if ((x - 10) * (x - 10) + (y - 12) * (y - 12) < 40) return 3;
        if (z > 15 && x > 25) return 7;
        return ids[pick(rng)];
    }, {{3, {"liver", {200, 100, 50}}}, {7, {"spine", {240, 240, 200}}}, {12, {"noise", {1, 2, 3}}}});
    octree::OctreeBuildOptions opt;
    opt.brickSize = 16;
    const auto store = dir_ / "labels.lbx";
    octree::buildOctree(vol, &labels, store, opt);
    brick::BrickStoreReader r(store);
    ASSERT_TRUE(r.metadata().hasLabels);
    ASSERT_EQ(r.metadata().labels.size(), 3u);
    EXPECT_EQ(r.metadata().labels[0].name, "liver");

    Grid level{dims, {}};
    for (int z = 0; z < dims[2]; ++z)
        for (int y = 0; y < dims[1]; ++y)
            for (int x = 0; x < dims[0]; ++x) level.v.push_back(labels.at(x, y, z));
    StoreSampler s(r, Channel::Label);
    for (int l = 0; l < r.layout().levelCount(); ++l) {
        if (l > 0) level = modeDown(level);
        for (int z = 0; z < level.d[2]; ++z)
            for (int y = 0; y < level.d[1]; ++y)
                for (int x = 0; x < level.d[0]; ++x) {
                    const double got = s.voxel(l, x, y, z);
                    ASSERT_TRUE(got == 0 || got == 3 || got == 7 || got == 12) << "invented " << got;
                    ASSERT_EQ(got, level.at(x, y, z)) << "level " << l;
                }
    }
}

TEST(MajorityLabel, TiesGoToTheSmallestId) {
    const std::uint16_t v[8] = {9, 4, 9, 4, 2, 2, 7, 1};
    EXPECT_EQ(octree::majorityLabel(v, 8), 2);  // 2, 4, 9 all twice
    const std::uint16_t w[3] = {5, 5, 1};
    EXPECT_EQ(octree::majorityLabel(w, 3), 5);
}

TEST_F(OctreeTest, UniformBricksAreStoredAsTheirValue) {
    test::MemoryVolume vol(makeInfo({64, 64, 64}, ScalarType::Int16),
                           [](int x, int y, int z) { return x < 20 ? 5 : -1000; });
    octree::OctreeBuildOptions opt;
    const auto store = dir_ / "uniform.lbx";
    octree::buildOctree(vol, nullptr, store, opt);
    brick::BrickStoreReader r(store);
    // Bricks with x in [32, 64) hold -1000 only (their apron at x=31 too).
    const auto idx = *r.findNode(0, 1, 0, 0);
    EXPECT_EQ(r.nodes()[idx].channels[0].codec, brick::Codec::Constant);
    EXPECT_EQ(r.nodes()[idx].minValue, -1000);
    EXPECT_EQ(r.storedBytes(idx, Channel::Scalar).size(), 0u);
    const auto data = r.decode(idx, Channel::Scalar);
    EXPECT_EQ(reinterpret_cast<const std::int16_t*>(data.data())[1234], -1000);
    const auto mixed = *r.findNode(0, 0, 0, 0);
    EXPECT_NE(r.nodes()[mixed].channels[0].codec, brick::Codec::Constant);
}

TEST_F(OctreeTest, MetadataHistogramAndRangeMatchTheVoxels) {
    auto info = makeInfo({50, 30, 20}, ScalarType::Int16);
    info.rescaleIntercept = -1024;
    test::MemoryVolume vol(info, [](int x, int y, int z) { return x * 40 + y; });
    octree::OctreeBuildOptions opt;
    opt.histogramBins = 64;
    const auto store = dir_ / "hist.lbx";
    octree::buildOctree(vol, nullptr, store, opt);
    brick::BrickStoreReader r(store);
    const auto& m = r.metadata();
    EXPECT_EQ(m.storedMin, 0);
    EXPECT_EQ(m.storedMax, 49 * 40 + 29);
    EXPECT_DOUBLE_EQ(m.histogramMin, -1024);
    std::vector<std::uint64_t> expect(64, 0);
    const double w = (m.histogramMax - m.histogramMin) / 64;
    for (int z = 0; z < 20; ++z)
        for (int y = 0; y < 30; ++y)
            for (int x = 0; x < 50; ++x)
                ++expect[std::min<std::size_t>(63, std::size_t((x * 40 + y - 1024 - m.histogramMin) / w))];
    EXPECT_EQ(m.histogram, expect);
    EXPECT_EQ(m.geometry.origin, info.geometry.origin);
}

TEST_F(OctreeTest, CorruptBlobIsCaughtOnDecode) {
    test::MemoryVolume vol(makeInfo({40, 40, 40}, ScalarType::Int16),
                           [](int x, int y, int z) { return (x * y + z * 17) % 300; });
    octree::OctreeBuildOptions opt;
    const auto store = dir_ / "corrupt.lbx";
    octree::buildOctree(vol, nullptr, store, opt);
    std::uint64_t offset = 0;
    {
        brick::BrickStoreReader r(store);
        offset = r.nodes()[1].channels[0].offset + 5;
    }
    {
        std::fstream f(store, std::ios::in | std::ios::out | std::ios::binary);
        f.seekg(static_cast<std::streamoff>(offset));
        char c;
        f.read(&c, 1);
        c ^= 0x10;
        f.seekp(static_cast<std::streamoff>(offset));
        f.write(&c, 1);
    }
    brick::BrickStoreReader r(store);  // structure is fine
    EXPECT_THROW(r.decode(1, Channel::Scalar), brick::StoreError);
    EXPECT_NO_THROW(r.decode(0, Channel::Scalar));
}

TEST_F(OctreeTest, RemoteReaderFromSkeletonDecodesLikeTheFileAndRefetchesBadBlobs) {
    test::MemoryVolume vol(makeInfo({70, 40, 33}, ScalarType::Int16),
                           [](int x, int y, int z) { return (x * 7 + y * y + z * 13) % 900 - 300; });
    octree::OctreeBuildOptions opt;
    opt.brickSize = 16;
    const auto store = dir_ / "remote.lbx";
    octree::buildOctree(vol, nullptr, store, opt);
    brick::BrickStoreReader file(store);
    const auto skeleton = file.skeleton();
    EXPECT_LT(skeleton.size(), file.fileSize());

    // A fetcher that hands out the file's bytes, damaging every blob's first delivery.
    std::mutex m;
    std::map<std::pair<std::uint32_t, int>, int> deliveries;
    brick::BrickStoreReader remote(skeleton, [&](std::uint32_t n, Channel c) {
        const auto bytes = file.storedBytes(n, c);
        std::vector<std::byte> out(bytes.begin(), bytes.end());
        std::lock_guard lock(m);
        if (deliveries[{n, int(c)}]++ == 0 && !out.empty()) out[out.size() / 2] ^= std::byte{0x40};
        return out;
    });
    EXPECT_TRUE(remote.isRemote());
    EXPECT_EQ(remote.fileSize(), file.fileSize());
    ASSERT_EQ(remote.nodes().size(), file.nodes().size());
    EXPECT_EQ(remote.metadata().geometry.dims, file.metadata().geometry.dims);
    std::uint64_t stored = 0;
    for (std::uint32_t n = 0; n < file.nodes().size(); ++n)
        for (auto c : {Channel::Scalar, Channel::Gradient}) {
            EXPECT_EQ(remote.decode(n, c), file.decode(n, c)) << n;
            if (!file.storedBytes(n, c).empty()) ++stored;
        }
    EXPECT_GT(stored, 0u);
    EXPECT_EQ(remote.refetchedBlobs(), stored);  // each damaged first delivery was refetched
    EXPECT_THROW(remote.storedBytes(1, Channel::Scalar), brick::StoreError);

    // A blob that never arrives intact is refused, not decoded.
    brick::BrickStoreReader broken(skeleton, [&](std::uint32_t n, Channel c) {
        const auto bytes = file.storedBytes(n, c);
        std::vector<std::byte> out(bytes.begin(), bytes.end());
        if (!out.empty()) out[0] ^= std::byte{1};
        return out;
    });
    std::uint32_t zstdNode = 0;
    while (file.storedBytes(zstdNode, Channel::Scalar).empty()) ++zstdNode;
    EXPECT_THROW(broken.decode(zstdNode, Channel::Scalar), brick::StoreError);

    // A damaged or truncated skeleton is refused like a damaged file.
    auto bad = skeleton;
    bad[sizeof(brick::FileHeader) + 40] ^= std::byte{1};
    const auto fetchNothing = [](std::uint32_t, Channel) { return std::vector<std::byte>{}; };
    EXPECT_THROW(brick::BrickStoreReader(bad, fetchNothing), brick::StoreError);
    auto shortSkeleton = skeleton;
    shortSkeleton.pop_back();
    EXPECT_THROW(brick::BrickStoreReader(shortSkeleton, fetchNothing), brick::StoreError);
    EXPECT_THROW(brick::BrickStoreReader(skeleton, nullptr), brick::StoreError);
}

TEST_F(OctreeTest, ReaderRefusesTruncatedAndForeignFiles) {
    test::MemoryVolume vol(makeInfo({20, 20, 20}, ScalarType::UInt8), [](int x, int, int) { return x; });
    const auto store = dir_ / "t.lbx";
    octree::buildOctree(vol, nullptr, store, {});
    const auto size = std::filesystem::file_size(store);
    std::filesystem::resize_file(store, size - 1);
    EXPECT_THROW(brick::BrickStoreReader{store}, brick::StoreError);
    std::ofstream(dir_ / "x.lbx") << "not a store at all, just some text that is long enough to be read";
    EXPECT_THROW(brick::BrickStoreReader{dir_ / "x.lbx"}, brick::StoreError);
    EXPECT_THROW(brick::BrickStoreReader{dir_ / "missing.lbx"}, brick::StoreError);
}

TEST_F(OctreeTest, OutputIsDeterministicAcrossThreadCounts) {
    test::MemoryVolume vol(makeInfo({90, 70, 66}, ScalarType::Int16),
                           [](int x, int y, int z) { return (x * x + y * 3 + z * z) % 1500; });
    octree::OctreeBuildOptions one, many;
    one.threads = 1;
    many.threads = 4;
    octree::buildOctree(vol, nullptr, dir_ / "a.lbx", one);
    octree::buildOctree(vol, nullptr, dir_ / "b.lbx", many);
    std::ifstream a(dir_ / "a.lbx", std::ios::binary), b(dir_ / "b.lbx", std::ios::binary);
    const std::string sa((std::istreambuf_iterator<char>(a)), {}), sb((std::istreambuf_iterator<char>(b)), {});
    EXPECT_EQ(sa.size(), sb.size());
    EXPECT_TRUE(sa == sb);
}

TEST_F(OctreeTest, RefusesAMemoryLimitBelowOneSlab) {
    test::MemoryVolume vol(makeInfo({200, 200, 40}, ScalarType::Int16), [](int, int, int) { return 1; });
    octree::OctreeBuildOptions opt;
    opt.memoryLimit = 1 << 20;
    EXPECT_THROW(octree::buildOctree(vol, nullptr, dir_ / "m.lbx", opt), volume::InputError);
    EXPECT_FALSE(std::filesystem::exists(dir_ / "m.lbx"));
    for (const auto& e : std::filesystem::directory_iterator(dir_))
        EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << "temporary left behind";
}

}  // namespace
