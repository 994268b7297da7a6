/// @brief Every shipped display parses to the geometry its source paper states.
#include "lightbox/display/DisplayModel.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>
#include <tuple>

using namespace lightbox::display;

namespace {

const std::filesystem::path kDisplays = std::filesystem::path(LIGHTBOX_CONFIG_DIR) / "displays";
constexpr double kDeg = std::numbers::pi / 180.0;

}  // namespace

TEST(DisplayConfig, HoloVizioMatchesAgus2009Section41) {
    const DisplayModel d = loadDisplay(kDisplays / "holovizio-96.json");
    ASSERT_EQ(d.kind, DisplayKind::LightField);
    const LightFieldDisplay& lf = d.lightField;
    EXPECT_EQ(d.imageCount(), 96);
    EXPECT_EQ(lf.projectorWidth, 320);
    EXPECT_EQ(lf.projectorHeight, 240);
    EXPECT_DOUBLE_EQ(lf.screenWidthMm, 500);
    EXPECT_DOUBLE_EQ(lf.pixelSizeMm, 1.25);
    EXPECT_DOUBLE_EQ(lf.beamAngleDeg, 0.8);
    EXPECT_DOUBLE_EQ(lf.fieldOfViewDeg, 50);
    EXPECT_DOUBLE_EQ(lf.viewerDistanceMm, 1000);
    EXPECT_EQ(lf.dvi.outputs, 4);
    EXPECT_EQ(lf.dvi.width, 1280);
    EXPECT_EQ(lf.dvi.height, 1024);
    EXPECT_EQ(lf.dvi.tileColumns * lf.dvi.tileRows, 16);
    // 96 projectors over 64 per DVI frame set: sent in two batches.
    EXPECT_EQ((96 + lf.dvi.projectorsPerFrame() - 1) / lf.dvi.projectorsPerFrame(), 2);

    // Every projector's image covers the whole screen: its rectangle R-/R+ relative to E,
    // shifted by E, is the screen rectangle.
    double minAngle = 90, maxAngle = -90;
    for (const Projector& p : lf.projectors) {
        EXPECT_LT(p.emitter.z, 0);
        EXPECT_NEAR(p.emitter.x + p.imageMinX, -250, 1e-3);
        EXPECT_NEAR(p.emitter.x + p.imageMaxX, 250, 1e-3);
        EXPECT_NEAR((p.imageMaxX - p.imageMinX) / (p.imageMaxY - p.imageMinY), 320.0 / 240, 1e-9);
        const double a = std::atan2(p.emitter.x, -p.emitter.z) / kDeg;
        minAngle = std::min(minAngle, a);
        maxAngle = std::max(maxAngle, a);
    }
    // Seen from the screen centre the emitters span the 50 degree field of view (to within one
    // projector's angular pitch).
    const double pitch = 50.0 / 96;
    EXPECT_NEAR(maxAngle - minAngle, 50 - pitch, pitch);
    EXPECT_NEAR(maxAngle + minAngle, 0, 1e-6);
}

TEST(DisplayConfig, LenticularMatchesDynamicRayCastingOpticalLayout) {
    const DisplayModel d = loadDisplay(kDisplays / "lenticular-9view.json");
    ASSERT_EQ(d.kind, DisplayKind::Lenticular);
    const LenticularDisplay& l = d.lenticular;
    EXPECT_EQ(l.width, 2560);
    EXPECT_EQ(l.height, 1440);
    EXPECT_DOUBLE_EQ(l.lensPitchMm, 0.991);
    EXPECT_DOUBLE_EQ(l.gapMm, 2.5);
    EXPECT_EQ(l.views, 9);
    // 235 PPI: dp = 25.4 / 235 mm; Nv = pitch / dp rounds down to the 9 views.
    EXPECT_NEAR(l.pixelPitchMm, 25.4 / 235, 1e-4);
    EXPECT_EQ(static_cast<int>(l.lensPitchMm / l.pixelPitchMm), 9);
    // Panel diagonal 12.5 inches.
    EXPECT_NEAR(std::hypot(l.width, l.height) * l.pixelPitchMm / 25.4, 12.5, 0.05);
    // FoV = pitch / gap * dis (the dynamic ray casting paper): about 198 mm at 500 mm.
    EXPECT_NEAR(l.lensPitchMm / l.gapMm * l.viewingDistanceMm, 198.2, 0.1);
}

TEST(DisplayConfig, QuiltAndMono) {
    const DisplayModel q = loadDisplay(kDisplays / "quilt-45.json");
    ASSERT_EQ(q.kind, DisplayKind::Quilt);
    EXPECT_EQ(q.imageCount(), 45);
    EXPECT_LE(q.quilt.views, q.quilt.columns * q.quilt.rows);
    EXPECT_LE(q.quilt.columns * q.quilt.viewWidth, 4096);
    EXPECT_LE(q.quilt.rows * q.quilt.viewHeight, 4096);

    const DisplayModel m = loadDisplay(kDisplays / "mono-256.json");
    ASSERT_EQ(m.kind, DisplayKind::Mono);
    EXPECT_EQ(m.imageWidth(), 256);
    EXPECT_EQ(m.imageHeight(), 256);
    EXPECT_FALSE(m.mono.camera.has_value());  // the scene supplies it

    const DisplayModel s = loadDisplay(kDisplays / "stereo-1080p.json");
    ASSERT_EQ(s.kind, DisplayKind::Stereo);
    EXPECT_EQ(s.imageCount(), 2);

    const DisplayModel e = loadDisplay(kDisplays / "endoscope-512.json");
    ASSERT_EQ(e.kind, DisplayKind::Endoscope);
    EXPECT_EQ(e.imageCount(), 1);
    EXPECT_EQ(e.imageWidth(), 512);
    EXPECT_EQ(e.imageHeight(), 512);
    EXPECT_EQ(displayKindName(e.kind), "endoscope");
}

TEST(DisplayConfig, EveryShippedDisplayParses) {
    int n = 0;
    for (const auto& e : std::filesystem::directory_iterator(kDisplays)) {
        if (e.path().extension() != ".json") continue;
        EXPECT_NO_THROW(loadDisplay(e.path())) << e.path();
        ++n;
    }
    EXPECT_GE(n, 5);
}

namespace {

std::string errorOf(const std::string& text) {
    try {
        parseDisplayText(text, "bad.json");
    } catch (const ConfigError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST(DisplayConfig, BadDescriptionsGiveOneLineErrors) {
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"{\"type\": \"mono\", \"width\": 256", "not valid JSON"},
        {"{\"type\": \"endoscope\", \"width\": 512, \"height\": 256}", "height must equal width"},
        {"{\"type\": \"endoscope\", \"width\": 512}", "height is missing"},
        {"{\"type\": \"mono\", \"width\": 64, \"height\": 64, \"camera\": {\"type\": \"endoscope\"}}",
         "camera of type endoscope needs the endoscope display type"},
        {"{\"type\": \"endoscope\", \"width\": 512, \"height\": 512, \"fov\": 3}",
         "fov is not a known field"},
        {"[1, 2]", "must be a JSON object"},
        {"{\"type\": \"hologram\"}", "type must be"},
        {"{\"type\": \"mono\", \"width\": 256}", "height is missing"},
        {"{\"type\": \"mono\", \"width\": -4, \"height\": 3}", "width must be a positive"},
        {"{\"type\": \"mono\", \"width\": 4, \"height\": 3, \"colour\": 1}", "colour is not"},
        {"{\"type\": \"light_field\", \"projector_width\": 320, \"projector_height\": 240,"
         " \"viewer\": {}, \"screen\": {}, \"projectors\": [{\"emitter\": [0, 0, 800],"
         " \"image_min\": [-1, -1], \"image_max\": [1, 1]}]}",
         "projectors[0].emitter must lie behind"},
        {"{\"type\": \"light_field\", \"projector_width\": 320, \"projector_height\": 240,"
         " \"viewer\": {}, \"screen\": {}, \"projectors\": []}", "projectors must be"},
        {"{\"type\": \"quilt\", \"views\": 50, \"columns\": 5, \"rows\": 9, \"view_width\": 8,"
         " \"view_height\": 8, \"screen\": {}}", "views exceed"},
    };
    for (const auto& [text, expected] : cases) {
        const std::string e = errorOf(text);
        EXPECT_NE(e.find("bad.json"), std::string::npos) << text << " -> " << e;
        EXPECT_NE(e.find(expected), std::string::npos) << text << " -> " << e;
        EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    }
    EXPECT_THROW(loadDisplay(kDisplays / "no-such-display.json"), ConfigError);
}

TEST(DisplayConfig, DviTilesOfTheHoloVizioNeverOverlap) {
    const LightFieldDisplay lf = loadDisplay(kDisplays / "holovizio-96.json").lightField;
    std::set<std::tuple<int, int, int, int>> used;  // batch, output, x, y
    for (int p = 0; p < 96; ++p) {
        const DviTile t = dviTile(lf, p);
        EXPECT_TRUE(used.insert({t.batch, t.output, t.x, t.y}).second) << p;
        EXPECT_GE(t.y, lf.dvi.headerRows);
        EXPECT_LE(t.x + lf.projectorWidth, 1280);
        EXPECT_LE(t.y + lf.projectorHeight, 1024);
        EXPECT_LT(t.output, 4);
        EXPECT_LT(t.batch, 2);
    }
    // 16 per output: projector 17 is output 1's second tile, projector 64 starts batch 1.
    EXPECT_EQ(dviTile(lf, 17).output, 1);
    EXPECT_EQ(dviTile(lf, 17).x, 320);
    EXPECT_EQ(dviTile(lf, 64).batch, 1);
    EXPECT_EQ(dviTile(lf, 64).output, 0);
    EXPECT_EQ(dviTile(lf, 15).y, lf.dvi.headerRows + 3 * 240);
    EXPECT_THROW(dviTile(lf, 96), ConfigError);
}
