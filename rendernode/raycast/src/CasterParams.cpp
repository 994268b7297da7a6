/// @brief The GPU caster's transfer-function table and parameter block, built on the CPU.
#include "lightbox/raycast/CasterParams.h"

#include "lightbox/raycast/EndoscopeCamera.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <string>

namespace lightbox::raycast {

using namespace gl::layout;

namespace {

vec4 row(const display::Mat4& m, int r) {
    return {float(m.m[r * 4 + 0]), float(m.m[r * 4 + 1]), float(m.m[r * 4 + 2]),
            float(m.m[r * 4 + 3])};
}

}  // namespace

int TransferTable::texelOf(double value) const {
    return std::clamp(int(std::floor(value * scale + offset)), 0, texels - 1);
}

int transferTableTexels(const TransferFunction& tf, double maxError) {
    const auto& p = tf.points();
    if (p.size() < 2 || !(p.back().value > p.front().value)) return 0;
    const double v0 = p.front().value, v1 = p.back().value;
    const auto holds = [&](int size) {
        const double texel = (v1 - v0) / (size - 1);
        for (std::size_t i = 1; i < p.size(); ++i) {
            const double texels = (p[i].value - p[i - 1].value) / texel;
            for (int c = 0; c < 4; ++c) {
                const double change = std::abs(p[i].rgba[c] - p[i - 1].rgba[c]);
                if (change != 0 && change / (2 * texels) > maxError) return false;
            }
        }
        return true;
    };
    for (int n = kTransferTableMinTexels; n <= kTransferTableMaxTexels; n *= 2)
        if (holds(n)) return n;
    return 0;
}

TransferTable buildTransferTable(const TransferFunction& tf, int levels, double stepMm,
                                 double voxelMm) {
    TransferTable t;
    const int size = transferTableTexels(tf);
    if (size == 0) return t;
    const auto& p = tf.points();
    const double v0 = p.front().value, v1 = p.back().value;
    const double texel = (v1 - v0) / (size - 1);
    t.texels = size;
    t.rows = levels + 1;
    // Nearest texel: index round((value - v0) / texel) = floor(value / texel + 0.5 - v0 / texel).
    t.scale = 1.0 / texel;
    t.offset = 0.5 - v0 / texel;
    t.rgba.resize(std::size_t(size) * 4 * std::size_t(t.rows));
    for (int r = 0; r < t.rows; ++r) {
        const double exponent = stepMm * std::ldexp(1.0, r) / voxelMm;
        for (int i = 0; i < size; ++i) {
            const Rgba c = tf.sample(v0 + i * texel);
            const double a = std::clamp(c.a, 0.0, 1.0);
            float* out = &t.rgba[(std::size_t(r) * std::size_t(size) + std::size_t(i)) * 4];
            out[0] = float(c.r);
            out[1] = float(c.g);
            out[2] = float(c.b);
            out[3] = float(r < levels ? 1.0 - std::pow(1.0 - a, exponent) : c.a);
        }
    }
    return t;
}

int workgroupTileStride(int tiles) {
    if (tiles <= 1) return 1;
    // The shader computes w * stride in uint with w < tiles.
    const std::int64_t limit = std::max<std::int64_t>(1, 0xffffffffLL / tiles);
    std::int64_t stride =
        std::clamp<std::int64_t>(std::llround(tiles * 0.6180339887498949), 1, limit);
    while (stride > 1 && std::gcd(stride, std::int64_t(tiles)) != 1) --stride;
    return int(stride);
}

int casterFlags(const RenderSetup& setup, const CasterFeatures& features,
                const TransferTable& table) {
    int flags = 0;
    if (features.storedGradients) flags |= LB_FLAG_STORED_GRADIENTS;
    if (setup.boundaryEnhancement.enabled) flags |= LB_FLAG_BOUNDARY_ENHANCEMENT;
    if (setup.viewDependentTransparency.enabled) flags |= LB_FLAG_VIEW_DEPENDENT;
    if (features.shaded) flags |= LB_FLAG_SHADED;
    if (features.skipCells) flags |= LB_FLAG_SKIP_CELLS;
    if (setup.mode == display::RenderMode::Dvr && !table.empty()) {
        flags |= LB_FLAG_TF_TABLE;
        if (!setup.boundaryEnhancement.enabled && !setup.viewDependentTransparency.enabled)
            flags |= LB_FLAG_TF_CORRECTED;
    }
    return flags;
}

RaycastParams packRaycastParams(const RenderSetup& setup, const std::array<int, 3>& dims,
                                int brickSize, const display::DisplayModel& d,
                                const TransferTable& table, int tileEdge,
                                const display::Camera* camera) {
    if (setup.clipPlanes.size() > std::size_t(LB_MAX_CLIP_PLANES))
        throw std::invalid_argument("at most " + std::to_string(LB_MAX_CLIP_PLANES) +
                                    " clip planes, display depth clip included");
    RaycastParams p{};
    for (int r = 0; r < 3; ++r) {
        p.worldToVoxel[r] = row(setup.worldToVoxel, r);
        p.gradientToWorld[r] = row(setup.axisGradientToWorld, r);
    }
    for (std::size_t i = 0; i < setup.clipPlanes.size(); ++i) {
        const auto& c = setup.clipPlanes[i];
        p.clipPlanes[i] = {float(c.normal.x), float(c.normal.y), float(c.normal.z),
                           float(c.offset)};
    }
    p.clipPlaneCount = int(setup.clipPlanes.size());
    p.isoColor = {float(setup.iso.color[0]), float(setup.iso.color[1]),
                  float(setup.iso.color[2]), 0};
    p.dimX = dims[0];
    p.dimY = dims[1];
    p.dimZ = dims[2];
    p.brickSize = brickSize;
    p.tfPointCount = int(setup.transferFunction.points().size());
    p.labelStyleCount = int(setup.labels.size());
    p.imageWidth = d.imageWidth();
    p.imageHeight = d.imageHeight();
    p.tilesX = (p.imageWidth + tileEdge - 1) / tileEdge;
    p.tilesY = (p.imageHeight + tileEdge - 1) / tileEdge;
    p.tileStride = workgroupTileStride(p.tilesX * p.tilesY);
    p.stepMm = float(setup.stepMm);
    p.voxelMm = float(setup.voxelMm);
    p.earlyTermination = float(setup.earlyTermination);
    p.isoValue = float(setup.iso.value);
    p.ambient = float(setup.shading.ambient);
    p.diffuse = float(setup.shading.diffuse);
    p.specular = float(setup.shading.specular);
    p.shininess = float(setup.shading.shininess);
    const auto& be = setup.boundaryEnhancement;
    p.boundaryKc = float(be.kc);
    p.boundaryKs = float(be.ks);
    p.boundaryKe = float(be.ke);
    p.boundaryGradientScale = float(be.gradientScale);
    const auto& vd = setup.viewDependentTransparency;
    p.viewKc = float(vd.kc);
    p.viewKs = float(vd.ks);
    p.viewKe = float(vd.ke);
    double lo = 0, hi = 0;
    setup.transferFunction.opaqueRange(lo, hi);
    // Widened by float rounding so that a one-value spike is never rejected by the test.
    const double pad = 1e-5 * std::max({1.0, std::abs(lo), std::abs(hi)});
    p.opaqueLo = lo <= hi ? float(lo - pad) : 1.f;
    p.opaqueHi = lo <= hi ? float(hi + pad) : 0.f;
    p.tfTableRows = table.rows;
    p.tfTableTexels = table.texels;
    p.tfTableScale = float(table.scale);
    p.tfTableOffset = float(table.offset);
    if (d.kind == display::DisplayKind::Lenticular) {
        const auto& l = d.lenticular;
        p.lensPixelPitchMm = float(l.pixelPitchMm);
        p.lensPitchMm = float(l.lensPitchMm);
        p.lensGapMm = float(l.gapMm);
        p.lensViews = l.views;
        p.lensViewingDistanceMm = float(l.viewingDistanceMm);
        p.lensSlant = float(l.slant);
        p.lensOffsetPx = float(l.offsetPx);
        p.lensWidthPx = float(l.width);
        p.lensHeightPx = float(l.height);
    }
    p.foregroundThreshold = float(setup.foreground.threshold);
    p.foregroundColor = {float(setup.foreground.color[0]), float(setup.foreground.color[1]),
                         float(setup.foreground.color[2]), 0};
    if (d.kind == display::DisplayKind::Endoscope) {
        if (!camera)
            throw std::invalid_argument("display '" + d.name + "' needs an endoscope camera");
        const EndoscopeLens l = endoscopeLens(*camera, d.endoscope.width, d.endoscope.height);
        const auto v = [](Vec3 a) { return vec4{float(a.x), float(a.y), float(a.z), 0}; };
        p.scopeEye = v(l.eye);
        p.scopeView = v(l.view);
        p.scopeRight = v(l.right);
        p.scopeUp = v(l.up);
        p.scopeTanHalfFov = float(l.tanHalfFov);
        p.scopeK1 = float(l.distortion.k1);
        p.scopeK2 = float(l.distortion.k2);
        p.scopeRhoMax = float(l.rhoMax);
        p.scopeRFold = std::isfinite(l.rFold) ? float(l.rFold) : 0.f;
        p.scopeNearMm = float(l.nearMm);
        p.scopeWidthPx = float(l.width);
        p.scopeHeightPx = float(l.height);
    }
    return p;
}

}  // namespace lightbox::raycast
