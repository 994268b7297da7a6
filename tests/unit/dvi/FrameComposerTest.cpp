/// @brief FrameComposer: the HoloVizio's 96 projectors land in 2 batches x 4 DVI channels as
/// Agus et al. 2009 section 4.1 describes; quilts, plain images; incoherent sets are refused.
#include "lightbox/compose/FrameComposer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>

using namespace lightbox;
using compose::ComposeError;
using compose::FrameComposer;
using dvi::Rgba8Image;

namespace {

const std::filesystem::path kConfig(LIGHTBOX_CONFIG_DIR);

// Image i: R = i, G = x, B = y (mod 256): every pixel says which image and where it came from.
Rgba8Image labelled(int i, int w, int h) {
    Rgba8Image im(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            std::uint8_t* p = im.at(x, y);
            p[0] = std::uint8_t(i);
            p[1] = std::uint8_t(x);
            p[2] = std::uint8_t(y);
        }
    return im;
}

std::vector<Rgba8Image> labelledSet(const display::DisplayModel& d) {
    std::vector<Rgba8Image> v;
    for (int i = 0; i < d.imageCount(); ++i)
        v.push_back(labelled(i, d.imageWidth(), d.imageHeight()));
    return v;
}

cluster::RenderedTile tileOf(const Rgba8Image& im, int image, std::uint64_t epoch) {
    cluster::RenderedTile t;
    t.nodeId = "n";
    t.epoch = epoch;
    t.image = image;
    t.width = im.width;
    t.height = im.height;
    t.pixels.resize(im.rgba.size());
    std::memcpy(t.pixels.data(), im.rgba.data(), im.rgba.size());
    return t;
}

std::string errorOf(const std::function<void()>& f) {
    try {
        f();
    } catch (const ComposeError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST(FrameComposer, HoloVizioProjectorsFillTwoBatchesOfFourChannels) {
    const display::DisplayModel d = display::loadDisplay(kConfig / "displays/holovizio-96.json");
    const FrameComposer c(d);
    const std::vector<Rgba8Image> images = labelledSet(d);
    std::vector<cluster::RenderedTile> tiles;
    for (int p = 95; p >= 0; --p) tiles.push_back(tileOf(images[p], p, 42));  // any order
    const auto outs = c.compose(42, tiles);
    ASSERT_EQ(outs.size(), 8u);
    std::vector<int> seen(96, 0);
    for (const auto& o : outs) {
        EXPECT_EQ(o.spec.name,
                  "dvi-" + std::to_string(o.spec.channel) + "-" + std::to_string(o.spec.batch));
        ASSERT_EQ(o.image.width, 1280);
        ASSERT_EQ(o.image.height, 1024);
        const dvi::DviFrame f = dvi::decodeDviFrame(o.image, d.lightField.dvi);
        EXPECT_EQ(f.header.epoch, 42u);
        EXPECT_EQ(f.header.batch, o.spec.batch);
        EXPECT_EQ(f.header.output, o.spec.channel);
        for (int t = 0; t < 16; ++t) {
            // 16 projectors a frame, 64 a batch of 4 channels, in order (Agus et al. 2009 4.1).
            const int expected = o.spec.batch * 64 + o.spec.channel * 16 + t;
            if (expected >= 96) {
                EXPECT_EQ(f.header.projectors[t], dvi::kEmptyTile);
                EXPECT_TRUE(f.tiles[t].empty());
                continue;
            }
            ASSERT_EQ(f.header.projectors[t], expected);
            ++seen[expected];
            EXPECT_EQ(f.tiles[t], images[expected]) << "projector " << expected;
            // And in the frame, at the tile's place.
            const int x0 = (t % 4) * 320, y0 = 64 + (t / 4) * 240;
            EXPECT_EQ(o.image.at(x0 + 17, y0 + 9)[0], expected);
            EXPECT_EQ(o.image.at(x0 + 17, y0 + 9)[1], 17);
            EXPECT_EQ(o.image.at(x0 + 17, y0 + 9)[2], 9);
        }
    }
    for (int p = 0; p < 96; ++p) EXPECT_EQ(seen[p], 1) << p;
}

TEST(FrameComposer, RefusesIncoherentSets) {
    const display::DisplayModel d = display::loadDisplay(kConfig / "displays/holovizio-96.json");
    const FrameComposer c(d);
    const std::vector<Rgba8Image> images = labelledSet(d);
    std::vector<cluster::RenderedTile> tiles;
    for (int p = 0; p < 96; ++p) tiles.push_back(tileOf(images[p], p, 7));

    auto mixed = tiles;
    mixed[30].epoch = 6;
    EXPECT_NE(errorOf([&] { c.compose(7, mixed); }).find("never mix epochs"), std::string::npos);
    auto missing = tiles;
    missing.erase(missing.begin() + 50);
    EXPECT_NE(errorOf([&] { c.compose(7, missing); }).find("image 50 is missing"),
              std::string::npos);
    auto twice = tiles;
    twice[3] = tileOf(images[4], 4, 7);
    EXPECT_NE(errorOf([&] { c.compose(7, twice); }).find("image 4 arrived twice"),
              std::string::npos);
    auto small = tiles;
    small[5] = tileOf(Rgba8Image(160, 120), 5, 7);
    EXPECT_NE(errorOf([&] { c.compose(7, small); }).find("image 5 is 160x120"), std::string::npos);
    auto grey = tiles;
    grey[8].format = cluster::PixelFormat::Float32;
    EXPECT_NE(errorOf([&] { c.compose(7, grey); }).find("mixes Float32 and RGBA8"),
              std::string::npos);
    EXPECT_NE(errorOf([&] { compose::tileImage(grey[8]); }).find("grey window"), std::string::npos);
    auto truncated = tiles;
    truncated[9].pixels.resize(100);
    EXPECT_NE(errorOf([&] { c.compose(7, truncated); }).find("100 bytes"), std::string::npos);
    EXPECT_NO_THROW(c.compose(7, tiles));

    display::DisplayModel wrong = d;
    wrong.lightField.projectorWidth = 300;
    EXPECT_NE(errorOf([&] { FrameComposer{wrong}; }).find("do not hold"), std::string::npos);
}

TEST(FrameComposer, QuiltPutsViewZeroBottomLeft) {
    display::DisplayModel d = display::loadDisplay(kConfig / "displays/quilt-45.json");
    d.quilt.viewWidth = 40;
    d.quilt.viewHeight = 24;
    const FrameComposer c(d);
    const auto outs = c.compose(3, labelledSet(d));
    ASSERT_EQ(outs.size(), 1u);
    const auto& q = outs[0];
    EXPECT_EQ(q.spec.name, "quilt-000");
    const int cols = d.quilt.columns, rows = d.quilt.rows;
    ASSERT_EQ(q.image.width, cols * 40);
    ASSERT_EQ(q.image.height, rows * 24);
    for (int v = 0; v < d.quilt.views; ++v) {
        // Column v % columns from the left, row v / columns counted from the bottom.
        const int x = (v % cols) * 40 + 5, yBottom = (v / cols) * 24 + 3;
        const std::uint8_t* p = q.image.at(x, q.image.height - 1 - yBottom);
        EXPECT_EQ(p[0], v);
        EXPECT_EQ(p[1], 5);
        EXPECT_EQ(p[2], 24 - 1 - 3);
    }
}

TEST(FrameComposer, MonoStereoAndLenticularArePlainImages) {
    for (const char* name : {"mono-256.json", "stereo-1080p.json", "lenticular-9view.json"}) {
        display::DisplayModel d = display::loadDisplay(kConfig / "displays" / name);
        d.mono.width = d.mono.height = 32;
        d.stereo.width = 48;
        d.stereo.height = 32;
        d.lenticular.width = 64;
        d.lenticular.height = 36;
        const FrameComposer c(d);
        const std::vector<Rgba8Image> images = labelledSet(d);
        const auto outs = c.compose(1, images);
        ASSERT_EQ(int(outs.size()), d.imageCount()) << name;
        for (int i = 0; i < d.imageCount(); ++i) {
            EXPECT_EQ(outs[i].image, images[i]);
            EXPECT_EQ(outs[i].epoch, 1u);
        }
        const std::string stem = d.kind == display::DisplayKind::Lenticular ? "panel" : "view";
        EXPECT_EQ(outs[0].spec.name, stem + "-000");
        if (d.imageCount() == 2) {
            EXPECT_EQ(outs[1].spec.name, "view-001");
        }
    }
}

TEST(FrameComposer, Float32TilesShareTheEpochsGreyWindow) {
    // Grey modes without a scene window: nodes send values (NaN = missed); the window is the
    // range of the whole epoch, so a tile whose own range is narrower still maps like the rest.
    display::DisplayModel d = display::loadDisplay(kConfig / "displays/stereo-1080p.json");
    d.stereo.width = 4;
    d.stereo.height = 2;
    const FrameComposer c(d);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const std::vector<std::vector<float>> values{{10, 20, 30, nan, 15, 12.5f, 25, 11},
                                                 {50, 40, nan, nan, 10, 45, 30, 35}};
    std::vector<cluster::RenderedTile> tiles;
    for (int i = 0; i < 2; ++i) {
        cluster::RenderedTile t;
        t.epoch = 2;
        t.image = i;
        t.width = 4;
        t.height = 2;
        t.format = cluster::PixelFormat::Float32;
        t.pixels.resize(32);
        std::memcpy(t.pixels.data(), values[i].data(), 32);
        tiles.push_back(t);
    }
    const auto outs = c.compose(2, tiles);
    for (int i = 0; i < 2; ++i)
        for (int p = 0; p < 8; ++p) {
            const std::uint8_t* px = outs[i].image.rgba.data() + 4 * p;
            const float v = values[i][p];
            if (std::isnan(v)) {
                EXPECT_EQ(px[0] + px[1] + px[2] + px[3], 0);
                continue;
            }
            // Frame window [10, 50].
            const int g = int(std::lround((v - 10.0) / 40.0 * 255.0));
            EXPECT_EQ(px[0], g) << i << " " << p;
            EXPECT_EQ(px[1], g);
            EXPECT_EQ(px[2], g);
            EXPECT_EQ(px[3], 255);
        }
    const raycast::GreyWindow w = compose::frameGreyWindow(tiles);
    EXPECT_EQ(w.lo, 10);
    EXPECT_EQ(w.hi, 50);
}
