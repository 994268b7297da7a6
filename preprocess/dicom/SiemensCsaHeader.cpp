/// @brief Reads the Siemens CSA image header (0029,1010) that describes MOSAIC images.
#include "dicom/SiemensCsaHeader.h"

#include <cstdlib>
#include <cstring>

namespace lightbox::dicom {
namespace {

std::uint32_t readU32(const std::uint8_t* p) {
    return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 |
           std::uint32_t(p[3]) << 24;
}

}  // namespace

SiemensCsaHeader SiemensCsaHeader::parse(const std::uint8_t* data, std::size_t size) {
    SiemensCsaHeader h;
    // CSA2 layout: "SV10" 4 bytes, 4 unused, uint32 tag count, uint32 (77); then per tag
    // name[64], vm, vr[4], syngodt, nitems, xx, and nitems of (4 x int32, data padded to 4).
    if (!data || size < 16 || std::memcmp(data, "SV10", 4) != 0) return h;
    const std::uint32_t nTags = readU32(data + 8);
    if (nTags == 0 || nTags > 1000) return h;
    std::size_t pos = 16;
    for (std::uint32_t t = 0; t < nTags; ++t) {
        if (pos + 84 > size) return SiemensCsaHeader{};
        std::string name(reinterpret_cast<const char*>(data + pos),
                         strnlen(reinterpret_cast<const char*>(data + pos), 64));
        const std::uint32_t nItems = readU32(data + pos + 76);
        pos += 84;
        if (nItems > 10000) return SiemensCsaHeader{};
        std::vector<std::string> items;
        for (std::uint32_t i = 0; i < nItems; ++i) {
            if (pos + 16 > size) return SiemensCsaHeader{};
            const std::uint32_t len = readU32(data + pos + 4);
            pos += 16;
            if (len > size - pos) return SiemensCsaHeader{};
            std::string value(reinterpret_cast<const char*>(data + pos),
                              strnlen(reinterpret_cast<const char*>(data + pos), len));
            while (!value.empty() && (value.back() == ' ' || value.back() == '\0'))
                value.pop_back();
            if (!value.empty()) items.push_back(value);
            pos += (len + 3) & ~std::size_t(3);
        }
        h.elements_[name] = std::move(items);
    }
    return h;
}

std::optional<double> SiemensCsaHeader::number(const std::string& name, std::size_t item) const {
    const auto it = elements_.find(name);
    if (it == elements_.end() || item >= it->second.size()) return std::nullopt;
    char* end = nullptr;
    const double v = std::strtod(it->second[item].c_str(), &end);
    if (end == it->second[item].c_str()) return std::nullopt;
    return v;
}

std::vector<double> SiemensCsaHeader::numbers(const std::string& name) const {
    std::vector<double> out;
    const auto it = elements_.find(name);
    if (it == elements_.end()) return out;
    for (std::size_t i = 0; i < it->second.size(); ++i)
        if (auto v = number(name, i)) out.push_back(*v);
    return out;
}

}  // namespace lightbox::dicom
