/// @brief An 8-bit RGBA image, row 0 at the top, 4 bytes a pixel: what every output carries.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace lightbox::dvi {

struct Rgba8Image {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgba;  ///< width * height * 4 bytes, row 0 at the top

    Rgba8Image() = default;
    /// A width x height image filled with one colour (opaque black by default).
    Rgba8Image(int w, int h, std::uint8_t r = 0, std::uint8_t g = 0, std::uint8_t b = 0,
               std::uint8_t a = 255);

    bool empty() const { return width <= 0 || height <= 0; }
    std::uint8_t* at(int x, int y) { return rgba.data() + (std::size_t(y) * width + x) * 4; }
    const std::uint8_t* at(int x, int y) const {
        return rgba.data() + (std::size_t(y) * width + x) * 4;
    }
    /// Copies `src` with its top-left corner at (x, y); throws std::out_of_range if it does
    /// not fit.
    void blit(const Rgba8Image& src, int x, int y);
    /// The w x h part whose top-left corner is (x, y); throws std::out_of_range if outside.
    Rgba8Image crop(int x, int y, int w, int h) const;
    bool operator==(const Rgba8Image&) const = default;
};

}  // namespace lightbox::dvi
