/// @brief Working-set selection on the bundled CT (ingested here) against brute-force walks:
/// LOD rule, frustum and clip culling, transparency, budget without holes, channels per mode.
#include "BundledCt.h"
#include "Subprocess.h"
#include "TestData.h"

#include "lightbox/loader/WorkingSetSelector.h"
#include "lightbox/raycast/EndoscopeCamera.h"
#include "lightbox/raycast/LevelOfDetail.h"
#include "lightbox/raycast/RayGeneration.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <memory>
#include <numbers>
#include <optional>
#include <random>
#include <set>

using namespace lightbox;
using namespace lightbox::loader;
using display::Vec3;

namespace {

const std::filesystem::path kConfig = LIGHTBOX_CONFIG_DIR;

class LoaderCt : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir_ = test::scratchDir("loader-ct");
        test::ProcessResult r;
        const auto store = test::ingestBundledCt(dir_, {"--no-gradients"}, r);
        ASSERT_EQ(r.exitCode, 0) << r.err;
        reader_ = std::make_unique<brick::BrickStoreReader>(store);
        display_ = display::loadDisplay(kConfig / "displays/holovizio-96.json");
    }
    static void TearDownTestSuite() {
        reader_.reset();
        std::filesystem::remove_all(dir_);
    }

    /// Model matrix that puts the volume's centre on the screen centre (world origin).
    static display::Mat4 centred() {
        const auto& g = reader_->metadata().geometry;
        const brick::Vec3d c = g.voxelToPatient({0.5 * double(g.dims[0] - 1),
                                                 0.5 * double(g.dims[1] - 1),
                                                 0.5 * double(g.dims[2] - 1)});
        display::Mat4 m;
        m.m[3] = -c[0];
        m.m[7] = -c[1];
        m.m[11] = -c[2];
        return m;
    }

    static display::Scene scene(display::RenderMode mode) {
        display::Scene s;
        s.mode = mode;
        s.model = centred();
        return s;
    }

    static SelectionRequest request(const display::Scene& s) {
        SelectionRequest r;
        r.display = &display_;
        r.scene = &s;
        r.channels = channelsForMode(s.mode, reader_->metadata());
        if (s.mode == display::RenderMode::Dvr)
            r.transferFunction = raycast::loadPreset(kConfig / "presets", "ct-bone");
        return r;
    }

    /// Level-0 voxel range [lo, hi) of a node on each axis, straight from FORMAT.md.
    static void voxelRange(std::uint32_t node, std::array<std::int64_t, 3>& lo,
                           std::array<std::int64_t, 3>& hi) {
        const auto& n = reader_->nodes()[node];
        const auto& g = reader_->metadata().geometry;
        const std::int64_t span = std::int64_t(reader_->metadata().brickSize) << n.level;
        for (int a = 0; a < 3; ++a) {
            lo[a] = n.brick[a] * span;
            hi[a] = std::min<std::int64_t>(lo[a] + span, g.dims[a]);
        }
    }

    /// World points on a k^3 grid spanning the node's cells (level-0 cell faces).
    static std::vector<Vec3> gridPoints(std::uint32_t node, const display::Mat4& model, int k) {
        std::array<std::int64_t, 3> lo{}, hi{};
        voxelRange(node, lo, hi);
        const auto& g = reader_->metadata().geometry;
        std::vector<Vec3> pts;
        for (int z = 0; z < k; ++z)
            for (int y = 0; y < k; ++y)
                for (int x = 0; x < k; ++x) {
                    const std::array<int, 3> t{x, y, z};
                    brick::Vec3d ijk{};
                    for (int a = 0; a < 3; ++a)
                        ijk[a] = double(lo[a]) - 0.5 + double(hi[a] - lo[a]) * t[a] / (k - 1);
                    const auto p = g.voxelToPatient(ijk);
                    pts.push_back(model.transformPoint({p[0], p[1], p[2]}));
                }
        return pts;
    }

    /// Longest edge of a voxel of the node's level (the model here is a translation).
    static double levelVoxelMm(int level) {
        const auto g = reader_->layout().levelGeometry(reader_->metadata().geometry, level);
        return std::max({g.spacing[0], g.spacing[1], g.spacing[2]});
    }

    static std::vector<int> allProjectors() {
        std::vector<int> all;
        for (int p = 0; p < display_.imageCount(); ++p) all.push_back(p);
        return all;
    }

    /// Brute force through Agus et al. 2008 eq. 1-2: every grid point of the node is beyond the
    /// depth clip, below the clip plane y >= clipY (when given), or projects outside the
    /// image of every listed projector.
    static bool unseen(std::uint32_t node, const display::Mat4& model,
                       const std::vector<int>& projectors,
                       std::optional<double> clipY = std::nullopt) {
        const auto& lf = display_.lightField;
        for (const Vec3& p : gridPoints(node, model, 5)) {
            if (std::abs(p.z) > lf.depthRangeMm || (clipY && p.y < *clipY)) continue;
            for (int t : projectors) {
                const auto h = raycast::mcopProject(lf, t, p);
                if (std::abs(h.hx) <= 1 && std::abs(h.hy) <= 1) return false;
            }
        }
        return true;
    }

    static inline std::filesystem::path dir_;
    static inline std::unique_ptr<brick::BrickStoreReader> reader_;
    static inline display::DisplayModel display_;
};

std::uint64_t nodeBytesOf(const brick::BrickStoreReader& r, brick::Channel c) {
    return r.nodes()[0].channels[std::size_t(c)].rawSize;  // decoded size, from the store
}

}  // namespace

TEST_F(LoaderCt, LightFieldWorkingSetIsFarSmallerThanFullResolution) {
    for (auto mode : {display::RenderMode::Mip, display::RenderMode::Dvr}) {
        const display::Scene s = scene(mode);
        const WorkingSet ws = selectWorkingSet(*reader_, request(s));
        std::int64_t stored0 = 0;
        for (const auto& n : reader_->nodes()) stored0 += n.level == 0;
        const std::uint64_t perNode = nodeBytesOf(*reader_, brick::Channel::Scalar);
        EXPECT_EQ(ws.fullResolutionBytes[0], std::uint64_t(stored0) * perNode);
        EXPECT_EQ(ws.residentBytes[0], ws.resident.size() * perNode);
        const double ratio = double(ws.totalResident()) / double(ws.totalFullResolution());
        std::printf("[ loader ] holovizio-96 %s: %zu resident nodes, %.1f MiB of %.1f MiB "
                    "at full resolution (ratio %.4f), %zu leaves\n",
                    std::string(display::renderModeName(mode)).c_str(), ws.resident.size(),
                    ws.totalResident() / 1048576.0, ws.totalFullResolution() / 1048576.0, ratio,
                    ws.leaves.size());
        // s(z) >= s0 = 1.25 mm everywhere, coarser than the CT's 0.78 mm voxels: level 0 is
        // never wanted, and with the depth growth most of the volume sits at levels 1-2.
        // Level 0 is wanted only within ~54 mm of the screen (eq. 3 reaches the 2 mm depth
        // of a level-1 voxel there) and the display's 100 mm depth clip cuts the rest of the
        // CT's 275 mm; DVR also drops the air and soft tissue the bone preset hides.
        EXPECT_LT(ratio, mode == display::RenderMode::Dvr ? 0.4 : 0.65);
        EXPECT_FALSE(ws.budgetLimited);
        int level0 = 0;
        for (const auto& n : ws.resident) level0 += n.level == 0;
        EXPECT_GT(level0, 0);  // s0 = 1.25 mm is finer than a level-1 voxel near the screen
    }
}

TEST_F(LoaderCt, EveryLeafSatisfiesTheLightFieldLodRuleByBruteForce) {
    const auto& lf = display_.lightField;
    // |d s / d z| of eq. 3: bounds how far the grid minimum can sit above the true minimum.
    const double lipschitz = 2 * std::tan(0.5 * lf.beamAngleDeg * std::numbers::pi / 180);
    constexpr int k = 9;
    for (double bias : {0.0, 1.0}) {
        display::Scene s = scene(display::RenderMode::Mip);
        s.quality.lodBias = bias;
        const WorkingSet ws = selectWorkingSet(*reader_, request(s));
        const double scale = std::exp2(bias);
        auto bounds = [&](std::uint32_t node, double& sampledMin, double& halfStep) {
            const auto pts = gridPoints(node, s.model, k);
            sampledMin = std::numeric_limits<double>::infinity();
            double zLo = sampledMin, zHi = -sampledMin;
            for (const Vec3& p : pts) {
                sampledMin = std::min(sampledMin, raycast::lightFieldVoxelSizeMm(lf, p.z));
                zLo = std::min(zLo, p.z);
                zHi = std::max(zHi, p.z);
            }
            halfStep = 0.5 * (zHi - zLo) / (k - 1);
        };
        int wanted = 0;
        for (const auto& leaf : ws.leaves) {
            if (leaf.state == LeafState::Culled) continue;  // beyond the 100 mm depth clip
            ASSERT_EQ(leaf.state, LeafState::Wanted);  // no budget, no value culling in MIP
            const auto& n = reader_->nodes()[leaf.node];
            double smin = 0, half = 0;
            bounds(leaf.node, smin, half);
            // Not coarser than the display anywhere in the box (the grid's minimum is at
            // least the true one, so this must hold), or already the finest level.
            if (n.level > 0) {
                EXPECT_LE(levelVoxelMm(n.level), smin * scale * (1 + 1e-12));
            }
            ++wanted;
        }
        EXPECT_GT(wanted, 8);
        // Every refined node was coarser than the display somewhere in its box: its voxel
        // exceeds the true minimum, which is at least the grid minimum less one half step.
        std::set<std::uint32_t> leaves;
        for (const auto& leaf : ws.leaves) leaves.insert(leaf.node);
        int refined = 0;
        for (const auto& r : ws.resident) {
            if (leaves.count(r.node)) continue;
            double smin = 0, half = 0;
            bounds(r.node, smin, half);
            EXPECT_GT(levelVoxelMm(r.level), (smin - lipschitz * half) * scale)
                << "node " << r.node << " level " << r.level;
            ++refined;
        }
        EXPECT_GT(refined, 0);
        std::printf("[ loader ] lod bias %.0f: %zu resident, %d leaves\n", bias,
                    ws.resident.size(), wanted);
    }
}

TEST_F(LoaderCt, HigherLodBiasSelectsFewerBytes) {
    display::Scene s0 = scene(display::RenderMode::Mip), s1 = s0;
    s1.quality.lodBias = 1;
    const auto a = selectWorkingSet(*reader_, request(s0));
    const auto b = selectWorkingSet(*reader_, request(s1));
    EXPECT_LT(b.totalResident(), a.totalResident());
}

TEST_F(LoaderCt, TransparentTransferFunctionSelectsOnlyTheRoot) {
    const display::Scene s = scene(display::RenderMode::Dvr);
    SelectionRequest r = request(s);
    r.transferFunction = raycast::TransferFunction(
        {{-2000, {1, 1, 1, 0}}, {0, {1, 0, 0, 0}}, {4000, {1, 1, 1, 0}}});
    const WorkingSet ws = selectWorkingSet(*reader_, r);
    ASSERT_EQ(ws.resident.size(), 1u);
    EXPECT_EQ(ws.resident[0].node, reader_->rootIndex());
    ASSERT_EQ(ws.leaves.size(), 1u);
    EXPECT_EQ(ws.leaves[0].state, LeafState::Transparent);
}

TEST_F(LoaderCt, TransparencyCullingDropsOnlyNodesOutsideTheOpaqueRange) {
    const display::Scene s = scene(display::RenderMode::Dvr);
    const SelectionRequest r = request(s);
    double lo = 0, hi = 0;
    r.transferFunction.opaqueRange(lo, hi);
    const WorkingSet ws = selectWorkingSet(*reader_, r);
    const auto& m = reader_->metadata();
    int transparent = 0;
    for (const auto& leaf : ws.leaves) {
        const auto& n = reader_->nodes()[leaf.node];
        // Brute force over the TF: the largest alpha at any value in [min, max] of the node.
        double maxAlpha = 0;
        const double a = m.realValue(n.minValue), b = m.realValue(n.maxValue);
        for (int i = 0; i <= 2000; ++i) maxAlpha = std::max(
            maxAlpha, r.transferFunction.sample(a + (b - a) * i / 2000.0).a);
        if (leaf.state == LeafState::Transparent) {
            EXPECT_EQ(maxAlpha, 0) << "node " << leaf.node;
            ++transparent;
        }
    }
    EXPECT_GT(transparent, 0);  // the bone preset leaves air and soft tissue out
    const auto mip = selectWorkingSet(*reader_, request(scene(display::RenderMode::Mip)));
    EXPECT_LT(ws.totalResident(), mip.totalResident());
}

TEST_F(LoaderCt, TinyBudgetKeepsTheRootAndLeavesNoHole) {
    const display::Scene s = scene(display::RenderMode::Mip);
    const std::uint64_t perNode = nodeBytesOf(*reader_, brick::Channel::Scalar);
    for (std::uint64_t budget : {std::uint64_t(0), 12 * perNode, 40 * perNode}) {
        SelectionRequest r = request(s);
        r.budgetBytes = budget;
        const WorkingSet ws = selectWorkingSet(*reader_, r);
        ASSERT_FALSE(ws.resident.empty());
        EXPECT_EQ(ws.resident[0].node, reader_->rootIndex());
        EXPECT_TRUE(ws.budgetLimited);
        if (budget >= perNode) {
            EXPECT_LE(ws.totalResident(), budget);
        }
        // Parents before children: the set is closed under ancestors.
        std::set<std::uint32_t> resident;
        for (const auto& n : ws.resident) {
            const auto& rec = reader_->nodes()[n.node];
            if (n.node != reader_->rootIndex()) {
                EXPECT_TRUE(resident.count(rec.parent));
            }
            resident.insert(n.node);
        }
        int ancestors = 0;
        for (const auto& leaf : ws.leaves) {
            // Only what no projector sees (or the depth clip removes) may be left out.
            if (!resident.count(leaf.node)) {
                EXPECT_EQ(leaf.state, LeafState::Culled);
                EXPECT_TRUE(unseen(leaf.node, s.model, allProjectors()));
            }
            if (leaf.state == LeafState::Ancestor) {
                ++ancestors;
                EXPECT_LT(leaf.wantedLevel, reader_->nodes()[leaf.node].level);
            }
        }
        EXPECT_GT(ancestors, 0);
        // Brute force: random level-0 voxels each lie in exactly one leaf.
        std::mt19937 rng(7);
        const auto& g = reader_->metadata().geometry;
        std::vector<std::array<std::int64_t, 6>> boxes;
        for (const auto& leaf : ws.leaves) {
            std::array<std::int64_t, 3> lo{}, hi{};
            voxelRange(leaf.node, lo, hi);
            boxes.push_back({lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]});
        }
        for (int i = 0; i < 20000; ++i) {
            std::array<std::int64_t, 3> v{};
            for (int a = 0; a < 3; ++a) v[a] = std::int64_t(rng() % std::uint64_t(g.dims[a]));
            int covering = 0;
            for (const auto& b : boxes)
                covering += v[0] >= b[0] && v[0] < b[3] && v[1] >= b[1] && v[1] < b[4] &&
                            v[2] >= b[2] && v[2] < b[5];
            ASSERT_EQ(covering, 1) << v[0] << "," << v[1] << "," << v[2];
        }
        std::printf("[ loader ] budget %.1f MiB: %zu resident, %d ancestor stand-ins\n",
                    budget / 1048576.0, ws.resident.size(), ancestors);
    }
}

TEST_F(LoaderCt, CulledNodesLieOutsideTheAssignedProjectorsAndClipPlanes) {
    display::Scene s = scene(display::RenderMode::Mip);
    s.clipPlanes.push_back({{0, 1, 0}, 0});  // keep y >= 0 only
    SelectionRequest r = request(s);
    for (int p = 0; p < 8; ++p) r.tiles.push_back(p);  // the leftmost projectors
    const WorkingSet ws = selectWorkingSet(*reader_, r);
    int culled = 0;
    for (const auto& leaf : ws.leaves) {
        if (leaf.state != LeafState::Culled) continue;
        ++culled;
        EXPECT_TRUE(unseen(leaf.node, s.model, r.tiles, 0)) << "node " << leaf.node;
    }
    EXPECT_GT(culled, 0);
    const auto all = selectWorkingSet(*reader_, request(scene(display::RenderMode::Mip)));
    EXPECT_LT(ws.totalResident(), all.totalResident());
    std::printf("[ loader ] 8 projectors, clip y >= 0: %zu resident of %zu, %d culled\n",
                ws.resident.size(), all.resident.size(), culled);
}

TEST_F(LoaderCt, MipAndXrayDoNotRequestGradients) {
    brick::StoreMetadata m = reader_->metadata();
    m.hasGradient = true;
    m.hasLabels = true;
    for (auto mode : {display::RenderMode::Mip, display::RenderMode::Xray}) {
        const ChannelNeeds n = channelsForMode(mode, m);
        EXPECT_TRUE(n.scalar);
        EXPECT_FALSE(n.gradient);
        EXPECT_FALSE(n.label);
    }
    EXPECT_TRUE(channelsForMode(display::RenderMode::Dvr, m).gradient);
    EXPECT_TRUE(channelsForMode(display::RenderMode::Iso, m).gradient);
    const ChannelNeeds labels = channelsForMode(display::RenderMode::Labels, m);
    EXPECT_TRUE(labels.label);
    EXPECT_FALSE(labels.gradient);
    EXPECT_FALSE(labels.scalar);
    m.hasGradient = false;  // a store without the channel is never asked for it
    EXPECT_FALSE(channelsForMode(display::RenderMode::Dvr, m).gradient);

    // Bytes follow the channels: X-ray counts no gradient bytes; DVR with gradients counts
    // 4-byte samples ((B+2)^3 * 4) for each resident node.
    const display::Scene xs = scene(display::RenderMode::Xray);
    const WorkingSet x = selectWorkingSet(*reader_, request(xs));
    EXPECT_EQ(x.residentBytes[1], 0u);
    EXPECT_EQ(x.residentBytes[2], 0u);
    SelectionRequest withGradients = request(xs);
    withGradients.channels.gradient = true;
    const WorkingSet g = selectWorkingSet(*reader_, withGradients);
    const std::uint64_t b = reader_->metadata().brickSize + 2;
    EXPECT_EQ(g.residentBytes[1], g.resident.size() * b * b * b * 4);
}

TEST_F(LoaderCt, PinholeViewFollowsThePixelFootprintAndItsFrustum) {
    const display::DisplayModel mono = display::loadDisplay(kConfig / "displays/mono-256.json");
    display::Scene s = scene(display::RenderMode::Mip);
    display::Camera cam;
    cam.eye = {40, -30, 450};
    cam.lookAt = {40, 0, 0};
    cam.up = {0, 1, 0};
    cam.fovYDeg = 20;
    s.camera = cam;
    SelectionRequest r = request(s);
    r.display = &mono;
    const WorkingSet ws = selectWorkingSet(*reader_, r);

    // Independent camera frame and projection (look-at convention of SCENE.md).
    const Vec3 f = display::normalize(cam.lookAt - cam.eye);
    const Vec3 right = display::normalize(display::cross(f, cam.up));
    const Vec3 up = display::cross(right, f);
    const double tanHalf = std::tan(0.5 * cam.fovYDeg * std::numbers::pi / 180);
    const double aspect = double(mono.mono.width) / mono.mono.height;
    auto footprint = [&](const Vec3& p) {
        return 2 * std::max(0.0, display::dot(p - cam.eye, f)) * tanHalf / mono.mono.height;
    };
    auto seen = [&](const Vec3& p) {
        const Vec3 q = p - cam.eye;
        const double depth = display::dot(q, f);
        return depth > 0 && std::abs(display::dot(q, right)) <= depth * tanHalf * aspect &&
               std::abs(display::dot(q, up)) <= depth * tanHalf;
    };
    // The footprint is linear in depth, so the minimum over a box is at a grid corner.
    auto minFootprint = [&](std::uint32_t node) {
        double m = std::numeric_limits<double>::infinity();
        for (const Vec3& p : gridPoints(node, s.model, 5)) m = std::min(m, footprint(p));
        return m;
    };
    std::set<std::uint32_t> leafNodes;
    int culled = 0, wanted = 0;
    for (const auto& leaf : ws.leaves) {
        leafNodes.insert(leaf.node);
        const int level = reader_->nodes()[leaf.node].level;
        if (leaf.state == LeafState::Culled) {
            ++culled;
            for (const Vec3& p : gridPoints(leaf.node, s.model, 7))
                ASSERT_FALSE(seen(p)) << "culled node " << leaf.node << " is in view";
            continue;
        }
        ASSERT_EQ(leaf.state, LeafState::Wanted);
        ++wanted;
        if (level > 0) {
            EXPECT_LE(levelVoxelMm(level), minFootprint(leaf.node) * (1 + 1e-12));
        }
    }
    for (const auto& n : ws.resident) {
        if (!leafNodes.count(n.node)) {
            EXPECT_GT(levelVoxelMm(n.level), minFootprint(n.node));
        }
    }
    EXPECT_GT(culled, 0);
    EXPECT_GT(wanted, 0);
    std::printf("[ loader ] mono-256 pinhole at 450 mm: %zu resident, %d culled leaves, "
                "%.1f MiB (ratio %.4f)\n", ws.resident.size(), culled,
                ws.totalResident() / 1048576.0,
                double(ws.totalResident()) / double(ws.totalFullResolution()));
}

TEST_F(LoaderCt, NoDisplayRayMeetsACulledNodeOnAnyShippedDisplay) {
    // Brute force for every display model: march real display rays through the volume and
    // look up the leaf at each sample; none may be Culled unless the depth clip removes it.
    const auto& g = reader_->metadata().geometry;
    const display::Mat4 model = centred();
    display::Mat4 voxelToPatient;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c)
            voxelToPatient.m[std::size_t(r * 4 + c)] =
                g.direction[std::size_t(r * 3 + c)] * g.spacing[std::size_t(c)];
        voxelToPatient.m[std::size_t(r * 4 + 3)] = g.origin[std::size_t(r)];
    }
    const display::Mat4 worldToVoxel =
        display::inverseAffine(display::multiply(model, voxelToPatient));
    const std::int64_t B = reader_->metadata().brickSize;
    const std::array<std::int64_t, 3> grid{(g.dims[0] + B - 1) / B, (g.dims[1] + B - 1) / B,
                                           (g.dims[2] + B - 1) / B};
    display::Camera cam;
    cam.eye = {0, 0, 700};
    cam.lookAt = {30, 20, 0};
    cam.fovYDeg = 25;
    for (const char* name : {"holovizio-96", "mono-256", "stereo-1080p", "lenticular-9view",
                             "quilt-45"}) {
        const display::DisplayModel d =
            display::loadDisplay(kConfig / "displays" / (std::string(name) + ".json"));
        display::Scene s = scene(display::RenderMode::Mip);
        s.camera = cam;
        SelectionRequest r = request(s);
        r.display = &d;
        r.tiles = {0};  // one projector, eye or view: the other images are culled away
        if (d.kind == display::DisplayKind::Lenticular) r.tiles.clear();
        const WorkingSet ws = selectWorkingSet(*reader_, r);
        // Leaf of every level-0 brick: leaves partition the volume at brick granularity.
        std::vector<int> owner(std::size_t(grid[0] * grid[1] * grid[2]), -1);
        for (std::size_t i = 0; i < ws.leaves.size(); ++i) {
            std::array<std::int64_t, 3> lo{}, hi{};
            voxelRange(ws.leaves[i].node, lo, hi);
            for (std::int64_t z = lo[2] / B; z < (hi[2] + B - 1) / B; ++z)
                for (std::int64_t y = lo[1] / B; y < (hi[1] + B - 1) / B; ++y)
                    for (std::int64_t x = lo[0] / B; x < (hi[0] + B - 1) / B; ++x) {
                        int& o = owner[std::size_t((z * grid[1] + y) * grid[0] + x)];
                        ASSERT_EQ(o, -1) << name << ": brick in two leaves";
                        o = int(i);
                    }
        }
        for (int o : owner) ASSERT_GE(o, 0) << name << ": hole in the partition";
        const double depthClip = d.kind == display::DisplayKind::LightField
                                     ? d.lightField.depthRangeMm
                                     : std::numeric_limits<double>::infinity();
        long samples = 0;
        const int w = d.imageWidth(), h = d.imageHeight();
        for (int j = 0; j <= 16; ++j)
            for (int i = 0; i <= 16; ++i)
                for (int sub = 0; sub < 3; ++sub) {
                    const int image = d.kind == display::DisplayKind::Lenticular ? 0 : r.tiles[0];
                    const raycast::Ray ray = raycast::displayRay(
                        d, &cam, image, (w - 1) * i / 16.0, (h - 1) * j / 16.0, sub);
                    const double t0 = std::isfinite(ray.tMin) ? ray.tMin : -1500.0;
                    for (double t = t0; t < t0 + 3000; t += 1.0) {
                        const Vec3 p = ray.origin + ray.dir * t;
                        if (std::abs(p.z) > depthClip) continue;
                        const Vec3 v = worldToVoxel.transformPoint(p);
                        const std::array<double, 3> vc{v.x, v.y, v.z};
                        std::array<std::int64_t, 3> b{};
                        bool inside = true;
                        for (int a = 0; a < 3; ++a) {
                            const auto k = std::int64_t(std::floor(vc[std::size_t(a)] + 0.5));
                            inside = inside && k >= 0 && k < g.dims[std::size_t(a)];
                            b[std::size_t(a)] = k / B;
                        }
                        if (!inside) continue;
                        ++samples;
                        const int o = owner[std::size_t((b[2] * grid[1] + b[1]) * grid[0] + b[0])];
                        ASSERT_NE(ws.leaves[std::size_t(o)].state, LeafState::Culled)
                            << name << " ray (" << i << "," << j << ") meets culled node "
                            << ws.leaves[std::size_t(o)].node << " at t " << t;
                    }
                }
        EXPECT_GT(samples, 1000) << name;
        int culled = 0;
        for (const auto& leaf : ws.leaves) culled += leaf.state == LeafState::Culled;
        std::printf("[ loader ] %s: %zu resident, %d culled leaves, ratio %.4f\n", name,
                    ws.resident.size(), culled,
                    double(ws.totalResident()) / double(ws.totalFullResolution()));
    }
}

TEST_F(LoaderCt, NoPixelRayOfAWideDistortedEndoscopeMeetsACulledOrTooCoarseBrick) {
    // The tip at the volume's centre, a 30-degree scope, 140 degrees across, barrel distortion:
    // the round image has no ray at its corners and its rays are no affine function of the
    // pixel, so the corner rays bound nothing. Every pixel's own ray is marched through the
    // volume; no brick it meets may be culled, nor coarser than the display resolves there.
    const auto& g = reader_->metadata().geometry;
    const display::Mat4 model = centred();
    display::Mat4 voxelToPatient;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c)
            voxelToPatient.m[std::size_t(r * 4 + c)] =
                g.direction[std::size_t(r * 3 + c)] * g.spacing[std::size_t(c)];
        voxelToPatient.m[std::size_t(r * 4 + 3)] = g.origin[std::size_t(r)];
    }
    const display::Mat4 worldToVoxel =
        display::inverseAffine(display::multiply(model, voxelToPatient));
    const std::int64_t B = reader_->metadata().brickSize;
    const std::array<std::int64_t, 3> grid{(g.dims[0] + B - 1) / B, (g.dims[1] + B - 1) / B,
                                           (g.dims[2] + B - 1) / B};
    display::DisplayModel d;
    d.name = "endoscope-96";
    d.kind = display::DisplayKind::Endoscope;
    d.endoscope.width = d.endoscope.height = 96;
    display::Camera cam;
    cam.type = display::CameraType::Endoscope;
    cam.eye = {10, -20, 5};
    cam.lookAt = {110, -20, 5};
    cam.up = {0, 0, 1};
    cam.fovDeg = 140;
    cam.viewAngleDeg = 30;
    cam.distortion = {-0.12, 0.01};
    cam.nearMm = 1;
    display::Scene s = scene(display::RenderMode::Mip);
    s.camera = cam;
    SelectionRequest r = request(s);
    r.display = &d;
    const WorkingSet ws = selectWorkingSet(*reader_, r);
    std::vector<int> owner(std::size_t(grid[0] * grid[1] * grid[2]), -1);
    for (std::size_t i = 0; i < ws.leaves.size(); ++i) {
        std::array<std::int64_t, 3> lo{}, hi{};
        voxelRange(ws.leaves[i].node, lo, hi);
        for (std::int64_t z = lo[2] / B; z < (hi[2] + B - 1) / B; ++z)
            for (std::int64_t y = lo[1] / B; y < (hi[1] + B - 1) / B; ++y)
                for (std::int64_t x = lo[0] / B; x < (hi[0] + B - 1) / B; ++x)
                    owner[std::size_t((z * grid[1] + y) * grid[0] + x)] = int(i);
    }
    for (int o : owner) ASSERT_GE(o, 0) << "hole in the partition";
    const raycast::EndoscopeLens lens = raycast::endoscopeLens(cam, 96, 96);
    long rays = 0, samples = 0, widest = 0;
    // The barrel lens widens the view: rays at the rim lie beyond the nominal half angle.
    const double nominalCos = std::cos(0.5 * cam.fovDeg * std::numbers::pi / 180);
    for (int py = 0; py < 96; ++py)
        for (int px = 0; px < 96; ++px) {
            const auto ray = raycast::endoscopeRay(lens, px, py);
            if (!ray) continue;
            ++rays;
            widest += display::dot(ray->dir, lens.view) < nominalCos;
            for (double t = ray->tMin; t < 700; t += 0.5) {
                const Vec3 p = ray->origin + ray->dir * t;
                const Vec3 v = worldToVoxel.transformPoint(p);
                const std::array<double, 3> vc{v.x, v.y, v.z};
                std::array<std::int64_t, 3> b{};
                bool inside = true;
                for (int a = 0; a < 3; ++a) {
                    const auto k = std::int64_t(std::floor(vc[std::size_t(a)] + 0.5));
                    inside = inside && k >= 0 && k < g.dims[std::size_t(a)];
                    b[std::size_t(a)] = k / B;
                }
                if (!inside) continue;
                ++samples;
                const auto& leaf =
                    ws.leaves[std::size_t(owner[std::size_t((b[2] * grid[1] + b[1]) * grid[0] + b[0])])];
                ASSERT_NE(leaf.state, LeafState::Culled)
                    << "pixel (" << px << "," << py << ") meets culled node " << leaf.node
                    << " at t " << t;
                const int level = reader_->nodes()[leaf.node].level;
                if (level > 0) {
                    ASSERT_LE(levelVoxelMm(level),
                              raycast::displayResolutionMm(d, &cam, p) * (1 + 1e-9))
                        << "pixel (" << px << "," << py << ") at t " << t;
                }
            }
        }
    int culled = 0, coarse = 0;
    for (const auto& leaf : ws.leaves) {
        culled += leaf.state == LeafState::Culled;
        coarse += reader_->nodes()[leaf.node].level > 0;
    }
    // Not vacuous: the lens circle's rays, some beyond 70 degrees off the view, a view that culls
    // what lies behind the tip, and a level of detail that coarsens with distance.
    EXPECT_GT(rays, 6000);
    EXPECT_GT(widest, 50);
    EXPECT_GT(samples, 100000);
    EXPECT_GT(culled, 0);
    EXPECT_GT(coarse, 0);
    std::printf("[ loader ] endoscope 140 deg: %ld rays (%ld beyond 70 degrees), "
                "%zu resident, %d culled leaves, ratio %.4f\n", rays, widest, ws.resident.size(),
                culled, double(ws.totalResident()) / double(ws.totalFullResolution()));
}

TEST_F(LoaderCt, BudgetFillIsMaximalAndCoarseLevelsGoFirst) {
    // A far pinhole sees the whole CT (no culling), so every child of a stand-in is needed.
    const display::DisplayModel mono = display::loadDisplay(kConfig / "displays/mono-256.json");
    display::Scene s = scene(display::RenderMode::Xray);
    display::Camera cam;
    cam.eye = {0, 0, 3000};
    cam.fovYDeg = 20;
    s.camera = cam;
    const std::uint64_t perNode = nodeBytesOf(*reader_, brick::Channel::Scalar);
    SelectionRequest r = request(s);
    r.display = &mono;
    const WorkingSet unlimited = selectWorkingSet(*reader_, r);
    for (const auto& leaf : unlimited.leaves) ASSERT_EQ(leaf.state, LeafState::Wanted);
    for (std::uint64_t nodes : {9, 30, 100, 200}) {
        r.budgetBytes = nodes * perNode;
        const WorkingSet ws = selectWorkingSet(*reader_, r);
        EXPECT_LE(ws.totalResident(), r.budgetBytes);
        const std::uint64_t left = r.budgetBytes - ws.totalResident();
        int standIns = 0, coarsestStandIn = 0;
        for (const auto& leaf : ws.leaves) {
            if (leaf.state != LeafState::Ancestor) continue;
            const auto& n = reader_->nodes()[leaf.node];
            // Refining it needs all its children at once: that must not have fitted.
            EXPECT_LT(left, std::uint64_t(std::popcount(unsigned(n.childMask))) * perNode);
            ++standIns;
            coarsestStandIn = std::max<int>(coarsestStandIn, n.level);
        }
        EXPECT_GT(standIns, 0);
        // Coarse levels first: refinements are tried level by level from the top, so a
        // node finer than a stand-in was refined only if its children cost less than the
        // stand-in's, which no longer fitted.
        std::set<std::uint32_t> leafNodes;
        for (const auto& leaf : ws.leaves) leafNodes.insert(leaf.node);
        auto children = [&](std::uint32_t node) {
            return std::popcount(unsigned(reader_->nodes()[node].childMask));
        };
        for (const auto& a : ws.leaves) {
            if (a.state != LeafState::Ancestor) continue;
            const int aLevel = reader_->nodes()[a.node].level;
            for (const auto& f : ws.resident) {
                if (!leafNodes.count(f.node) && f.level < aLevel) {
                    EXPECT_LT(children(f.node), children(a.node))
                        << "node " << f.node << " refined before stand-in " << a.node;
                }
            }
        }
        EXPECT_LT(ws.totalResident(), unlimited.totalResident());
    }
}
