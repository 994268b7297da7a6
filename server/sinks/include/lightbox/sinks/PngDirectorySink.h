/// @brief Writes every output as DIR/<name>.png (dvi-<channel>-<batch>.png, view-000.png, ...)
/// through a temporary file and a rename, so a reader never sees half a frame.
#pragma once

#include "lightbox/sinks/FrameSink.h"

#include <filesystem>

namespace lightbox::sinks {

class PngDirectorySink : public FrameSink {
public:
    /// Creates `dir` if needed; throws SinkError if it cannot.
    explicit PngDirectorySink(std::filesystem::path dir);
    /// DVI frames are written as 8-bit RGB (DVI carries no alpha), other outputs as RGBA.
    void present(const std::vector<compose::ComposedOutput>& outputs) override;
    std::filesystem::path pathOf(const std::string& outputName) const;

private:
    std::filesystem::path dir_;
};

/// The RGBA8 image of a PNG file (RGB files get alpha 255). Throws SinkError naming the file.
dvi::Rgba8Image readPng(const std::filesystem::path& path);

}  // namespace lightbox::sinks
