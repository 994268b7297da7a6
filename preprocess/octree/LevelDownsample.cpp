#include "octree/LevelDownsample.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace lightbox::octree {

using brick::ScalarType;

namespace {
template <typename T>
T loadAt(const std::byte* p, std::int64_t i) {
    T v;
    std::memcpy(&v, p + i * static_cast<std::int64_t>(sizeof(T)), sizeof(T));
    return v;
}

template <typename T>
void downsampleTyped(const std::byte* a, const std::byte* b, std::int64_t nx, std::int64_t ny,
                     std::byte* out, std::int64_t rowBegin, std::int64_t rowEnd) {
    const std::int64_t ox = (nx + 1) / 2, oy = rowEnd < 0 ? (ny + 1) / 2 : rowEnd;
    const std::byte* slices[2] = {a, b};
    const int ns = b ? 2 : 1;
    auto* o = reinterpret_cast<T*>(out);
    for (std::int64_t y = rowBegin; y < oy; ++y) {
        const std::int64_t y0 = 2 * y, y1 = std::min(2 * y + 1, ny - 1);
        const int ny2 = y1 > y0 ? 2 : 1;
        for (std::int64_t x = 0; x < ox; ++x) {
            const std::int64_t x0 = 2 * x, x1 = std::min(2 * x + 1, nx - 1);
            const int nx2 = x1 > x0 ? 2 : 1;
            const int n = ns * ny2 * nx2;
            if constexpr (std::is_floating_point_v<T>) {
                double sum = 0;
                for (int s = 0; s < ns; ++s)
                    for (int yy = 0; yy < ny2; ++yy)
                        for (int xx = 0; xx < nx2; ++xx)
                            sum += loadAt<T>(slices[s], (y0 + yy) * nx + x0 + xx);
                o[y * ox + x] = static_cast<T>(sum / n);
            } else {
                std::int64_t sum = 0;
                for (int s = 0; s < ns; ++s)
                    for (int yy = 0; yy < ny2; ++yy)
                        for (int xx = 0; xx < nx2; ++xx)
                            sum += loadAt<T>(slices[s], (y0 + yy) * nx + x0 + xx);
                // floor((2 sum + n) / 2n): round half up, also for negative sums.
                const std::int64_t num = 2 * sum + n, den = 2 * n;
                std::int64_t q = num / den;
                if ((num % den != 0) && (num < 0)) --q;
                o[y * ox + x] = static_cast<T>(q);
            }
        }
    }
}
}  // namespace

void downsampleScalarSlice(ScalarType type, const std::byte* a, const std::byte* b,
                           std::int64_t nx, std::int64_t ny, std::byte* out, std::int64_t rowBegin,
                           std::int64_t rowEnd) {
    switch (type) {
    case ScalarType::UInt8: downsampleTyped<std::uint8_t>(a, b, nx, ny, out, rowBegin, rowEnd); break;
    case ScalarType::Int16: downsampleTyped<std::int16_t>(a, b, nx, ny, out, rowBegin, rowEnd); break;
    case ScalarType::UInt16: downsampleTyped<std::uint16_t>(a, b, nx, ny, out, rowBegin, rowEnd); break;
    case ScalarType::Float32: downsampleTyped<float>(a, b, nx, ny, out, rowBegin, rowEnd); break;
    }
}

std::uint16_t majorityLabel(const std::uint16_t* values, int n) {
    // Insertion sort: at most 8 values, and std::sort's 16-element threshold trips -Warray-bounds.
    std::uint16_t v[8] = {};
    n = std::clamp(n, 1, 8);
    for (int i = 0; i < n; ++i) {
        int j = i;
        for (; j > 0 && v[j - 1] > values[i]; --j) v[j] = v[j - 1];
        v[j] = values[i];
    }
    std::uint16_t best = v[0];
    int bestCount = 0;
    for (int i = 0; i < n;) {
        int j = i;
        while (j < n && v[j] == v[i]) ++j;
        if (j - i > bestCount) {  // strict: an equal count keeps the smaller id seen first
            bestCount = j - i;
            best = v[i];
        }
        i = j;
    }
    return best;
}

void downsampleLabelSlice(const std::uint16_t* a, const std::uint16_t* b, std::int64_t nx,
                          std::int64_t ny, std::uint16_t* out) {
    const std::int64_t ox = (nx + 1) / 2, oy = (ny + 1) / 2;
    const std::uint16_t* slices[2] = {a, b};
    const int ns = b ? 2 : 1;
    for (std::int64_t y = 0; y < oy; ++y) {
        const std::int64_t y0 = 2 * y, y1 = std::min(2 * y + 1, ny - 1);
        for (std::int64_t x = 0; x < ox; ++x) {
            const std::int64_t x0 = 2 * x, x1 = std::min(2 * x + 1, nx - 1);
            std::uint16_t v[8];
            int n = 0;
            for (int s = 0; s < ns; ++s)
                for (std::int64_t yy = y0; yy <= y1; ++yy)
                    for (std::int64_t xx = x0; xx <= x1; ++xx) v[n++] = slices[s][yy * nx + xx];
            out[y * ox + x] = majorityLabel(v, n);
        }
    }
}

}  // namespace lightbox::octree
