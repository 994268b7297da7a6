/// @brief Parsing of `--images`.
#include "app/ImageSelection.h"

#include <algorithm>
#include <charconv>
#include <stdexcept>
#include <string_view>

namespace lightbox::node {

namespace {

int parseIndex(std::string_view text, const std::string& spec) {
    int v = -1;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (text.empty() || ec != std::errc() || end != text.data() + text.size())
        throw std::invalid_argument("--images '" + spec + "': '" + std::string(text) +
                                    "' is not an image index (use e.g. 0,3,8-15)");
    return v;
}

}  // namespace

std::vector<int> parseImageSelection(const std::string& spec, int count) {
    std::vector<int> out;
    if (spec.empty()) {
        for (int i = 0; i < count; ++i) out.push_back(i);
        return out;
    }
    std::string_view rest = spec;
    while (true) {
        const auto comma = rest.find(',');
        const std::string_view item = rest.substr(0, comma);
        const auto dash = item.find('-');
        const int lo = parseIndex(item.substr(0, dash), spec);
        const int hi =
            dash == std::string_view::npos ? lo : parseIndex(item.substr(dash + 1), spec);
        if (hi < lo)
            throw std::invalid_argument("--images '" + spec + "': range " + std::string(item) +
                                        " runs backwards");
        if (hi >= count)
            throw std::invalid_argument("--images '" + spec + "': image " + std::to_string(hi) +
                                        " does not exist (the display has " +
                                        std::to_string(count) + ")");
        for (int i = lo; i <= hi; ++i) out.push_back(i);
        if (comma == std::string_view::npos) break;
        rest = rest.substr(comma + 1);
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
}

}  // namespace lightbox::node
