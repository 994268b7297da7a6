/// @brief SpaceMouse motion mapping: dead zone, sensitivity, axis signs, time integration, config.
#include "lightbox/input/MotionMapper.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

namespace lightbox::input {
namespace {

using Json = nlohmann::json;

constexpr std::pair<ButtonAction, std::string_view> kActionNames[] = {
    {ButtonAction::None, "none"},
    {ButtonAction::ResetView, "reset_view"},
    {ButtonAction::NextPreset, "next_preset"},
    {ButtonAction::PreviousPreset, "previous_preset"},
    {ButtonAction::SnapAnterior, "snap_anterior"},
    {ButtonAction::SnapLateral, "snap_lateral"},
    {ButtonAction::SnapAxial, "snap_axial"},
    {ButtonAction::ToggleRotation, "toggle_rotation"},
};

class Parser {
public:
    explicit Parser(std::string source) : source_(std::move(source)) {}

    [[noreturn]] void fail(const std::string& path, const std::string& reason) const
    {
        throw ConfigError(source_ + ": " + path + " " + reason);
    }

    void onlyKeys(const Json& object, const std::string& path,
                  std::initializer_list<std::string_view> allowed) const
    {
        if (!object.is_object()) fail(path.empty() ? "(top level)" : path, "must be an object");
        for (const auto& [key, value] : object.items()) {
            if (key == "name" || key == "description") continue;
            if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
                fail(join(path, key), "is not a known key");
            }
        }
    }

    double number(const Json& object, const std::string& path, std::string_view key,
                  double fallback, double min, double max, bool openMin = false) const
    {
        auto it = object.find(std::string(key));
        if (it == object.end()) return fallback;
        const auto where = join(path, std::string(key));
        if (!it->is_number()) fail(where, "must be a number");
        const double value = it->get<double>();
        if (!std::isfinite(value) || value > max || value < min || (openMin && value == min)) {
            std::ostringstream range;
            range << "must be in " << (openMin ? "(" : "[") << min << ", " << max << "], got "
                  << value;
            fail(where, range.str());
        }
        return value;
    }

    static std::string join(const std::string& path, const std::string& key)
    {
        return path.empty() ? key : path + "." + key;
    }

private:
    std::string source_;
};

AxisMapping parseAxis(const Parser& p, const Json& group, const std::string& path,
                      std::string_view key, std::array<std::string_view, 3> names,
                      AxisMapping fallback)
{
    auto it = group.find(std::string(key));
    if (it == group.end()) return fallback;
    const auto where = Parser::join(path, std::string(key));
    p.onlyKeys(*it, where, {"from", "sign", "sensitivity"});
    AxisMapping axis = fallback;
    if (auto from = it->find("from"); from != it->end()) {
        if (!from->is_string()) p.fail(where + ".from", "must be a string");
        const auto name = from->get<std::string>();
        const auto found = std::find(names.begin(), names.end(), name);
        if (found == names.end()) {
            p.fail(where + ".from", "must be one of " + std::string(names[0]) + ", " +
                                        std::string(names[1]) + ", " + std::string(names[2]) +
                                        ", got \"" + name + "\"");
        }
        axis.source = static_cast<int>(found - names.begin());
    }
    if (auto sign = it->find("sign"); sign != it->end()) {
        if (!sign->is_number() || (sign->get<double>() != 1.0 && sign->get<double>() != -1.0)) {
            p.fail(where + ".sign", "must be 1 or -1");
        }
        axis.sign = sign->get<double>();
    }
    axis.sensitivity = p.number(*it, where, "sensitivity", axis.sensitivity, 0.0, 100.0);
    return axis;
}

void parseGroup(const Parser& p, const Json& root, std::string_view key,
                std::array<std::string_view, 3> names, std::array<AxisMapping, 3>& axes)
{
    auto it = root.find(std::string(key));
    if (it == root.end()) return;
    const std::string path(key);
    p.onlyKeys(*it, path, {"x", "y", "z"});
    constexpr std::string_view out[] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i) axes[i] = parseAxis(p, *it, path, out[i], names, axes[i]);
}

}  // namespace

std::string_view toString(ButtonAction action)
{
    for (const auto& [value, name] : kActionNames) {
        if (value == action) return name;
    }
    return "none";
}

std::optional<ButtonAction> buttonActionFromString(std::string_view name)
{
    for (const auto& [value, n] : kActionNames) {
        if (n == name) return value;
    }
    return std::nullopt;
}

MotionConfig parseMotionConfig(std::string_view text, const std::string& sourceName)
{
    Json root;
    try {
        root = Json::parse(text);
    } catch (const Json::parse_error& e) {
        // nlohmann's message is one line: "[json.exception.parse_error.101] parse error at ..."
        std::string what = e.what();
        std::replace(what.begin(), what.end(), '\n', ' ');
        throw ConfigError(sourceName + ": invalid JSON: " + what);
    }
    const Parser p(sourceName);
    p.onlyKeys(root, "", {"full_scale", "dead_zone", "translate_mm_per_s", "rotate_deg_per_s",
                          "max_step_s", "translation", "rotation", "buttons"});
    MotionConfig config;
    config.fullScale = p.number(root, "", "full_scale", config.fullScale, 0.0, 32767.0, true);
    config.deadZone = p.number(root, "", "dead_zone", config.deadZone, 0.0, 0.95);
    config.translateMmPerSecond =
        p.number(root, "", "translate_mm_per_s", config.translateMmPerSecond, 0.0, 1e5);
    config.rotateDegPerSecond =
        p.number(root, "", "rotate_deg_per_s", config.rotateDegPerSecond, 0.0, 1e4);
    config.maxStepSeconds = p.number(root, "", "max_step_s", config.maxStepSeconds, 0.0, 10.0,
                                     true);
    parseGroup(p, root, "translation", {"x", "y", "z"}, config.translation);
    parseGroup(p, root, "rotation", {"rx", "ry", "rz"}, config.rotation);
    if (auto it = root.find("buttons"); it != root.end()) {
        if (!it->is_object()) p.fail("buttons", "must be an object");
        for (const auto& [key, value] : it->items()) {
            const auto where = "buttons." + key;
            int index = -1;
            std::size_t used = 0;
            try {
                index = std::stoi(key, &used);
            } catch (const std::exception&) {
                used = 0;
            }
            if (used != key.size() || index < 0 || index > 63) {
                p.fail(where, "must be a button index 0..63");
            }
            if (!value.is_string()) p.fail(where, "must be a string");
            const auto action = buttonActionFromString(value.get<std::string>());
            if (!action) {
                p.fail(where, "is not an action (reset_view, next_preset, previous_preset, "
                              "snap_anterior, snap_lateral, snap_axial, toggle_rotation, "
                              "none): \"" + value.get<std::string>() + "\"");
            }
            config.buttons[index] = *action;
        }
    }
    return config;
}

MotionConfig loadMotionConfig(const std::filesystem::path& path)
{
    std::ifstream in(path, std::ios::binary);
    if (!in) throw ConfigError(path.string() + ": cannot be read");
    std::ostringstream text;
    text << in.rdbuf();
    return parseMotionConfig(text.str(), path.string());
}

bool MotionDelta::isZero() const
{
    const auto zero = [](const auto& v) {
        return std::all_of(v.begin(), v.end(), [](double x) { return x == 0.0; });
    };
    return zero(translateMm) && zero(rotateDeg);
}

namespace {

using Mat4 = std::array<double, 16>;

Mat4 multiply(const Mat4& a, const Mat4& b)
{
    Mat4 r{};
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 4; ++j) {
            double sum = 0.0;
            for (int k = 0; k < 4; ++k) sum += a[i * 4 + k] * b[k * 4 + j];
            r[i * 4 + j] = sum;
        }
    }
    return r;
}

Mat4 translation(double x, double y, double z)
{
    return {1, 0, 0, x, 0, 1, 0, y, 0, 0, 1, z, 0, 0, 0, 1};
}

Mat4 rotationAbout(int axis, double degrees)
{
    const double a = degrees * std::numbers::pi / 180.0;
    const double c = std::cos(a);
    const double s = std::sin(a);
    switch (axis) {
    case 0: return {1, 0, 0, 0, 0, c, -s, 0, 0, s, c, 0, 0, 0, 0, 1};
    case 1: return {c, 0, s, 0, 0, 1, 0, 0, -s, 0, c, 0, 0, 0, 0, 1};
    default: return {c, -s, 0, 0, s, c, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    }
}

}  // namespace

std::array<double, 16> deltaMatrix(const MotionDelta& delta, const std::array<double, 3>& pivot)
{
    // x first, then y, then z: R = Rz * Ry * Rx.
    Mat4 r = multiply(rotationAbout(2, delta.rotateDeg[2]),
                      multiply(rotationAbout(1, delta.rotateDeg[1]),
                               rotationAbout(0, delta.rotateDeg[0])));
    Mat4 m = multiply(translation(pivot[0], pivot[1], pivot[2]),
                      multiply(r, translation(-pivot[0], -pivot[1], -pivot[2])));
    return multiply(translation(delta.translateMm[0], delta.translateMm[1], delta.translateMm[2]),
                    m);
}

std::array<double, 16> applyDelta(const std::array<double, 16>& model, const MotionDelta& delta,
                                  const std::array<double, 3>& pivot)
{
    return multiply(deltaMatrix(delta, pivot), model);
}

MotionMapper::MotionMapper(MotionConfig config) : config_(std::move(config)) {}

double MotionMapper::shape(int counts) const
{
    const double v = std::clamp(static_cast<double>(counts) / config_.fullScale, -1.0, 1.0);
    const double magnitude = std::abs(v);
    if (magnitude <= config_.deadZone) return 0.0;
    return std::copysign((magnitude - config_.deadZone) / (1.0 - config_.deadZone), v);
}

MotionDelta MotionMapper::rate(const MotionState& state) const
{
    MotionDelta out;
    for (int i = 0; i < 3; ++i) {
        const auto& t = config_.translation[i];
        out.translateMm[i] = t.sign * t.sensitivity * config_.translateMmPerSecond *
                             shape(state.translation[t.source]);
        const auto& r = config_.rotation[i];
        out.rotateDeg[i] = rotationEnabled_ ? r.sign * r.sensitivity *
                                                  config_.rotateDegPerSecond *
                                                  shape(state.rotation[r.source])
                                            : 0.0;
    }
    // -0.0 from a zero rate times a negative sign: keep deltas comparable to zero exactly.
    for (auto& v : out.translateMm) v += 0.0;
    for (auto& v : out.rotateDeg) v += 0.0;
    return out;
}

MotionDelta MotionMapper::step(const MotionState& state, double seconds) const
{
    const double dt = std::clamp(seconds, 0.0, config_.maxStepSeconds);
    MotionDelta out = rate(state);
    for (auto& v : out.translateMm) v *= dt;
    for (auto& v : out.rotateDeg) v *= dt;
    return out;
}

MotionDelta MotionMapper::advance(const MotionState& state,
                                  std::chrono::steady_clock::time_point now)
{
    if (!last_) {
        last_ = now;
        return {};
    }
    const double seconds = std::chrono::duration<double>(now - *last_).count();
    last_ = now;
    return step(state, seconds);
}

std::vector<ButtonAction> MotionMapper::pressedActions(std::uint64_t before,
                                                       std::uint64_t after) const
{
    std::vector<ButtonAction> actions;
    const std::uint64_t pressed = after & ~before;
    for (const auto& [index, action] : config_.buttons) {
        if ((pressed >> index) & 1U && action != ButtonAction::None) actions.push_back(action);
    }
    return actions;
}

}  // namespace lightbox::input
