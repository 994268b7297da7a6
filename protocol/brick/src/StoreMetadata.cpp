#include "lightbox/brick/StoreMetadata.h"

#include "lightbox/brick/BrickFormat.h"
#include "lightbox/brick/SurfaceChannel.h"

namespace lightbox::brick {

using nlohmann::json;

json toJson(const StoreMetadata& m) {
    const auto& g = m.geometry;
    OctreeLayout layout(g.dims, m.brickSize);
    json levels = json::array();
    for (int l = 0; l < layout.levelCount(); ++l) {
        const auto lg = layout.levelGeometry(g, l);
        levels.push_back({{"level", l},
                          {"dims", lg.dims},
                          {"grid", layout.level(l).grid},
                          {"spacing", lg.spacing},
                          {"origin", lg.origin}});
    }
    json labels = json::array();
    for (const auto& li : m.labels)
        labels.push_back({{"id", li.id}, {"name", li.name}, {"rgb", li.rgb}});
    json channels = {{"scalar", {{"dtype", scalarTypeName(m.scalarType)}}}};
    if (m.hasGradient)
        channels["gradient"] = {{"dtype", "int8x4"}, {"encoding", kGradientEncoding}};
    if (m.hasLabels) channels["label"] = {{"dtype", "uint16"}};
    if (m.hasSurfaces)
        channels["surface"] = {{"dtype", "int8"},
                               {"encoding", kSurfaceEncoding},
                               {"bandVoxels", kSurfaceBandVoxels},
                               {"openingRadiusVoxels", m.surfaceOpeningVoxels},
                               {"labels", m.surfaceLabels}};
    return {
        {"format", "lightbox-brick-store"},
        {"version", kFormatVersion},
        {"dims", g.dims},
        {"spacing", g.spacing},
        {"origin", g.origin},
        {"direction", g.direction},
        {"coordinateSystem", "LPS"},
        {"dtype", scalarTypeName(m.scalarType)},
        {"rescale", {{"slope", m.rescaleSlope}, {"intercept", m.rescaleIntercept}}},
        {"units", m.units},
        {"modality", m.modality},
        {"sourceFormat", m.sourceFormat},
        {"description", m.description},
        {"brickSize", m.brickSize},
        {"apron", kApron},
        {"valueRange",
         {{"stored", {m.storedMin, m.storedMax}},
          {"real", {m.realValue(m.storedMin), m.realValue(m.storedMax)}}}},
        {"histogram",
         {{"range", {m.histogramMin, m.histogramMax}}, {"counts", m.histogram}}},
        {"channels", channels},
        {"labels", labels},
        {"levels", levels},
        {"createdBy", m.createdBy},
    };
}

namespace {
template <typename T>
T field(const json& j, const char* key) {
    if (!j.contains(key)) throw StoreError(std::string("metadata lacks '") + key + "'");
    try {
        return j.at(key).get<T>();
    } catch (const json::exception&) {
        throw StoreError(std::string("metadata field '") + key + "' has the wrong type");
    }
}
}  // namespace

StoreMetadata metadataFromJson(const json& j) {
    if (!j.is_object()) throw StoreError("metadata is not a JSON object");
    StoreMetadata m;
    m.geometry.dims = field<Index3>(j, "dims");
    m.geometry.spacing = field<Vec3d>(j, "spacing");
    m.geometry.origin = field<Vec3d>(j, "origin");
    m.geometry.direction = field<std::array<double, 9>>(j, "direction");
    const auto dtype = parseScalarType(field<std::string>(j, "dtype"));
    if (!dtype) throw StoreError("metadata has an unknown dtype");
    m.scalarType = *dtype;
    const auto rescale = field<json>(j, "rescale");
    m.rescaleSlope = field<double>(rescale, "slope");
    m.rescaleIntercept = field<double>(rescale, "intercept");
    m.units = field<std::string>(j, "units");
    m.modality = field<std::string>(j, "modality");
    m.sourceFormat = field<std::string>(j, "sourceFormat");
    m.description = field<std::string>(j, "description");
    // Stores before UIDs left them carried "seriesUids": it is ignored, never passed on.
    m.brickSize = field<int>(j, "brickSize");
    const auto range = field<json>(j, "valueRange");
    const auto stored = field<std::array<double, 2>>(range, "stored");
    m.storedMin = stored[0];
    m.storedMax = stored[1];
    const auto hist = field<json>(j, "histogram");
    const auto hr = field<std::array<double, 2>>(hist, "range");
    m.histogramMin = hr[0];
    m.histogramMax = hr[1];
    m.histogram = field<std::vector<std::uint64_t>>(hist, "counts");
    const auto channels = field<json>(j, "channels");
    m.hasGradient = channels.contains("gradient");
    m.hasLabels = channels.contains("label");
    m.hasSurfaces = channels.contains("surface");
    if (m.hasSurfaces) {
        const auto surface = field<json>(channels, "surface");
        if (field<float>(surface, "bandVoxels") != kSurfaceBandVoxels)
            throw StoreError("metadata's surface channel has an unknown band");
        m.surfaceOpeningVoxels = field<double>(surface, "openingRadiusVoxels");
        m.surfaceLabels = field<std::vector<std::uint32_t>>(surface, "labels");
    }
    for (const auto& l : field<json>(j, "labels")) {
        LabelInfo li;
        li.id = field<std::uint32_t>(l, "id");
        li.name = field<std::string>(l, "name");
        li.rgb = field<std::array<std::uint8_t, 3>>(l, "rgb");
        m.labels.push_back(li);
    }
    m.createdBy = field<std::string>(j, "createdBy");
    for (double s : m.geometry.spacing)
        if (!(s > 0)) throw StoreError("metadata spacing must be positive");
    return m;
}

}  // namespace lightbox::brick
