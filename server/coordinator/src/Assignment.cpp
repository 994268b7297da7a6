/// @brief Proportional, contiguous image splits (largest remainder) and their predicted frame time.
#include "lightbox/coordinator/Assignment.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace lightbox::coordinator {

std::vector<int> splitProportional(int images, const std::vector<double>& weights) {
    const int n = static_cast<int>(weights.size());
    if (n == 0) return {};
    if (images < 0) throw std::invalid_argument("splitProportional: negative image count");
    double sum = 0;
    for (double w : weights) {
        if (!(w > 0) || !std::isfinite(w))
            throw std::invalid_argument("splitProportional: weights must be positive and finite");
        sum += w;
    }
    std::vector<int> counts(n);
    std::vector<double> frac(n);
    int given = 0;
    for (int i = 0; i < n; ++i) {
        const double quota = images * weights[i] / sum;
        counts[i] = static_cast<int>(std::floor(quota));
        frac[i] = quota - counts[i];
        given += counts[i];
    }
    // Largest remainders first; ties go to the earlier node so equal weights split stably.
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return frac[a] > frac[b]; });
    for (int k = 0; given < images; ++k, ++given) ++counts[order[k % n]];
    if (images >= n) {
        for (int i = 0; i < n; ++i) {
            if (counts[i] > 0) continue;
            const int donor = static_cast<int>(
                std::max_element(counts.begin(), counts.end()) - counts.begin());
            --counts[donor];
            ++counts[i];
        }
    }
    return counts;
}

std::vector<std::vector<int>> contiguousRanges(const std::vector<int>& images,
                                               const std::vector<int>& counts) {
    const int total = std::accumulate(counts.begin(), counts.end(), 0);
    if (total != static_cast<int>(images.size()))
        throw std::invalid_argument("contiguousRanges: counts do not sum to the image count");
    std::vector<std::vector<int>> runs;
    runs.reserve(counts.size());
    auto it = images.begin();
    for (int c : counts) {
        runs.emplace_back(it, it + c);
        it += c;
    }
    return runs;
}

double predictedFrameMs(const std::vector<int>& counts, const std::vector<double>& tileMs) {
    double worst = 0;
    for (std::size_t i = 0; i < counts.size() && i < tileMs.size(); ++i)
        worst = std::max(worst, counts[i] * tileMs[i]);
    return worst;
}

}  // namespace lightbox::coordinator
