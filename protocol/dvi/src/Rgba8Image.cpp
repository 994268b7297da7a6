/// @brief Rgba8Image fill, blit and crop.
#include "lightbox/dvi/Rgba8Image.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>

namespace lightbox::dvi {

Rgba8Image::Rgba8Image(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b, std::uint8_t a)
    : width(w), height(h), rgba(std::size_t(std::max(w, 0)) * std::max(h, 0) * 4) {
    for (std::size_t i = 0; i < rgba.size(); i += 4) {
        rgba[i] = r;
        rgba[i + 1] = g;
        rgba[i + 2] = b;
        rgba[i + 3] = a;
    }
}

void Rgba8Image::blit(const Rgba8Image& src, int x, int y) {
    if (x < 0 || y < 0 || x + src.width > width || y + src.height > height)
        throw std::out_of_range("image of " + std::to_string(src.width) + "x" +
                                std::to_string(src.height) + " does not fit at " +
                                std::to_string(x) + "," + std::to_string(y));
    for (int r = 0; r < src.height; ++r)
        std::memcpy(at(x, y + r), src.at(0, r), std::size_t(src.width) * 4);
}

Rgba8Image Rgba8Image::crop(int x, int y, int w, int h) const {
    if (x < 0 || y < 0 || w < 0 || h < 0 || x + w > width || y + h > height)
        throw std::out_of_range("crop " + std::to_string(w) + "x" + std::to_string(h) + " at " +
                                std::to_string(x) + "," + std::to_string(y) + " is outside");
    Rgba8Image out(w, h);
    for (int r = 0; r < h; ++r) std::memcpy(out.at(0, r), at(x, y + r), std::size_t(w) * 4);
    return out;
}

}  // namespace lightbox::dvi
