/// @brief DVI frames: random headers and every projector id round trip; a damaged header cell
/// or tile pixel is detected; 8-bit RGB (PNG), JPEG q90 and a mild blur keep the header.
#include "lightbox/dvi/DviFrame.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <random>

using namespace lightbox;
using dvi::DviCheck;
using dvi::DviError;
using dvi::DviHeader;
using dvi::Rgba8Image;

namespace {

display::DviLayout holovizioLayout() {
    return {4, 1280, 1024, 4, 4, 64};  // Agus et al. 2009 section 4.1
}

Rgba8Image randomTile(std::mt19937_64& rng, int w, int h) {
    Rgba8Image t(w, h);
    for (std::size_t i = 0; i < t.rgba.size(); i += 4)
        for (int c = 0; c < 3; ++c) t.rgba[i + c] = std::uint8_t(rng());
    return t;
}

struct Frame {
    DviHeader header;
    std::vector<Rgba8Image> tiles;
};

Frame randomFrame(std::mt19937_64& rng, const display::DviLayout& l, double emptyFraction) {
    int tw = 0, th = 0;
    dvi::dviTileSize(l, tw, th);
    Frame f;
    f.header.epoch = rng();
    f.header.batch = int(rng() % 65536);
    f.header.output = int(rng() % 65536);
    std::uniform_real_distribution<double> u(0, 1);
    for (int t = 0; t < l.tileColumns * l.tileRows; ++t) {
        if (u(rng) < emptyFraction) {
            f.header.projectors.push_back(dvi::kEmptyTile);
            f.tiles.emplace_back();
        } else {
            f.header.projectors.push_back(int(rng() % (dvi::kMaxProjectorId + 1)));
            f.tiles.push_back(randomTile(rng, tw, th));
        }
    }
    return f;
}

cv::Mat toBgr(const Rgba8Image& im) {
    cv::Mat rgba(im.height, im.width, CV_8UC4, const_cast<std::uint8_t*>(im.rgba.data()));
    cv::Mat bgr;
    cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
    return bgr;
}

Rgba8Image fromBgr(const cv::Mat& bgr) {
    Rgba8Image im(bgr.cols, bgr.rows);
    cv::Mat rgba(im.height, im.width, CV_8UC4, im.rgba.data());
    cv::cvtColor(bgr, rgba, cv::COLOR_BGR2RGBA);
    return im;
}

Rgba8Image throughCodec(const Rgba8Image& im, const std::string& ext, std::vector<int> params) {
    std::vector<std::uint8_t> bytes;
    EXPECT_TRUE(cv::imencode(ext, toBgr(im), bytes, params));
    return fromBgr(cv::imdecode(bytes, cv::IMREAD_COLOR));
}

void expectSameRgb(const Rgba8Image& a, const Rgba8Image& b) {
    ASSERT_EQ(a.width, b.width);
    ASSERT_EQ(a.height, b.height);
    for (std::size_t i = 0; i < a.rgba.size(); i += 4)
        for (int c = 0; c < 3; ++c) ASSERT_EQ(a.rgba[i + c], b.rgba[i + c]) << "byte " << i + c;
}

std::string errorOf(const Rgba8Image& im, const display::DviLayout& l, DviCheck check) {
    try {
        dvi::decodeDviFrame(im, l, check);
    } catch (const DviError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST(DviFrame, RandomHeadersAndTilesRoundTrip) {
    std::mt19937_64 rng(4);
    const display::DviLayout l = holovizioLayout();
    for (int i = 0; i < 40; ++i) {
        const Frame f = randomFrame(rng, l, i % 4 == 0 ? 0.5 : 0.1);
        const Rgba8Image im = dvi::encodeDviFrame(l, f.header, f.tiles);
        ASSERT_EQ(im.width, 1280);
        ASSERT_EQ(im.height, 1024);
        const dvi::DviFrame d = dvi::decodeDviFrame(im, l);
        EXPECT_EQ(d.header, f.header);
        ASSERT_EQ(d.tiles.size(), f.tiles.size());
        for (std::size_t t = 0; t < f.tiles.size(); ++t) {
            EXPECT_EQ(d.tiles[t].empty(), f.tiles[t].empty());
            if (!f.tiles[t].empty()) expectSameRgb(d.tiles[t], f.tiles[t]);
        }
    }
    // The extremes of every field.
    DviHeader h{~std::uint64_t(0), 65535, 65535, std::vector<int>(16, dvi::kMaxProjectorId)};
    std::vector<Rgba8Image> tiles(16, Rgba8Image(320, 240, 255, 255, 255));
    EXPECT_EQ(dvi::decodeDviFrame(dvi::encodeDviFrame(l, h, tiles), l).header, h);
    h = {0, 0, 0, std::vector<int>(16, dvi::kEmptyTile)};
    EXPECT_EQ(dvi::decodeDviFrame(dvi::encodeDviFrame(l, h, std::vector<Rgba8Image>(16)), l).header,
              h);
}

TEST(DviFrame, TilesSitWhereTheLayoutSays) {
    const display::DviLayout l = holovizioLayout();
    DviHeader h{7, 1, 2, {}};
    std::vector<Rgba8Image> tiles;
    for (int t = 0; t < 16; ++t) {
        h.projectors.push_back(100 + t);
        tiles.emplace_back(320, 240, std::uint8_t(10 * t), std::uint8_t(255 - 10 * t), 7);
    }
    const Rgba8Image im = dvi::encodeDviFrame(l, h, tiles);
    for (int t = 0; t < 16; ++t) {
        // Tile t's top-left and bottom-right pixels, from the layout's definition (DVI.md).
        const int x0 = (t % 4) * 320, y0 = 64 + (t / 4) * 240;
        for (auto [x, y] : {std::pair{x0, y0}, std::pair{x0 + 319, y0 + 239}}) {
            EXPECT_EQ(im.at(x, y)[0], 10 * t);
            EXPECT_EQ(im.at(x, y)[1], 255 - 10 * t);
            EXPECT_EQ(im.at(x, y)[2], 7);
        }
    }
}

TEST(DviFrame, EveryProjectorIdRoundTrips) {
    // A small layout (320x48: 16 tiles of 80x8) so 4096 frames stay quick.
    const display::DviLayout l{1, 320, 48, 4, 4, 16};
    std::vector<Rgba8Image> tiles(16, Rgba8Image(80, 8, 1, 2, 3));
    for (int first = 0; first <= dvi::kMaxProjectorId; first += 16) {
        DviHeader h{std::uint64_t(first) * 977, first % 3, first % 5, {}};
        std::vector<Rgba8Image> frameTiles = tiles;
        for (int t = 0; t < 16; ++t) {
            const int id = first + t;
            h.projectors.push_back(id <= dvi::kMaxProjectorId ? id : dvi::kEmptyTile);
            if (id > dvi::kMaxProjectorId) frameTiles[t] = {};
        }
        const DviHeader back = dvi::decodeDviFrame(dvi::encodeDviFrame(l, h, frameTiles), l).header;
        ASSERT_EQ(back, h) << "ids from " << first;
    }
}

TEST(DviFrame, EveryDamagedHeaderCellIsDetected) {
    std::mt19937_64 rng(11);
    const display::DviLayout l = holovizioLayout();
    const Frame f = randomFrame(rng, l, 0.2);
    const Rgba8Image good = dvi::encodeDviFrame(l, f.header, f.tiles);
    // Cells are 16x16; rows 1..3 carry the payload's 68 bytes in the first 182 cells and
    // black padding after them.
    for (int k = 0; k < 240; ++k) {
        Rgba8Image bad = good;
        const int cx = (k % 80) * 16, cy = 16 + (k / 80) * 16;
        const int channel = k % 3;
        for (int y = cy; y < cy + 16; ++y)
            for (int x = cx; x < cx + 16; ++x) bad.at(x, y)[channel] ^= 0xFF;  // flip one bit
        const std::string e = errorOf(bad, l, DviCheck::HeaderOnly);
        EXPECT_NE(e.find(k < 181 ? "CRC mismatch" : "damaged"), std::string::npos)
            << "cell " << k << ": '" << e << "'";
    }
    // A damaged sync cell.
    Rgba8Image bad = good;
    for (int y = 0; y < 16; ++y)
        for (int x = 32; x < 48; ++x) bad.at(x, y)[0] ^= 0xFF;
    EXPECT_NE(errorOf(bad, l, DviCheck::Full).find("sync cell 2"), std::string::npos);
}

TEST(DviFrame, AnyChangedTilePixelFailsTheChecksum) {
    std::mt19937_64 rng(12);
    const display::DviLayout l = holovizioLayout();
    const Frame f = randomFrame(rng, l, 0.25);
    const Rgba8Image good = dvi::encodeDviFrame(l, f.header, f.tiles);
    for (int i = 0; i < 20; ++i) {
        Rgba8Image bad = good;
        const int x = int(rng() % 1280), y = 64 + int(rng() % 960), c = int(rng() % 3);
        bad.at(x, y)[c] ^= std::uint8_t(1 << (rng() % 8));
        EXPECT_NE(errorOf(bad, l, DviCheck::Full).find("pixel checksum mismatch"),
                  std::string::npos)
            << x << "," << y;
        // The header itself is intact.
        EXPECT_EQ(dvi::decodeDviFrame(bad, l, DviCheck::HeaderOnly).header, f.header);
    }
    // Alpha is not transported, so it is not checked.
    Rgba8Image alpha = good;
    alpha.at(5, 500)[3] = 0;
    EXPECT_EQ(dvi::decodeDviFrame(alpha, l).header, f.header);
}

TEST(DviFrame, EightBitRgbTransportDecodesFully) {
    std::mt19937_64 rng(13);
    for (const display::DviLayout& l :
         {holovizioLayout(), display::DviLayout{1, 640, 544, 4, 4, 64}}) {
        const Frame f = randomFrame(rng, l, 0.1);
        const Rgba8Image im = dvi::encodeDviFrame(l, f.header, f.tiles);
        const Rgba8Image back = throughCodec(im, ".png", {});
        const dvi::DviFrame d = dvi::decodeDviFrame(back, l, DviCheck::Full);
        EXPECT_EQ(d.header, f.header);
        for (std::size_t t = 0; t < f.tiles.size(); ++t)
            if (!f.tiles[t].empty()) expectSameRgb(d.tiles[t], f.tiles[t]);
    }
}

TEST(DviFrame, HeaderSurvivesJpegAndBlur) {
    std::mt19937_64 rng(14);
    // 16 px cells (1280 wide) and 8 px cells (640 wide): both aligned to JPEG's 8x8 blocks.
    for (const display::DviLayout& l :
         {holovizioLayout(), display::DviLayout{1, 640, 544, 4, 4, 64}}) {
        for (int trial = 0; trial < 5; ++trial) {
            const Frame f = randomFrame(rng, l, 0.1);
            const Rgba8Image im = dvi::encodeDviFrame(l, f.header, f.tiles);
            for (int q : {90, 75}) {
                const Rgba8Image jpeg = throughCodec(im, ".jpg", {cv::IMWRITE_JPEG_QUALITY, q});
                EXPECT_EQ(dvi::decodeDviFrame(jpeg, l, DviCheck::HeaderOnly).header, f.header)
                    << l.width << " q" << q;
                // Lossy pixels are caught by the full check.
                EXPECT_NE(errorOf(jpeg, l, DviCheck::Full).find("pixel checksum"),
                          std::string::npos);
            }
            cv::Mat blurred;
            cv::GaussianBlur(toBgr(im), blurred, cv::Size(3, 3), 0.8);
            EXPECT_EQ(dvi::decodeDviFrame(fromBgr(blurred), l, DviCheck::HeaderOnly).header,
                      f.header);
        }
    }
}

TEST(DviFrame, HeaderSurvivesLimitedRangeLevelsAndNoise) {
    // A link that squeezes levels to video range (16..235) and adds noise (sigma 8 levels):
    // the sync row's measured levels set the thresholds.
    std::mt19937_64 rng(16);
    const display::DviLayout l = holovizioLayout();
    const Frame f = randomFrame(rng, l, 0.1);
    Rgba8Image im = dvi::encodeDviFrame(l, f.header, f.tiles);
    std::normal_distribution<double> noise(0, 8);
    for (std::size_t i = 0; i < im.rgba.size(); i += 4)
        for (int c = 0; c < 3; ++c)
            im.rgba[i + c] =
                cv::saturate_cast<std::uint8_t>(16 + im.rgba[i + c] * 219.0 / 255 + noise(rng));
    EXPECT_EQ(dvi::decodeDviFrame(im, l, DviCheck::HeaderOnly).header, f.header);
}

TEST(DviFrame, BadInputIsOneLineError) {
    const display::DviLayout l = holovizioLayout();
    EXPECT_NE(errorOf(Rgba8Image(1280, 1000), l, DviCheck::Full).find("is 1280x1000"),
              std::string::npos);
    EXPECT_NE(errorOf(Rgba8Image(1280, 1024), l, DviCheck::Full).find("no sync pattern"),
              std::string::npos);
    EXPECT_NE(
        errorOf(Rgba8Image(1280, 1024, 255, 255, 255), l, DviCheck::Full).find("no sync pattern"),
        std::string::npos);
    // A frame read with another tile layout of the same size.
    std::mt19937_64 rng(15);
    const Frame f = randomFrame(rng, l, 0);
    const Rgba8Image im = dvi::encodeDviFrame(l, f.header, f.tiles);
    const display::DviLayout other{4, 1280, 1024, 2, 4, 64};
    EXPECT_NE(errorOf(im, other, DviCheck::Full).find("does not match the layout"),
              std::string::npos);
    // Encoding what the layout cannot carry.
    DviHeader h = f.header;
    h.projectors.pop_back();
    EXPECT_THROW(dvi::encodeDviFrame(l, h, f.tiles), DviError);
    std::vector<Rgba8Image> wrong = f.tiles;
    wrong[3] = Rgba8Image(100, 100);
    EXPECT_THROW(dvi::encodeDviFrame(l, f.header, wrong), DviError);
    EXPECT_THROW(dvi::encodeDviFrame({4, 1000, 1024, 4, 4, 64}, f.header, f.tiles), DviError);
    h = f.header;
    h.projectors[0] = 70000;
    EXPECT_THROW(dvi::encodeDviFrame(l, h, f.tiles), DviError);
}
