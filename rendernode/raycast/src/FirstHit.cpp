/// @brief The exact first crossing of a threshold along a ray through the trilinear field.
#include "lightbox/raycast/FirstHit.h"

#include <algorithm>
#include <cmath>

namespace lightbox::raycast {

namespace {

// (a0 + a1 s) * p(s), p of degree < 3.
CellCubic timesLinear(const CellCubic& p, double a0, double a1) {
    return {a0 * p[0], a0 * p[1] + a1 * p[0], a0 * p[2] + a1 * p[1], a0 * p[3] + a1 * p[2]};
}

CellCubic plus(const CellCubic& a, const CellCubic& b) {
    return {a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]};
}

// Roots of 3 c3 s^2 + 2 c2 s + c1 inside (0, length), ascending.
int extrema(const CellCubic& c, double length, double out[2]) {
    const double a = 3 * c[3], b = 2 * c[2], k = c[1];
    double roots[2];
    int n = 0;
    if (std::abs(a) <= 1e-300) {
        if (b != 0) roots[n++] = -k / b;
    } else {
        const double disc = b * b - 4 * a * k;
        if (disc >= 0) {
            const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b == 0 ? 1.0 : b));
            roots[n++] = q / a;
            if (q != 0) roots[n++] = k / q;
        }
    }
    int m = 0;
    for (int i = 0; i < n; ++i)
        if (roots[i] > 0 && roots[i] < length) out[m++] = roots[i];
    if (m == 2 && out[0] > out[1]) std::swap(out[0], out[1]);
    return m;
}

}  // namespace

double evaluateCubic(const CellCubic& c, double s) {
    return c[0] + s * (c[1] + s * (c[2] + s * c[3]));
}

std::optional<double> firstCubicCrossing(const CellCubic& c, double length, double level) {
    if (evaluateCubic(c, 0) >= level) return 0.0;
    if (!(length > 0)) return std::nullopt;
    double cuts[4] = {0, 0, 0, length};
    double ext[2];
    const int m = extrema(c, length, ext);
    int n = 1;
    for (int i = 0; i < m; ++i) cuts[n++] = ext[i];
    cuts[n++] = length;
    for (int i = 0; i + 1 < n; ++i) {
        double lo = cuts[i], hi = cuts[i + 1];
        if (!(evaluateCubic(c, hi) >= level)) continue;  // monotone piece ending below: none
        // evaluate(lo) < level here (the previous piece ended below it).
        for (int it = 0; it < 80 && hi - lo > 1e-15 * std::max(1.0, hi); ++it) {
            const double mid = 0.5 * (lo + hi);
            (evaluateCubic(c, mid) >= level ? hi : lo) = mid;
        }
        return hi;
    }
    return std::nullopt;
}

std::optional<double> firstHit(const DenseVolume& v, Vec3 ov, Vec3 dv, double t0, double t1,
                               double threshold) {
    return firstHit(v.geometry.dims, v.values.data(), false, ov, dv, t0, t1, threshold);
}

std::optional<double> firstHit(const brick::Index3& dims, const float* field, bool below,
                               Vec3 ov, Vec3 dv, double t0, double t1, double level) {
    if (!(t0 <= t1)) return std::nullopt;
    // Searching field <= level is searching -field >= -level.
    const double sign = below ? -1.0 : 1.0;
    const double threshold = sign * level;
    auto at = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
        return sign * double(field[std::size_t((k * dims[1] + j) * dims[0] + i)]);
    };
    const double o[3] = {ov.x, ov.y, ov.z}, d[3] = {dv.x, dv.y, dv.z};
    const std::int64_t n[3] = {dims[0], dims[1], dims[2]};
    // Cell c spans [c, c + 1] along an axis, c in [-1, n - 1]: -1 and n - 1 are the
    // clamp-to-edge halves at the faces (their two corner planes are the same voxels).
    std::int64_t cell[3];
    double tNext[3], tDelta[3];
    int step[3];
    const double pStart[3] = {o[0] + d[0] * t0, o[1] + d[1] * t0, o[2] + d[2] * t0};
    for (int a = 0; a < 3; ++a) {
        cell[a] = std::clamp<std::int64_t>(std::int64_t(std::floor(pStart[a])), -1, n[a] - 1);
        step[a] = d[a] > 0 ? 1 : (d[a] < 0 ? -1 : 0);
        if (step[a] == 0) {
            tNext[a] = tDelta[a] = kInfinity;
        } else {
            const double boundary = double(cell[a] + (step[a] > 0 ? 1 : 0));
            tNext[a] = (boundary - o[a]) / d[a];
            tDelta[a] = 1.0 / std::abs(d[a]);
        }
    }
    double tc = t0;
    const std::int64_t maxCells = 3 * (n[0] + n[1] + n[2]) + 8;
    for (std::int64_t visited = 0; visited < maxCells; ++visited) {
        const int a = tNext[0] <= tNext[1] ? (tNext[0] <= tNext[2] ? 0 : 2)
                                           : (tNext[1] <= tNext[2] ? 1 : 2);
        const double tEnd = std::min(std::max(tNext[a], tc), t1);
        // The eight corners (clamped, as sampleTrilinear reads them).
        std::int64_t lo[3], hi[3];
        for (int b = 0; b < 3; ++b) {
            lo[b] = std::clamp<std::int64_t>(cell[b], 0, n[b] - 1);
            hi[b] = std::clamp<std::int64_t>(cell[b] + 1, 0, n[b] - 1);
        }
        double c[2][2][2];
        double cMax = -kInfinity;
        for (int z = 0; z < 2; ++z)
            for (int y = 0; y < 2; ++y)
                for (int x = 0; x < 2; ++x) {
                    c[z][y][x] = at(x ? hi[0] : lo[0], y ? hi[1] : lo[1], z ? hi[2] : lo[2]);
                    cMax = std::max(cMax, c[z][y][x]);
                }
        if (cMax >= threshold) {  // a void cell (all corners below) cannot hold the surface
            // Local coordinates u = p - cell along the ray, from the cell's entry tc.
            double u0[3], du[3];
            for (int b = 0; b < 3; ++b) {
                u0[b] = o[b] + d[b] * tc - double(cell[b]);
                du[b] = d[b];
            }
            CellCubic poly{0, 0, 0, 0};
            for (int z = 0; z < 2; ++z) {
                CellCubic plane{0, 0, 0, 0};
                for (int y = 0; y < 2; ++y) {
                    // Along x: linear.
                    const double e0 = c[z][y][0] * (1 - u0[0]) + c[z][y][1] * u0[0];
                    const double e1 = (c[z][y][1] - c[z][y][0]) * du[0];
                    const CellCubic line{e0, e1, 0, 0};
                    plane = plus(plane, y ? timesLinear(line, u0[1], du[1])
                                          : timesLinear(line, 1 - u0[1], -du[1]));
                }
                poly = plus(poly, z ? timesLinear(plane, u0[2], du[2])
                                    : timesLinear(plane, 1 - u0[2], -du[2]));
            }
            if (const auto s = firstCubicCrossing(poly, tEnd - tc, threshold))
                return tc + *s;
        }
        if (tEnd >= t1) return std::nullopt;
        tc = tEnd;
        cell[a] += step[a];
        tNext[a] += tDelta[a];
        if (cell[a] < -1 || cell[a] > n[a] - 1) return std::nullopt;  // left the volume
    }
    return std::nullopt;
}

}  // namespace lightbox::raycast
