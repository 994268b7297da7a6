/// @brief Closed-form test fields (anisotropic Gaussians, a sphere's distance) sampled onto a
/// volume placed obliquely in the world, and their exact line integrals, maxima, intersections.
#pragma once

#include "lightbox/raycast/DenseVolume.h"
#include "lightbox/raycast/ReferenceRenderer.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>

namespace lightbox::raycast::test {

using display::Mat4;

inline Mat4 rotation(Vec3 axis, double deg) {
    const Vec3 a = normalize(axis);
    const double t = deg * std::numbers::pi / 180, c = std::cos(t), s = std::sin(t);
    Mat4 r;
    r.m = {c + a.x * a.x * (1 - c), a.x * a.y * (1 - c) - a.z * s, a.x * a.z * (1 - c) + a.y * s, 0,
           a.y * a.x * (1 - c) + a.z * s, c + a.y * a.y * (1 - c), a.y * a.z * (1 - c) - a.x * s, 0,
           a.z * a.x * (1 - c) - a.y * s, a.z * a.y * (1 - c) + a.x * s, c + a.z * a.z * (1 - c), 0,
           0, 0, 0, 1};
    return r;
}

inline Mat4 translation(Vec3 t) {
    Mat4 m;
    m.m[3] = t.x;
    m.m[7] = t.y;
    m.m[11] = t.z;
    return m;
}

/// A anisotropic Gaussian amp * exp(-(p-c)^T M (p-c) / 2) in world mm; M = R diag(1/s^2) R^T.
struct Gaussian {
    Vec3 centre;
    std::array<double, 9> m{};
    double amp = 1;

    Gaussian(Vec3 c, Vec3 sigma, const Mat4& rot, double a) : centre(c), amp(a) {
        const double inv[3] = {1 / (sigma.x * sigma.x), 1 / (sigma.y * sigma.y),
                               1 / (sigma.z * sigma.z)};
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) {
                double s = 0;
                for (int k = 0; k < 3; ++k) s += rot.m[i * 4 + k] * inv[k] * rot.m[j * 4 + k];
                m[i * 3 + j] = s;
            }
    }
    double quad(Vec3 a, Vec3 b) const {
        return a.x * (m[0] * b.x + m[1] * b.y + m[2] * b.z) +
               a.y * (m[3] * b.x + m[4] * b.y + m[5] * b.z) +
               a.z * (m[6] * b.x + m[7] * b.y + m[8] * b.z);
    }
    double operator()(Vec3 p) const { return amp * std::exp(-0.5 * quad(p - centre, p - centre)); }

    /// Along o + t d: q(t) = alpha t^2 + 2 beta t + gamma.
    void coefficients(Vec3 o, Vec3 d, double& alpha, double& beta, double& gamma) const {
        alpha = quad(d, d);
        beta = quad(d, o - centre);
        gamma = quad(o - centre, o - centre);
    }
    /// Exact integral over t in [t0, t1] (either may be infinite).
    double lineIntegral(Vec3 o, Vec3 d, double t0, double t1) const {
        double a, b, g;
        coefficients(o, d, a, b, g);
        const double k = std::sqrt(a / 2), mid = b / a;
        auto e = [&](double t) {
            return std::isinf(t) ? (t > 0 ? 1.0 : -1.0) : std::erf((t + mid) * k);
        };
        return amp * std::sqrt(std::numbers::pi / (2 * a)) * std::exp(-0.5 * (g - b * b / a)) *
               (e(t1) - e(t0));
    }
    /// Maximum along the segment: at the peak t* = -beta/alpha, or the nearer end.
    double maxAlong(Vec3 o, Vec3 d, double t0, double t1) const {
        double a, b, g;
        coefficients(o, d, a, b, g);
        const double t = std::clamp(-b / a, t0, t1);
        return (*this)(o + d * t);
    }
};

/// Places a dims volume of the given spacing and direction so that its centre lands on
/// worldCentre, through an oblique model matrix; returns the scene's model matrix.
struct PlacedVolume {
    DenseVolume volume;
    Mat4 model;
};

inline PlacedVolume placeVolume(brick::Index3 dims, brick::Vec3d spacing, const Mat4& direction,
                                Vec3 patientCentre, const Mat4& modelRotation, Vec3 worldCentre,
                                const std::function<double(Vec3)>& worldField) {
    PlacedVolume pv;
    auto& g = pv.volume.geometry;
    g.dims = dims;
    g.spacing = spacing;
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) g.direction[r * 3 + c] = direction.m[r * 4 + c];
    // origin so that the middle voxel position (dims-1)/2 maps to patientCentre.
    Vec3 half{};
    const double h[3] = {(dims[0] - 1) * 0.5 * spacing[0], (dims[1] - 1) * 0.5 * spacing[1],
                         (dims[2] - 1) * 0.5 * spacing[2]};
    half = {g.direction[0] * h[0] + g.direction[1] * h[1] + g.direction[2] * h[2],
            g.direction[3] * h[0] + g.direction[4] * h[1] + g.direction[5] * h[2],
            g.direction[6] * h[0] + g.direction[7] * h[1] + g.direction[8] * h[2]};
    g.origin = {patientCentre.x - half.x, patientCentre.y - half.y, patientCentre.z - half.z};
    pv.model = display::multiply(translation(worldCentre),
                                 display::multiply(modelRotation, translation(-patientCentre)));
    pv.volume.values.resize(std::size_t(dims[0] * dims[1] * dims[2]));
    std::size_t n = 0;
    for (std::int64_t k = 0; k < dims[2]; ++k)
        for (std::int64_t j = 0; j < dims[1]; ++j)
            for (std::int64_t i = 0; i < dims[0]; ++i, ++n) {
                const auto p = g.voxelToPatient({double(i), double(j), double(k)});
                pv.volume.values[n] =
                    float(worldField(pv.model.transformPoint({p[0], p[1], p[2]})));
            }
    return pv;
}

}  // namespace lightbox::raycast::test
