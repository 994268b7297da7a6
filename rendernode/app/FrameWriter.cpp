/// @brief PNG and PFM output of lightbox-node, with a grey window shared by the frame.
#include "app/FrameWriter.h"
#include "lightbox/brick/AtomicFile.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <system_error>

namespace fs = std::filesystem;

namespace lightbox::node {

namespace {

using display::RenderMode;

bool isGrey(RenderMode m) {
    return m == RenderMode::Mip || m == RenderMode::Xray;
}

std::string threeDigits(int i) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%03d", i);
    return buf;
}

float finiteOrZero(double v) {
    return std::isfinite(v) ? static_cast<float>(v) : 0.0f;
}

}  // namespace

std::string outputStem(display::DisplayKind kind) {
    switch (kind) {
        case display::DisplayKind::Mono:
        case display::DisplayKind::Stereo:
        case display::DisplayKind::Endoscope:
            return "view";
        case display::DisplayKind::LightField:
            return "projector";
        case display::DisplayKind::Lenticular:
            return "panel";
        case display::DisplayKind::Quilt:
            return "quilt";
    }
    return "image";
}

std::string encodePfm(int width, int height, int channels, const std::vector<float>& values) {
    static_assert(std::endian::native == std::endian::little,
                  "PFM scale -1 promises little-endian floats");
    std::string out = std::string(channels == 1 ? "Pf" : "PF") + "\n" + std::to_string(width) +
                      " " + std::to_string(height) + "\n-1.0\n";
    const std::size_t header = out.size();
    const std::size_t row = std::size_t(width) * channels * sizeof(float);
    out.resize(header + row * std::size_t(height));
    for (int y = 0; y < height; ++y)  // PFM rows run bottom to top
        std::memcpy(out.data() + header + std::size_t(height - 1 - y) * row,
                    values.data() + std::size_t(y) * width * channels, row);
    return out;
}

FrameWriter::FrameWriter(fs::path dir, const display::DisplayModel& d, RenderMode mode,
                         std::optional<display::WindowLevel> window, bool writeFloat,
                         const std::vector<int>& images)
    : dir_(std::move(dir)),
      display_(d),
      mode_(mode),
      window_(window),
      writeFloat_(writeFloat),
      writeDepth_(writeFloat && mode == RenderMode::Endoscopy),
      grey_(isGrey(mode)),
      channels_(isGrey(mode) ? 1 : 3),
      outputOfImage_(std::size_t(d.imageCount()), -1),
      lo_(std::numeric_limits<double>::infinity()),
      hi_(-std::numeric_limits<double>::infinity()) {
    const std::string stem = outputStem(d.kind);
    if (d.kind == display::DisplayKind::Quilt) {
        Output o;
        o.stem = stem + "-000";
        if (writeDepth_) o.depthStem = "depth-000";
        o.width = d.quilt.columns * d.quilt.viewWidth;
        o.height = d.quilt.rows * d.quilt.viewHeight;
        o.pending = int(images.size());
        outputs_.push_back(std::move(o));
        for (int i : images) outputOfImage_[std::size_t(i)] = 0;
        return;
    }
    for (int i : images) {
        Output o;
        o.stem = stem + "-" + threeDigits(i);
        if (writeDepth_) o.depthStem = "depth-" + threeDigits(i);
        o.width = d.imageWidth();
        o.height = d.imageHeight();
        o.pending = 1;
        outputOfImage_[std::size_t(i)] = int(outputs_.size());
        outputs_.push_back(std::move(o));
    }
}

FrameWriter::Placement FrameWriter::placement(int image) const {
    Placement p;
    p.output = outputOfImage_.at(std::size_t(image));
    if (p.output < 0)
        throw std::logic_error("image " + std::to_string(image) + " is not in the frame");
    if (display_.kind == display::DisplayKind::Quilt) {
        const auto& q = display_.quilt;
        p.x = (image % q.columns) * q.viewWidth;
        p.y = (q.rows - 1 - image / q.columns) * q.viewHeight;  // view 0 at the bottom left
    }
    return p;
}

void FrameWriter::add(int image, const raycast::RenderedImage& r) {
    const Placement at = placement(image);
    Output& o = outputs_[std::size_t(at.output)];
    if (r.width != display_.imageWidth() || r.height != display_.imageHeight() ||
        r.pixels.size() != std::size_t(r.width) * std::size_t(r.height))
        throw std::runtime_error("renderer returned a " + std::to_string(r.width) + "x" +
                                 std::to_string(r.height) + " image for image " +
                                 std::to_string(image));
    if (o.pending <= 0) throw std::logic_error("output " + o.stem + " received too many images");
    const std::size_t n = std::size_t(o.width) * std::size_t(o.height);
    const bool deferPng = grey_ && !window_;
    if (writeFloat_ && o.linear.empty()) o.linear.assign(n * std::size_t(channels_), 0.0f);
    if (writeDepth_ && o.depth.empty()) o.depth.assign(n, -1.0f);
    if (deferPng && o.value.empty()) {
        o.value.assign(n, 0.0);
        o.hit.assign(n, 0);
    }
    if (!deferPng && o.rgba.empty()) o.rgba.assign(n, {0, 0, 0, 0});
    // Known now unless the frame's range decides it.
    const raycast::GreyWindow w = deferPng ? raycast::GreyWindow{} : greyWindow();
    for (int y = 0; y < r.height; ++y)
        for (int x = 0; x < r.width; ++x) {
            const raycast::RayResult& px = r.at(x, y);
            const std::size_t dst = std::size_t(at.y + y) * std::size_t(o.width) + (at.x + x);
            if (grey_ && px.hit && std::isfinite(px.value)) {
                lo_ = std::min(lo_, px.value);
                hi_ = std::max(hi_, px.value);
            }
            if (deferPng) {
                o.value[dst] = px.value;
                o.hit[dst] = px.hit ? 1 : 0;
            } else {
                o.rgba[dst] = raycast::toRgba8(px, mode_, w);
            }
            if (writeDepth_ && px.hit && std::isfinite(px.depth) && px.depth >= 0)
                o.depth[dst] = static_cast<float>(px.depth);
            if (writeFloat_) {
                float* f = o.linear.data() + dst * std::size_t(channels_);
                if (grey_) {
                    f[0] = finiteOrZero(px.value);
                } else {
                    f[0] = finiteOrZero(px.color.r);
                    f[1] = finiteOrZero(px.color.g);
                    f[2] = finiteOrZero(px.color.b);
                }
            }
        }
    if (--o.pending == 0) complete(o);
}

void FrameWriter::complete(Output& o) {
    if (writeFloat_) {
        const fs::path path = dir_ / (o.stem + ".pfm");
        brick::writeFileAtomically(path, encodePfm(o.width, o.height, channels_, o.linear));
        written_.push_back(path);
        o.linear = {};
    }
    if (!o.depth.empty()) {
        const fs::path path = dir_ / (o.depthStem + ".pfm");
        brick::writeFileAtomically(path, encodePfm(o.width, o.height, 1, o.depth));
        written_.push_back(path);
        o.depth = {};
    }
    if (!o.rgba.empty()) writePng(o, {});
}

void FrameWriter::writePng(Output& o, const raycast::GreyWindow& w) {
    cv::Mat bgra(o.height, o.width, CV_8UC4);
    for (int y = 0; y < o.height; ++y) {
        auto* row = bgra.ptr<cv::Vec4b>(y);
        for (int x = 0; x < o.width; ++x) {
            const std::size_t i = std::size_t(y) * std::size_t(o.width) + x;
            std::array<std::uint8_t, 4> c;
            if (!o.rgba.empty()) {
                c = o.rgba[i];
            } else {
                raycast::RayResult r;
                r.value = o.value[i];
                r.hit = o.hit[i] != 0;
                c = raycast::toRgba8(r, mode_, w);
            }
            row[x] = cv::Vec4b(c[2], c[1], c[0], c[3]);
        }
    }
    const fs::path path = dir_ / (o.stem + ".png");
    // Encoded in memory, then written like every other file: an exclusive, unguessable
    // temporary renamed into place.
    std::vector<std::uint8_t> png;
    bool ok = false;
    std::string why = "the PNG encoder failed";
    try {
        ok = cv::imencode(".png", bgra, png);
    } catch (const cv::Exception& e) {
        why = e.what();
    }
    if (!ok) throw std::runtime_error("cannot write " + path.string() + ": " + why);
    brick::writeFileAtomically(
        path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
    written_.push_back(path);
    o.pngDone = true;
    o.rgba = {};
    o.value = {};
    o.hit = {};
}

void FrameWriter::finish() {
    for (const Output& o : outputs_)
        if (o.pending != 0)
            throw std::logic_error("output " + o.stem + " is missing " + std::to_string(o.pending) +
                                   " images");
    const raycast::GreyWindow w = greyWindow();
    for (Output& o : outputs_)
        if (!o.pngDone) writePng(o, w);
}

void FrameWriter::discard() noexcept {
    for (const fs::path& p : written_) {
        std::error_code ec;
        fs::remove(p, ec);
    }
    written_.clear();
}

raycast::GreyWindow FrameWriter::greyWindow() const {
    if (window_) return raycast::greyWindow(raycast::RenderedImage{}, window_);
    return raycast::greyWindowOfRange(lo_, hi_);
}

}  // namespace lightbox::node
