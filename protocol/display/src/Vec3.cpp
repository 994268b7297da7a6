/// @brief Affine 4x4 helpers for the model and world-to-voxel transforms.
#include "lightbox/display/Vec3.h"

#include <cmath>
#include <stdexcept>

namespace lightbox::display {

Mat4 multiply(const Mat4& a, const Mat4& b) {
    Mat4 r;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            double s = 0;
            for (int k = 0; k < 4; ++k) s += a.m[i * 4 + k] * b.m[k * 4 + j];
            r.m[i * 4 + j] = s;
        }
    return r;
}

Mat4 inverseAffine(const Mat4& a) {
    const auto& m = a.m;
    const double c00 = m[5] * m[10] - m[6] * m[9];
    const double c01 = m[6] * m[8] - m[4] * m[10];
    const double c02 = m[4] * m[9] - m[5] * m[8];
    const double det = m[0] * c00 + m[1] * c01 + m[2] * c02;
    const double scale = std::abs(m[0]) + std::abs(m[1]) + std::abs(m[2]) + std::abs(m[4]) +
                         std::abs(m[5]) + std::abs(m[6]) + std::abs(m[8]) + std::abs(m[9]) +
                         std::abs(m[10]);
    if (!(std::abs(det) > 1e-12 * scale * scale * scale))
        throw std::invalid_argument("matrix is singular");
    Mat4 r;
    auto& o = r.m;
    o[0] = c00 / det;
    o[1] = (m[2] * m[9] - m[1] * m[10]) / det;
    o[2] = (m[1] * m[6] - m[2] * m[5]) / det;
    o[4] = c01 / det;
    o[5] = (m[0] * m[10] - m[2] * m[8]) / det;
    o[6] = (m[2] * m[4] - m[0] * m[6]) / det;
    o[8] = c02 / det;
    o[9] = (m[1] * m[8] - m[0] * m[9]) / det;
    o[10] = (m[0] * m[5] - m[1] * m[4]) / det;
    for (int i = 0; i < 3; ++i)
        o[i * 4 + 3] = -(o[i * 4 + 0] * m[3] + o[i * 4 + 1] * m[7] + o[i * 4 + 2] * m[11]);
    o[12] = o[13] = o[14] = 0;
    o[15] = 1;
    return r;
}

Mat4 transposeLinear(const Mat4& a) {
    Mat4 r;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) r.m[i * 4 + j] = a.m[j * 4 + i];
    return r;
}

}  // namespace lightbox::display
