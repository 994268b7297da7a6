/// @brief Where transfer-function presets (config/presets/<name>.json) are found: one search
/// order for every program that resolves a scene's preset names.
#pragma once

#include <filesystem>
#include <optional>

namespace lightbox::display {

/// `flag` (a --presets option), else $LIGHTBOX_CONFIG_DIR/presets, else `sourceTreeDir` (the
/// build's config/presets), else <executable>/../share/lightbox/presets; empty when none is
/// there. Throws ConfigError when the flag or LIGHTBOX_CONFIG_DIR names no such folder.
std::filesystem::path findPresetDirectory(const std::optional<std::filesystem::path>& flag,
                                          const std::filesystem::path& sourceTreeDir);

/// The folder of the running executable (/proc/self/exe); empty if it cannot be read.
std::filesystem::path executableDir();

}  // namespace lightbox::display
