/// @brief One GLFW window per DVI output of a light field, fullscreen on monitor i (windowed
/// where there are fewer monitors), drawing the channel's frame 1:1 and cycling its batches.
#pragma once

#include "lightbox/sinks/FrameSink.h"

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace lightbox::sinks {

struct GlfwWindowOptions {
    /// Fullscreen on monitor `channel` where it exists; false: every window is windowed.
    bool fullscreen = true;
    /// Windowed windows are placed at (x0 + channel * width, y0).
    int x0 = 0, y0 = 0;
    /// Redraws a second (batches of a light field are shown in turn, one per redraw). Asked of
    /// the monitor for fullscreen windows (Agus et al. 2009: 75 Hz DVI); the swap interval paces it on
    /// a real display, this bounds the loop where there is no vsync (Xvfb).
    double refreshHz = 75;
    std::string title = "Lightbox DVI";
};

/// All GLFW and GL work happens on the sink's own thread (X11: any one thread may own the
/// GLFW state); present() only hands the frames over. The X display comes from $DISPLAY.
class GlfwWindowSink : public FrameSink {
public:
    /// Opens the windows; throws SinkError when GLFW cannot start (no X server) or a window
    /// cannot be created, or the display is not a light field.
    GlfwWindowSink(const display::DisplayModel& d, GlfwWindowOptions options = {});
    ~GlfwWindowSink() override;
    GlfwWindowSink(const GlfwWindowSink&) = delete;
    GlfwWindowSink& operator=(const GlfwWindowSink&) = delete;

    /// Takes the DVI outputs of the set (others are ignored); each window then shows its
    /// channel's frames, batch after batch, until the next set.
    void present(const std::vector<compose::ComposedOutput>& outputs) override;

    int channels() const;
    /// The X11 window id of a channel's window (tests read its pixels with XGetImage).
    unsigned long x11Window(int channel) const;
    /// Waits until every window has drawn each batch of the latest set at least once; false
    /// on timeout.
    bool waitUntilShown(std::chrono::milliseconds timeout) const;
    /// The channel's back buffer right after drawing `batch` of the latest set, read with
    /// glReadPixels (row 0 at the top).
    dvi::Rgba8Image readBack(int channel, int batch) const;

private:
    struct State;
    std::unique_ptr<State> state_;
};

}  // namespace lightbox::sinks
