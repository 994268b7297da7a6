#include "octree/SobelGradient.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace lightbox::octree {

namespace {
// [1 4 6 4 1] and [-1 -2 0 2 1] on samples p[0..4*stride]; symmetric forms halve the multiplies.
inline float smooth5(const float* p, std::size_t s) {
    return (p[0] + p[4 * s]) + 4.f * (p[s] + p[3 * s]) + 6.f * p[2 * s];
}
inline float derive5(const float* p, std::size_t s) {
    return (p[4 * s] - p[0]) + 2.f * (p[3 * s] - p[s]);
}
}  // namespace

void sobelGradient(std::span<const float> in, int n, const brick::Vec3d& spacing,
                   std::span<float> out) {
    const std::size_t g = static_cast<std::size_t>(n) + 2 * kSobelRadius;  // input side
    const std::size_t m = static_cast<std::size_t>(n);
    // Per-thread passes, reused: allocating (and zeroing) them per brick cost more than the filter.
    thread_local std::vector<float> sz, dz, sysz, dysz, sydz;
    sz.resize(g * g * m), dz.resize(g * g * m);
    sysz.resize(g * m * m), dysz.resize(g * m * m), sydz.resize(g * m * m);
    // Pass along z: (g, g, m) arrays of smoothed and derived values.
    for (std::size_t z = 0; z < m; ++z)
        for (std::size_t y = 0; y < g; ++y) {
            const float* p = in.data() + (z * g + y) * g;
            float* s = sz.data() + (z * g + y) * g;
            float* d = dz.data() + (z * g + y) * g;
            for (std::size_t x = 0; x < g; ++x) {
                s[x] = smooth5(p + x, g * g);
                d[x] = derive5(p + x, g * g);
            }
        }
    // Pass along y: (g, m, m).
    for (std::size_t z = 0; z < m; ++z)
        for (std::size_t y = 0; y < m; ++y) {
            const std::size_t src = (z * g + y) * g, dst = (z * m + y) * g;
            for (std::size_t x = 0; x < g; ++x) {
                sysz[dst + x] = smooth5(sz.data() + src + x, g);
                dysz[dst + x] = derive5(sz.data() + src + x, g);
                sydz[dst + x] = smooth5(dz.data() + src + x, g);
            }
        }
    // Pass along x: (m, m, m), scaled to units per mm.
    const float sx = static_cast<float>(1.0 / (2048.0 * spacing[0]));
    const float sy = static_cast<float>(1.0 / (2048.0 * spacing[1]));
    const float szc = static_cast<float>(1.0 / (2048.0 * spacing[2]));
    for (std::size_t z = 0; z < m; ++z)
        for (std::size_t y = 0; y < m; ++y) {
            const std::size_t row = (z * m + y) * g;
            float* o = out.data() + (z * m + y) * m * 3;
            for (std::size_t x = 0; x < m; ++x) {
                o[3 * x + 0] = derive5(sysz.data() + row + x, 1) * sx;
                o[3 * x + 1] = smooth5(dysz.data() + row + x, 1) * sy;
                o[3 * x + 2] = smooth5(sydz.data() + row + x, 1) * szc;
            }
        }
}

namespace {
/// 2 * log2 of the 1024 mantissa bins' centres: log2 without libm, the same on every machine.
struct MantissaLog2 {
    float v[1024];
    MantissaLog2() {
        for (int i = 0; i < 1024; ++i) v[i] = static_cast<float>(std::log2(1.0 + (i + 0.5) / 1024.0));
    }
};
const MantissaLog2 kMantissaLog2;

/// The magnitude code from the squared magnitude: 64 + 4 log2 |g| = 64 + 2 log2 |g|^2.
inline int magnitudeCode(float m2) {
    std::uint32_t bits;
    std::memcpy(&bits, &m2, 4);
    const int exponent = static_cast<int>(bits >> 23) - 127;
    const float l2 = static_cast<float>(exponent) + kMantissaLog2.v[(bits >> 13) & 1023];
    // Round half up by truncating a positive number: codes start at -136 for m2 = 1e-30, and
    // std::floor is a libm call per voxel where SSE4.1 is not assumed.
    const float x = static_cast<float>(kGradientLogZero) +
                    static_cast<float>(kGradientStepsPerOctave / 2) * l2;
    return static_cast<int>(x + 256.5f) - 256;
}
}  // namespace

float encodeGradients(std::span<const float> gradients, std::span<std::int8_t> packed) {
    const std::size_t count = gradients.size() / 3;
    float gmax2 = 0.f;
    for (std::size_t i = 0; i < count; ++i) {
        const float* v = gradients.data() + 3 * i;
        std::int8_t* p = packed.data() + 4 * i;
        const float m2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        // Zero, denormal, inf and NaN all land outside 1..127 or fail the test: flat.
        const int w = m2 >= 1e-30f && m2 <= 1e30f ? magnitudeCode(m2) : 0;
        if (w < 1) {
            p[0] = p[1] = p[2] = p[3] = 0;
            continue;
        }
        gmax2 = std::max(gmax2, m2);
        const float k = 127.f / std::sqrt(m2);
        p[0] = static_cast<std::int8_t>(std::lrint(v[0] * k));
        p[1] = static_cast<std::int8_t>(std::lrint(v[1] * k));
        p[2] = static_cast<std::int8_t>(std::lrint(v[2] * k));
        p[3] = static_cast<std::int8_t>(std::min(w, 127));
    }
    return std::sqrt(gmax2);
}

double decodeGradientMagnitude(std::int8_t w) {
    if (w <= 0) return 0.0;
    return std::exp2((w - kGradientLogZero) / kGradientStepsPerOctave);
}

brick::Vec3d decodeGradient(const std::int8_t* p) {
    const double dx = p[0] / 127.0, dy = p[1] / 127.0, dz = p[2] / 127.0;
    const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (len == 0.0) return {0, 0, 0};
    const double mag = decodeGradientMagnitude(p[3]);
    return {dx / len * mag, dy / len * mag, dz / len * mag};
}

}  // namespace lightbox::octree
