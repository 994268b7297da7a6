/// @brief The text header of a NRRD file: fields, key/value pairs and the grid they describe.
#include "NrrdHeader.h"

#include "RawVolumeSource.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>
#include <vector>

namespace lightbox::volume {
namespace {

std::string trim(std::string s) {
    auto notSpace = [](unsigned char c) { return !std::isspace(c); };
    s.erase(s.begin(), std::find_if(s.begin(), s.end(), notSpace));
    s.erase(std::find_if(s.rbegin(), s.rend(), notSpace).base(), s.end());
    return s;
}

std::vector<double> numbers(const std::string& s) {
    std::string t = s;
    for (char& c : t)
        if (c == '(' || c == ')' || c == ',') c = ' ';
    std::istringstream in(t);
    std::vector<double> out;
    double v;
    while (in >> v) out.push_back(v);
    return out;
}

}  // namespace

NrrdHeader NrrdHeader::read(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path.string() + ": cannot open NRRD file");
    std::string line;
    if (!std::getline(in, line) || line.rfind("NRRD", 0) != 0)
        throw InputError(path.string() + ": not a NRRD file (no NRRD magic)");
    NrrdHeader h;
    std::uint64_t bytes = line.size() + 1;
    bool ended = false;
    while (std::getline(in, line)) {
        bytes += line.size() + (in.eof() ? 0 : 1);
        if (bytes > (1u << 20)) throw InputError(path.string() + ": NRRD header too long");
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line.empty()) {  // end of header; the data follows
            ended = true;
            break;
        }
        if (line[0] == '#') continue;
        if (auto kv = line.find(":="); kv != std::string::npos) {
            h.keyValues[trim(line.substr(0, kv))] = trim(line.substr(kv + 2));
        } else if (auto f = line.find(':'); f != std::string::npos) {
            std::string key = trim(line.substr(0, f));
            std::transform(key.begin(), key.end(), key.begin(),
                           [](unsigned char c) { return std::tolower(c); });
            h.fields[key] = trim(line.substr(f + 1));
        }
    }
    h.dataOffset = ended ? bytes : 0;
    if (!ended && !h.fields.count("data file") && !h.fields.count("datafile"))
        throw InputError(path.string() + ": NRRD header has no blank line before the data");
    return h;
}

VolumeGeometry NrrdHeader::geometry(const brick::Index3& dims,
                                    const std::filesystem::path& path) const {
    const std::string what = path.string();
    GridAffine aff;
    std::string space;
    if (auto it = fields.find("space"); it != fields.end()) space = it->second;
    std::transform(space.begin(), space.end(), space.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    auto dirIt = fields.find("space directions");
    if (dirIt != fields.end()) {
        // One "(x,y,z)" per axis; "none" marks a non-spatial (vector) axis.
        std::vector<std::vector<double>> axes;
        std::istringstream in(dirIt->second);
        std::string tok;
        while (in >> tok) {
            if (tok == "none") {
                axes.push_back({});
                continue;
            }
            std::string vec = tok;
            while (vec.find(')') == std::string::npos && in >> tok) vec += tok;
            axes.push_back(numbers(vec));
        }
        std::vector<std::vector<double>> spatial;
        for (auto& a : axes)
            if (!a.empty()) spatial.push_back(a);
        if (spatial.size() != 3 && !(spatial.size() == 2 && dims[2] == 1))
            throw InputError(what + ": NRRD space directions must give 3 spatial axes");
        for (std::size_t c = 0; c < spatial.size(); ++c) {
            if (spatial[c].size() < 3)
                throw InputError(what + ": NRRD space directions must be 3-vectors");
            for (int r = 0; r < 3; ++r) aff.linear[r * 3 + c] = spatial[c][r];
        }
        if (spatial.size() == 2) {
            for (int r = 0; r < 3; ++r) aff.linear[r * 3 + 2] = 0;
            aff.linear[8] = 1;
        }
    } else if (auto sp = fields.find("spacings"); sp != fields.end()) {
        const auto s = numbers(sp->second);
        for (int c = 0; c < 3; ++c) {
            const double v = c < int(s.size()) && std::isfinite(s[c]) ? s[c] : 1.0;
            aff.linear[c * 3 + c] = v;
        }
    }
    if (auto org = fields.find("space origin"); org != fields.end()) {
        const auto o = numbers(org->second);
        if (o.size() < 3) throw InputError(what + ": NRRD space origin must be a 3-vector");
        aff.translation = {o[0], o[1], o[2]};
    }
    // Anatomical spaces other than LPS flip the x and/or y axes.
    bool flipX = false, flipY = false;
    if (space == "right-anterior-superior" || space == "ras")
        flipX = flipY = true;
    else if (space == "left-anterior-superior" || space == "las")
        flipY = true;
    else if (space == "right-posterior-superior" || space == "rps")
        flipX = true;
    else if (!space.empty() && space != "left-posterior-superior" && space != "lps" &&
             space != "scanner-xyz" && space != "3d-right-handed")
        throw InputError(what + ": unsupported NRRD space \"" + space + "\"");
    for (int c = 0; c < 3; ++c) {
        if (flipX) aff.linear[0 * 3 + c] = -aff.linear[0 * 3 + c];
        if (flipY) aff.linear[1 * 3 + c] = -aff.linear[1 * 3 + c];
    }
    if (flipX) aff.translation[0] = -aff.translation[0];
    if (flipY) aff.translation[1] = -aff.translation[1];
    return geometryFromAffine(aff, dims, what);
}

namespace {

std::optional<StoredType> nrrdType(std::string t) {
    std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
    static const std::pair<const char*, StoredType> names[] = {
        {"signed char", StoredType::Int8},
        {"int8", StoredType::Int8},
        {"int8_t", StoredType::Int8},
        {"uchar", StoredType::UInt8},
        {"unsigned char", StoredType::UInt8},
        {"uint8", StoredType::UInt8},
        {"uint8_t", StoredType::UInt8},
        {"short", StoredType::Int16},
        {"short int", StoredType::Int16},
        {"signed short", StoredType::Int16},
        {"signed short int", StoredType::Int16},
        {"int16", StoredType::Int16},
        {"int16_t", StoredType::Int16},
        {"ushort", StoredType::UInt16},
        {"unsigned short", StoredType::UInt16},
        {"unsigned short int", StoredType::UInt16},
        {"uint16", StoredType::UInt16},
        {"uint16_t", StoredType::UInt16},
        {"int", StoredType::Int32},
        {"signed int", StoredType::Int32},
        {"int32", StoredType::Int32},
        {"int32_t", StoredType::Int32},
        {"uint", StoredType::UInt32},
        {"unsigned int", StoredType::UInt32},
        {"uint32", StoredType::UInt32},
        {"uint32_t", StoredType::UInt32},
        {"float", StoredType::Float32},
        {"double", StoredType::Float64}};
    for (const auto& [n, st] : names)
        if (t == n) return st;
    return std::nullopt;
}

}  // namespace

std::unique_ptr<VolumeSource> openNrrdVolume(const std::filesystem::path& path) {
    const std::string what = path.string();
    const NrrdHeader h = NrrdHeader::read(path);
    auto field = [&](const char* k) {
        auto it = h.fields.find(k);
        return it == h.fields.end() ? std::string() : it->second;
    };
    const auto type = nrrdType(field("type"));
    if (!type) throw InputError(what + ": unsupported NRRD type \"" + field("type") + "\"");
    const int dimension = std::atoi(field("dimension").c_str());
    std::vector<std::int64_t> sizes;
    {
        std::istringstream in(field("sizes"));
        std::int64_t v;
        while (in >> v) sizes.push_back(v);
    }
    if (dimension < 2 || dimension > 4 || int(sizes.size()) != dimension)
        throw InputError(what + ": NRRD dimension " + std::to_string(dimension) + " with " +
                         std::to_string(sizes.size()) + " sizes is not a 2D/3D image");
    for (auto s : sizes)
        if (s <= 0) throw InputError(what + ": NRRD sizes must be positive");
    // Axes whose kind is not spatial (or whose space direction is "none") are vector axes.
    std::vector<std::string> kinds;
    {
        std::istringstream in(field("kinds"));
        std::string k;
        while (in >> k) kinds.push_back(k);
    }
    std::vector<bool> spatial(std::size_t(dimension), true);
    if (int(kinds.size()) == dimension)
        for (int a = 0; a < dimension; ++a)
            spatial[a] = kinds[a] == "domain" || kinds[a] == "space" || kinds[a] == "time";
    if (auto dirs = field("space directions"); !dirs.empty()) {
        std::istringstream in(dirs);
        std::string tok;
        for (int a = 0; a < dimension && in >> tok; ++a) {
            if (tok == "none") spatial[a] = false;
            while (tok.find(')') == std::string::npos && tok != "none" && in >> tok) {
            }
        }
    }
    brick::Index3 dims{1, 1, 1};
    int axis = 0;
    for (int a = 0; a < dimension; ++a) {
        if (!spatial[a]) {
            if (sizes[a] != 1)
                throw InputError(what + ": NRRD axis " + std::to_string(a) + " holds " +
                                 std::to_string(sizes[a]) +
                                 " components; only scalar volumes are supported");
            continue;
        }
        if (axis == 3)
            throw InputError(what + ": NRRD has more than 3 spatial axes (4D is not supported)");
        dims[axis++] = sizes[a];
    }
    std::string encoding = field("encoding");
    std::transform(encoding.begin(), encoding.end(), encoding.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    RawLayout layout;
    layout.stored = *type;
    if (encoding == "gzip" || encoding == "gz")
        layout.gzip = true;
    else if (encoding != "raw")
        throw InputError(what + ": NRRD encoding \"" + encoding +
                         "\" unsupported (raw and gzip are)");
    std::string endian = field("endian");
    layout.bigEndian = endian == "big";
    for (const char* skip : {"byte skip", "byteskip", "line skip", "lineskip"})
        if (!field(skip).empty() && std::atoll(field(skip).c_str()) != 0)
            throw InputError(what + ": NRRD \"" + skip + "\" is not supported");
    std::string dataFile = field("data file");
    if (dataFile.empty()) dataFile = field("datafile");
    if (!dataFile.empty()) {
        if (dataFile.rfind("LIST", 0) == 0 || dataFile.find(' ') != std::string::npos)
            throw InputError(what + ": NRRD data split over several files is not supported");
        layout.file = path.parent_path() / dataFile;
    } else {
        layout.file = path;
        if (layout.gzip)
            layout.fileOffset = h.dataOffset;
        else
            layout.byteOffset = h.dataOffset;
        layout.allowTrailingBytes = !layout.gzip;
    }
    VolumeInfo info;
    info.sourceFormat = "nrrd";
    info.geometry = h.geometry(dims, path);
    info.description = field("content");
    return std::make_unique<RawVolumeSource>(std::move(info), std::move(layout));
}

}  // namespace lightbox::volume
