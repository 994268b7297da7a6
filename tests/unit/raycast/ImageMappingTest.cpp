/// @brief Window/level and colour quantisation of reference images.
#include "lightbox/raycast/ImageMapping.h"

#include <gtest/gtest.h>

using namespace lightbox;
using namespace lightbox::raycast;

TEST(ImageMapping, WindowLevelAndImageRange) {
    RenderedImage img;
    img.width = 3;
    img.height = 1;
    img.pixels.resize(3);
    img.pixels[0].hit = true;
    img.pixels[0].value = -20;
    img.pixels[1].hit = true;
    img.pixels[1].value = 80;
    img.pixels[2].hit = false;
    img.pixels[2].value = 1e9;  // a miss never widens the range
    const GreyWindow range = greyWindow(img, std::nullopt);
    EXPECT_DOUBLE_EQ(range.lo, -20);
    EXPECT_DOUBLE_EQ(range.hi, 80);
    EXPECT_EQ(toRgba8(img.pixels[0], display::RenderMode::Mip, range)[0], 0);
    EXPECT_EQ(toRgba8(img.pixels[1], display::RenderMode::Mip, range)[0], 255);
    EXPECT_EQ(toRgba8(img.pixels[2], display::RenderMode::Mip, range)[3], 0);

    // CT soft-tissue window 40 / 400: -160 HU black, 240 HU white, 40 HU mid grey.
    const GreyWindow w = greyWindow(img, display::WindowLevel{40, 400});
    RayResult r;
    r.hit = true;
    r.value = 40;
    EXPECT_EQ(toRgba8(r, display::RenderMode::Xray, w)[1], 128);  // round(127.5)
    r.value = -500;
    EXPECT_EQ(toRgba8(r, display::RenderMode::Xray, w)[1], 0);
    r.value = 1000;
    EXPECT_EQ(toRgba8(r, display::RenderMode::Xray, w)[1], 255);
    r.value = 140;
    EXPECT_EQ(toRgba8(r, display::RenderMode::Xray, w)[2], 191);  // round(0.75 * 255)
}

TEST(ImageMapping, CompositedColours) {
    RayResult r;
    r.color = {0.5, 1.2, -0.1, 0.25};
    const auto px = toRgba8(r, display::RenderMode::Dvr, {});
    EXPECT_EQ(px[0], 128);
    EXPECT_EQ(px[1], 255);
    EXPECT_EQ(px[2], 0);
    EXPECT_EQ(px[3], 64);
}
