/// @brief Tile-corner casting with bilinear fill and recursive subdivision.
#include "lightbox/raycast/PixelCoherence.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <thread>
#include <vector>

namespace lightbox::raycast {

namespace {

enum : std::uint8_t { kEmpty = 0, kCast = 1, kFilled = 2 };

struct TileCaster {
    int width, height;
    const std::function<RayResult(int, int)>& cast;
    const CoherenceOptions& options;
    std::vector<RayResult>& pixels;
    std::vector<std::uint8_t>& state;
    long rays = 0;

    RayResult& at(int x, int y) { return pixels[std::size_t(y) * width + x]; }
    std::uint8_t& stateAt(int x, int y) { return state[std::size_t(y) * width + x]; }

    const RayResult& ensure(int x, int y) {
        if (stateAt(x, y) != kCast) {
            at(x, y) = cast(x, y);
            stateAt(x, y) = kCast;
            ++rays;
        }
        return at(x, y);
    }

    // Corners (x0, y0) .. (x1, y1), inclusive.
    void tile(int x0, int y0, int x1, int y1) {
        const RayResult& a = ensure(x0, y0);
        const RayResult& b = ensure(x1, y0);
        const RayResult& c = ensure(x0, y1);
        const RayResult& d = ensure(x1, y1);
        if (x1 - x0 <= 1 && y1 - y0 <= 1) return;  // every pixel is a corner
        const CoherenceOptions& o = options;
        const bool agree = coherent(a, b, o) && coherent(a, c, o) && coherent(a, d, o) &&
                           coherent(b, c, o) && coherent(b, d, o) && coherent(c, d, o);
        if (agree) {
            fill(x0, y0, x1, y1);
            return;
        }
        const int xm = (x0 + x1) / 2, ym = (y0 + y1) / 2;
        if (x1 - x0 <= 1) {
            tile(x0, y0, x1, ym);
            tile(x0, ym, x1, y1);
        } else if (y1 - y0 <= 1) {
            tile(x0, y0, xm, y1);
            tile(xm, y0, x1, y1);
        } else {
            tile(x0, y0, xm, ym);
            tile(xm, y0, x1, ym);
            tile(x0, ym, xm, y1);
            tile(xm, ym, x1, y1);
        }
    }

    void fill(int x0, int y0, int x1, int y1) {
        const RayResult a = at(x0, y0), b = at(x1, y0), c = at(x0, y1), d = at(x1, y1);
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
                if (stateAt(x, y) == kCast) continue;
                const double u = x1 > x0 ? double(x - x0) / (x1 - x0) : 0.0;
                const double v = y1 > y0 ? double(y - y0) / (y1 - y0) : 0.0;
                const double wa = (1 - u) * (1 - v), wb = u * (1 - v), wc = (1 - u) * v,
                             wd = u * v;
                auto mix = [&](double pa, double pb, double pc, double pd) {
                    return wa * pa + wb * pb + wc * pc + wd * pd;
                };
                RayResult& r = at(x, y);
                r.color = {mix(a.color.r, b.color.r, c.color.r, d.color.r),
                           mix(a.color.g, b.color.g, c.color.g, d.color.g),
                           mix(a.color.b, b.color.b, c.color.b, d.color.b),
                           mix(a.color.a, b.color.a, c.color.a, d.color.a)};
                r.value = mix(a.value, b.value, c.value, d.value);
                r.depth = mix(a.depth, b.depth, c.depth, d.depth);
                r.hit = a.hit;
                stateAt(x, y) = kFilled;
            }
    }
};

}  // namespace

bool coherent(const RayResult& a, const RayResult& b, const CoherenceOptions& o) {
    if (a.hit != b.hit) return false;
    const double dc = std::max({std::abs(a.color.r - b.color.r), std::abs(a.color.g - b.color.g),
                                std::abs(a.color.b - b.color.b), std::abs(a.color.a - b.color.a)});
    if (!(dc <= o.colorTolerance)) return false;
    if (a.hit && !(std::abs(a.depth - b.depth) <= o.depthToleranceMm)) return false;
    if (!a.hit && a.depth != b.depth) return false;  // no ray (-1) against a miss
    return std::abs(a.value - b.value) <= o.valueTolerance;
}

RenderedImage castImage(int width, int height, const std::function<RayResult(int, int)>& cast,
                        const CoherenceOptions* options, int threads, long* raysCast) {
    RenderedImage out;
    out.width = width;
    out.height = height;
    out.pixels.resize(std::size_t(width) * height);
    int n = threads > 0 ? threads : int(std::max(1u, std::thread::hardware_concurrency()));
    auto parallel = [&](int count, const std::function<void(int)>& job) {
        const int workers = std::max(1, std::min(n, count));
        std::atomic<int> next{0};
        std::vector<std::thread> pool;
        for (int t = 0; t < workers; ++t)
            pool.emplace_back([&] {
                for (int i = next++; i < count; i = next++) job(i);
            });
        for (auto& t : pool) t.join();
    };
    if (!options) {
        parallel(height, [&](int y) {
            for (int x = 0; x < width; ++x) out.pixels[std::size_t(y) * width + x] = cast(x, y);
        });
        if (raysCast) *raysCast = long(width) * height;
        return out;
    }
    const int t = options->tile;
    if (t < 1 || (t & (t - 1)) != 0) throw std::invalid_argument("tile must be a power of two");
    std::vector<std::uint8_t> state(out.pixels.size(), kEmpty);
    const int tilesX = std::max(1, (width - 1 + t - 1) / t);
    const int tilesY = std::max(1, (height - 1 + t - 1) / t);
    std::vector<long> rays(std::size_t(tilesY), 0);
    auto row = [&](int ty) {
        TileCaster c{width, height, cast, *options, out.pixels, state};
        const int y0 = ty * t, y1 = std::min(y0 + t, height - 1);
        for (int tx = 0; tx < tilesX; ++tx) {
            const int x0 = tx * t, x1 = std::min(x0 + t, width - 1);
            c.tile(x0, y0, x1, y1);
        }
        rays[std::size_t(ty)] = c.rays;
    };
    // Rows of tiles share their edges with the rows above and below only.
    const int evens = (tilesY + 1) / 2, odds = tilesY / 2;
    parallel(evens, [&](int i) { row(2 * i); });
    parallel(odds, [&](int i) { row(2 * i + 1); });
    long total = 0;
    for (long r : rays) total += r;
    if (raysCast) *raysCast = total;
    return out;
}

}  // namespace lightbox::raycast
