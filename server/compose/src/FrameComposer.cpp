/// @brief FrameComposer: places images by display::dviTile and the quilt rule, and encodes
/// DVI frames with their header.
#include "lightbox/compose/FrameComposer.h"

#include <cstring>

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
            outputs_[std::size_t(t.batch * l.outputs + t.output)].images[std::size_t(t.tile)] = p;
        }
        break;
    }
    case DisplayKind::Quilt: {
        const display::QuiltDisplay& q = display_.quilt;
        OutputSpec s{"quilt-000", OutputKind::Quilt, 0, 0, q.columns * q.viewWidth,
                     q.rows * q.viewHeight, {}};
        for (int v = 0; v < q.views; ++v) s.images.push_back(v);
        outputs_.push_back(std::move(s));
        break;
    }
    case DisplayKind::Mono:
    case DisplayKind::Stereo:
    case DisplayKind::Lenticular: {
        const std::string stem = display_.kind == DisplayKind::Lenticular ? "panel" : "view";
        for (int i = 0; i < display_.imageCount(); ++i)
            outputs_.push_back({stem + "-" + threeDigits(i), OutputKind::Image, 0, 0,
                                imageWidth_, imageHeight_, {i}});
        break;
    }
    }
}

std::vector<ComposedOutput> FrameComposer::compose(
    std::uint64_t epoch, const std::vector<dvi::Rgba8Image>& images) const {
    if (int(images.size()) != display_.imageCount())
        throw ComposeError("epoch " + std::to_string(epoch) + ": " +
                           std::to_string(images.size()) + " images for display '" +
                           display_.name + "' of " + std::to_string(display_.imageCount()));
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
            for (int p : s.images) tiles.push_back(p == dvi::kEmptyTile ? dvi::Rgba8Image{}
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
        case OutputKind::Image: c.image = images[std::size_t(s.images[0])]; break;
        }
        out.push_back(std::move(c));
    }
    return out;
}

std::vector<ComposedOutput> FrameComposer::compose(
    std::uint64_t epoch, const std::vector<cluster::RenderedTile>& tiles) const {
    std::vector<dvi::Rgba8Image> images(std::size_t(display_.imageCount()));
    std::vector<bool> seen(images.size(), false);
    for (const cluster::RenderedTile& t : tiles) {
        if (t.epoch != epoch)
            throw ComposeError("tile " + std::to_string(t.image) + " of epoch " +
                               std::to_string(t.epoch) + " offered for epoch " +
                               std::to_string(epoch) + " (outputs never mix epochs)");
        if (t.image < 0 || t.image >= int(images.size()))
            throw ComposeError("epoch " + std::to_string(epoch) + ": tile for image " +
                               std::to_string(t.image) + ", display '" + display_.name +
                               "' has " + std::to_string(images.size()));
        if (seen[std::size_t(t.image)])
            throw ComposeError("epoch " + std::to_string(epoch) + ": image " +
                               std::to_string(t.image) + " arrived twice");
        seen[std::size_t(t.image)] = true;
        images[std::size_t(t.image)] = tileImage(t);
    }
    for (std::size_t i = 0; i < seen.size(); ++i)
        if (!seen[i])
            throw ComposeError("epoch " + std::to_string(epoch) + " is incomplete: image " +
                               std::to_string(i) + " is missing");
    return compose(epoch, images);
}

dvi::Rgba8Image tileImage(const cluster::RenderedTile& tile) {
    if (tile.format != cluster::PixelFormat::Rgba8)
        throw ComposeError("tile " + std::to_string(tile.image) +
                           ": Float32 tiles cannot be composed (map them to RGBA8 on the node)");
    const std::size_t bytes = std::size_t(std::max(tile.width, 0)) * std::max(tile.height, 0) * 4;
    if (tile.width <= 0 || tile.height <= 0 || tile.pixels.size() != bytes)
        throw ComposeError("tile " + std::to_string(tile.image) + ": " +
                           std::to_string(tile.pixels.size()) + " bytes for " +
                           std::to_string(tile.width) + "x" + std::to_string(tile.height) +
                           " RGBA8");
    dvi::Rgba8Image im;
    im.width = tile.width;
    im.height = tile.height;
    im.rgba.resize(bytes);
    std::memcpy(im.rgba.data(), tile.pixels.data(), bytes);
    return im;
}

}  // namespace lightbox::compose
