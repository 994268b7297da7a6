/// @brief The DVI channel frame of a light field (DVI.md): projector tiles below a colour-coded
/// header carrying sync, version, epoch, batch, output, projector ids and two checksums.
#pragma once

#include "lightbox/display/DisplayModel.h"
#include "lightbox/dvi/Rgba8Image.h"

#include <cstdint>
#include <stdexcept>
#include <vector>

namespace lightbox::dvi {

/// A frame that is not a decodable DVI frame (size, sync, header CRC, layout, pixel checksum).
/// what() is one line saying which check failed.
class DviError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

inline constexpr int kDviFormatVersion = 1;
/// Id slots in every header: a layout may use fewer tiles, never more.
inline constexpr int kDviMaxTiles = 16;
/// A tile that carries no projector (black pixels).
inline constexpr int kEmptyTile = -1;
/// The largest projector id a header can name (0xFFFF is the empty marker on the wire).
inline constexpr int kMaxProjectorId = 0xFFFE;

struct DviHeader {
    std::uint64_t epoch = 0;
    int batch = 0;   ///< 0 .. 65535
    int output = 0;  ///< the DVI channel, 0 .. 65535
    /// One id per tile, in tile order (row by row): a projector id or kEmptyTile.
    std::vector<int> projectors;
    bool operator==(const DviHeader&) const = default;
};

struct DviFrame {
    DviHeader header;
    /// One per tile in tile order; an empty tile decodes as an empty image.
    std::vector<Rgba8Image> tiles;
};

/// Tile size of a layout: width / tileColumns by (height - headerRows) / tileRows. Throws
/// DviError when the layout cannot carry the header (DVI.md: width a multiple of 80, at least
/// 320; headerRows a multiple of 4, at least 16; at most kDviMaxTiles tiles).
void dviTileSize(const display::DviLayout& layout, int& tileWidth, int& tileHeight);

/// The frame: opaque, header on top, tile t at ((t % columns) * tileWidth, headerRows +
/// (t / columns) * tileHeight). `tiles` holds one image per tile (empty for an empty tile, and
/// only there); alpha is not transported (DVI is RGB), the frame's alpha is 255.
/// Throws DviError for a header or tiles the layout cannot carry.
Rgba8Image encodeDviFrame(const display::DviLayout& layout, const DviHeader& header,
                          const std::vector<Rgba8Image>& tiles);

enum class DviCheck {
    Full,        ///< header CRC and the pixel checksum over header and tiles (lossless links)
    HeaderOnly,  ///< header CRC only: for lossy copies (JPEG preview), whose pixels change
};

/// Reads a frame back. Throws DviError (one line) for a wrong size, a missing sync pattern, a
/// header whose CRC fails, a header that does not match the layout, or (Full) tile pixels
/// whose checksum fails. Alpha is ignored, so an RGB round trip decodes.
DviFrame decodeDviFrame(const Rgba8Image& image, const display::DviLayout& layout,
                        DviCheck check = DviCheck::Full);

}  // namespace lightbox::dvi
