/// @brief Piecewise-linear transfer function evaluation and preset loading.
#include "lightbox/raycast/TransferFunction.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <limits>
#include <sstream>

namespace lightbox::raycast {

TransferFunction::TransferFunction(std::vector<display::TfPoint> points)
    : points_(std::move(points)) {
    if (points_.empty()) throw display::ConfigError("transfer function has no points");
    for (std::size_t i = 1; i < points_.size(); ++i)
        if (!(points_[i].value >= points_[i - 1].value))
            throw display::ConfigError("transfer function points decrease in value");
}

Rgba TransferFunction::sample(double value) const {
    if (points_.empty()) return {};
    auto rgba = [](const display::TfPoint& p) {
        return Rgba{p.rgba[0], p.rgba[1], p.rgba[2], p.rgba[3]};
    };
    if (!(value >= points_.front().value)) return rgba(points_.front());  // NaN lands here
    if (value >= points_.back().value) return rgba(points_.back());
    // First point strictly above value; equal values (a step) resolve to the right side.
    std::size_t hi = 1;
    while (points_[hi].value <= value) ++hi;
    const auto& a = points_[hi - 1];
    const auto& b = points_[hi];
    const double w = (value - a.value) / (b.value - a.value);  // b.value > a.value here
    return {a.rgba[0] + w * (b.rgba[0] - a.rgba[0]), a.rgba[1] + w * (b.rgba[1] - a.rgba[1]),
            a.rgba[2] + w * (b.rgba[2] - a.rgba[2]), a.rgba[3] + w * (b.rgba[3] - a.rgba[3])};
}

void TransferFunction::opaqueRange(double& lo, double& hi) const {
    constexpr double inf = std::numeric_limits<double>::infinity();
    lo = inf;
    hi = -inf;
    const std::size_t n = points_.size();
    for (std::size_t i = 0; i < n; ++i) {
        const bool opaqueHere = points_[i].rgba[3] > 0;
        const bool opaqueLeft = i > 0 && points_[i - 1].rgba[3] > 0;
        const bool opaqueRight = i + 1 < n && points_[i + 1].rgba[3] > 0;
        if (!(opaqueHere || opaqueLeft || opaqueRight)) continue;
        // The linear segments next to an opaque point are opaque up to their far end.
        lo = std::min(lo, i == 0 && opaqueHere ? -inf : points_[i].value);
        hi = std::max(hi, i + 1 == n && opaqueHere ? inf : points_[i].value);
    }
}

TransferFunction loadPreset(const std::filesystem::path& presetDir, const std::string& name) {
    const auto path = presetDir / (name + ".json");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw display::ConfigError(path.string() + ": no such transfer-function preset");
    std::ostringstream text;
    text << in.rdbuf();
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(text.str());
    } catch (const nlohmann::json::exception&) {
        throw display::ConfigError(path.string() + ": not valid JSON");
    }
    if (!j.is_object() || !j.contains("points"))
        throw display::ConfigError(path.string() + ": preset has no points");
    return TransferFunction(display::parseTransferFunctionPoints(j.at("points"), path.string()));
}

TransferFunction resolveTransferFunction(const display::TransferFunctionSpec& spec,
                                         const std::filesystem::path& presetDir) {
    if (!spec.points.empty()) return TransferFunction(spec.points);
    return loadPreset(presetDir, spec.preset);
}

}  // namespace lightbox::raycast
