/// @brief Where tests find the shared data and the built binaries.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <unistd.h>
#include <vector>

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

/// Removes `dir` when this test process exits (not in forked children, which _exit), so CI
/// runs leave no stores behind; LIGHTBOX_KEEP_SCRATCH=1 keeps them for a post-mortem.
inline void removeAtExit(const std::filesystem::path& dir) {
    struct Registry {
        pid_t owner = ::getpid();
        std::mutex mutex;
        std::vector<std::filesystem::path> dirs;
        ~Registry() {
            if (::getpid() != owner || std::getenv("LIGHTBOX_KEEP_SCRATCH")) return;
            for (const auto& d : dirs) {
                std::error_code ec;
                std::filesystem::remove_all(d, ec);
            }
        }
    };
    static Registry registry;
    std::lock_guard lock(registry.mutex);
    registry.dirs.push_back(dir);
}

/// A fresh folder in the system's temporary folder, removed when the test process exits.
inline std::filesystem::path scratchDir(const std::string& name) {
    auto p = std::filesystem::temp_directory_path() / ("lightbox-test-" + name + "-" +
                                                       std::to_string(::getpid()));
    std::filesystem::remove_all(p);
    std::filesystem::create_directories(p);
    removeAtExit(p);
    return p;
}

}  // namespace lightbox::test
