#include "lightbox/mpr/SectionRenderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace lightbox::mpr {

using display::dot;

Vec3 SectionGrid::pixelCentre(const SectionPlane& plane, int i, int j) const {
    const double a = (i - 0.5 * (width - 1)) * pixelMm, b = (j - 0.5 * (height - 1)) * pixelMm;
    return plane.origin + plane.u * a + plane.v * b;
}

std::array<double, 2> SectionGrid::toPixel(const std::array<double, 2>& mm) const {
    return {mm[0] / pixelMm + 0.5 * (width - 1), mm[1] / pixelMm + 0.5 * (height - 1)};
}

namespace {

/// Patient mm to continuous level-0 voxel index: the inverse of origin + D diag(s) ijk.
struct PatientToVoxel {
    std::array<double, 9> inv{};
    brick::Vec3d origin{};
    explicit PatientToVoxel(const brick::VolumeGeometry& g) : origin(g.origin) {
        double m[9];
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) m[r * 3 + c] = g.direction[r * 3 + c] * g.spacing[c];
        const double det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
                           m[2] * (m[3] * m[7] - m[4] * m[6]);
        if (!(std::abs(det) > 0)) throw std::invalid_argument("the store's grid is singular");
        inv = {(m[4] * m[8] - m[5] * m[7]) / det, (m[2] * m[7] - m[1] * m[8]) / det,
               (m[1] * m[5] - m[2] * m[4]) / det, (m[5] * m[6] - m[3] * m[8]) / det,
               (m[0] * m[8] - m[2] * m[6]) / det, (m[2] * m[3] - m[0] * m[5]) / det,
               (m[3] * m[7] - m[4] * m[6]) / det, (m[1] * m[6] - m[0] * m[7]) / det,
               (m[0] * m[4] - m[1] * m[3]) / det};
    }
    brick::Vec3d operator()(Vec3 p) const {
        const double d[3] = {p.x - origin[0], p.y - origin[1], p.z - origin[2]};
        return {inv[0] * d[0] + inv[1] * d[1] + inv[2] * d[2],
                inv[3] * d[0] + inv[4] * d[1] + inv[5] * d[2],
                inv[6] * d[0] + inv[7] * d[1] + inv[8] * d[2]};
    }
};

double storedAt(brick::ScalarType t, const std::byte* data, std::size_t i) {
    switch (t) {
    case brick::ScalarType::UInt8: return std::to_integer<std::uint8_t>(data[i]);
    case brick::ScalarType::Int16: {
        std::int16_t v;
        std::memcpy(&v, data + 2 * i, 2);
        return v;
    }
    case brick::ScalarType::UInt16: {
        std::uint16_t v;
        std::memcpy(&v, data + 2 * i, 2);
        return v;
    }
    case brick::ScalarType::Float32: {
        float v;
        std::memcpy(&v, data + 4 * i, 4);
        return v;
    }
    }
    return 0;
}

/// One pixel's trilinear cell: its brick, the local index of its lower corner, the weights.
struct PixelCell {
    std::uint32_t node;
    std::uint32_t pixel;
    int local[3];
    float f[3];
};

}  // namespace

SectionValues SectionSampler::sample(const SectionPlane& plane, const SectionGrid& grid) const {
    if (grid.width <= 0 || grid.height <= 0 || !(grid.pixelMm > 0))
        throw std::invalid_argument("a section needs a positive size and pixel spacing");
    const auto& m = store_.metadata();
    const auto& dims = m.geometry.dims;
    const int B = store_.layout().brickSize();
    const int n = B + 2;
    const PatientToVoxel toVoxel(m.geometry);
    SectionValues out;
    out.grid = grid;
    const std::size_t pixels = static_cast<std::size_t>(grid.width) * grid.height;
    out.value.assign(pixels, std::numeric_limits<float>::quiet_NaN());
    out.label.assign(pixels, 0);

    std::vector<PixelCell> cells;
    cells.reserve(pixels);
    for (int j = 0; j < grid.height; ++j)
        for (int i = 0; i < grid.width; ++i) {
            const auto ijk = toVoxel(grid.pixelCentre(plane, i, j));
            PixelCell c{};
            std::int64_t b[3];
            bool inside = true;
            for (int a = 0; a < 3 && inside; ++a) {
                // Outside the voxel centres there is nothing to interpolate between.
                if (!(ijk[a] >= 0 && ijk[a] <= double(dims[a] - 1))) {
                    inside = false;
                    break;
                }
                const std::int64_t base =
                    std::min<std::int64_t>(static_cast<std::int64_t>(ijk[a]), std::max<std::int64_t>(0, dims[a] - 2));
                b[a] = base / B;
                c.local[a] = static_cast<int>(base - b[a] * B + 1);
                c.f[a] = static_cast<float>(ijk[a] - double(base));
            }
            if (!inside) continue;
            const auto node = store_.findNode(0, std::uint32_t(b[0]), std::uint32_t(b[1]), std::uint32_t(b[2]));
            if (!node) throw brick::StoreError("the store lacks a level-0 brick a section crosses");
            c.node = *node;
            c.pixel = static_cast<std::uint32_t>(j * grid.width + i);
            cells.push_back(c);
        }
    std::stable_sort(cells.begin(), cells.end(),
                     [](const PixelCell& a, const PixelCell& b) { return a.node < b.node; });

    const bool labels = m.hasLabels;
    std::vector<std::byte> scalar, label;
    for (std::size_t k = 0; k < cells.size();) {
        const std::uint32_t node = cells[k].node;
        scalar = store_.decode(node, brick::Channel::Scalar);
        if (labels) label = store_.decode(node, brick::Channel::Label);
        ++out.bricksRead;
        for (; k < cells.size() && cells[k].node == node; ++k) {
            const PixelCell& c = cells[k];
            double v = 0;
            for (int corner = 0; corner < 8; ++corner) {
                double w = 1;
                std::size_t idx = 0, stride = 1;
                for (int a = 0; a < 3; ++a) {
                    const int o = corner >> a & 1;
                    w *= o ? c.f[a] : 1.0 - c.f[a];
                    idx += static_cast<std::size_t>(c.local[a] + o) * stride;
                    stride *= static_cast<std::size_t>(n);
                }
                if (w != 0) v += w * storedAt(m.scalarType, scalar.data(), idx);
            }
            out.value[c.pixel] = static_cast<float>(m.realValue(v));
            if (labels) {
                std::size_t idx = 0, stride = 1;
                for (int a = 0; a < 3; ++a) {
                    idx += static_cast<std::size_t>(c.local[a] + (c.f[a] >= 0.5f)) * stride;
                    stride *= static_cast<std::size_t>(n);
                }
                std::uint16_t id;
                std::memcpy(&id, label.data() + 2 * idx, 2);
                out.label[c.pixel] = id;
            }
        }
    }
    return out;
}

namespace {

struct Canvas {
    SectionImage& img;
    void blend(int x, int y, const std::array<std::uint8_t, 3>& c, float a) {
        if (x < 0 || y < 0 || x >= img.width || y >= img.height) return;
        auto* p = &img.rgb[(static_cast<std::size_t>(y) * img.width + x) * 3];
        for (int k = 0; k < 3; ++k) p[k] = static_cast<std::uint8_t>(std::lround(p[k] + a * (c[k] - p[k])));
    }
    /// A one-pixel line from p to q (pixel coordinates), clipped by plotting only inside.
    void line(std::array<double, 2> p, std::array<double, 2> q, const std::array<std::uint8_t, 3>& c) {
        const double dx = q[0] - p[0], dy = q[1] - p[1];
        const int steps = static_cast<int>(std::ceil(std::max({std::abs(dx), std::abs(dy), 1.0})));
        for (int s = 0; s <= steps; ++s) {
            const double t = double(s) / steps;
            blend(static_cast<int>(std::lround(p[0] + t * dx)), static_cast<int>(std::lround(p[1] + t * dy)), c, 1);
        }
    }
};

std::array<std::uint8_t, 3> planeColour(SectionKind k) {
    switch (k) {
    case SectionKind::Axial: return {230, 60, 60};
    case SectionKind::Coronal: return {60, 200, 80};
    case SectionKind::Sagittal: return {235, 210, 60};
    }
    return {255, 255, 255};
}

}  // namespace

SectionImage drawSection(const SectionValues& values, const SectionPlane& plane,
                         const std::array<SectionPlane, 3>& planes, const EndoscopeView& view,
                         const brick::StoreMetadata& store, const SectionStyle& style) {
    const auto& g = values.grid;
    SectionImage img;
    img.width = g.width;
    img.height = g.height;
    img.rgb.assign(static_cast<std::size_t>(g.width) * g.height * 3, 0);
    const double lo = style.window.level - 0.5 * style.window.window;
    const double w = std::max(style.window.window, 1e-12);
    std::vector<std::array<std::uint8_t, 3>> table(65536, {0, 0, 0});
    std::vector<bool> known(65536, false);
    for (const auto& l : store.labels)
        if (l.id < 65536) table[l.id] = l.rgb, known[l.id] = true;
    Canvas canvas{img};
    for (std::size_t i = 0; i < values.value.size(); ++i) {
        const float v = values.value[i];
        if (std::isnan(v)) continue;
        const auto grey = static_cast<std::uint8_t>(std::lround(255 * std::clamp((v - lo) / w, 0.0, 1.0)));
        auto* p = &img.rgb[i * 3];
        p[0] = p[1] = p[2] = grey;
        const std::uint16_t id = values.label[i];
        if (id && known[id])
            canvas.blend(int(i % g.width), int(i / g.width), table[id], style.labelOpacity);
    }
    // Lines through the tip reach at most the image's diagonal.
    const double reach = std::hypot(g.width, g.height) * g.pixelMm;
    const auto tipPx = g.toPixel(planeCoordinates(plane, view.eye));
    const auto at = [&](double theta, double r) {
        return g.toPixel({planeCoordinates(plane, view.eye)[0] + r * std::cos(theta),
                          planeCoordinates(plane, view.eye)[1] + r * std::sin(theta)});
    };
    if (const auto cut = frustumCut(plane, view)) {
        // Tint the wedge's inside, then its edges.
        const std::array<std::uint8_t, 3> cyan{60, 220, 235};
        for (int y = 0; y < g.height; ++y)
            for (int x = 0; x < g.width; ++x) {
                const double a = (x - tipPx[0]) * g.pixelMm, b = (y - tipPx[1]) * g.pixelMm;
                const double r = std::hypot(a, b);
                if (r <= cut->nearAlongEdge) continue;
                double t = std::atan2(b, a);
                while (t < cut->theta0) t += 2 * M_PI;
                while (t > cut->theta0 + 2 * M_PI) t -= 2 * M_PI;
                if (t <= cut->theta1) canvas.blend(x, y, cyan, 0.12f);
            }
        for (double t : {cut->theta0, cut->theta1}) canvas.line(at(t, cut->nearAlongEdge), at(t, reach), cyan);
    }
    for (const auto& other : planes) {
        if (other.kind == plane.kind) continue;
        if (const auto d = intersectionDirection(plane, other)) {
            const double t = std::atan2((*d)[1], (*d)[0]);
            canvas.line(at(t + M_PI, reach), at(t, reach), planeColour(other.kind));
        }
    }
    // The view vector's projection onto the plane, then the tip.
    const Vec3 dir = view.viewDirection();
    const double a = dot(dir, plane.u), b = dot(dir, plane.v);
    if (std::hypot(a, b) > 1e-9)
        canvas.line(tipPx, at(std::atan2(b, a), style.viewVectorMm * std::hypot(a, b)), {255, 255, 255});
    for (int k = 0; k < 32; ++k) {
        const double t = 2 * M_PI * k / 32;
        canvas.blend(int(std::lround(tipPx[0] + 3 * std::cos(t))), int(std::lround(tipPx[1] + 3 * std::sin(t))),
                     {255, 255, 255}, 1);
    }
    return img;
}

}  // namespace lightbox::mpr
