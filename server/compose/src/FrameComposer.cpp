/// @brief FrameComposer: places images by display::dviTile and the quilt rule, and encodes
/// DVI frames with their header.
#include "lightbox/compose/FrameComposer.h"

#include <cmath>
#include <cstring>
#include <limits>

namespace lightbox::compose {

namespace {

std::string threeDigits(int i) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%03d", i);
    return buf;
}

}  // namespace

FrameComposer::FrameComposer(display::DisplayModel d) : display_(std::move(d)) {
    using display::DisplayKind;
    imageWidth_ = display_.imageWidth();
    imageHeight_ = display_.imageHeight();
    switch (display_.kind) {
        case DisplayKind::LightField: {
            const display::LightFieldDisplay& lf = display_.lightField;
            const display::DviLayout& l = lf.dvi;
            int tw = 0, th = 0;
            try {
                dvi::dviTileSize(l, tw, th);
            } catch (const dvi::DviError& e) {
                throw ComposeError("display '" + display_.name + "': " + e.what());
            }
            if (tw != lf.projectorWidth || th != lf.projectorHeight)
                throw ComposeError("display '" + display_.name + "': DVI tiles of " +
                                   std::to_string(tw) + "x" + std::to_string(th) +
                                   " do not hold its " + std::to_string(lf.projectorWidth) + "x" +
                                   std::to_string(lf.projectorHeight) + " projector images");
            const int projectors = int(lf.projectors.size());
            const int perFrame = l.projectorsPerFrame();
            const int batches = (projectors + perFrame - 1) / perFrame;
            const int perOutput = l.tileColumns * l.tileRows;
            for (int b = 0; b < batches; ++b)
                for (int o = 0; o < l.outputs; ++o) {
                    OutputSpec s;
                    s.name = "dvi-" + std::to_string(o) + "-" + std::to_string(b);
                    s.kind = OutputKind::Dvi;
                    s.batch = b;
                    s.channel = o;
                    s.width = l.width;
                    s.height = l.height;
                    s.images.assign(std::size_t(perOutput), dvi::kEmptyTile);
                    outputs_.push_back(std::move(s));
                }
            // Every projector goes where dviTile says (the node-side and header contract).
            for (int p = 0; p < projectors; ++p) {
                const display::DviTile t = display::dviTile(lf, p);
                outputs_[std::size_t(t.batch * l.outputs + t.output)].images[std::size_t(t.tile)] =
                    p;
            }
            break;
        }
        case DisplayKind::Quilt: {
            const display::QuiltDisplay& q = display_.quilt;
            OutputSpec s{"quilt-000", OutputKind::Quilt,       0,
                         0,           q.columns * q.viewWidth, q.rows * q.viewHeight,
                         {}};
            for (int v = 0; v < q.views; ++v) s.images.push_back(v);
            outputs_.push_back(std::move(s));
            break;
        }
        case DisplayKind::Mono:
        case DisplayKind::Stereo:
        case DisplayKind::Endoscope:
        case DisplayKind::Lenticular: {
            const std::string stem = display_.kind == DisplayKind::Lenticular ? "panel" : "view";
            for (int i = 0; i < display_.imageCount(); ++i)
                outputs_.push_back({stem + "-" + threeDigits(i),
                                    OutputKind::Image,
                                    0,
                                    0,
                                    imageWidth_,
                                    imageHeight_,
                                    {i}});
            break;
        }
    }
}

std::vector<ComposedOutput> FrameComposer::compose(
    std::uint64_t epoch, const std::vector<dvi::Rgba8Image>& images) const {
    if (int(images.size()) != display_.imageCount())
        throw ComposeError("epoch " + std::to_string(epoch) + ": " + std::to_string(images.size()) +
                           " images for display '" + display_.name + "' of " +
                           std::to_string(display_.imageCount()));
    for (std::size_t i = 0; i < images.size(); ++i)
        if (images[i].width != imageWidth_ || images[i].height != imageHeight_ ||
            images[i].rgba.size() != std::size_t(imageWidth_) * imageHeight_ * 4)
            throw ComposeError("epoch " + std::to_string(epoch) + ": image " + std::to_string(i) +
                               " is " + std::to_string(images[i].width) + "x" +
                               std::to_string(images[i].height) + ", display '" + display_.name +
                               "' needs " + std::to_string(imageWidth_) + "x" +
                               std::to_string(imageHeight_));

    std::vector<ComposedOutput> out;
    out.reserve(outputs_.size());
    for (const OutputSpec& s : outputs_) {
        ComposedOutput c{s, epoch, {}};
        switch (s.kind) {
            case OutputKind::Dvi: {
                dvi::DviHeader h{epoch, s.batch, s.channel, s.images};
                std::vector<dvi::Rgba8Image> tiles;
                for (int p : s.images)
                    tiles.push_back(p == dvi::kEmptyTile ? dvi::Rgba8Image{}
                                                         : images[std::size_t(p)]);
                c.image = dvi::encodeDviFrame(display_.lightField.dvi, h, tiles);
                break;
            }
            case OutputKind::Quilt: {
                const display::QuiltDisplay& q = display_.quilt;
                c.image = dvi::Rgba8Image(s.width, s.height, 0, 0, 0, 0);
                for (int v : s.images) {
                    // View 0 bottom left, rows upwards (raycast::quiltTileOrigin).
                    const int x0 = (v % q.columns) * q.viewWidth;
                    const int y0 = (q.rows - 1 - v / q.columns) * q.viewHeight;
                    c.image.blit(images[std::size_t(v)], x0, y0);
                }
                break;
            }
            case OutputKind::Image:
                c.image = images[std::size_t(s.images[0])];
                break;
        }
        out.push_back(std::move(c));
    }
    return out;
}

std::vector<ComposedOutput> FrameComposer::compose(
    std::uint64_t epoch, const std::vector<cluster::RenderedTile>& tiles) const {
    std::vector<dvi::Rgba8Image> images(std::size_t(display_.imageCount()));
    std::vector<bool> seen(images.size(), false);
    std::optional<raycast::GreyWindow> window;
    if (!tiles.empty() && tiles.front().format == cluster::PixelFormat::Float32)
        window = frameGreyWindow(tiles);
    for (const cluster::RenderedTile& t : tiles) {
        if (t.format != tiles.front().format)
            throw ComposeError("epoch " + std::to_string(epoch) +
                               " mixes Float32 and RGBA8 tiles (one grey window per frame)");
        if (t.epoch != epoch)
            throw ComposeError("tile " + std::to_string(t.image) + " of epoch " +
                               std::to_string(t.epoch) + " offered for epoch " +
                               std::to_string(epoch) + " (outputs never mix epochs)");
        if (t.image < 0 || t.image >= int(images.size()))
            throw ComposeError("epoch " + std::to_string(epoch) + ": tile for image " +
                               std::to_string(t.image) + ", display '" + display_.name + "' has " +
                               std::to_string(images.size()));
        if (seen[std::size_t(t.image)])
            throw ComposeError("epoch " + std::to_string(epoch) + ": image " +
                               std::to_string(t.image) + " arrived twice");
        seen[std::size_t(t.image)] = true;
        images[std::size_t(t.image)] = tileImage(t, window);
    }
    for (std::size_t i = 0; i < seen.size(); ++i)
        if (!seen[i])
            throw ComposeError("epoch " + std::to_string(epoch) + " is incomplete: image " +
                               std::to_string(i) + " is missing");
    return compose(epoch, images);
}

raycast::GreyWindow frameGreyWindow(const std::vector<cluster::RenderedTile>& tiles) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const cluster::RenderedTile& t : tiles) {
        if (t.format != cluster::PixelFormat::Float32) continue;
        for (std::size_t i = 0; i + 4 <= t.pixels.size(); i += 4) {
            float v = 0;
            std::memcpy(&v, t.pixels.data() + i, 4);
            if (!std::isfinite(v)) continue;
            lo = std::min(lo, double(v));
            hi = std::max(hi, double(v));
        }
    }
    return raycast::greyWindowOfRange(lo, hi);
}

dvi::Rgba8Image tileImage(const cluster::RenderedTile& tile,
                          const std::optional<raycast::GreyWindow>& window) {
    const bool grey = tile.format == cluster::PixelFormat::Float32;
    if (grey && !window)
        throw ComposeError("tile " + std::to_string(tile.image) +
                           ": Float32 values need the frame's grey window");
    const std::size_t n = std::size_t(std::max(tile.width, 0)) * std::max(tile.height, 0);
    if (tile.width <= 0 || tile.height <= 0 || tile.pixels.size() != n * 4)
        throw ComposeError("tile " + std::to_string(tile.image) + ": " +
                           std::to_string(tile.pixels.size()) + " bytes for " +
                           std::to_string(tile.width) + "x" + std::to_string(tile.height) +
                           (grey ? " Float32" : " RGBA8"));
    dvi::Rgba8Image im;
    im.width = tile.width;
    im.height = tile.height;
    im.rgba.resize(n * 4);
    if (!grey) {
        std::memcpy(im.rgba.data(), tile.pixels.data(), n * 4);
        return im;
    }
    for (std::size_t i = 0; i < n; ++i) {
        float v = 0;
        std::memcpy(&v, tile.pixels.data() + 4 * i, 4);
        raycast::RayResult r;
        r.hit = std::isfinite(v);
        r.value = r.hit ? double(v) : 0;
        const auto c = raycast::toRgba8(r, display::RenderMode::Xray, *window);
        std::memcpy(im.rgba.data() + 4 * i, c.data(), 4);
    }
    return im;
}

}  // namespace lightbox::compose
