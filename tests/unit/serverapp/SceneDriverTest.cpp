/// @brief The control page's scene driver over a real Coordinator (no nodes: epochs are only
/// numbered and recorded): preview first, the full light field once the preview is shown and
/// nothing newer came; and the snap views' anatomy.
#include "app/SceneDriver.h"
#include "app/SpaceMouseSteering.h"

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <iterator>
#include <cmath>
#include <thread>
#include <unistd.h>

using namespace lightbox;
using namespace std::chrono_literals;

namespace {

std::string displayText(const char* name) {
    std::ifstream in(std::string(LIGHTBOX_CONFIG_DIR) + "/displays/" + name);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

/// Waits (up to 5 s) until the coordinator has numbered `n` epochs.
bool waitSubmitted(const coordinator::Coordinator& c, std::uint64_t n) {
    for (int i = 0; i < 500; ++i) {
        if (c.stats().epochsSubmitted >= n) return true;
        std::this_thread::sleep_for(10ms);
    }
    return false;
}

const nlohmann::json kScene = {{"mode", "xray"}};

}  // namespace

TEST(CentralViewerPreview, IsAPinholeFromTheVirtualViewerFramingTheScreen) {
    const auto lf = display::parseDisplayText(displayText("holovizio-96.json"), "holovizio");
    const auto text = server::centralViewerPreviewDisplay(lf);
    ASSERT_TRUE(text);
    const auto d = display::parseDisplayText(*text, "preview");
    ASSERT_EQ(d.kind, display::DisplayKind::Mono);
    EXPECT_EQ(d.mono.width, 320);  // the 500 x 375 mm screen's 4:3 at 240 rows
    EXPECT_EQ(d.mono.height, 240);
    ASSERT_TRUE(d.mono.camera);
    // Agus et al. 2008's V: height 0, distance 1000 mm; the screen's 375 mm fill the height.
    EXPECT_DOUBLE_EQ(d.mono.camera->eye.z, 1000);
    EXPECT_DOUBLE_EQ(d.mono.camera->eye.y, 0);
    EXPECT_NEAR(d.mono.camera->fovYDeg, 2 * std::atan(187.5 / 1000) * 180 / M_PI, 1e-12);
    const auto mono = display::parseDisplayText(displayText("mono-256.json"), "mono");
    EXPECT_FALSE(server::centralViewerPreviewDisplay(mono));
}

TEST(SceneDriver, PreviewFirstThenTheFullFrameUnlessSomethingNewerCame) {
    coordinator::CoordinatorOptions o;
    o.expectedNodes = 1;
    coordinator::Coordinator coord(o);
    const std::string lfText = displayText("holovizio-96.json");
    const auto lf = display::parseDisplayText(lfText, "holovizio");
    server::SceneDriver driver(coord, lfText, lf);

    const auto e1 = driver.submit("ct", kScene);
    EXPECT_TRUE(driver.isPreview(e1));
    EXPECT_EQ(coord.stats().epochsSubmitted, 1u);
    driver.presented(e1);
    ASSERT_TRUE(waitSubmitted(coord, 2)) << "the full frame did not follow the preview";
    const auto e2 = driver.latestEpoch();
    EXPECT_EQ(e2, e1 + 1);
    EXPECT_FALSE(driver.isPreview(e2));
    EXPECT_EQ(driver.state()["scene"], kScene);

    EXPECT_EQ(server::previewScene(kScene)["quality"]["step_voxels"], 1.0);
    EXPECT_EQ(server::previewScene({{"quality", {{"step_voxels", 2.0}}}})["quality"]["step_voxels"], 2.0);

    // Two changes before the first preview is shown: the older preview brings nothing.
    const auto e3 = driver.submit("ct", kScene);
    const auto e4 = driver.submit("ct", {{"mode", "mip"}});
    driver.presented(e3);
    std::this_thread::sleep_for(200ms);
    EXPECT_EQ(coord.stats().epochsSubmitted, 4u);
    // The full frame of an older scene being shown brings nothing either.
    driver.presented(e2);
    std::this_thread::sleep_for(200ms);
    EXPECT_EQ(coord.stats().epochsSubmitted, 4u);
    driver.presented(e4);
    ASSERT_TRUE(waitSubmitted(coord, 5));
    EXPECT_EQ(driver.state()["scene"]["mode"], "mip");
    coord.shutdown();
}

TEST(SceneDriver, AMonitorGetsItsScenesDirectly) {
    coordinator::CoordinatorOptions o;
    coordinator::Coordinator coord(o);
    const std::string text = displayText("mono-256.json");
    server::SceneDriver driver(coord, text, display::parseDisplayText(text, "mono"));
    const auto e = driver.submit("ct", kScene);
    EXPECT_FALSE(driver.isPreview(e));
    EXPECT_FALSE(driver.previewDisplay());
    driver.presented(e);
    std::this_thread::sleep_for(100ms);
    EXPECT_EQ(coord.stats().epochsSubmitted, 1u);
    coord.shutdown();
}

// Each view against anatomy in LPS (x: patient left, y: posterior, z: superior); world x is
// the viewer's right, y up, z towards the viewer.
// The scene on the display outlives the process: the newest submission is in the state file
// (mode 600) once the driver is gone, however fast the changes came.
TEST(SceneDriver, TheNewestSceneIsSavedForTheNextStart) {
    const auto dir = std::filesystem::temp_directory_path() / ("lightbox-scene-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const auto file = dir / "current-scene.json";
    coordinator::CoordinatorOptions o;
    coordinator::Coordinator coord(o);
    const std::string monoText = displayText("mono-256.json");
    nlohmann::json last;
    {
        server::SceneDriver driver(coord, monoText, display::parseDisplayText(monoText, "mono"), file);
        for (int i = 0; i < 40; ++i) {  // a drag: faster than the one write a second
            last = {{"mode", "mip"}, {"model", {{"matrix", {1, 0, 0, i, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}}}}};
            driver.submit("ct-" + std::to_string(i % 3), last);
        }
    }
    const auto saved = server::SceneDriver::loadSaved(file);
    ASSERT_TRUE(saved);
    EXPECT_EQ(saved->dataset, "ct-0");  // 39 % 3
    EXPECT_EQ(saved->scene, last);
    EXPECT_EQ(std::filesystem::status(file).permissions() & std::filesystem::perms::all,
              std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
    std::ofstream(file) << "{\"dataset\": 3}";
    EXPECT_FALSE(server::SceneDriver::loadSaved(file)) << "not a saved scene";
    EXPECT_FALSE(server::SceneDriver::loadSaved(dir / "none.json"));
    std::filesystem::remove_all(dir);
}

TEST(SnapViews, PutTheNamedAnatomyTowardsTheViewer) {
    const std::array<double, 3> c{10, -20, 30};
    const auto apply = [](const std::array<double, 16>& m, std::array<double, 3> p) {
        std::array<double, 3> w{};
        for (int i = 0; i < 3; ++i) w[i] = m[4 * i] * p[0] + m[4 * i + 1] * p[1] + m[4 * i + 2] * p[2] + m[4 * i + 3];
        return w;
    };
    const auto expectDir = [&](input::ButtonAction v, std::array<double, 3> lps, std::array<double, 3> world) {
        const auto m = server::snapModel(v, c);
        const auto o = apply(m, c);
        for (int i = 0; i < 3; ++i) EXPECT_NEAR(o[i], 0, 1e-12) << "the centre goes to the origin";
        const auto p = apply(m, {c[0] + lps[0], c[1] + lps[1], c[2] + lps[2]});
        for (int i = 0; i < 3; ++i) EXPECT_NEAR(p[i], world[i], 1e-12);
    };
    using A = input::ButtonAction;
    expectDir(A::SnapAnterior, {0, -1, 0}, {0, 0, 1});  // anterior towards the viewer
    expectDir(A::SnapAnterior, {0, 0, 1}, {0, 1, 0});   // head up
    expectDir(A::SnapAnterior, {1, 0, 0}, {1, 0, 0});   // patient left on the viewer's right
    expectDir(A::SnapLateral, {1, 0, 0}, {0, 0, 1});    // the left side towards the viewer
    expectDir(A::SnapLateral, {0, 0, 1}, {0, 1, 0});
    expectDir(A::SnapAxial, {0, 0, -1}, {0, 0, 1});     // seen from the feet
    expectDir(A::SnapAxial, {0, -1, 0}, {0, 1, 0});     // anterior up
    expectDir(A::SnapAxial, {1, 0, 0}, {1, 0, 0});      // patient left on the viewer's right
    expectDir(A::ResetView, {1, 0, 0}, {1, 0, 0});
}
