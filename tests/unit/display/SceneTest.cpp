/// @brief Scene JSON: the contract scene parses unchanged, defaults hold, bad input is refused.
#include "lightbox/display/Scene.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

using namespace lightbox::display;

namespace {

// Verbatim from the contract: scripts rely on it.
const char* kContractScene =
    R"({"mode":"xray", "camera":{"type":"pinhole","eye":[64,64,-400],"look_at":[64,64,64],)"
    R"("up":[0,-1,0],"fov_y_deg":20}, "model":{"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}})";

std::string errorOf(const std::string& text) {
    try {
        parseSceneText(text, "scene.json");
    } catch (const ConfigError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST(Scene, ContractSceneParses) {
    const Scene s = parseSceneText(kContractScene, "contract");
    EXPECT_EQ(s.mode, RenderMode::Xray);
    ASSERT_TRUE(s.camera.has_value());
    EXPECT_EQ(s.camera->type, CameraType::Pinhole);
    EXPECT_DOUBLE_EQ(s.camera->eye.z, -400);
    EXPECT_DOUBLE_EQ(s.camera->lookAt.x, 64);
    EXPECT_DOUBLE_EQ(s.camera->up.y, -1);
    EXPECT_DOUBLE_EQ(s.camera->fovYDeg, 20);
    const Mat4 identity;
    EXPECT_EQ(s.model.m, identity.m);
}

TEST(Scene, NumbersBeyondDoubleAreRefusedOnOneLine) {
    // nlohmann reports these as out_of_range, not as a parse error; found by fuzz_scene_json.
    for (const char* text : {R"({"iso": {"value": 1e400}})", R"({"mode": "mip", "x": -3e333})"}) {
        const std::string e = errorOf(text);
        EXPECT_NE(e.find("scene.json: not valid JSON (number overflow"), std::string::npos) << e;
        EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    }
}

TEST(Scene, OmittedFieldsTakeDocumentedDefaults) {
    const Scene s = parseSceneText("{}", "empty");
    EXPECT_EQ(s.mode, RenderMode::Dvr);
    EXPECT_FALSE(s.camera.has_value());
    EXPECT_EQ(s.transferFunction.preset, "ct-soft-tissue");
    EXPECT_FALSE(s.window.has_value());
    EXPECT_TRUE(s.clipPlanes.empty());
    EXPECT_DOUBLE_EQ(s.quality.stepVoxels, 0.5);
    EXPECT_DOUBLE_EQ(s.quality.lodBias, 0);
    EXPECT_DOUBLE_EQ(s.quality.earlyTermination, 0.99);
    EXPECT_DOUBLE_EQ(s.iso.value, 300);
    const Camera c = parseCamera(nlohmann::json::parse("{}"), "cam");
    EXPECT_EQ(c.type, CameraType::Pinhole);
    EXPECT_DOUBLE_EQ(c.fovYDeg, 30);
}

TEST(Scene, FullSceneRoundsTrip) {
    const Scene s = parseSceneText(R"({
        "mode": "iso",
        "camera": {"type": "orthographic", "eye": [0, 0, 500], "height_mm": 250},
        "model": {"matrix": [0, -1, 0, 10, 1, 0, 0, 20, 0, 0, 1, 30, 0, 0, 0, 1]},
        "transfer_function": {"points": [{"value": 0, "rgba": [0, 0, 0, 0]},
                                         {"value": 100, "rgba": [1, 0.5, 0.25, 0.5]}]},
        "window": {"center": 40, "width": 400},
        "clip_planes": [{"normal": [0, 0, 2], "offset": 10}],
        "quality": {"step_voxels": 0.25, "lod_bias": -1, "early_termination": 0.95},
        "iso": {"value": 150, "color": [1, 0, 0]},
        "labels": [{"id": 3, "rgba": [0, 1, 0, 1], "visible": false}]
    })", "full");
    EXPECT_EQ(s.mode, RenderMode::Iso);
    EXPECT_EQ(s.camera->type, CameraType::Orthographic);
    EXPECT_DOUBLE_EQ(s.camera->heightMm, 250);
    EXPECT_DOUBLE_EQ(s.model.transformPoint({1, 0, 0}).y, 21);
    ASSERT_EQ(s.transferFunction.points.size(), 2u);
    EXPECT_DOUBLE_EQ(s.transferFunction.points[1].rgba[2], 0.25);
    EXPECT_DOUBLE_EQ(s.window->width, 400);
    // Plane normals are normalised with their offset, so offsets are distances in mm.
    ASSERT_EQ(s.clipPlanes.size(), 1u);
    EXPECT_DOUBLE_EQ(s.clipPlanes[0].normal.z, 1);
    EXPECT_DOUBLE_EQ(s.clipPlanes[0].offset, 5);
    EXPECT_DOUBLE_EQ(s.quality.lodBias, -1);
    EXPECT_DOUBLE_EQ(s.iso.value, 150);
    ASSERT_EQ(s.labels.size(), 1u);
    EXPECT_FALSE(s.labels[0].visible);
}

TEST(Scene, EndoscopeCameraContractParses) {
    // The contract's camera, verbatim.
    const Scene s = parseSceneText(
        R"({"camera": {"type": "endoscope", "eye": [1, 2, 3], "look_at": [1, 2, 13], )"
        R"("up": [0, -1, 0], "fov_deg": 120, "view_angle_deg": 30, )"
        R"("distortion": {"k1": -0.1, "k2": 0.01}}})",
        "endoscope");
    ASSERT_TRUE(s.camera.has_value());
    const Camera& c = *s.camera;
    EXPECT_EQ(c.type, CameraType::Endoscope);
    EXPECT_EQ(c.eye.z, 3);
    EXPECT_EQ(c.lookAt.z, 13);
    EXPECT_EQ(c.up.y, -1);
    EXPECT_EQ(c.fovDeg, 120);
    EXPECT_EQ(c.viewAngleDeg, 30);
    EXPECT_EQ(c.distortion.k1, -0.1);
    EXPECT_EQ(c.distortion.k2, 0.01);
    EXPECT_EQ(c.nearMm, 0);
    // Defaults: 90 degrees, a straight scope, no distortion.
    const Camera d = *parseSceneText(R"({"camera": {"type": "endoscope"}})", "d").camera;
    EXPECT_EQ(d.fovDeg, 90);
    EXPECT_EQ(d.viewAngleDeg, 0);
    EXPECT_EQ(d.distortion.k1, 0);
    EXPECT_EQ(d.distortion.k2, 0);
}

TEST(Scene, EndoscopyModeAndForeground) {
    const Scene s = parseSceneText(
        R"({"mode": "endoscopy", "foreground": {"threshold": -420, "color": [1, 0.5, 0]}})", "e");
    EXPECT_EQ(s.mode, RenderMode::Endoscopy);
    EXPECT_EQ(renderModeName(s.mode), "endoscopy");
    EXPECT_EQ(s.foreground.threshold, -420);
    EXPECT_EQ(s.foreground.color[1], 0.5);
    EXPECT_EQ(parseSceneText(R"({"mode": "endoscopy"})", "e").foreground.threshold, -500);
    EXPECT_FALSE(parseSceneText("{}", "e").quality.pixelCoherence.enabled);
    const auto pc = parseSceneText(R"({"quality": {"pixel_coherence": {"tile": 4}}})", "e")
                        .quality.pixelCoherence;
    EXPECT_TRUE(pc.enabled);
    EXPECT_EQ(pc.tile, 4);
    EXPECT_EQ(pc.colorTolerance, 0.03);
    EXPECT_EQ(pc.depthToleranceMm, 1.0);
    const Scene b = parseSceneText(
        R"({"mode": "endoscopy", "background": [{"label": 3, "color": [0, 0, 1], )"
        R"("threshold_mm": 0.5}], "fusion": {"opacity_near": 0.1, "distance_mm": 4}})",
        "b");
    ASSERT_EQ(b.background.size(), 1u);
    EXPECT_EQ(b.background[0].label, 3u);
    EXPECT_EQ(b.background[0].color[2], 1);
    EXPECT_EQ(b.background[0].thresholdMm, 0.5);
    EXPECT_TRUE(b.background[0].visible);
    EXPECT_EQ(b.fusion.opacityNear, 0.1);
    EXPECT_EQ(b.fusion.opacityFar, 0.9);
    EXPECT_EQ(b.fusion.distanceMm, 4);
}

TEST(Scene, BadScenesGiveOneLineErrors) {
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"{\"mode\": \"xray\"", "not valid JSON"},
        {"{\"mode\": \"volume\"}", "mode must be"},
        {"{\"mode\": 3}", "mode must be a string"},
        {"{\"camera\": {\"eye\": [0, 0]}}", "camera.eye must be an array of 3"},
        {"{\"camera\": {\"eye\": [0, 0, 5], \"look_at\": [0, 0, 5]}}", "must differ"},
        {"{\"camera\": {\"up\": [0, 0, 1]}}", "camera.up must not be parallel"},
        {"{\"camera\": {\"fov_y_deg\": 0}}", "fov_y_deg must lie"},
        {"{\"model\": {\"matrix\": [1, 0, 0]}}", "model.matrix must be an array of 16"},
        {"{\"model\": {\"matrix\": [0,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}}", "singular"},
        {"{\"model\": {\"matrix\": [1,0,0,0, 0,1,0,0, 0,0,1,0, 1,0,0,1]}}", "affine"},
        {"{\"transfer_function\": {\"points\": [{\"value\": 5, \"rgba\": [0, 0, 0, 0]},"
         " {\"value\": 1, \"rgba\": [0, 0, 0, 1]}]}}", "must not decrease"},
        {"{\"transfer_function\": {\"points\": [{\"value\": 5, \"rgba\": [0, 0, 0, 2]}]}}",
         "rgba components"},
        {"{\"transfer_function\": {\"preset\": \"../../etc/passwd\"}}", "bare preset name"},
        {"{\"quality\": {\"step_voxels\": -1}}", "step_voxels must be positive"},
        {"{\"quality\": {\"early_termination\": 0}}", "early_termination must lie"},
        {"{\"clip_planes\": [{\"normal\": [0, 0, 0]}]}", "normal must be non-zero"},
        {"{\"labels\": [{\"id\": 1.5}]}", "labels[0].id must be an integer"},
        {"{\"modee\": \"dvr\"}", "modee is not a known field"},
        {"{\"camera\": {\"type\": \"fisheye\"}}", "camera.type must be pinhole"},
        {"{\"camera\": {\"type\": \"endoscope\", \"fov_deg\": 150}}", "fov_deg must lie in (0, 140]"},
        {"{\"camera\": {\"type\": \"endoscope\", \"fov_deg\": 0}}", "fov_deg must lie"},
        {"{\"camera\": {\"type\": \"endoscope\", \"view_angle_deg\": 20}}",
         "view_angle_deg must be 0, 30, 45 or 70"},
        {"{\"camera\": {\"type\": \"endoscope\", \"distortion\": {\"k3\": 1}}}",
         "camera.distortion.k3 is not a known field"},
        {"{\"camera\": {\"type\": \"endoscope\", \"distortion\": {\"k1\": \"a\"}}}",
         "k1 must be a number"},
        {"{\"camera\": {\"type\": \"endoscope\", \"distortion\": 3}}",
         "distortion must be an object"},
        {"{\"camera\": {\"type\": \"endoscope\", \"near_mm\": -1}}", "near_mm must be >= 0"},
        {"{\"camera\": {\"type\": \"endoscope\", \"fov_y_deg\": 30}}",
         "fov_y_deg is not a known field"},
        {"{\"camera\": {\"type\": \"pinhole\", \"fov_deg\": 30}}", "fov_deg is not a known field"},
        {"{\"foreground\": {\"threshold\": \"air\"}}", "foreground.threshold must be a number"},
        {"{\"foreground\": {\"color\": [2, 0, 0]}}", "foreground.color components"},
        {"{\"foreground\": {\"level\": 1}}", "foreground.level is not a known field"},
        {"{\"quality\": {\"pixel_coherence\": {\"tile\": 6}}}", "tile must be a power of two"},
        {"{\"background\": [{\"label\": 0}]}", "background[0].label must be an integer"},
        {"{\"background\": [{\"label\": 2, \"colour\": [1, 0, 0]}]}", "colour is not a known"},
        {"{\"background\": {\"label\": 2}}", "background must be an array"},
        {"{\"fusion\": {\"opacity_near\": 0.95}}", "0 <= near <= far <= 1"},
        {"{\"fusion\": {\"distance_mm\": 0}}", "fusion.distance_mm must be positive"},
        {"{\"quality\": {\"pixel_coherence\": {\"color_tolerance\": -1}}}", "must be >= 0"},
    };
    for (const auto& [text, expected] : cases) {
        const std::string e = errorOf(text);
        EXPECT_NE(e.find("scene.json"), std::string::npos) << text << " -> " << e;
        EXPECT_NE(e.find(expected), std::string::npos) << text << " -> " << e;
        EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    }
}
