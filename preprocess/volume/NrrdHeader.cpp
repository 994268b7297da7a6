/// @brief The text header of a NRRD file: fields, key/value pairs and the grid they describe.
#include "NrrdHeader.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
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
    std::size_t bytes = 0;
    while (std::getline(in, line)) {
        bytes += line.size();
        if (bytes > (1u << 20)) throw InputError(path.string() + ": NRRD header too long");
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line.empty()) break;  // end of header; the data follows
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
    if (space == "right-anterior-superior" || space == "ras") flipX = flipY = true;
    else if (space == "left-anterior-superior" || space == "las") flipY = true;
    else if (space == "right-posterior-superior" || space == "rps") flipX = true;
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

}  // namespace lightbox::volume
