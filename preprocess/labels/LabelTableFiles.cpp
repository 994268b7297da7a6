/// @brief Label tables from the files that travel beside label maps.
#include "LabelTableFiles.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace lightbox::labels {
namespace fs = std::filesystem;
using volume::InputError;
using volume::LabelTable;

namespace {

std::uint8_t clampByte(double v) {
    return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
}

// "brain.nii.gz" -> "brain", "seg.nrrd" -> "seg".
fs::path stemPath(const fs::path& p) {
    fs::path s = p;
    if (s.extension() == ".gz") s.replace_extension();
    return s.replace_extension();
}

}  // namespace

LabelTable readNiivueLabelJson(const fs::path& path) {
    std::ifstream in(path);
    if (!in) throw InputError(path.string() + ": cannot open label table");
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(in);
        const auto& R = j.at("R");
        const auto& G = j.at("G");
        const auto& B = j.at("B");
        const std::size_t n = R.size();
        if (G.size() != n || B.size() != n)
            throw InputError(path.string() + ": label table R, G, B differ in length");
        const nlohmann::json* I = j.contains("I") ? &j["I"] : nullptr;
        const nlohmann::json* names = j.contains("labels") ? &j["labels"] : nullptr;
        if (I && I->size() != n)
            throw InputError(path.string() + ": label table I and R differ in length");
        LabelTable t;
        for (std::size_t k = 0; k < n; ++k) {
            const double id = I ? (*I)[k].get<double>() : double(k);
            if (id < 0 || id > 65535 || id != std::floor(id))
                throw InputError(path.string() + ": label table index " + std::to_string(id) +
                                 " is not an id in 0..65535");
            volume::LabelTableEntry e;
            e.rgb = {clampByte(R[k].get<double>()), clampByte(G[k].get<double>()),
                     clampByte(B[k].get<double>())};
            e.name = names && k < names->size() ? (*names)[k].get<std::string>()
                                                : "label " + std::to_string(std::uint32_t(id));
            t[std::uint32_t(id)] = std::move(e);
        }
        return t;
    } catch (const nlohmann::json::exception& e) {
        throw InputError(path.string() + ": malformed label table JSON: " + e.what());
    }
}

LabelTable readColourTableText(const fs::path& path) {
    std::ifstream in(path);
    if (!in) throw InputError(path.string() + ": cannot open colour table");
    LabelTable t;
    std::string line;
    int lineNo = 0;
    while (std::getline(in, line)) {
        ++lineNo;
        if (auto h = line.find('#'); h != std::string::npos) line.erase(h);
        std::istringstream s(line);
        long id;
        std::string name;
        double r, g, b;
        if (!(s >> id)) continue;  // blank or comment
        if (!(s >> name >> r >> g >> b) || id < 0 || id > 65535)
            throw InputError(path.string() + ": line " + std::to_string(lineNo) +
                             " is not \"id name r g b [a]\"");
        t[std::uint32_t(id)] = {name, {clampByte(r), clampByte(g), clampByte(b)}};
    }
    if (t.empty()) throw InputError(path.string() + ": colour table has no entries");
    return t;
}

LabelTable readSlicerSegmentKeys(const std::map<std::string, std::string>& kv) {
    LabelTable t;
    for (int n = 0;; ++n) {
        const std::string p = "Segment" + std::to_string(n) + "_";
        auto value = kv.find(p + "LabelValue");
        if (value == kv.end()) {
            if (kv.find(p + "Name") == kv.end()) break;
        }
        const long id = value != kv.end() ? std::atol(value->second.c_str()) : n + 1;
        if (id < 0 || id > 65535) continue;
        volume::LabelTableEntry e;
        if (auto it = kv.find(p + "Name"); it != kv.end()) e.name = it->second;
        if (auto it = kv.find(p + "Color"); it != kv.end()) {
            std::istringstream s(it->second);
            double r = 1, g = 1, b = 1;
            s >> r >> g >> b;
            e.rgb = {clampByte(r * 255), clampByte(g * 255), clampByte(b * 255)};
        }
        t[std::uint32_t(id)] = std::move(e);
    }
    return t;
}

std::optional<LabelTable> readSidecarLabelTable(const fs::path& labelMap) {
    const fs::path stem = stemPath(labelMap);
    // FILE.json may also be a raw volume's geometry sidecar: only a colormap counts here.
    if (fs::path j = fs::path(stem) += ".json"; fs::is_regular_file(j)) {
        std::ifstream in(j);
        const auto doc = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
        if (doc.is_discarded() || (doc.is_object() && doc.contains("R")))
            return readNiivueLabelJson(j);  // a broken colormap is reported, not skipped
    }
    for (const char* ext : {".txt", ".lut", ".ctbl"})
        if (fs::path p = fs::path(stem) += ext; fs::is_regular_file(p))
            return readColourTableText(p);
    return std::nullopt;
}

}  // namespace lightbox::labels
