/// @brief XvfbServer: fork/exec of Xvfb, stopped by its own pid; XGetImage read-back.
#include "XvfbServer.h"

#include <X11/Xlib.h>
#include <X11/Xutil.h>

#include <sys/wait.h>
#include <unistd.h>
#include <csignal>
#include <cstdlib>
#include <filesystem>

namespace lightbox::test {

XvfbServer::XvfbServer(const std::string& screen) {
    int n = 80 + getpid() % 300;
    while (std::filesystem::exists("/tmp/.X" + std::to_string(n) + "-lock") ||
           std::filesystem::exists("/tmp/.X11-unix/X" + std::to_string(n)))
        ++n;
    const std::string name = ":" + std::to_string(n);
    pid_ = fork();
    if (pid_ == 0) {
        execlp("Xvfb", "Xvfb", name.c_str(), "-screen", "0", screen.c_str(), "-nolisten", "tcp",
               static_cast<char*>(nullptr));
        _exit(127);
    }
    for (int i = 0; i < 200 && !display_; ++i) {
        display_ = XOpenDisplay(name.c_str());
        if (!display_) usleep(50000);
    }
    if (display_) setenv("DISPLAY", name.c_str(), 1);
}

XvfbServer::~XvfbServer() {
    if (display_) XCloseDisplay(static_cast<Display*>(display_));
    if (pid_ > 0) {
        kill(pid_, SIGTERM);
        waitpid(pid_, nullptr, 0);
    }
}

dvi::Rgba8Image XvfbServer::grab(unsigned long window, int w, int h) const {
    Display* dpy = static_cast<Display*>(display_);
    if (!dpy) return {};
    XSync(dpy, False);
    XImage* x = XGetImage(dpy, window, 0, 0, unsigned(w), unsigned(h), AllPlanes, ZPixmap);
    if (!x) return {};
    dvi::Rgba8Image im(w, h);
    for (int y = 0; y < h; ++y)
        for (int xx = 0; xx < w; ++xx) {
            const unsigned long p = XGetPixel(x, xx, y);
            std::uint8_t* d = im.at(xx, y);
            d[0] = std::uint8_t((p & x->red_mask) >> __builtin_ctzl(x->red_mask));
            d[1] = std::uint8_t((p & x->green_mask) >> __builtin_ctzl(x->green_mask));
            d[2] = std::uint8_t((p & x->blue_mask) >> __builtin_ctzl(x->blue_mask));
        }
    XDestroyImage(x);
    return im;
}

}  // namespace lightbox::test
