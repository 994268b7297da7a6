/// @brief Small files (reports, sidecars, port files) written whole or not at all.
#pragma once

#include <filesystem>
#include <string_view>
#include <sys/types.h>

namespace lightbox::brick {

/// Writes `bytes` to a hidden temporary beside `path` (same extension, unique per process),
/// flushes it to disk and renames it over `path`: readers see the old file or the new one,
/// never a part. `mode` 0600 keeps secrets and patient data to the owner. On failure the
/// temporary is removed and std::runtime_error says "cannot write <path>: <reason>".
void writeFileAtomically(const std::filesystem::path& path, std::string_view bytes,
                         mode_t mode = 0644);

/// The temporary name writeFileAtomically uses: `.<stem>.tmp-<pid><extension>`.
std::filesystem::path atomicTemporaryName(const std::filesystem::path& path);

}  // namespace lightbox::brick
