/// @brief A private Xvfb for window tests, and the pixels of an X window as the server holds
/// them (XGetImage); X11's headers stay in the .cpp (their macros clash with gtest).
#pragma once

#include "lightbox/dvi/Rgba8Image.h"

#include <sys/types.h>
#include <string>

namespace lightbox::test {

class XvfbServer {
public:
    /// Starts `Xvfb :N -screen 0 <screen>` on a free N and sets $DISPLAY to it.
    explicit XvfbServer(const std::string& screen);
    ~XvfbServer();
    XvfbServer(const XvfbServer&) = delete;
    XvfbServer& operator=(const XvfbServer&) = delete;
    bool running() const { return display_ != nullptr; }
    /// RGB of the window's w x h pixels (alpha 255); empty if X cannot read it.
    dvi::Rgba8Image grab(unsigned long window, int w, int h) const;

private:
    pid_t pid_ = -1;
    void* display_ = nullptr;
};

}  // namespace lightbox::test
