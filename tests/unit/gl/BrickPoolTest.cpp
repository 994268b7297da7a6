/// @brief The brick pool: uploads read back by texelFetch, seamless trilinear across bricks.
#include "GlTestShaders.h"
#include "MemoryVolume.h"
#include "TestData.h"
#include "gl/BrickPool.h"
#include "gl/ComputeProgram.h"
#include "gl/GlError.h"
#include "gl/HeadlessEglPlatform.h"
#include "lightbox/brick/BrickStoreReader.h"
#include "octree/OctreeBuilder.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <random>

using namespace lightbox;
using brick::Channel;
using brick::ScalarType;

namespace {

/// Normalised 16-bit texels decode to stored * (1 + e) with |e| near float epsilon; rounding the
/// decode must give the stored integer back exactly, and the float itself lies this close.
constexpr double kNormalisedDecodeTolerance = 0.02;
/// GPUs filter with a fixed-point sub-texel weight; 8 bits is the minimum D3D and Vulkan
/// implementations provide (NVIDIA uses 8, llvmpipe more). A weight off by 2^-9 on each of three
/// axes moves the result by at most 3 * 2^-9 of the spread of the 8 corner samples.
constexpr double kWeightErrorPerAxis = 1.0 / 512.0;
/// Float rounding of the interpolation and of the normalised decode, relative to |value| + 1.
constexpr double kTrilinearFloatTolerance = 2e-4;

volume::VolumeInfo makeInfo(brick::Index3 dims, ScalarType type) {
    volume::VolumeInfo info;
    info.geometry.dims = dims;
    info.geometry.spacing = {0.8, 0.9, 1.5};
    info.geometry.origin = {-20, 10, 5};
    info.scalarType = type;
    info.rescaleSlope = 1.0;
    info.rescaleIntercept = type == ScalarType::Int16 ? -1024.0 : 0.0;
    info.sourceFormat = "memory";
    return info;
}

/// Values that make any layout mistake visible: a hash of (x, y, z) over the type's full range.
double hashedValue(ScalarType t, int x, int y, int z) {
    std::uint32_t h = static_cast<std::uint32_t>(x) * 73856093u ^
                      static_cast<std::uint32_t>(y) * 19349663u ^
                      static_cast<std::uint32_t>(z) * 83492791u;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    switch (t) {
        case ScalarType::UInt8:
            return h & 0xffu;
        case ScalarType::UInt16:
            return h & 0xffffu;
        case ScalarType::Int16:
            return static_cast<double>(h & 0xffffu) - 32768.0;
        case ScalarType::Float32:
            return (static_cast<double>(h & 0xfffffu) - 524288.0) * 0.013;
    }
    return 0;
}

class BrickPoolTest : public ::testing::Test {
protected:
    void SetUp() override { dir_ = test::scratchDir("glpool"); }
    void TearDown() override { std::filesystem::remove_all(dir_); }

    std::filesystem::path build(test::MemoryVolume& vol, test::MemoryLabels* labels, bool gradients,
                                const std::string& name) {
        octree::OctreeBuildOptions opt;
        opt.brickSize = 32;
        opt.gradients = gradients;
        opt.threads = 2;
        const auto path = dir_ / name;
        octree::buildOctree(vol, labels, path, opt);
        return path;
    }

    gl::HeadlessEglPlatform platform_;
    std::filesystem::path dir_;
};

/// Reads one slot back through pool_fetch.comp.
struct SlotReadback {
    std::vector<float> scalar;
    std::vector<float> gradient;  // 4 per sample
    std::vector<std::uint32_t> labels;
};

SlotReadback readSlot(const gl::BrickPool& pool, const gl::ComputeProgram& fetch, int slot,
                      bool gradient, bool labels) {
    const auto n = static_cast<std::size_t>(pool.brickEdge()) * pool.brickEdge() * pool.brickEdge();
    gl::Buffer scalarOut(n * 4), gradientOut(n * 16), labelOut(n * 4);
    pool.bind();
    scalarOut.bindBase(GL_SHADER_STORAGE_BUFFER, 1);
    gradientOut.bindBase(GL_SHADER_STORAGE_BUFFER, 2);
    labelOut.bindBase(GL_SHADER_STORAGE_BUFFER, 3);
    fetch.set("slot", slot);
    fetch.set("channels", (gradient ? 1 : 0) | (labels ? 2 : 0));
    fetch.dispatchCovering({pool.brickEdge(), pool.brickEdge(), pool.brickEdge()});
    SlotReadback r;
    r.scalar.resize(n);
    scalarOut.read(0, std::as_writable_bytes(std::span(r.scalar)));
    if (gradient) {
        r.gradient.resize(4 * n);
        gradientOut.read(0, std::as_writable_bytes(std::span(r.gradient)));
    }
    if (labels) {
        r.labels.resize(n);
        labelOut.read(0, std::as_writable_bytes(std::span(r.labels)));
    }
    return r;
}

double storedSample(ScalarType t, const std::vector<std::byte>& blob, std::size_t i) {
    switch (t) {
        case ScalarType::UInt8:
            return static_cast<double>(std::to_integer<std::uint8_t>(blob[i]));
        case ScalarType::Int16: {
            std::int16_t v;
            std::memcpy(&v, blob.data() + 2 * i, 2);
            return v;
        }
        case ScalarType::UInt16: {
            std::uint16_t v;
            std::memcpy(&v, blob.data() + 2 * i, 2);
            return v;
        }
        case ScalarType::Float32: {
            float v;
            std::memcpy(&v, blob.data() + 4 * i, 4);
            return v;
        }
    }
    return 0;
}

}  // namespace

TEST_F(BrickPoolTest, EveryUploadedBrickReadsBackAsItsDecodedBlob) {
    const auto lib = test::glTestLibrary();
    const gl::ComputeProgram fetch(lib, "pool_fetch.comp");
    for (ScalarType type :
         {ScalarType::UInt8, ScalarType::Int16, ScalarType::UInt16, ScalarType::Float32}) {
        SCOPED_TRACE(std::string(brick::scalarTypeName(type)));
        // 70x40x33 at B = 32: 3x2x2 bricks, then 2x1x1, then the root: 15 nodes, partial edges.
        test::MemoryVolume vol(makeInfo({70, 40, 33}, type),
                               [&](int x, int y, int z) { return hashedValue(type, x, y, z); });
        // Gradients and labels ride along once, on the 16-bit CT-like type.
        const bool extras = type == ScalarType::Int16;
        test::MemoryLabels labels(
            vol.info().geometry,
            [](int x, int y, int z) { return static_cast<std::uint16_t>((x / 5 + y / 7 + z) % 9); },
            {{1, {"one", {255, 0, 0}}}});
        brick::BrickStoreReader reader(
            build(vol, extras ? &labels : nullptr, extras,
                  "pool-" + std::string(brick::scalarTypeName(type)) + ".lbx"));
        ASSERT_EQ(reader.nodes().size(), 15u);

        gl::BrickPoolOptions opt;
        opt.slotGrid = {4, 2, 2};
        opt.gradient = extras;
        opt.labels = extras;
        gl::BrickPool pool(reader.metadata(), opt);
        EXPECT_EQ(pool.brickEdge(), 34);
        EXPECT_EQ(pool.header().atlasSize.x, 4 * 34);
        // Nodes go into slots in reverse so that slot and node index differ.
        std::vector<int> slotOf(reader.nodes().size());
        for (std::size_t k = 0; k < reader.nodes().size(); ++k) {
            const auto node = static_cast<std::uint32_t>(reader.nodes().size() - 1 - k);
            const auto slot = pool.allocate();
            ASSERT_TRUE(slot.has_value());
            pool.upload(*slot, reader, node);
            slotOf[node] = *slot;
        }
        for (std::uint32_t node = 0; node < reader.nodes().size(); ++node) {
            SCOPED_TRACE("node " + std::to_string(node));
            const int slot = slotOf[node];
            const auto& rec = reader.nodes()[node];
            const auto& info = pool.brickInfo(slot);
            EXPECT_EQ(info.atlasOrigin.w, static_cast<int>(node));
            EXPECT_EQ(info.brick.w, rec.level);
            EXPECT_EQ(info.brick.x, static_cast<int>(rec.brick[0]));
            EXPECT_EQ(info.range.y, static_cast<float>(rec.maxValue));

            const auto got = readSlot(pool, fetch, slot, extras, extras);
            const auto blob = reader.decode(node, Channel::Scalar);
            int mismatches = 0;
            for (std::size_t i = 0; i < got.scalar.size(); ++i) {
                const double expected = storedSample(type, blob, i);
                const double g = got.scalar[i];
                if (type == ScalarType::Float32)
                    mismatches += g != expected;
                else
                    mismatches += std::abs(g - expected) > kNormalisedDecodeTolerance ||
                                  std::nearbyint(g) != expected;
            }
            EXPECT_EQ(mismatches, 0);
            if (!extras) continue;
            const auto grad = reader.decode(node, Channel::Gradient);
            const auto lab = reader.decode(node, Channel::Label);
            int gradMismatches = 0, labelMismatches = 0;
            for (std::size_t i = 0; i < got.scalar.size(); ++i) {
                for (int c = 0; c < 4; ++c) {
                    const auto b = static_cast<std::int8_t>(std::to_integer<int>(grad[4 * i + c]));
                    // GL's snorm8 decode: max(b / 127, -1).
                    const double expected = std::max(b / 127.0, -1.0);
                    gradMismatches += std::abs(got.gradient[4 * i + c] - expected) > 1e-6;
                }
                std::uint16_t l;
                std::memcpy(&l, lab.data() + 2 * i, 2);
                labelMismatches += got.labels[i] != l;
            }
            EXPECT_EQ(gradMismatches, 0);
            EXPECT_EQ(labelMismatches, 0);
        }
    }
}

TEST_F(BrickPoolTest, TrilinearSamplesAcrossASharedFaceMatchTheCpuReference) {
    const auto lib = test::glTestLibrary();
    const gl::ComputeProgram probe(lib, "pool_probe.comp");
    for (ScalarType type : {ScalarType::Float32, ScalarType::Int16}) {
        SCOPED_TRACE(std::string(brick::scalarTypeName(type)));
        // 64x32x32 at B = 32: two level-0 bricks meeting at the face between voxels 31 and 32.
        const auto f = [&](int x, int y, int z) {
            const double v =
                400 * std::sin(0.21 * x + 0.05 * z) + 300 * std::cos(0.17 * y) + 9.0 * z - 2.0 * x;
            return type == ScalarType::Int16 ? std::round(v) : v;
        };
        test::MemoryVolume vol(makeInfo({64, 32, 32}, type), f);
        brick::BrickStoreReader reader(build(
            vol, nullptr, false, "face-" + std::string(brick::scalarTypeName(type)) + ".lbx"));
        const auto left = reader.findNode(0, 0, 0, 0), right = reader.findNode(0, 1, 0, 0);
        ASSERT_TRUE(left && right);
        gl::BrickPool pool(reader.metadata(), {});
        // Slots far apart in the atlas: a sample leaking out of its slot would read garbage.
        for (int i = 0; i < 5; ++i) pool.allocate();
        const int leftSlot = *pool.allocate();
        for (int i = 0; i < 20; ++i) pool.allocate();
        const int rightSlot = *pool.allocate();
        pool.upload(leftSlot, reader, *left);
        pool.upload(rightSlot, reader, *right);

        // Level-0 voxel coordinates v (centres at integers) and the brick that samples them.
        struct Probe {
            std::array<double, 3> v;
            int brick;
        };
        std::vector<Probe> probes;
        std::mt19937 rng(42);
        std::uniform_real_distribution<double> face(31.0, 32.0), yz(0.0, 31.0);
        for (int i = 0; i < 2000; ++i) {
            // The same point straddling the face, sampled from both sides.
            const std::array<double, 3> v{face(rng), yz(rng), yz(rng)};
            probes.push_back({v, 0});
            probes.push_back({v, 1});
        }
        std::uniform_real_distribution<double> inLeft(0.0, 32.0), inRight(31.0, 63.0);
        for (int i = 0; i < 1000; ++i) {
            probes.push_back({{inLeft(rng), yz(rng), yz(rng)}, 0});
            probes.push_back({{inRight(rng), yz(rng), yz(rng)}, 1});
        }
        // Exactly on voxel centres and on the face itself.
        probes.push_back({{31.0, 7.0, 9.0}, 0});
        probes.push_back({{32.0, 7.0, 9.0}, 1});
        probes.push_back({{31.5, 0.0, 31.0}, 0});
        probes.push_back({{31.5, 0.0, 31.0}, 1});

        std::vector<float> gpuIn;
        for (const auto& p : probes) {
            // Brick sample coordinate: voxel v of brick b is sample v - b * B + 1.
            gpuIn.push_back(static_cast<float>(p.v[0] - 32.0 * p.brick + 1.0));
            gpuIn.push_back(static_cast<float>(p.v[1] + 1.0));
            gpuIn.push_back(static_cast<float>(p.v[2] + 1.0));
            gpuIn.push_back(static_cast<float>(p.brick == 0 ? leftSlot : rightSlot));
        }
        gl::Buffer in(gpuIn.size() * 4, gpuIn.data()), out(probes.size() * 4);
        pool.bind();
        in.bindBase(GL_SHADER_STORAGE_BUFFER, 1);
        out.bindBase(GL_SHADER_STORAGE_BUFFER, 2);
        probe.set("probeCount", static_cast<int>(probes.size()));
        probe.dispatchCovering({static_cast<int>(probes.size()), 1, 1});
        std::vector<float> got(probes.size());
        out.read(0, std::as_writable_bytes(std::span(got)));

        double worstRatio = 0;
        for (std::size_t i = 0; i < probes.size(); ++i) {
            // The CPU reference interpolates the source volume's own values in double,
            // at the coordinates the GPU received (rounded to float).
            const std::array<double, 3> v{gpuIn[4 * i] - 1.0 + 32.0 * probes[i].brick,
                                          gpuIn[4 * i + 1] - 1.0, gpuIn[4 * i + 2] - 1.0};
            std::array<int, 3> c0{};
            std::array<double, 3> t{};
            for (int a = 0; a < 3; ++a) {
                c0[a] = std::min(static_cast<int>(std::floor(v[a])),
                                 static_cast<int>(vol.info().geometry.dims[a]) - 2);
                t[a] = v[a] - c0[a];
            }
            double ref = 0, lo = 1e300, hi = -1e300;
            for (int k = 0; k < 8; ++k) {
                const int dx = k & 1, dy = k >> 1 & 1, dz = k >> 2;
                const double s = vol.at(c0[0] + dx, c0[1] + dy, c0[2] + dz);
                ref += s * (dx ? t[0] : 1 - t[0]) * (dy ? t[1] : 1 - t[1]) * (dz ? t[2] : 1 - t[2]);
                lo = std::min(lo, s);
                hi = std::max(hi, s);
            }
            const double tol = 3 * kWeightErrorPerAxis * (hi - lo) +
                               kTrilinearFloatTolerance * (std::abs(ref) + 1);
            ASSERT_NEAR(got[i], ref, tol) << "probe " << i << " brick " << probes[i].brick << " at "
                                          << v[0] << "," << v[1] << "," << v[2];
            worstRatio = std::max(worstRatio, std::abs(got[i] - ref) / tol);
        }
        RecordProperty("worst_error_over_tolerance_" + std::string(brick::scalarTypeName(type)),
                       std::to_string(worstRatio));
    }
}

TEST_F(BrickPoolTest, UploadingANewBrickResetsItsSlotsCellBoxesToEveryCell) {
    test::MemoryVolume vol(makeInfo({40, 36, 34}, ScalarType::Int16),
                           [](int x, int y, int z) { return x + y - z; });
    test::MemoryLabels labels(vol.info().geometry, [](int x, int, int) { return std::uint16_t(x % 3); },
                              {{1, {"a", {1, 2, 3}}}});
    brick::BrickStoreReader reader(build(vol, &labels, false, "cell-box-reset.lbx"));
    // Every cell, 8 per edge at B = 32: per octant, cells 0-3 or 4-7 on each axis.
    const auto packed = [](std::array<int, 3> lo, std::array<int, 3> hi) {
        return lo[0] | lo[1] << 4 | lo[2] << 8 | hi[0] << 12 | hi[1] << 16 | hi[2] << 20;
    };
    std::array<std::int32_t, 8> every{};
    for (int o = 0; o < 8; ++o) {
        std::array<int, 3> lo{}, hi{};
        for (int a = 0; a < 3; ++a) {
            lo[std::size_t(a)] = (o >> a & 1) ? 4 : 0;
            hi[std::size_t(a)] = lo[std::size_t(a)] + 3;
        }
        every[std::size_t(o)] = packed(lo, hi);
    }
    const auto boxesOf = [](const gl::BrickPool& pool, int slot) {
        std::array<std::int32_t, 8> b{};
        for (int o = 0; o < 8; ++o) b[std::size_t(o)] = pool.packedCellBox(slot, o);
        return b;
    };
    const std::int32_t none = gl::layout::LB_NO_VISIBLE_CELL;
    const auto node = reader.findNode(0, 0, 0, 0);
    ASSERT_TRUE(node);
    // Label mode uploads the label channel alone: it must reset the box as a scalar upload does.
    for (const brick::Channel c : {brick::Channel::Scalar, brick::Channel::Label}) {
        SCOPED_TRACE(c == brick::Channel::Label ? "label upload" : "scalar upload");
        gl::BrickPoolOptions opt;
        opt.labels = true;
        gl::BrickPool pool(reader.metadata(), opt);
        const int slot = *pool.allocate();
        EXPECT_EQ(boxesOf(pool, slot), every);
        // One box for the brick is cut to each octant: cell (2, 3, 4) lies in octant 4 (upper z).
        loader::CellBox one;
        one.empty = false;
        one.lo = one.hi = {2, 3, 4};
        pool.setVisibleCellBox(slot, one);
        EXPECT_EQ(boxesOf(pool, slot),
                  (std::array<std::int32_t, 8>{none, none, none, none, packed({2, 3, 4}, {2, 3, 4}),
                                               none, none, none}));
        // Cells 3-4 on x straddle the octant planes: one half each.
        one.lo = {3, 0, 0};
        one.hi = {4, 1, 1};
        pool.setVisibleCellBox(slot, one);
        EXPECT_EQ(boxesOf(pool, slot),
                  (std::array<std::int32_t, 8>{packed({3, 0, 0}, {3, 1, 1}),
                                               packed({4, 0, 0}, {4, 1, 1}), none, none, none,
                                               none, none, none}));
        pool.setVisibleCellBox(slot, loader::CellBox{});  // empty
        EXPECT_EQ(boxesOf(pool, slot), (std::array<std::int32_t, 8>{none, none, none, none, none,
                                                                    none, none, none}));
        pool.uploadChannel(slot, c, reader.decode(*node, c));  // a new brick in the slot
        EXPECT_EQ(boxesOf(pool, slot), every);
        loader::CellBox outside;
        outside.empty = false;
        outside.hi = {8, 0, 0};
        EXPECT_THROW(pool.setVisibleCellBox(slot, outside), gl::GlError);
        // Per octant, a box must stay inside its octant.
        loader::OctantCellBoxes crossing = loader::octantCellBoxes(loader::CellBox{}, pool.cellLayout());
        crossing[0].empty = false;
        crossing[0].hi = {4, 0, 0};
        EXPECT_THROW(pool.setVisibleCellBoxes(slot, crossing), gl::GlError);
        EXPECT_THROW((void)pool.packedCellBox(slot, 8), gl::GlError);
    }
}

TEST_F(BrickPoolTest, LabelsAreSampledNearestNeighbourAcrossBricks) {
    const auto lib = test::glTestLibrary();
    const gl::ComputeProgram probe(lib, "pool_label_probe.comp");
    test::MemoryVolume vol(makeInfo({64, 40, 20}, ScalarType::UInt8),
                           [](int x, int y, int z) { return x; });
    const auto labelOf = [](int x, int y, int z) {
        return static_cast<std::uint16_t>((x * 3 + y * 5 + z * 7) % 11 + (x >= 32 ? 100 : 0));
    };
    test::MemoryLabels labels(vol.info().geometry, labelOf, {{1, {"a", {1, 2, 3}}}});
    brick::BrickStoreReader reader(build(vol, &labels, false, "labels.lbx"));
    gl::BrickPoolOptions opt;
    opt.labels = true;
    opt.slotGrid = {2, 2, 2};
    gl::BrickPool pool(reader.metadata(), opt);
    // Level 0 is 2x2x1 bricks; each gets a slot.
    std::map<std::array<int, 3>, int> slotOf;
    for (std::uint32_t bx = 0; bx < 2; ++bx)
        for (std::uint32_t by = 0; by < 2; ++by) {
            const auto node = reader.findNode(0, bx, by, 0);
            ASSERT_TRUE(node);
            const int slot = *pool.allocate();
            pool.upload(slot, reader, *node);
            slotOf[{static_cast<int>(bx), static_cast<int>(by), 0}] = slot;
        }
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> ux(-0.49, 63.49), uy(-0.49, 39.49), uz(-0.49, 19.49);
    std::vector<float> in;
    std::vector<std::uint16_t> expected;
    while (expected.size() < 4000) {
        const std::array<double, 3> v{ux(rng), uy(rng), uz(rng)};
        // Skip points within float rounding of a half-voxel boundary: either answer is right.
        bool ambiguous = false;
        for (double c : v) ambiguous |= std::abs(c - std::floor(c) - 0.5) < 1e-3;
        if (ambiguous) continue;
        // Any brick whose sample range covers the point may answer, its neighbour via the apron.
        std::array<int, 3> b{};
        for (int a = 0; a < 2; ++a) {
            const int own = std::clamp(static_cast<int>(std::floor(v[a] / 32)), 0, 1);
            const bool nearFace = std::abs(v[a] - 31.5) < 1.0;
            b[a] = nearFace && (rng() & 1) ? 1 - own : own;
        }
        const auto vi = [&](int a) { return static_cast<int>(std::floor(v[a] + 0.5)); };
        expected.push_back(labelOf(vi(0), vi(1), vi(2)));
        in.push_back(static_cast<float>(v[0] - 32.0 * b[0] + 1.0));
        in.push_back(static_cast<float>(v[1] - 32.0 * b[1] + 1.0));
        in.push_back(static_cast<float>(v[2] + 1.0));
        in.push_back(static_cast<float>(slotOf[{b[0], b[1], 0}]));
    }
    gl::Buffer inBuf(in.size() * 4, in.data()), outBuf(expected.size() * 4);
    pool.bind();
    inBuf.bindBase(GL_SHADER_STORAGE_BUFFER, 1);
    outBuf.bindBase(GL_SHADER_STORAGE_BUFFER, 2);
    probe.set("probeCount", static_cast<int>(expected.size()));
    probe.dispatchCovering({static_cast<int>(expected.size()), 1, 1});
    std::vector<std::uint32_t> got(expected.size());
    outBuf.read(0, std::as_writable_bytes(std::span(got)));
    int mismatches = 0;
    for (std::size_t i = 0; i < got.size(); ++i) mismatches += got[i] != expected[i];
    EXPECT_EQ(mismatches, 0);
}

TEST_F(BrickPoolTest, SlotsAreAllocatedReleasedAndBounded) {
    test::MemoryVolume vol(makeInfo({20, 20, 20}, ScalarType::UInt8),
                           [](int x, int y, int z) { return x + y + z; });
    brick::BrickStoreReader reader(build(vol, nullptr, false, "slots.lbx"));
    gl::BrickPoolOptions opt;
    opt.slotGrid = {3, 2, 1};
    gl::BrickPool pool(reader.metadata(), opt);
    EXPECT_EQ(pool.capacity(), 6);
    std::vector<int> slots;
    while (auto s = pool.allocate()) slots.push_back(*s);
    EXPECT_EQ(slots, (std::vector<int>{0, 1, 2, 3, 4, 5}));
    EXPECT_EQ(pool.freeSlotCount(), 0);
    EXPECT_EQ(pool.slotOrigin(4), (std::array<int, 3>{34, 34, 0}));
    pool.upload(4, reader, 0);
    EXPECT_EQ(pool.brickInfo(4).atlasOrigin.w, 0);
    pool.release(4);
    EXPECT_EQ(pool.brickInfo(4).atlasOrigin.w, gl::layout::LB_FREE_SLOT);
    EXPECT_THROW(pool.release(4), gl::GlError);
    EXPECT_EQ(pool.allocate(), std::optional<int>(4));
    EXPECT_THROW(pool.slotOrigin(6), gl::GlError);
    EXPECT_THROW(pool.upload(0, reader, 99), gl::GlError);
    // A store without gradients cannot fill a gradient atlas.
    gl::BrickPoolOptions grad;
    grad.gradient = true;
    EXPECT_THROW(gl::BrickPool(reader.metadata(), grad), gl::GlError);
    // Beyond GL_MAX_3D_TEXTURE_SIZE: refused with the limit named, not a GL error later.
    gl::BrickPoolOptions huge;
    huge.slotGrid = {platform_.capabilities().max3DTextureSize / 34 + 1, 1, 1};
    try {
        gl::BrickPool tooBig(reader.metadata(), huge);
        FAIL();
    } catch (const gl::GlError& e) {
        EXPECT_NE(std::string(e.what()).find("GL_MAX_3D_TEXTURE_SIZE"), std::string::npos);
    }
    // Atlas texels, the 64-byte header, then per slot a 48-byte info record and 8 octants'
    // cell boxes.
    EXPECT_EQ(pool.gpuBytes(), 3u * 34 * 2 * 34 * 34 + 64 + 6 * 48 + 6 * 8 * 4);
}

TEST_F(BrickPoolTest, BudgetSizedPoolsFitTheirBudgetWithTheMostSlots) {
    test::MemoryVolume vol(makeInfo({40, 40, 40}, ScalarType::Int16),
                           [](int x, int y, int z) { return x - y + z; });
    brick::BrickStoreReader reader(build(vol, nullptr, true, "budget.lbx"));
    const auto& m = reader.metadata();
    // int16 + gradient: 34^3 * (2 + 4) bytes per slot, plus its 48-byte info record and its
    // 8 octants' 4-byte visible-cell boxes.
    const std::uint64_t perSlot = 34ull * 34 * 34 * 6;
    EXPECT_EQ(gl::bytesPerSlot(m, true, false), perSlot);
    const int maxSize = platform_.capabilities().max3DTextureSize;
    const int perAxis = maxSize / 34;
    for (std::uint64_t slots : {1ull, 7ull, 61ull, 119ull, 1000ull}) {
        const std::uint64_t budget = slots * (perSlot + 48 + 8 * 4) + 64 + 1000;
        const auto grid = gl::slotGridForBudget(m, true, false, budget, maxSize);
        const std::uint64_t count = static_cast<std::uint64_t>(grid[0]) * grid[1] * grid[2];
        // The best count any grid within the texture limit reaches, by brute force over all.
        std::uint64_t best = 0;
        for (int x = 1; x <= perAxis; ++x)
            for (int y = 1; y <= perAxis; ++y)
                for (int z = 1; z <= perAxis; ++z) {
                    const std::uint64_t c = static_cast<std::uint64_t>(x) * y * z;
                    if (c <= slots) best = std::max(best, c);
                }
        EXPECT_EQ(count, best) << slots;
        for (int a = 0; a < 3; ++a) EXPECT_LE(grid[a], perAxis);
        if (slots > 200) continue;  // keep the GPU allocations of the test small
        gl::BrickPoolOptions opt;
        opt.slotGrid = grid;
        opt.gradient = true;
        gl::BrickPool pool(m, opt);
        EXPECT_LE(pool.gpuBytes(), budget);
        EXPECT_EQ(static_cast<std::uint64_t>(pool.capacity()), count);
    }
    EXPECT_THROW(gl::slotGridForBudget(m, true, false, perSlot, maxSize), gl::GlError);
}
