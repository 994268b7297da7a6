/// @brief GlfwWindowSink: every GLFW and GL call of the server lives in this file, on the
/// sink's own thread; frames are drawn 1:1 with glDrawPixels (no shaders, any GL 1.4+).
#include "lightbox/sinks/GlfwWindowSink.h"

#include <GLFW/glfw3.h>

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <future>
#include <mutex>
#include <thread>

// glfw3native.h would pull in Xrandr's headers (not installed) for this one declaration; an
// X11 Window is an XID, an unsigned long.
extern "C" unsigned long glfwGetX11Window(GLFWwindow* window);

namespace lightbox::sinks {

namespace {

using WindowPos2i = void (*)(GLint, GLint);

}  // namespace

struct GlfwWindowSink::State {
    int channels = 0, width = 0, height = 0;
    GlfwWindowOptions options;

    std::thread thread;
    mutable std::mutex mutex;
    mutable std::condition_variable changed;
    bool started = false, stop = false;
    std::string startError;
    std::vector<GLFWwindow*> windows;
    std::vector<unsigned long> xids;

    // The latest set: frames[channel][batch]; shown[channel][batch] once drawn and swapped.
    std::vector<std::vector<std::shared_ptr<const dvi::Rgba8Image>>> frames;
    std::vector<std::vector<bool>> shown;
    struct ReadRequest {
        int channel = 0, batch = 0;
        std::promise<dvi::Rgba8Image> result;
    };
    std::deque<ReadRequest> reads;

    void run();
    void draw(int channel, const dvi::Rgba8Image* frame, WindowPos2i windowPos);
};

void GlfwWindowSink::State::draw(int channel, const dvi::Rgba8Image* frame, WindowPos2i windowPos) {
    GLFWwindow* w = windows[std::size_t(channel)];
    glfwMakeContextCurrent(w);
    int fbw = 0, fbh = 0;
    glfwGetFramebufferSize(w, &fbw, &fbh);
    glViewport(0, 0, fbw, fbh);
    glClearColor(0, 0, 0, 1);
    glClear(GL_COLOR_BUFFER_BIT);
    if (!frame) return;
    // Row 0 of the frame at the window's top row, one frame pixel per window pixel.
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glPixelZoom(1.0f, -1.0f);
    windowPos(0, fbh);
    glDrawPixels(frame->width, frame->height, GL_RGBA, GL_UNSIGNED_BYTE, frame->rgba.data());
}

void GlfwWindowSink::State::run() {
    auto fail = [&](const std::string& why) {
        std::lock_guard lock(mutex);
        startError = why;
        started = true;
        changed.notify_all();
    };
    if (!glfwInit()) {
        const char* desc = nullptr;
        glfwGetError(&desc);
        return fail(std::string("cannot start GLFW: ") + (desc ? desc : "no display"));
    }
    int monitorCount = 0;
    GLFWmonitor** monitors = glfwGetMonitors(&monitorCount);
    glfwWindowHint(GLFW_RESIZABLE, GLFW_FALSE);
    glfwWindowHint(GLFW_DECORATED, GLFW_FALSE);
    glfwWindowHint(GLFW_AUTO_ICONIFY, GLFW_FALSE);
    glfwWindowHint(GLFW_REFRESH_RATE, int(std::lround(options.refreshHz)));
    for (int c = 0; c < channels; ++c) {
        GLFWmonitor* m = options.fullscreen && c < monitorCount ? monitors[c] : nullptr;
        const std::string title = options.title + " " + std::to_string(c);
        GLFWwindow* w = glfwCreateWindow(width, height, title.c_str(), m, nullptr);
        if (!w) {
            const char* desc = nullptr;
            glfwGetError(&desc);
            for (GLFWwindow* o : windows) glfwDestroyWindow(o);
            windows.clear();
            glfwTerminate();
            return fail("cannot open the window of DVI output " + std::to_string(c) + ": " +
                        (desc ? desc : "unknown GLFW error"));
        }
        if (!m) glfwSetWindowPos(w, options.x0 + c * width, options.y0);
        glfwMakeContextCurrent(w);
        glfwSwapInterval(1);
        windows.push_back(w);
        xids.push_back(static_cast<unsigned long>(glfwGetX11Window(w)));
    }
    const auto windowPos = reinterpret_cast<WindowPos2i>(glfwGetProcAddress("glWindowPos2i"));
    if (!windowPos) {
        for (GLFWwindow* o : windows) glfwDestroyWindow(o);
        windows.clear();
        glfwTerminate();
        return fail("the GL context has no glWindowPos2i (GL 1.4)");
    }
    {
        std::lock_guard lock(mutex);
        started = true;
    }
    changed.notify_all();

    const auto period = std::chrono::duration<double>(1.0 / std::max(1.0, options.refreshHz));
    std::uint64_t tick = 0;
    for (;;) {
        std::vector<std::vector<std::shared_ptr<const dvi::Rgba8Image>>> set;
        std::deque<ReadRequest> todo;
        {
            std::unique_lock lock(mutex);
            changed.wait_for(lock, period, [&] { return stop || !reads.empty(); });
            if (stop) break;
            set = frames;
            todo.swap(reads);
        }
        for (ReadRequest& r : todo) {
            const auto& batches = set[std::size_t(r.channel)];
            const dvi::Rgba8Image* f =
                r.batch < int(batches.size()) ? batches[std::size_t(r.batch)].get() : nullptr;
            draw(r.channel, f, windowPos);
            glFinish();
            dvi::Rgba8Image out(width, height);
            std::vector<std::uint8_t> rows(out.rgba.size());
            glPixelStorei(GL_PACK_ALIGNMENT, 1);
            glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, rows.data());
            // GL rows go bottom up.
            for (int y = 0; y < height; ++y)
                std::copy_n(rows.data() + std::size_t(height - 1 - y) * width * 4,
                            std::size_t(width) * 4, out.at(0, y));
            r.result.set_value(std::move(out));
        }
        std::vector<std::pair<int, int>> drawn;
        for (int c = 0; c < channels; ++c) {
            const auto& batches = set[std::size_t(c)];
            const int b = batches.empty() ? -1 : int(tick % batches.size());
            draw(c, b >= 0 ? batches[std::size_t(b)].get() : nullptr, windowPos);
            glfwSwapBuffers(windows[std::size_t(c)]);
            if (b >= 0) drawn.push_back({c, b});
        }
        glfwPollEvents();
        ++tick;
        {
            std::lock_guard lock(mutex);
            // Only marks what belongs to the set still current (present() resets the flags).
            for (auto [c, b] : drawn)
                if (b < int(frames[std::size_t(c)].size()) &&
                    frames[std::size_t(c)][std::size_t(b)] == set[std::size_t(c)][std::size_t(b)])
                    shown[std::size_t(c)][std::size_t(b)] = true;
        }
        changed.notify_all();
    }
    for (ReadRequest& r : reads)
        r.result.set_exception(std::make_exception_ptr(SinkError("window sink closed")));
    for (GLFWwindow* w : windows) glfwDestroyWindow(w);
    glfwTerminate();
}

GlfwWindowSink::GlfwWindowSink(const display::DisplayModel& d, GlfwWindowOptions options)
    : state_(std::make_unique<State>()) {
    if (d.kind != display::DisplayKind::LightField)
        throw SinkError("display '" + d.name + "' has no DVI outputs for window sinks");
    State& s = *state_;
    s.channels = d.lightField.dvi.outputs;
    s.width = d.lightField.dvi.width;
    s.height = d.lightField.dvi.height;
    s.options = std::move(options);
    s.frames.assign(std::size_t(s.channels), {});
    s.shown.assign(std::size_t(s.channels), {});
    s.thread = std::thread([&s] { s.run(); });
    std::unique_lock lock(s.mutex);
    s.changed.wait(lock, [&] { return s.started; });
    if (!s.startError.empty()) {
        const std::string why = s.startError;
        lock.unlock();
        s.thread.join();
        throw SinkError(why);
    }
}

GlfwWindowSink::~GlfwWindowSink() {
    {
        std::lock_guard lock(state_->mutex);
        state_->stop = true;
    }
    state_->changed.notify_all();
    if (state_->thread.joinable()) state_->thread.join();
}

void GlfwWindowSink::present(const std::vector<compose::ComposedOutput>& outputs) {
    commonEpoch(outputs);
    State& s = *state_;
    std::vector<std::vector<std::shared_ptr<const dvi::Rgba8Image>>> set(std::size_t(s.channels));
    for (const auto& o : outputs) {
        if (o.spec.kind != compose::OutputKind::Dvi) continue;
        if (o.spec.channel < 0 || o.spec.channel >= s.channels || o.image.width != s.width ||
            o.image.height != s.height)
            throw SinkError("output " + o.spec.name + " does not fit the windows of " +
                            std::to_string(s.channels) + " channels of " + std::to_string(s.width) +
                            "x" + std::to_string(s.height));
        auto& batches = set[std::size_t(o.spec.channel)];
        if (int(batches.size()) <= o.spec.batch) batches.resize(std::size_t(o.spec.batch) + 1);
        batches[std::size_t(o.spec.batch)] = std::make_shared<const dvi::Rgba8Image>(o.image);
    }
    {
        std::lock_guard lock(s.mutex);
        s.frames = std::move(set);
        for (int c = 0; c < s.channels; ++c)
            s.shown[std::size_t(c)].assign(s.frames[std::size_t(c)].size(), false);
    }
    s.changed.notify_all();
}

int GlfwWindowSink::channels() const {
    return state_->channels;
}

unsigned long GlfwWindowSink::x11Window(int channel) const {
    return state_->xids.at(std::size_t(channel));
}

bool GlfwWindowSink::waitUntilShown(std::chrono::milliseconds timeout) const {
    State& s = *state_;
    std::unique_lock lock(s.mutex);
    return s.changed.wait_for(lock, timeout, [&] {
        for (const auto& c : s.shown)
            for (bool b : c)
                if (!b) return false;
        return true;
    });
}

dvi::Rgba8Image GlfwWindowSink::readBack(int channel, int batch) const {
    State& s = *state_;
    if (channel < 0 || channel >= s.channels)
        throw SinkError("no window for DVI output " + std::to_string(channel));
    std::future<dvi::Rgba8Image> f;
    {
        std::lock_guard lock(s.mutex);
        s.reads.push_back({channel, batch, {}});
        f = s.reads.back().result.get_future();
    }
    s.changed.notify_all();
    return f.get();
}

}  // namespace lightbox::sinks
