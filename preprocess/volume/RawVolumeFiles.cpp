/// @brief Raw arrays described by a JSON sidecar, an Open SciVis name, or a vtk.js index.json.
#include "GridAffine.h"
#include "RawVolumeSource.h"
#include "VolumeFiles.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <regex>
#include <sstream>

namespace lightbox::volume {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json readJsonFile(const fs::path& p, const std::string& forWhat) {
    std::ifstream in(p);
    if (!in) throw InputError(p.string() + ": cannot open " + forWhat);
    try {
        return json::parse(in);
    } catch (const json::exception& e) {
        std::string msg = e.what();
        for (char& c : msg)
            if (c == '\n' || c == '\r') c = ' ';
        throw InputError(p.string() + ": broken JSON: " + msg);
    }
}

std::array<double, 3> numberTriple(const json& j, const char* key, const fs::path& where) {
    if (!j.contains(key)) throw InputError(where.string() + ": missing \"" + key + "\"");
    const json& v = j.at(key);
    if (!v.is_array() || v.size() != 3)
        throw InputError(where.string() + ": \"" + key + "\" must be an array of 3 numbers");
    std::array<double, 3> out{};
    for (int i = 0; i < 3; ++i) {
        if (!v[i].is_number())
            throw InputError(where.string() + ": \"" + key + "\" must be an array of 3 numbers");
        out[i] = v[i].get<double>();
        if (!std::isfinite(out[i]))
            throw InputError(where.string() + ": \"" + key + "\" holds a non-finite number");
    }
    return out;
}

brick::Index3 dimsTriple(const json& j, const char* key, const fs::path& where) {
    const auto d = numberTriple(j, key, where);
    brick::Index3 out{};
    for (int i = 0; i < 3; ++i) {
        if (d[i] != std::floor(d[i]) || d[i] <= 0 || d[i] > 1e9)
            throw InputError(where.string() + ": \"" + key + "\" must hold 3 positive integers");
        out[i] = static_cast<std::int64_t>(d[i]);
    }
    return out;
}

// The affine of origin + D * diag(s) * ijk; D row-major, columns the axes.
VolumeGeometry axisGeometry(const brick::Index3& dims, const std::array<double, 3>& spacing,
                            const std::array<double, 3>& origin, const std::array<double, 9>& d,
                            const fs::path& where) {
    for (int a = 0; a < 3; ++a)
        if (!(spacing[a] > 0))
            throw InputError(where.string() + ": spacing must hold 3 positive numbers");
    GridAffine aff;
    aff.translation = origin;
    // Normalise D's columns first so that spacing stays exactly what the file says.
    for (int c = 0; c < 3; ++c) {
        double n = 0;
        for (int r = 0; r < 3; ++r) n += d[r * 3 + c] * d[r * 3 + c];
        n = std::sqrt(n);
        if (!(n > 1e-9)) throw InputError(where.string() + ": direction has a zero column");
        for (int r = 0; r < 3; ++r) aff.linear[r * 3 + c] = d[r * 3 + c] / n * spacing[c];
    }
    VolumeGeometry g = geometryFromAffine(aff, dims, where.string());
    g.spacing = spacing;
    return g;
}

fs::path sidecarFor(const fs::path& raw) {
    fs::path p = raw;
    if (p.extension() == ".gz") p.replace_extension();
    return p.replace_extension(".json");
}

std::optional<StoredType> parseStoredType(const std::string& s) {
    static const std::pair<const char*, StoredType> names[] = {
        {"int8", StoredType::Int8},       {"uint8", StoredType::UInt8},
        {"int16", StoredType::Int16},     {"uint16", StoredType::UInt16},
        {"int32", StoredType::Int32},     {"uint32", StoredType::UInt32},
        {"float32", StoredType::Float32}, {"float64", StoredType::Float64}};
    for (const auto& [n, t] : names)
        if (s == n) return t;
    return std::nullopt;
}

}  // namespace

std::unique_ptr<VolumeSource> openRawVolume(const fs::path& rawPath) {
    const bool gz = rawPath.extension() == ".gz";
    if (!fs::is_regular_file(rawPath))
        throw InputError(rawPath.string() + ": raw volume file not found");
    const fs::path sidecar = sidecarFor(rawPath);
    VolumeInfo info;
    info.sourceFormat = "raw";
    RawLayout layout;
    layout.file = rawPath;
    layout.gzip = gz;
    if (fs::exists(sidecar)) {
        const json j = readJsonFile(sidecar, "raw sidecar");
        if (!j.is_object()) throw InputError(sidecar.string() + ": sidecar must be a JSON object");
        const auto dims = dimsTriple(j, "dims", sidecar);
        const auto spacing = numberTriple(j, "spacing", sidecar);
        const auto origin = numberTriple(j, "origin", sidecar);
        if (!j.contains("dtype") || !j["dtype"].is_string())
            throw InputError(sidecar.string() + ": missing \"dtype\" string");
        const std::string dtype = j["dtype"].get<std::string>();
        const auto st = brick::parseScalarType(dtype);
        if (!st)
            throw InputError(sidecar.string() + ": unknown dtype \"" + dtype +
                             "\" (expected uint8, int16, uint16 or float32)");
        static const StoredType fromScalar[] = {StoredType::UInt8, StoredType::Int16,
                                                StoredType::UInt16, StoredType::Float32};
        layout.stored = fromScalar[static_cast<int>(*st)];
        std::array<double, 9> d{1, 0, 0, 0, 1, 0, 0, 0, 1};
        if (j.contains("direction")) {
            const json& dj = j["direction"];
            if (!dj.is_array() || dj.size() != 9)
                throw InputError(sidecar.string() + ": \"direction\" must be 9 numbers");
            for (int i = 0; i < 9; ++i) {
                if (!dj[i].is_number())
                    throw InputError(sidecar.string() + ": \"direction\" must be 9 numbers");
                d[i] = dj[i].get<double>();
            }
        }
        info.geometry = axisGeometry(dims, spacing, origin, d, sidecar);
        if (j.contains("modality") && j["modality"].is_string())
            info.modality = j["modality"].get<std::string>();
    } else {
        // Open SciVis datasets name their layout: engine_256x256x128_uint8.raw
        static const std::regex scivis(
            R"(^.*_(\d+)x(\d+)x(\d+)_(u?int8|u?int16|u?int32|float32|float64)\.raw(\.gz)?$)");
        std::smatch m;
        const std::string name = rawPath.filename().string();
        if (!std::regex_match(name, m, scivis))
            throw InputError(rawPath.string() + ": no sidecar " + sidecar.filename().string() +
                             " and the name does not follow NAME_NXxNYxNZ_DTYPE.raw");
        brick::Index3 dims{std::stoll(m[1]), std::stoll(m[2]), std::stoll(m[3])};
        if (dims[0] <= 0 || dims[1] <= 0 || dims[2] <= 0)
            throw InputError(rawPath.string() + ": dims in the name must be positive");
        layout.stored = *parseStoredType(m[4]);
        info.geometry =
            axisGeometry(dims, {1, 1, 1}, {0, 0, 0}, {1, 0, 0, 0, 1, 0, 0, 0, 1}, rawPath);
        info.description = "Open SciVis raw (spacing 1 mm assumed)";
    }
    return std::make_unique<RawVolumeSource>(std::move(info), std::move(layout));
}

std::unique_ptr<VolumeSource> openVtkJsVolume(const fs::path& path) {
    const fs::path index = fs::is_directory(path) ? path / "index.json" : path;
    if (!fs::is_regular_file(index))
        throw InputError(path.string() + ": no vtk.js index.json found");
    const json j = readJsonFile(index, "vtk.js index");
    try {
        if (j.value("vtkClass", "") != "vtkImageData")
            throw InputError(index.string() + ": vtk.js dataset is not a vtkImageData");
        const json& arrays = j.at("pointData").at("arrays");
        if (!arrays.is_array() || arrays.empty())
            throw InputError(index.string() + ": vtk.js image has no point data array");
        const json* chosen = &arrays[0];
        for (const auto& a : arrays)
            if (a.at("data").at("ref").value("registration", "") == "setScalars") {
                chosen = &a;
                break;
            }
        const json& data = chosen->at("data");
        const int comps = data.value("numberOfComponents", 1);
        if (comps != 1)
            throw InputError(index.string() + ": vtk.js array has " + std::to_string(comps) +
                             " components; only scalar images are supported");
        static const std::pair<const char*, StoredType> types[] = {
            {"Int8Array", StoredType::Int8},       {"Uint8Array", StoredType::UInt8},
            {"Int16Array", StoredType::Int16},     {"Uint16Array", StoredType::UInt16},
            {"Int32Array", StoredType::Int32},     {"Uint32Array", StoredType::UInt32},
            {"Float32Array", StoredType::Float32}, {"Float64Array", StoredType::Float64}};
        const std::string dt = data.at("dataType").get<std::string>();
        std::optional<StoredType> st;
        for (const auto& [n, t] : types)
            if (dt == n) st = t;
        if (!st) throw InputError(index.string() + ": unsupported vtk.js dataType " + dt);
        const json& ref = data.at("ref");
        const std::string enc = ref.value("encode", "LittleEndian");
        if (enc != "LittleEndian")
            throw InputError(index.string() + ": unsupported vtk.js encoding " + enc);
        const fs::path base = index.parent_path() / ref.value("basepath", "data");
        const std::string id = ref.at("id").get<std::string>();
        RawLayout layout;
        layout.stored = *st;
        if (fs::is_regular_file(base / (id + ".gz"))) {
            layout.file = base / (id + ".gz");
            layout.gzip = true;
        } else {
            layout.file = base / id;
        }
        const json& ext = j.at("extent");
        if (!ext.is_array() || ext.size() != 6)
            throw InputError(index.string() + ": vtk.js extent must be 6 integers");
        brick::Index3 dims{};
        std::array<double, 3> first{};
        for (int a = 0; a < 3; ++a) {
            const auto lo = ext[2 * a].get<std::int64_t>(), hi = ext[2 * a + 1].get<std::int64_t>();
            dims[a] = hi - lo + 1;
            first[a] = double(lo);
            if (dims[a] <= 0) throw InputError(index.string() + ": empty vtk.js extent");
        }
        if (data.contains("size") &&
            data["size"].get<std::int64_t>() != dims[0] * dims[1] * dims[2])
            throw InputError(index.string() + ": vtk.js array size disagrees with its extent");
        const auto spacing = numberTriple(j, "spacing", index);
        auto origin = numberTriple(j, "origin", index);
        std::array<double, 9> d{1, 0, 0, 0, 1, 0, 0, 0, 1};
        if (j.contains("direction")) {
            const json& dj = j["direction"];
            if (!dj.is_array() || dj.size() != 9)
                throw InputError(index.string() + ": vtk.js direction must be 9 numbers");
            // vtk.js stores the direction column by column (gl-matrix order).
            for (int c = 0; c < 3; ++c)
                for (int r = 0; r < 3; ++r) d[r * 3 + c] = dj[c * 3 + r].get<double>();
        }
        VolumeInfo info;
        info.sourceFormat = "vtkjs";
        info.description = j.contains("metadata") ? j["metadata"].value("name", "") : "";
        info.geometry = axisGeometry(dims, spacing, origin, d, index);
        // A non-zero extent start moves the first voxel, not the origin.
        info.geometry.origin = info.geometry.voxelToPatient(first);
        return std::make_unique<RawVolumeSource>(std::move(info), std::move(layout));
    } catch (const json::exception& e) {
        throw InputError(index.string() + ": malformed vtk.js index: " + e.what());
    }
}

}  // namespace lightbox::volume
