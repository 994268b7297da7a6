/// @brief The shader's affine ray frames reproduce RayGeneration's rays for every display.
#include "lightbox/display/Scene.h"
#include "lightbox/raycast/RayFrame.h"
#include "lightbox/raycast/RayGeneration.h"

#include <gtest/gtest.h>

#include <random>

using namespace lightbox;
using namespace lightbox::raycast;

namespace {
const std::filesystem::path kConfig(LIGHTBOX_CONFIG_DIR);

// Both rays must describe the same line with the same orientation and parameter origin.
void expectSameRay(const Ray& a, const Ray& b, const std::string& where) {
    EXPECT_NEAR(length(a.dir - b.dir), 0, 1e-12) << where;
    EXPECT_NEAR(length(a.origin - b.origin), 0, 1e-9) << where;
    EXPECT_EQ(a.tMin, b.tMin) << where;
}
}  // namespace

TEST(RayFrame, ReproducesEveryDisplaysRaysAtRandomPixels) {
    display::Camera cams[2];
    cams[0].eye = {30, -40, 700};
    cams[0].lookAt = {5, 10, -20};
    cams[0].up = {0.1, 1, 0};
    cams[0].fovYDeg = 35;
    cams[1] = cams[0];
    cams[1].type = display::CameraType::Orthographic;
    cams[1].heightMm = 240;
    std::mt19937 rng(7);
    int checked = 0;
    for (const char* name : {"mono-256", "stereo-1080p", "holovizio-96", "quilt-45"}) {
        const auto d = display::loadDisplay(kConfig / "displays" / (std::string(name) + ".json"));
        std::uniform_real_distribution<double> px(0, d.imageWidth() - 1), py(0,
                                                                             d.imageHeight() - 1);
        for (const auto& cam : cams)
            for (int image = 0; image < d.imageCount(); image += std::max(1, d.imageCount() / 7)) {
                const RayFrame f = rayFrame(d, &cam, image);
                for (int k = 0; k < 20; ++k) {
                    const int x = int(px(rng)), y = int(py(rng));
                    expectSameRay(f.ray(x, y), displayRay(d, &cam, image, x, y),
                                  std::string(name) + " image " + std::to_string(image));
                    ++checked;
                }
            }
    }
    EXPECT_GT(checked, 500);
}

TEST(RayFrame, LenticularAndMissingCamerasAreRefused) {
    const auto lenticular = display::loadDisplay(kConfig / "displays/lenticular-9view.json");
    EXPECT_THROW(rayFrame(lenticular, nullptr, 0), std::invalid_argument);
    const auto stereo = display::loadDisplay(kConfig / "displays/stereo-1080p.json");
    EXPECT_THROW(rayFrame(stereo, nullptr, 0), std::invalid_argument);
}
