/// @brief DVI frame encoding and decoding: a grid of saturated colour cells, three bits a cell,
/// read back by thresholding each cell's interior mean against the sync row's levels.
#include "lightbox/dvi/DviFrame.h"

#include <xxhash.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <string>

namespace lightbox::dvi {

namespace {

constexpr int kCellColumns = 80;
constexpr int kCellRows = 4;  // row 0: sync; rows 1..3: payload
constexpr int kDataCells = kCellColumns * (kCellRows - 1);
// Every 3-bit value once, each channel on in four of the eight cells.
constexpr std::array<int, 8> kSync = {7, 0, 1, 6, 2, 5, 4, 3};
constexpr std::array<std::uint8_t, 4> kMagic = {'L', 'B', 'D', 'V'};
constexpr std::uint16_t kWireEmpty = 0xFFFF;
// Payload bytes (little-endian), DVI.md: the checksum covers [0, kChecksumOffset) and the
// tile pixels; the CRC covers [0, kCrcOffset).
constexpr std::size_t kIdsOffset = 24;
constexpr std::size_t kChecksumOffset = kIdsOffset + 2 * kDviMaxTiles;  // 56
constexpr std::size_t kCrcOffset = kChecksumOffset + 8;                 // 64
constexpr std::size_t kPayloadBytes = kCrcOffset + 4;                   // 68
static_assert(kPayloadBytes * 8 <= std::size_t(kDataCells) * 3);
// Sync on/off levels closer than this are not a header (a photo, a blank frame).
constexpr double kMinContrast = 96;

struct Geometry {
    int cellW = 0, cellH = 0, tileW = 0, tileH = 0, tiles = 0;
};

Geometry geometry(const display::DviLayout& l) {
    Geometry g;
    if (l.width < 320 || l.width % kCellColumns != 0)
        throw DviError("DVI layout: width " + std::to_string(l.width) +
                       " is not a multiple of 80 of at least 320");
    if (l.headerRows < 16 || l.headerRows % kCellRows != 0)
        throw DviError("DVI layout: header rows " + std::to_string(l.headerRows) +
                       " is not a multiple of 4 of at least 16");
    g.tiles = l.tileColumns * l.tileRows;
    if (l.tileColumns <= 0 || l.tileRows <= 0 || g.tiles > kDviMaxTiles)
        throw DviError("DVI layout: " + std::to_string(l.tileColumns) + "x" +
                       std::to_string(l.tileRows) + " tiles (1 to 16 allowed)");
    if (l.width % l.tileColumns != 0 || l.height <= l.headerRows ||
        (l.height - l.headerRows) % l.tileRows != 0)
        throw DviError("DVI layout: " + std::to_string(l.width) + "x" + std::to_string(l.height) +
                       " does not split into " + std::to_string(l.tileColumns) + "x" +
                       std::to_string(l.tileRows) + " tiles below the header");
    g.cellW = l.width / kCellColumns;
    g.cellH = l.headerRows / kCellRows;
    g.tileW = l.width / l.tileColumns;
    g.tileH = (l.height - l.headerRows) / l.tileRows;
    return g;
}

void put16(std::uint8_t* p, std::uint32_t v) {
    p[0] = std::uint8_t(v);
    p[1] = std::uint8_t(v >> 8);
}
void put32(std::uint8_t* p, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) p[i] = std::uint8_t(v >> (8 * i));
}
void put64(std::uint8_t* p, std::uint64_t v) {
    for (int i = 0; i < 8; ++i) p[i] = std::uint8_t(v >> (8 * i));
}
std::uint32_t get16(const std::uint8_t* p) {
    return p[0] | (std::uint32_t(p[1]) << 8);
}
std::uint32_t get32(const std::uint8_t* p) {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= std::uint32_t(p[i]) << (8 * i);
    return v;
}
std::uint64_t get64(const std::uint8_t* p) {
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= std::uint64_t(p[i]) << (8 * i);
    return v;
}

using Payload = std::array<std::uint8_t, kPayloadBytes>;

// XXH3-64 of the payload's first 56 bytes and the RGB of every pixel below the header.
std::uint64_t frameChecksum(const Payload& p, const Rgba8Image& frame, int headerRows) {
    XXH3_state_t* st = XXH3_createState();
    if (!st) throw std::bad_alloc();
    XXH3_64bits_reset(st);
    XXH3_64bits_update(st, p.data(), kChecksumOffset);
    std::vector<std::uint8_t> row(std::size_t(frame.width) * 3);
    for (int y = headerRows; y < frame.height; ++y) {
        const std::uint8_t* s = frame.at(0, y);
        for (int x = 0; x < frame.width; ++x) {
            row[3 * x] = s[4 * x];
            row[3 * x + 1] = s[4 * x + 1];
            row[3 * x + 2] = s[4 * x + 2];
        }
        XXH3_64bits_update(st, row.data(), row.size());
    }
    const std::uint64_t h = XXH3_64bits_digest(st);
    XXH3_freeState(st);
    return h;
}

std::uint32_t headerCrc(const Payload& p) {
    return std::uint32_t(crc32(0L, p.data(), uInt(kCrcOffset)));
}

void fillCell(Rgba8Image& f, const Geometry& g, int col, int row, int value) {
    const std::uint8_t r = (value & 1) ? 255 : 0, gr = (value & 2) ? 255 : 0,
                       b = (value & 4) ? 255 : 0;
    for (int y = row * g.cellH; y < (row + 1) * g.cellH; ++y)
        for (int x = col * g.cellW; x < (col + 1) * g.cellW; ++x) {
            std::uint8_t* px = f.at(x, y);
            px[0] = r;
            px[1] = gr;
            px[2] = b;
            px[3] = 255;
        }
}

// Mean R, G, B of the cell's interior (a quarter of the cell in from each side), so that
// filtering and chroma rounding at the edges between cells do not reach it.
std::array<double, 3> cellMean(const Rgba8Image& f, const Geometry& g, int col, int row) {
    const int mx = std::max(1, g.cellW / 4), my = std::max(1, g.cellH / 4);
    std::array<double, 3> s{0, 0, 0};
    int n = 0;
    for (int y = row * g.cellH + my; y < (row + 1) * g.cellH - my; ++y)
        for (int x = col * g.cellW + mx; x < (col + 1) * g.cellW - mx; ++x, ++n) {
            const std::uint8_t* px = f.at(x, y);
            for (int c = 0; c < 3; ++c) s[c] += px[c];
        }
    for (double& v : s) v /= n;
    return s;
}

}  // namespace

void dviTileSize(const display::DviLayout& layout, int& tileWidth, int& tileHeight) {
    const Geometry g = geometry(layout);
    tileWidth = g.tileW;
    tileHeight = g.tileH;
}

Rgba8Image encodeDviFrame(const display::DviLayout& layout, const DviHeader& header,
                          const std::vector<Rgba8Image>& tiles) {
    const Geometry g = geometry(layout);
    if (int(header.projectors.size()) != g.tiles)
        throw DviError("DVI header: " + std::to_string(header.projectors.size()) +
                       " projector ids for a layout of " + std::to_string(g.tiles) + " tiles");
    if (int(tiles.size()) != g.tiles)
        throw DviError("DVI frame: " + std::to_string(tiles.size()) + " tiles for a layout of " +
                       std::to_string(g.tiles));
    if (header.batch < 0 || header.batch > 0xFFFF || header.output < 0 || header.output > 0xFFFF)
        throw DviError("DVI header: batch " + std::to_string(header.batch) + " or output " +
                       std::to_string(header.output) + " outside 0..65535");

    Payload p{};
    std::memcpy(p.data(), kMagic.data(), 4);
    p[4] = kDviFormatVersion;
    p[5] = std::uint8_t(layout.tileColumns);
    p[6] = std::uint8_t(layout.tileRows);
    put16(&p[8], std::uint32_t(g.tileW));
    put16(&p[10], std::uint32_t(g.tileH));
    put16(&p[12], std::uint32_t(header.batch));
    put16(&p[14], std::uint32_t(header.output));
    put64(&p[16], header.epoch);
    for (int t = 0; t < kDviMaxTiles; ++t) put16(&p[kIdsOffset + 2 * t], kWireEmpty);

    Rgba8Image frame(layout.width, layout.height);
    for (int t = 0; t < g.tiles; ++t) {
        const int id = header.projectors[t];
        const Rgba8Image& tile = tiles[t];
        if (id == kEmptyTile) {
            if (!tile.empty())
                throw DviError("DVI frame: tile " + std::to_string(t) +
                               " has pixels but no projector id");
            continue;
        }
        if (id < 0 || id > kMaxProjectorId)
            throw DviError("DVI header: projector id " + std::to_string(id) + " outside 0..65534");
        if (tile.width != g.tileW || tile.height != g.tileH)
            throw DviError("DVI frame: tile " + std::to_string(t) + " is " +
                           std::to_string(tile.width) + "x" + std::to_string(tile.height) +
                           ", the layout's tiles are " + std::to_string(g.tileW) + "x" +
                           std::to_string(g.tileH));
        put16(&p[kIdsOffset + 2 * t], std::uint32_t(id));
        const int x0 = (t % layout.tileColumns) * g.tileW;
        const int y0 = layout.headerRows + (t / layout.tileColumns) * g.tileH;
        for (int y = 0; y < g.tileH; ++y) {
            const std::uint8_t* s = tile.at(0, y);
            std::uint8_t* d = frame.at(x0, y0 + y);
            for (int x = 0; x < g.tileW; ++x) {
                d[4 * x] = s[4 * x];
                d[4 * x + 1] = s[4 * x + 1];
                d[4 * x + 2] = s[4 * x + 2];
            }
        }
    }
    put64(&p[kChecksumOffset], frameChecksum(p, frame, layout.headerRows));
    put32(&p[kCrcOffset], headerCrc(p));

    for (int c = 0; c < kCellColumns; ++c) fillCell(frame, g, c, 0, kSync[c % kSync.size()]);
    for (int k = 0; k < kDataCells; ++k) {
        int v = 0;
        for (int b = 0; b < 3; ++b) {
            const std::size_t bit = std::size_t(k) * 3 + b;
            if (bit < kPayloadBytes * 8 && ((p[bit / 8] >> (bit % 8)) & 1)) v |= 1 << b;
        }
        fillCell(frame, g, k % kCellColumns, 1 + k / kCellColumns, v);
    }
    return frame;
}

DviFrame decodeDviFrame(const Rgba8Image& image, const display::DviLayout& layout, DviCheck check) {
    const Geometry g = geometry(layout);
    if (image.width != layout.width || image.height != layout.height ||
        image.rgba.size() != std::size_t(image.width) * image.height * 4)
        throw DviError("DVI frame: image is " + std::to_string(image.width) + "x" +
                       std::to_string(image.height) + ", the layout's frames are " +
                       std::to_string(layout.width) + "x" + std::to_string(layout.height));

    // Per-channel levels of the sync row: threshold halfway between its on and off cells.
    std::array<double, 3> on{0, 0, 0}, off{0, 0, 0};
    std::array<int, 3> nOn{0, 0, 0}, nOff{0, 0, 0};
    std::vector<std::array<double, 3>> sync(kCellColumns);
    for (int c = 0; c < kCellColumns; ++c) {
        sync[c] = cellMean(image, g, c, 0);
        for (int ch = 0; ch < 3; ++ch) {
            if ((kSync[c % kSync.size()] >> ch) & 1) {
                on[ch] += sync[c][ch];
                ++nOn[ch];
            } else {
                off[ch] += sync[c][ch];
                ++nOff[ch];
            }
        }
    }
    std::array<double, 3> threshold{};
    for (int ch = 0; ch < 3; ++ch) {
        on[ch] /= nOn[ch];
        off[ch] /= nOff[ch];
        if (on[ch] - off[ch] < kMinContrast)
            throw DviError(
                "DVI header: no sync pattern in the top row (not a Lightbox DVI "
                "frame, or its colours were lost)");
        threshold[ch] = 0.5 * (on[ch] + off[ch]);
    }
    auto cellValue = [&](const std::array<double, 3>& m) {
        int v = 0;
        for (int ch = 0; ch < 3; ++ch)
            if (m[ch] > threshold[ch]) v |= 1 << ch;
        return v;
    };
    for (int c = 0; c < kCellColumns; ++c)
        if (cellValue(sync[c]) != kSync[c % kSync.size()])
            throw DviError("DVI header: sync cell " + std::to_string(c) + " is damaged");

    Payload p{};
    for (int k = 0; k < kDataCells; ++k) {
        const int v = cellValue(cellMean(image, g, k % kCellColumns, 1 + k / kCellColumns));
        for (int b = 0; b < 3; ++b) {
            if (!((v >> b) & 1)) continue;
            const std::size_t bit = std::size_t(k) * 3 + b;
            // Bits past the payload are black on the wire: anything else is damage the CRC
            // would not see.
            if (bit >= kPayloadBytes * 8)
                throw DviError("DVI header: padding cell " + std::to_string(k) +
                               " is not black (header cells damaged)");
            p[bit / 8] |= std::uint8_t(1 << (bit % 8));
        }
    }
    if (get32(&p[kCrcOffset]) != headerCrc(p))
        throw DviError("DVI header: CRC mismatch (header cells damaged)");
    if (std::memcmp(p.data(), kMagic.data(), 4) != 0)
        throw DviError("DVI header: bad magic (not a Lightbox DVI frame)");
    if (p[4] != kDviFormatVersion)
        throw DviError("DVI header: format version " + std::to_string(p[4]) +
                       ", this build reads version " + std::to_string(kDviFormatVersion));
    if (p[5] != layout.tileColumns || p[6] != layout.tileRows || int(get16(&p[8])) != g.tileW ||
        int(get16(&p[10])) != g.tileH)
        throw DviError("DVI header: frame of " + std::to_string(p[5]) + "x" + std::to_string(p[6]) +
                       " tiles of " + std::to_string(get16(&p[8])) + "x" +
                       std::to_string(get16(&p[10])) + " does not match the layout");
    if (check == DviCheck::Full &&
        get64(&p[kChecksumOffset]) != frameChecksum(p, image, layout.headerRows))
        throw DviError("DVI frame: pixel checksum mismatch (tile pixels damaged in transport)");

    DviFrame f;
    f.header.batch = int(get16(&p[12]));
    f.header.output = int(get16(&p[14]));
    f.header.epoch = get64(&p[16]);
    for (int t = 0; t < g.tiles; ++t) {
        const std::uint32_t id = get16(&p[kIdsOffset + 2 * t]);
        f.header.projectors.push_back(id == kWireEmpty ? kEmptyTile : int(id));
        if (id == kWireEmpty) {
            f.tiles.emplace_back();
            continue;
        }
        Rgba8Image tile =
            image.crop((t % layout.tileColumns) * g.tileW,
                       layout.headerRows + (t / layout.tileColumns) * g.tileH, g.tileW, g.tileH);
        for (std::size_t i = 3; i < tile.rgba.size(); i += 4) tile.rgba[i] = 255;
        f.tiles.push_back(std::move(tile));
    }
    for (int t = g.tiles; t < kDviMaxTiles; ++t)
        if (get16(&p[kIdsOffset + 2 * t]) != kWireEmpty)
            throw DviError("DVI header: id slot " + std::to_string(t) +
                           " is used beyond the layout's tiles");
    return f;
}

}  // namespace lightbox::dvi
