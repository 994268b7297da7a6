/// @brief `lightbox-node render`: store + display + scene -> image files and render-stats.json.
#pragma once

#include "app/ImageRenderer.h"

#include <nlohmann/json.hpp>

#include <atomic>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>

namespace lightbox::node {

/// Bad input to the command (files, folders, options). what() is one line naming the culprit.
class CommandError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// The run was stopped by SIGINT/SIGTERM; its files were removed.
class Interrupted : public std::runtime_error {
public:
    Interrupted() : std::runtime_error("interrupted; the images of this run were removed") {}
};

struct RenderOptions {
    std::filesystem::path store, display, scene, out;
    std::string images;       ///< --images list; empty: all
    bool writeFloat = false;  ///< --float: .pfm beside each .png
    RendererChoice renderer = RendererChoice::Default;
    RenderInputs::Gpu gpu;  ///< --gpu-budget, --full-quality
    int threads = 0;
    /// --warm N: render each batch N more times once loaded and report the median of those
    /// (images[].ms; the first, loading call is images[].cold_ms).
    int warmRepeats = 0;
    std::optional<std::filesystem::path> presets;  ///< --presets
    /// Set by a signal handler; checked between render calls (a run stops, cleaned up, with
    /// Interrupted).
    const std::atomic<bool>* interrupted = nullptr;
};

/// Where transfer-function presets are read from: --presets, else $LIGHTBOX_CONFIG_DIR/presets,
/// else the source tree's config/presets (compiled in), else <exe>/../share/lightbox/presets.
/// An explicit choice (flag or environment) that is not a folder is an error; otherwise the
/// first folder that exists (empty when none does).
std::filesystem::path presetDirectory(const std::optional<std::filesystem::path>& flag);

/// Validates every input before it creates or writes anything, renders, writes the images,
/// then `render-stats.json` (last: its presence marks a complete run), and returns the stats.
/// On any failure the files of this run are removed (and the output folder, if this run made
/// it and it is empty) and the error is rethrown.
nlohmann::json runRender(const RenderOptions& o);

}  // namespace lightbox::node
