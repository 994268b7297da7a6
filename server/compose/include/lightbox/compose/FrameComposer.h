/// @brief Turns one epoch's complete set of rendered images into the display's outputs: DVI
/// frames per (batch, output) for a light field, a quilt, or plain images.
#pragma once

#include "lightbox/cluster/Coordination.h"
#include "lightbox/display/DisplayModel.h"
#include "lightbox/dvi/DviFrame.h"
#include "lightbox/dvi/Rgba8Image.h"
#include "lightbox/raycast/ImageMapping.h"

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace lightbox::compose {

/// A set of images that cannot make a coherent frame (missing, duplicated, wrong size, another
/// epoch). One line; the output is never composed from such a set.
class ComposeError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

enum class OutputKind {
    Dvi,    ///< a light field's DVI channel frame (protocol/dvi/DVI.md)
    Quilt,  ///< all views of a quilt panel in one image
    Image,  ///< a plain image: mono view, one stereo eye, a lenticular panel
};

/// One output of the display. name: "dvi-<channel>-<batch>", "quilt-000", "view-000",
/// "view-001" (stereo right) or "panel-000", the stem of its file.
struct OutputSpec {
    std::string name;
    OutputKind kind = OutputKind::Image;
    int batch = 0, channel = 0;  ///< DVI only
    int width = 0, height = 0;
    std::vector<int> images;  ///< display images it carries (DVI: tile order, -1 empty)
};

struct ComposedOutput {
    OutputSpec spec;
    std::uint64_t epoch = 0;
    dvi::Rgba8Image image;
};

class FrameComposer {
public:
    /// Throws ComposeError for a light field whose projector images do not match its DVI
    /// layout's tiles (or a layout DVI.md cannot carry).
    explicit FrameComposer(display::DisplayModel d);

    const display::DisplayModel& displayModel() const { return display_; }
    /// Every output, in a fixed order (DVI: batch by batch, channel by channel).
    const std::vector<OutputSpec>& outputs() const { return outputs_; }

    /// images[i] is display image i (projector, view, eye), imageWidth x imageHeight RGBA8.
    /// Throws ComposeError unless there is exactly one image per display image, each of the
    /// display's image size.
    std::vector<ComposedOutput> compose(std::uint64_t epoch,
                                        const std::vector<dvi::Rgba8Image>& images) const;

    /// The same from the nodes' tiles: every tile must be of `epoch` (no output mixes
    /// epochs) and each display image must come exactly once. RGBA8 tiles are used as sent;
    /// Float32 tiles (grey modes without a scene window: values, NaN where the ray missed) are
    /// mapped to grey with the window of the whole epoch (frameGreyWindow), as the standalone
    /// writer maps a frame. An epoch may not mix the two formats.
    std::vector<ComposedOutput> compose(std::uint64_t epoch,
                                        const std::vector<cluster::RenderedTile>& tiles) const;

private:
    display::DisplayModel display_;
    std::vector<OutputSpec> outputs_;
    int imageWidth_ = 0, imageHeight_ = 0;
};

/// greyWindow's rule (raycast/ImageMapping.h) over every finite value of every Float32 tile:
/// [lo, hi] of the frame, [v - 0.5, v + 0.5] when all are v, [0, 1] when none hit.
raycast::GreyWindow frameGreyWindow(const std::vector<cluster::RenderedTile>& tiles);

/// The RGBA8 image of one tile: RGBA8 as sent; Float32 mapped by raycast::toRgba8 with
/// `window` (grey, alpha 255; NaN: transparent black). Throws ComposeError for a Float32 tile
/// without a window or a pixel count that does not match.
dvi::Rgba8Image tileImage(const cluster::RenderedTile& tile,
                          const std::optional<raycast::GreyWindow>& window = std::nullopt);

}  // namespace lightbox::compose
