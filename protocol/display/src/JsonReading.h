/// @brief Strict typed access to JSON fields with one-line errors naming the source and key.
#pragma once

#include "lightbox/display/DisplayModel.h"

#include <nlohmann/json.hpp>

#include <initializer_list>
#include <string>

namespace lightbox::display::detail {

/// A JSON object being read; path names where it sits ("camera", "projectors[3]").
class JsonReader {
public:
    JsonReader(const nlohmann::json& j, std::string source, std::string path);

    [[noreturn]] void fail(const std::string& key, const std::string& reason) const;
    /// Refuses keys outside allowed, so a typo is an error rather than a silent default.
    void allowOnly(std::initializer_list<const char*> allowed) const;

    bool has(const char* key) const { return j_.contains(key); }
    const nlohmann::json& raw(const char* key) const { return j_.at(key); }
    JsonReader child(const char* key) const;

    double number(const char* key) const;
    double number(const char* key, double fallback) const;
    double positive(const char* key, double fallback) const;
    int positiveInt(const char* key) const;
    int positiveInt(const char* key, int fallback) const;
    bool boolean(const char* key, bool fallback) const;
    std::string string(const char* key) const;
    std::string string(const char* key, const std::string& fallback) const;
    Vec3 vec3(const char* key) const;
    Vec3 vec3(const char* key, Vec3 fallback) const;
    /// A numeric array of exactly n entries.
    std::vector<double> numbers(const char* key, std::size_t n) const;

    const std::string& source() const { return source_; }
    std::string where(const std::string& key) const;

private:
    const nlohmann::json& j_;
    std::string source_;
    std::string path_;
};

/// Parses text, converting nlohmann's parse error into a one-line ConfigError.
nlohmann::json parseJsonText(const std::string& text, const std::string& source);
/// Reads a file whole (configs are small); a missing file is a ConfigError.
std::string readTextFile(const std::filesystem::path& path);

}  // namespace lightbox::display::detail
