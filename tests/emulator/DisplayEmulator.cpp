/// @brief Frame-set checks, and the screen's horizontal beam selection with vertical diffusion.
#include "DisplayEmulator.h"

#include "lightbox/raycast/RayGeneration.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace lightbox::emulator {

DecodedLightField decodeLightField(const display::DisplayModel& d,
                                   const std::vector<dvi::Rgba8Image>& frames) {
    if (d.kind != display::DisplayKind::LightField)
        throw EmulatorError("display '" + d.name + "' is not a light field");
    const display::LightFieldDisplay& lf = d.lightField;
    const int projectors = int(lf.projectors.size());
    const int perFrame = lf.dvi.projectorsPerFrame();
    const int batches = (projectors + perFrame - 1) / perFrame;
    const int tiles = lf.dvi.tileColumns * lf.dvi.tileRows;
    // What each (batch, channel) must carry, from dviTile.
    std::vector<std::vector<int>> expected(std::size_t(batches * lf.dvi.outputs),
                                           std::vector<int>(std::size_t(tiles), dvi::kEmptyTile));
    for (int p = 0; p < projectors; ++p) {
        const display::DviTile t = display::dviTile(lf, p);
        expected[std::size_t(t.batch * lf.dvi.outputs + t.output)][std::size_t(t.tile)] = p;
    }
    if (int(frames.size()) != batches * lf.dvi.outputs)
        throw EmulatorError(std::to_string(frames.size()) + " DVI frames, display '" + d.name +
                            "' takes " + std::to_string(batches * lf.dvi.outputs));

    DecodedLightField out;
    out.projectors.resize(std::size_t(projectors));
    std::vector<bool> frameSeen(expected.size(), false);
    for (std::size_t i = 0; i < frames.size(); ++i) {
        dvi::DviFrame f;
        try {
            f = dvi::decodeDviFrame(frames[i], lf.dvi);
        } catch (const dvi::DviError& e) {
            throw EmulatorError("frame " + std::to_string(i) + ": " + e.what());
        }
        const dvi::DviHeader& h = f.header;
        if (i == 0) out.epoch = h.epoch;
        if (h.epoch != out.epoch)
            throw EmulatorError("frame " + std::to_string(i) + " is of epoch " +
                                std::to_string(h.epoch) + ", frame 0 of " +
                                std::to_string(out.epoch));
        if (h.batch >= batches || h.output >= lf.dvi.outputs)
            throw EmulatorError("frame " + std::to_string(i) + " names batch " +
                                std::to_string(h.batch) + " channel " + std::to_string(h.output) +
                                ", which the display does not have");
        const std::size_t slot = std::size_t(h.batch * lf.dvi.outputs + h.output);
        if (frameSeen[slot])
            throw EmulatorError("two frames for batch " + std::to_string(h.batch) + " channel " +
                                std::to_string(h.output));
        frameSeen[slot] = true;
        for (int t = 0; t < tiles; ++t) {
            if (h.projectors[std::size_t(t)] != expected[slot][std::size_t(t)])
                throw EmulatorError("batch " + std::to_string(h.batch) + " channel " +
                                    std::to_string(h.output) + " tile " + std::to_string(t) +
                                    " names projector " +
                                    std::to_string(h.projectors[std::size_t(t)]) + ", expected " +
                                    std::to_string(expected[slot][std::size_t(t)]));
            if (h.projectors[std::size_t(t)] != dvi::kEmptyTile)
                out.projectors[std::size_t(h.projectors[std::size_t(t)])] =
                    std::move(f.tiles[std::size_t(t)]);
        }
    }
    return out;  // every slot seen once and every projector named once by construction
}

ScreenEmulator::ScreenEmulator(const display::LightFieldDisplay& d,
                               std::vector<dvi::Rgba8Image> projectors, double beamAngleDeg)
    : display_(d), projectors_(std::move(projectors)) {
    if (projectors_.size() != d.projectors.size())
        throw EmulatorError(std::to_string(projectors_.size()) + " projector images for " +
                            std::to_string(d.projectors.size()) + " projectors");
    for (const auto& p : projectors_)
        if (p.width != d.projectorWidth || p.height != d.projectorHeight)
            throw EmulatorError("projector image of " + std::to_string(p.width) + "x" +
                                std::to_string(p.height) + ", the display's are " +
                                std::to_string(d.projectorWidth) + "x" +
                                std::to_string(d.projectorHeight));
    const double deg = beamAngleDeg > 0 ? beamAngleDeg : d.beamAngleDeg;
    beamRad_ = deg * std::numbers::pi / 180.0;
}

void ScreenEmulator::projectorPixel(int p, double sx, double sy, double& px, double& py) const {
    // Inverse of raycast::projectorScreenPoint.
    const display::Projector& pr = display_.projectors[std::size_t(p)];
    const double u = (sx - pr.emitter.x - pr.imageMinX) / (pr.imageMaxX - pr.imageMinX);
    const double v = (pr.emitter.y + pr.imageMaxY - sy) / (pr.imageMaxY - pr.imageMinY);
    px = u * display_.projectorWidth;
    py = v * display_.projectorHeight;
}

std::optional<std::array<double, 3>> ScreenEmulator::radiance(double sx, double sy, Vec3 v) const {
    const double toViewer = std::atan2(v.x - sx, v.z);
    std::array<double, 3> sum{0, 0, 0};
    double weight = 0;
    for (int p = 0; p < int(projectors_.size()); ++p) {
        const Vec3 e = display_.projectors[std::size_t(p)].emitter;
        // The beam E -> S goes on past the screen at this horizontal angle.
        const double beam = std::atan2(sx - e.x, -e.z);
        const double w = 1.0 - std::abs(beam - toViewer) / beamRad_;
        if (w <= 0) continue;
        double px = 0, py = 0;
        projectorPixel(p, sx, sy, px, py);
        const int W = display_.projectorWidth, H = display_.projectorHeight;
        if (px < 0 || py < 0 || px > W || py > H) continue;  // S outside this image
        // Bilinear between pixel centres (at +0.5), clamped to the edge pixels.
        const double fx = std::clamp(px - 0.5, 0.0, W - 1.0);
        const double fy = std::clamp(py - 0.5, 0.0, H - 1.0);
        const int x0 = int(fx), y0 = int(fy);
        const int x1 = std::min(x0 + 1, W - 1), y1 = std::min(y0 + 1, H - 1);
        const double ax = fx - x0, ay = fy - y0;
        const dvi::Rgba8Image& im = projectors_[std::size_t(p)];
        for (int c = 0; c < 3; ++c) {
            const double top = im.at(x0, y0)[c] * (1 - ax) + im.at(x1, y0)[c] * ax;
            const double bottom = im.at(x0, y1)[c] * (1 - ax) + im.at(x1, y1)[c] * ax;
            sum[c] += w * (top * (1 - ay) + bottom * ay);
        }
        weight += w;
    }
    if (weight <= 0) return std::nullopt;
    for (double& s : sum) s /= weight;
    return sum;
}

ViewerImage ScreenEmulator::view(const display::Camera& camera, int width, int height) const {
    ViewerImage out;
    out.width = width;
    out.height = height;
    out.rgb.assign(std::size_t(width) * height, {0, 0, 0});
    out.covered.assign(std::size_t(width) * height, 0);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            const raycast::Ray r = raycast::pinholeRay(camera, width, height, x, y);
            if (std::abs(r.dir.z) < 1e-12) continue;
            const double t = -r.origin.z / r.dir.z;
            if (t <= 0) continue;  // looking away from the screen
            const Vec3 s = r.origin + r.dir * t;
            const auto c = radiance(s.x, s.y, camera.eye);
            if (!c) continue;
            out.rgb[std::size_t(y) * width + x] = *c;
            out.covered[std::size_t(y) * width + x] = 1;
        }
    return out;
}

}  // namespace lightbox::emulator
