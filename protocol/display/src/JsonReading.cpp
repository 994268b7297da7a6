/// @brief Strict typed JSON field access for display and scene descriptions.
#include "JsonReading.h"

#include <cmath>
#include <fstream>
#include <sstream>

namespace lightbox::display::detail {

JsonReader::JsonReader(const nlohmann::json& j, std::string source, std::string path)
    : j_(j), source_(std::move(source)), path_(std::move(path)) {
    if (!j_.is_object())
        throw ConfigError(source_ + ": " + (path_.empty() ? std::string("document") : path_) +
                          " must be a JSON object");
}

std::string JsonReader::where(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
}

void JsonReader::fail(const std::string& key, const std::string& reason) const {
    throw ConfigError(source_ + ": " + where(key) + " " + reason);
}

void JsonReader::allowOnly(std::initializer_list<const char*> allowed) const {
    for (const auto& [key, value] : j_.items()) {
        bool ok = false;
        for (const char* a : allowed) ok = ok || key == a;
        if (!ok) fail(key, "is not a known field");
    }
}

JsonReader JsonReader::child(const char* key) const {
    if (!j_.contains(key)) fail(key, "is missing");
    if (!j_.at(key).is_object()) fail(key, "must be an object");
    return JsonReader(j_.at(key), source_, where(key));
}

double JsonReader::number(const char* key) const {
    if (!j_.contains(key)) fail(key, "is missing");
    const auto& v = j_.at(key);
    if (!v.is_number()) fail(key, "must be a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) fail(key, "must be finite");
    return d;
}

double JsonReader::number(const char* key, double fallback) const {
    return j_.contains(key) ? number(key) : fallback;
}

double JsonReader::positive(const char* key, double fallback) const {
    const double d = number(key, fallback);
    if (!(d > 0)) fail(key, "must be positive");
    return d;
}

int JsonReader::positiveInt(const char* key) const {
    if (!j_.contains(key)) fail(key, "is missing");
    const auto& v = j_.at(key);
    if (!v.is_number_integer() || v.get<long long>() <= 0 || v.get<long long>() > 1 << 20)
        fail(key, "must be a positive integer");
    return static_cast<int>(v.get<long long>());
}

int JsonReader::positiveInt(const char* key, int fallback) const {
    return j_.contains(key) ? positiveInt(key) : fallback;
}

bool JsonReader::boolean(const char* key, bool fallback) const {
    if (!j_.contains(key)) return fallback;
    if (!j_.at(key).is_boolean()) fail(key, "must be true or false");
    return j_.at(key).get<bool>();
}

std::string JsonReader::string(const char* key) const {
    if (!j_.contains(key)) fail(key, "is missing");
    if (!j_.at(key).is_string()) fail(key, "must be a string");
    return j_.at(key).get<std::string>();
}

std::string JsonReader::string(const char* key, const std::string& fallback) const {
    return j_.contains(key) ? string(key) : fallback;
}

std::vector<double> JsonReader::numbers(const char* key, std::size_t n) const {
    if (!j_.contains(key)) fail(key, "is missing");
    const auto& v = j_.at(key);
    if (!v.is_array() || v.size() != n) fail(key, "must be an array of " + std::to_string(n) +
                                                      " numbers");
    std::vector<double> out;
    for (const auto& e : v) {
        if (!e.is_number()) fail(key, "must be an array of " + std::to_string(n) + " numbers");
        const double d = e.get<double>();
        if (!std::isfinite(d)) fail(key, "must hold finite numbers");
        out.push_back(d);
    }
    return out;
}

Vec3 JsonReader::vec3(const char* key) const {
    const auto v = numbers(key, 3);
    return {v[0], v[1], v[2]};
}

Vec3 JsonReader::vec3(const char* key, Vec3 fallback) const {
    return j_.contains(key) ? vec3(key) : fallback;
}

nlohmann::json parseJsonText(const std::string& text, const std::string& source) {
    try {
        return nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
        // Syntax errors, and numbers beyond double's range (out_of_range 406). nlohmann's
        // message is one line already; keep only the part after its "[json.exception...] ".
        std::string what = e.what();
        if (const auto pos = what.find("] "); what.rfind("[json.exception.", 0) == 0 &&
                                              pos != std::string::npos)
            what = what.substr(pos + 2);
        throw ConfigError(source + ": not valid JSON (" + what + ")");
    }
}

std::string readTextFile(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw ConfigError(path.string() + ": cannot be opened");
    std::ostringstream s;
    s << in.rdbuf();
    if (in.bad()) throw ConfigError(path.string() + ": read failed");
    return s.str();
}

}  // namespace lightbox::display::detail
