/// @brief Files written whole or not at all (stores, reports, sidecars, port files), through
/// temporaries no other user can predict or redirect.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <sys/types.h>

namespace lightbox::brick {

/// Writes `bytes` to a fresh temporary beside `path` (createTemporaryBeside), flushes it to disk
/// and renames it over `path`: readers see the old file or the new one, never a part. The file
/// gets exactly `mode` whatever the umask: 0640 by default (stores and frames show patients),
/// 0600 for secrets and patient identity. On failure the temporary is removed and
/// std::runtime_error says "cannot write <path>: <reason>".
void writeFileAtomically(const std::filesystem::path& path, std::string_view bytes,
                         mode_t mode = 0640);

/// Creates `path` for writing with O_CREAT | O_EXCL | O_NOFOLLOW: anything already there, a
/// file or a symbolic link planted by another user, makes it fail rather than be opened or
/// followed. The mode is then set to exactly `mode`. Returns the descriptor (O_CLOEXEC);
/// throws std::runtime_error "cannot create <path>: <reason>".
int createExclusive(const std::filesystem::path& path, mode_t mode);

/// 16 hex digits from the kernel's random source, for names nobody can guess.
std::string randomToken();

/// A temporary created by createExclusive beside `path`, hidden and keeping its extension for
/// encoders that pick a format by it: `.<stem>.tmp-<pid>-<randomToken><extension>`.
struct TemporaryFile {
    std::filesystem::path path;
    int fd = -1;
};
TemporaryFile createTemporaryBeside(const std::filesystem::path& path, mode_t mode);

}  // namespace lightbox::brick
