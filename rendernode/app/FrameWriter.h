/// @brief Turns the rendered images of one frame into files: PNG (OpenCV) and optional PFM,
/// each written to a temporary name in the output folder and renamed into place.
#pragma once

#include "lightbox/display/DisplayModel.h"
#include "lightbox/display/Scene.h"
#include "lightbox/raycast/ImageMapping.h"
#include "lightbox/raycast/ReferenceRenderer.h"

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace lightbox::node {

/// "view", "projector", "panel" or "quilt": the stem of a display's output files.
std::string outputStem(display::DisplayKind kind);

/// Standard PFM bytes: "Pf" (channels 1) or "PF" (3), scale -1 (little-endian), rows bottom to
/// top. `values` are top row first, `channels` per pixel.
std::string encodePfm(int width, int height, int channels, const std::vector<float>& values);

class FrameWriter {
public:
    /// `images` are the display images this frame will deliver (sorted). Quilt displays gather
    /// all of them into one quilt-000 image (view v in tile column v % columns, tile row
    /// v / columns from the bottom); other displays write one file per image.
    FrameWriter(std::filesystem::path dir, const display::DisplayModel& d, display::RenderMode mode,
                std::optional<display::WindowLevel> window, bool writeFloat,
                const std::vector<int>& images);

    /// Takes one rendered image. Its PFM, and its PNG where the grey window is already known
    /// (colour modes, or a scene window), are written as soon as its output is complete. With
    /// writeFloat, the endoscopy mode also writes depth-NNN.pfm: one channel, the hit's
    /// distance in mm along the ray, -1 where nothing is hit or the pixel has no ray.
    void add(int image, const raycast::RenderedImage& r);
    /// Writes the PNGs that waited for the frame's grey window.
    void finish();
    /// Removes every file this writer has written (a failed run leaves no partial set).
    void discard() noexcept;

    /// The frame's grey window: the scene's, else the range of every hit pixel of every image
    /// of the frame (greyWindow's rule over the whole frame). Valid after finish().
    raycast::GreyWindow greyWindow() const;
    const std::vector<std::filesystem::path>& written() const { return written_; }

private:
    struct Output {
        std::string stem;
        int width = 0, height = 0;
        int pending = 0;  ///< images still to arrive
        // Grey modes without a scene window keep value and hit (9 bytes a pixel) until the
        // frame's window is known; whole RayResults would be 56.
        std::vector<double> value;
        std::vector<std::uint8_t> hit;
        std::vector<std::array<std::uint8_t, 4>> rgba;
        std::vector<float> linear;  ///< PFM values, top row first
        std::string depthStem;      ///< "depth-NNN" where depth is written
        std::vector<float> depth;   ///< mm along the ray, -1 where nothing is hit
        bool pngDone = false;
    };
    struct Placement {
        int output = 0, x = 0, y = 0;
    };

    Placement placement(int image) const;
    void complete(Output& o);
    void writePng(Output& o, const raycast::GreyWindow& w);

    std::filesystem::path dir_;
    const display::DisplayModel& display_;
    display::RenderMode mode_;
    std::optional<display::WindowLevel> window_;
    bool writeFloat_;
    bool writeDepth_;
    bool grey_;
    int channels_;
    std::vector<Output> outputs_;
    std::vector<int> outputOfImage_;  ///< display image -> output, -1 when not in the frame
    double lo_, hi_;                  ///< range of hit values so far
    std::vector<std::filesystem::path> written_;
};

}  // namespace lightbox::node
