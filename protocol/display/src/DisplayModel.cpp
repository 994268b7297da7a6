/// @brief Parses config/displays/*.json into DisplayModel, refusing inconsistent geometry.
#include "lightbox/display/DisplayModel.h"
#include "lightbox/display/Scene.h"

#include "JsonReading.h"

#include <cmath>

namespace lightbox::display {

using detail::JsonReader;

namespace {

Projector parseProjector(const JsonReader& r) {
    r.allowOnly({"emitter", "image_min", "image_max"});
    Projector p;
    p.emitter = r.vec3("emitter");
    const auto lo = r.numbers("image_min", 2);
    const auto hi = r.numbers("image_max", 2);
    p.imageMinX = lo[0];
    p.imageMinY = lo[1];
    p.imageMaxX = hi[0];
    p.imageMaxY = hi[1];
    // Emitters sit behind the screen (z < 0): eq. 4 divides by E_z.
    if (!(p.emitter.z < 0)) r.fail("emitter", "must lie behind the screen (z < 0)");
    if (!(p.imageMaxX > p.imageMinX) || !(p.imageMaxY > p.imageMinY))
        r.fail("image_max", "must exceed image_min on both axes");
    return p;
}

LightFieldDisplay parseLightField(const JsonReader& r) {
    LightFieldDisplay d;
    d.projectorWidth = r.positiveInt("projector_width");
    d.projectorHeight = r.positiveInt("projector_height");
    const JsonReader viewer = r.child("viewer");
    viewer.allowOnly({"height_mm", "distance_mm"});
    d.viewerHeightMm = viewer.number("height_mm", 0);
    d.viewerDistanceMm = viewer.positive("distance_mm", 1000);
    const JsonReader screen = r.child("screen");
    screen.allowOnly({"width_mm", "height_mm"});
    d.screenWidthMm = screen.positive("width_mm", 500);
    d.screenHeightMm = screen.positive("height_mm", 375);
    d.pixelSizeMm = r.positive("pixel_size_mm", 1.25);
    d.beamAngleDeg = r.positive("beam_angle_deg", 0.8);
    d.fieldOfViewDeg = r.positive("field_of_view_deg", 50);
    d.depthRangeMm = r.number("depth_range_mm", 0);
    if (d.depthRangeMm < 0) r.fail("depth_range_mm", "must be >= 0");
    if (!r.has("projectors") || !r.raw("projectors").is_array() || r.raw("projectors").empty())
        r.fail("projectors", "must be a non-empty array");
    const auto& list = r.raw("projectors");
    for (std::size_t i = 0; i < list.size(); ++i)
        d.projectors.push_back(parseProjector(
            JsonReader(list[i], r.source(), r.where("projectors[" + std::to_string(i) + "]"))));
    if (r.has("dvi")) {
        const JsonReader dvi = r.child("dvi");
        dvi.allowOnly({"outputs", "width", "height", "tile_columns", "tile_rows", "header_rows"});
        auto& o = d.dvi;
        o.outputs = dvi.positiveInt("outputs");
        o.width = dvi.positiveInt("width");
        o.height = dvi.positiveInt("height");
        o.tileColumns = dvi.positiveInt("tile_columns");
        o.tileRows = dvi.positiveInt("tile_rows");
        o.headerRows = static_cast<int>(dvi.number("header_rows", 0));
        if (o.tileColumns * d.projectorWidth > o.width ||
            o.headerRows + o.tileRows * d.projectorHeight > o.height)
            dvi.fail("tile_columns", "tiles of the projector size do not fit the frame");
    }
    return d;
}

LenticularDisplay parseLenticular(const JsonReader& r) {
    LenticularDisplay d;
    d.width = r.positiveInt("width");
    d.height = r.positiveInt("height");
    d.pixelPitchMm = r.positive("pixel_pitch_mm", d.pixelPitchMm);
    d.lensPitchMm = r.positive("lens_pitch_mm", d.lensPitchMm);
    d.gapMm = r.positive("gap_mm", d.gapMm);
    d.views = r.positiveInt("views", d.views);
    d.viewingDistanceMm = r.positive("viewing_distance_mm", d.viewingDistanceMm);
    d.slant = r.number("slant", 0);
    d.offsetPx = r.number("offset_px", 0);
    return d;
}

QuiltDisplay parseQuilt(const JsonReader& r) {
    QuiltDisplay d;
    d.views = r.positiveInt("views");
    d.columns = r.positiveInt("columns");
    d.rows = r.positiveInt("rows");
    d.viewWidth = r.positiveInt("view_width");
    d.viewHeight = r.positiveInt("view_height");
    const JsonReader screen = r.child("screen");
    screen.allowOnly({"width_mm", "height_mm"});
    d.screenWidthMm = screen.positive("width_mm", d.screenWidthMm);
    d.screenHeightMm = screen.positive("height_mm", d.screenHeightMm);
    d.viewingDistanceMm = r.positive("viewing_distance_mm", d.viewingDistanceMm);
    d.viewConeDeg = r.positive("view_cone_deg", d.viewConeDeg);
    if (d.views > d.columns * d.rows) r.fail("views", "exceed columns x rows");
    if (d.views < 2) r.fail("views", "must be at least 2");
    return d;
}

}  // namespace

DviTile dviTile(const LightFieldDisplay& d, int projector) {
    const DviLayout& o = d.dvi;
    const int perOutput = o.tileColumns * o.tileRows;
    if (perOutput <= 0 || o.outputs <= 0)
        throw ConfigError("display has no DVI layout");
    if (projector < 0 || projector >= int(d.projectors.size()))
        throw ConfigError("projector " + std::to_string(projector) + " does not exist");
    DviTile t;
    t.batch = projector / o.projectorsPerFrame();
    const int q = projector % o.projectorsPerFrame();
    t.output = q / perOutput;
    t.tile = q % perOutput;
    t.x = (t.tile % o.tileColumns) * d.projectorWidth;
    t.y = o.headerRows + (t.tile / o.tileColumns) * d.projectorHeight;
    return t;
}

int DisplayModel::imageCount() const {
    switch (kind) {
    case DisplayKind::Mono: return 1;
    case DisplayKind::Stereo: return 2;
    case DisplayKind::LightField: return static_cast<int>(lightField.projectors.size());
    case DisplayKind::Lenticular: return 1;
    case DisplayKind::Quilt: return quilt.views;
    case DisplayKind::Endoscope: return 1;
    }
    return 0;
}

int DisplayModel::imageWidth() const {
    switch (kind) {
    case DisplayKind::Mono: return mono.width;
    case DisplayKind::Stereo: return stereo.width;
    case DisplayKind::LightField: return lightField.projectorWidth;
    case DisplayKind::Lenticular: return lenticular.width;
    case DisplayKind::Quilt: return quilt.viewWidth;
    case DisplayKind::Endoscope: return endoscope.width;
    }
    return 0;
}

int DisplayModel::imageHeight() const {
    switch (kind) {
    case DisplayKind::Mono: return mono.height;
    case DisplayKind::Stereo: return stereo.height;
    case DisplayKind::LightField: return lightField.projectorHeight;
    case DisplayKind::Lenticular: return lenticular.height;
    case DisplayKind::Quilt: return quilt.viewHeight;
    case DisplayKind::Endoscope: return endoscope.height;
    }
    return 0;
}

std::string_view displayKindName(DisplayKind kind) {
    switch (kind) {
    case DisplayKind::Mono: return "mono";
    case DisplayKind::Stereo: return "stereo";
    case DisplayKind::LightField: return "light_field";
    case DisplayKind::Lenticular: return "lenticular";
    case DisplayKind::Quilt: return "quilt";
    case DisplayKind::Endoscope: return "endoscope";
    }
    return "?";
}

DisplayModel parseDisplay(const nlohmann::json& j, const std::string& source) {
    const JsonReader r(j, source, "");
    DisplayModel d;
    d.name = r.string("name", "");
    const std::string type = r.string("type");
    if (type == "mono") {
        r.allowOnly({"name", "description", "type", "width", "height", "camera"});
        d.kind = DisplayKind::Mono;
        d.mono.width = r.positiveInt("width");
        d.mono.height = r.positiveInt("height");
        if (r.has("camera")) d.mono.camera = parseCamera(r.raw("camera"), source);
        if (d.mono.camera && d.mono.camera->type == CameraType::Endoscope)
            r.fail("camera", "of type endoscope needs the endoscope display type");
    } else if (type == "stereo") {
        r.allowOnly({"name", "description", "type", "width", "height", "eye_separation_mm"});
        d.kind = DisplayKind::Stereo;
        d.stereo.width = r.positiveInt("width");
        d.stereo.height = r.positiveInt("height");
        d.stereo.eyeSeparationMm = r.positive("eye_separation_mm", 65);
    } else if (type == "light_field") {
        r.allowOnly({"name", "description", "type", "projector_width", "projector_height",
                     "viewer", "screen", "pixel_size_mm", "beam_angle_deg",
                     "field_of_view_deg", "depth_range_mm", "projectors", "dvi"});
        d.kind = DisplayKind::LightField;
        d.lightField = parseLightField(r);
    } else if (type == "lenticular") {
        r.allowOnly({"name", "description", "type", "width", "height", "pixel_pitch_mm",
                     "lens_pitch_mm", "gap_mm", "views", "viewing_distance_mm", "slant",
                     "offset_px"});
        d.kind = DisplayKind::Lenticular;
        d.lenticular = parseLenticular(r);
    } else if (type == "quilt") {
        r.allowOnly({"name", "description", "type", "views", "columns", "rows", "view_width",
                     "view_height", "screen", "viewing_distance_mm", "view_cone_deg"});
        d.kind = DisplayKind::Quilt;
        d.quilt = parseQuilt(r);
    } else if (type == "endoscope") {
        r.allowOnly({"name", "description", "type", "width", "height"});
        d.kind = DisplayKind::Endoscope;
        d.endoscope.width = r.positiveInt("width");
        d.endoscope.height = r.positiveInt("height");
        if (d.endoscope.width != d.endoscope.height)
            r.fail("height", "must equal width (the endoscope image is round)");
    } else {
        r.fail("type", "must be mono, stereo, light_field, lenticular, quilt or endoscope (got \"" +
                           type + "\")");
    }
    return d;
}

DisplayModel parseDisplayText(const std::string& text, const std::string& source) {
    return parseDisplay(detail::parseJsonText(text, source), source);
}

DisplayModel loadDisplay(const std::filesystem::path& path) {
    return parseDisplayText(detail::readTextFile(path), path.string());
}

}  // namespace lightbox::display
