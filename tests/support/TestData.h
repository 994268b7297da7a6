/// @brief Where tests find the shared data and the built binaries.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unistd.h>

namespace lightbox::test {

/// A whole file as a string (empty when it cannot be read: the caller's assertions say so).
inline std::string readFile(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

/// ../shared/data, from LIGHTBOX_DATA_DIR that ctest sets. A missing folder is a
/// failure, not a skip: the tests exist to read that data.
inline std::filesystem::path dataDir() {
    const char* d = std::getenv("LIGHTBOX_DATA_DIR");
    std::filesystem::path p = d ? d : LIGHTBOX_DEFAULT_DATA_DIR;
    if (!std::filesystem::is_directory(p))
        throw std::runtime_error("test data folder not found: " + p.string());
    return p;
}

/// The build's bin/ folder holding lightbox-ingest and friends.
inline std::filesystem::path binDir() {
    const char* d = std::getenv("LIGHTBOX_BIN_DIR");
    return d ? d : LIGHTBOX_DEFAULT_BIN_DIR;
}

/// A fresh folder under the build tree's tmp, removed by the caller when done.
inline std::filesystem::path scratchDir(const std::string& name) {
    auto p = std::filesystem::temp_directory_path() / ("lightbox-test-" + name + "-" +
                                                       std::to_string(::getpid()));
    std::filesystem::remove_all(p);
    std::filesystem::create_directories(p);
    return p;
}

}  // namespace lightbox::test
