/// @brief Parses scene JSON (SCENE.md) with documented defaults and one-line errors.
#include "lightbox/display/Scene.h"

#include "JsonReading.h"

#include <algorithm>
#include <cmath>

namespace lightbox::display {

using detail::JsonReader;

namespace {

std::array<double, 4> rgbaOf(const JsonReader& r, const char* key) {
    const auto v = r.numbers(key, 4);
    for (double c : v)
        if (c < 0 || c > 1) r.fail(key, "components must lie in [0, 1]");
    return {v[0], v[1], v[2], v[3]};
}

const nlohmann::json& arrayField(const JsonReader& r, const char* key) {
    if (!r.raw(key).is_array()) r.fail(key, "must be an array");
    return r.raw(key);
}

}  // namespace

double Fusion::opacity(double dz) const {
    if (!(dz > 0)) return opacityNear;
    return opacityFar - (opacityFar - opacityNear) * std::exp(-dz / distanceMm);
}

std::string_view renderModeName(RenderMode mode) {
    switch (mode) {
    case RenderMode::Dvr: return "dvr";
    case RenderMode::Mip: return "mip";
    case RenderMode::Xray: return "xray";
    case RenderMode::Iso: return "iso";
    case RenderMode::Labels: return "labels";
    case RenderMode::Endoscopy: return "endoscopy";
    }
    return "?";
}

Camera parseCamera(const nlohmann::json& j, const std::string& source) {
    const JsonReader r(j, source, "camera");
    const std::string type = r.string("type", "pinhole");
    Camera c;
    if (type == "pinhole" || type == "orthographic") {
        r.allowOnly({"type", "eye", "look_at", "up", "fov_y_deg", "height_mm"});
        c.type = type == "pinhole" ? CameraType::Pinhole : CameraType::Orthographic;
    } else if (type == "endoscope") {
        r.allowOnly({"type", "eye", "look_at", "up", "fov_deg", "view_angle_deg", "distortion",
                     "near_mm"});
        c.type = CameraType::Endoscope;
    } else {
        r.fail("type", "must be pinhole, orthographic or endoscope (got \"" + type + "\")");
    }
    c.eye = r.vec3("eye", c.eye);
    c.lookAt = r.vec3("look_at", c.lookAt);
    c.up = r.vec3("up", c.up);
    c.fovYDeg = r.number("fov_y_deg", c.fovYDeg);
    c.heightMm = r.positive("height_mm", c.heightMm);
    if (!(c.fovYDeg > 0 && c.fovYDeg < 180)) r.fail("fov_y_deg", "must lie in (0, 180)");
    if (c.type == CameraType::Endoscope) {
        c.fovDeg = r.number("fov_deg", c.fovDeg);
        if (!(c.fovDeg > 0 && c.fovDeg <= 140)) r.fail("fov_deg", "must lie in (0, 140]");
        c.viewAngleDeg = r.number("view_angle_deg", c.viewAngleDeg);
        if (c.viewAngleDeg != 0 && c.viewAngleDeg != 30 && c.viewAngleDeg != 45 &&
            c.viewAngleDeg != 70)
            r.fail("view_angle_deg", "must be 0, 30, 45 or 70");
        if (r.has("distortion")) {
            const JsonReader d = r.child("distortion");
            d.allowOnly({"k1", "k2"});
            c.distortion.k1 = d.number("k1", 0);
            c.distortion.k2 = d.number("k2", 0);
        }
        c.nearMm = r.number("near_mm", c.nearMm);
        if (!(c.nearMm >= 0)) r.fail("near_mm", "must be >= 0");
    }
    const Vec3 forward = c.lookAt - c.eye;
    if (!(length(forward) > 0)) r.fail("look_at", "must differ from eye");
    const Vec3 right = cross(forward, c.up);
    if (!(length(right) > 1e-9 * length(forward) * length(c.up)))
        r.fail("up", "must not be parallel to the view direction");
    return c;
}

std::vector<TfPoint> parseTransferFunctionPoints(const nlohmann::json& j,
                                                 const std::string& source) {
    if (!j.is_array() || j.size() < 1)
        throw ConfigError(source + ": transfer function points must be a non-empty array");
    std::vector<TfPoint> points;
    for (std::size_t i = 0; i < j.size(); ++i) {
        const JsonReader p(j[i], source, "points[" + std::to_string(i) + "]");
        p.allowOnly({"value", "rgba"});
        points.push_back({p.number("value"), rgbaOf(p, "rgba")});
        if (i > 0 && !(points[i].value >= points[i - 1].value))
            p.fail("value", "must not decrease along the points");
    }
    return points;
}

Scene parseScene(const nlohmann::json& j, const std::string& source) {
    const JsonReader r(j, source, "");
    r.allowOnly({"name", "description", "mode", "camera", "model", "transfer_function",
                 "window", "clip_planes", "quality", "shading", "iso", "labels",
                 "boundary_enhancement", "view_dependent_transparency", "foreground",
                 "background", "fusion"});
    Scene s;
    const std::string mode = r.string("mode", "dvr");
    if (mode == "dvr")
        s.mode = RenderMode::Dvr;
    else if (mode == "mip")
        s.mode = RenderMode::Mip;
    else if (mode == "xray")
        s.mode = RenderMode::Xray;
    else if (mode == "iso")
        s.mode = RenderMode::Iso;
    else if (mode == "labels")
        s.mode = RenderMode::Labels;
    else if (mode == "endoscopy")
        s.mode = RenderMode::Endoscopy;
    else
        r.fail("mode",
               "must be dvr, mip, xray, iso, labels or endoscopy (got \"" + mode + "\")");

    if (r.has("camera")) s.camera = parseCamera(r.raw("camera"), source);

    if (r.has("model")) {
        const JsonReader m = r.child("model");
        m.allowOnly({"matrix"});
        const auto v = m.numbers("matrix", 16);
        std::copy(v.begin(), v.end(), s.model.m.begin());
        if (v[12] != 0 || v[13] != 0 || v[14] != 0 || v[15] != 1)
            m.fail("matrix", "must be affine (last row 0 0 0 1)");
        try {
            (void)inverseAffine(s.model);
        } catch (const std::invalid_argument&) {
            m.fail("matrix", "is singular");
        }
    }

    if (r.has("transfer_function")) {
        const JsonReader t = r.child("transfer_function");
        t.allowOnly({"preset", "points"});
        s.transferFunction.preset = t.string("preset", "");
        if (t.has("points"))
            s.transferFunction.points =
                parseTransferFunctionPoints(t.raw("points"), source + ": transfer_function");
        if (s.transferFunction.preset.empty() && s.transferFunction.points.empty())
            t.fail("preset", "or points must be given");
        if (s.transferFunction.preset.find_first_of("/\\") != std::string::npos)
            t.fail("preset", "must be a bare preset name");
    }

    if (r.has("window")) {
        const JsonReader w = r.child("window");
        w.allowOnly({"center", "width"});
        s.window = WindowLevel{w.number("center"), w.positive("width", 1)};
    }

    if (r.has("clip_planes")) {
        const auto& list = arrayField(r, "clip_planes");
        for (std::size_t i = 0; i < list.size(); ++i) {
            const JsonReader p(list[i], source, "clip_planes[" + std::to_string(i) + "]");
            p.allowOnly({"normal", "offset"});
            ClipPlane c{p.vec3("normal"), p.number("offset", 0)};
            const double n = length(c.normal);
            if (!(n > 0)) p.fail("normal", "must be non-zero");
            c.normal = c.normal / n;  // offsets are then in mm
            c.offset /= n;
            s.clipPlanes.push_back(c);
        }
    }

    if (r.has("quality")) {
        const JsonReader q = r.child("quality");
        q.allowOnly({"step_voxels", "lod_bias", "early_termination", "pixel_coherence"});
        s.quality.stepVoxels = q.positive("step_voxels", s.quality.stepVoxels);
        s.quality.lodBias = q.number("lod_bias", s.quality.lodBias);
        s.quality.earlyTermination = q.number("early_termination", s.quality.earlyTermination);
        if (!(s.quality.earlyTermination > 0 && s.quality.earlyTermination <= 1))
            q.fail("early_termination", "must lie in (0, 1]");
        if (q.has("pixel_coherence")) {
            const JsonReader c = q.child("pixel_coherence");
            c.allowOnly({"tile", "color_tolerance", "depth_tolerance_mm", "value_tolerance"});
            auto& pc = s.quality.pixelCoherence;
            pc.enabled = true;
            pc.tile = c.positiveInt("tile", pc.tile);
            if ((pc.tile & (pc.tile - 1)) != 0 || pc.tile > 64)
                c.fail("tile", "must be a power of two up to 64");
            pc.colorTolerance = c.number("color_tolerance", pc.colorTolerance);
            pc.depthToleranceMm = c.number("depth_tolerance_mm", pc.depthToleranceMm);
            pc.valueTolerance = c.number("value_tolerance", pc.valueTolerance);
            if (pc.colorTolerance < 0 || pc.depthToleranceMm < 0 || pc.valueTolerance < 0)
                c.fail("color_tolerance", "and the other tolerances must be >= 0");
        }
    }

    if (r.has("shading")) {
        const JsonReader h = r.child("shading");
        h.allowOnly({"ambient", "diffuse", "specular", "shininess"});
        s.shading.ambient = h.number("ambient", s.shading.ambient);
        s.shading.diffuse = h.number("diffuse", s.shading.diffuse);
        s.shading.specular = h.number("specular", s.shading.specular);
        s.shading.shininess = h.positive("shininess", s.shading.shininess);
    }

    auto modulation = [&](const char* key, OpacityModulation& m) {
        if (!r.has(key)) return;
        const JsonReader b = r.child(key);
        b.allowOnly({"kc", "ks", "ke", "gradient_scale"});
        m.enabled = true;
        m.kc = b.number("kc", m.kc);
        m.ks = b.number("ks", m.ks);
        m.ke = b.positive("ke", m.ke);
        m.gradientScale = b.positive("gradient_scale", m.gradientScale);
        if (m.kc < 0 || m.ks < 0) b.fail("kc", "and ks must be >= 0");
    };
    modulation("boundary_enhancement", s.boundaryEnhancement);
    modulation("view_dependent_transparency", s.viewDependentTransparency);

    if (r.has("iso")) {
        const JsonReader i = r.child("iso");
        i.allowOnly({"value", "color"});
        s.iso.value = i.number("value", s.iso.value);
        if (i.has("color")) {
            const auto c = i.numbers("color", 3);
            s.iso.color = {c[0], c[1], c[2]};
        }
    }

    if (r.has("foreground")) {
        const JsonReader f = r.child("foreground");
        f.allowOnly({"threshold", "color"});
        s.foreground.threshold = f.number("threshold", s.foreground.threshold);
        if (f.has("color")) {
            const auto c = f.numbers("color", 3);
            for (double x : c)
                if (x < 0 || x > 1) f.fail("color", "components must lie in [0, 1]");
            s.foreground.color = {c[0], c[1], c[2]};
        }
    }

    if (r.has("background")) {
        const auto& list = arrayField(r, "background");
        for (std::size_t i = 0; i < list.size(); ++i) {
            const JsonReader b(list[i], source, "background[" + std::to_string(i) + "]");
            b.allowOnly({"label", "color", "threshold_mm", "visible"});
            const double id = b.number("label");
            if (id < 1 || id > 65535 || id != std::floor(id))
                b.fail("label", "must be an integer label id in [1, 65535]");
            BackgroundObject o;
            o.label = static_cast<std::uint32_t>(id);
            if (b.has("color")) {
                const auto c = b.numbers("color", 3);
                for (double x : c)
                    if (x < 0 || x > 1) b.fail("color", "components must lie in [0, 1]");
                o.color = {c[0], c[1], c[2]};
            }
            o.thresholdMm = b.number("threshold_mm", 0);
            o.visible = b.boolean("visible", true);
            s.background.push_back(o);
        }
    }

    if (r.has("fusion")) {
        const JsonReader f = r.child("fusion");
        f.allowOnly({"opacity_near", "opacity_far", "distance_mm"});
        s.fusion.opacityNear = f.number("opacity_near", s.fusion.opacityNear);
        s.fusion.opacityFar = f.number("opacity_far", s.fusion.opacityFar);
        s.fusion.distanceMm = f.positive("distance_mm", s.fusion.distanceMm);
        if (!(s.fusion.opacityNear >= 0 && s.fusion.opacityNear <= s.fusion.opacityFar &&
              s.fusion.opacityFar <= 1))
            f.fail("opacity_near", "and opacity_far must satisfy 0 <= near <= far <= 1");
    }

    if (r.has("labels")) {
        const auto& list = arrayField(r, "labels");
        for (std::size_t i = 0; i < list.size(); ++i) {
            const JsonReader l(list[i], source, "labels[" + std::to_string(i) + "]");
            l.allowOnly({"id", "rgba", "visible"});
            const double id = l.number("id");
            if (id < 0 || id > 65535 || id != std::floor(id))
                l.fail("id", "must be an integer label id in [0, 65535]");
            LabelStyle style;
            style.id = static_cast<std::uint32_t>(id);
            if (l.has("rgba")) style.rgba = rgbaOf(l, "rgba");
            style.visible = l.boolean("visible", true);
            s.labels.push_back(style);
        }
    }
    return s;
}

Scene parseSceneText(const std::string& text, const std::string& source) {
    return parseScene(detail::parseJsonText(text, source), source);
}

Scene loadScene(const std::filesystem::path& path) {
    return parseSceneText(detail::readTextFile(path), path.string());
}

}  // namespace lightbox::display
