/// @brief Sinks: PNG files decode back to the composed frames, the latest-frame sink stays
/// coherent under concurrent readers and its JPEG keeps the header, and the GLFW windows show
/// each DVI frame 1:1 under Xvfb (read back by XGetImage and glReadPixels).
#include "lightbox/compose/FrameComposer.h"
#include "lightbox/sinks/GlfwWindowSink.h"
#include "lightbox/sinks/LatestFrameSink.h"
#include "lightbox/sinks/PngDirectorySink.h"

#include "TestData.h"
#include "XvfbServer.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <atomic>
#include <fstream>
#include <thread>

using namespace lightbox;
using dvi::Rgba8Image;
namespace fs = std::filesystem;

namespace {

const fs::path kConfig(LIGHTBOX_CONFIG_DIR);

Rgba8Image labelled(int i, int w, int h, int salt = 0) {
    Rgba8Image im(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            std::uint8_t* p = im.at(x, y);
            p[0] = std::uint8_t(i * 7 + salt);
            p[1] = std::uint8_t(x + salt);
            p[2] = std::uint8_t(y * 3 + x / 64);
        }
    return im;
}

std::vector<compose::ComposedOutput> composed(const compose::FrameComposer& c, std::uint64_t epoch,
                                              int salt = 0) {
    const display::DisplayModel& d = c.displayModel();
    std::vector<Rgba8Image> images;
    for (int i = 0; i < d.imageCount(); ++i)
        images.push_back(labelled(i, d.imageWidth(), d.imageHeight(), salt));
    return c.compose(epoch, images);
}

void expectSameRgb(const Rgba8Image& a, const Rgba8Image& b, const std::string& what) {
    ASSERT_EQ(a.width, b.width) << what;
    ASSERT_EQ(a.height, b.height) << what;
    std::size_t differ = 0;
    for (std::size_t i = 0; i < a.rgba.size(); i += 4)
        for (int c = 0; c < 3; ++c) differ += a.rgba[i + c] != b.rgba[i + c];
    EXPECT_EQ(differ, 0u) << what;
}

// A light field of `projectors` HoloVizio projectors on `outputs` DVI channels.
display::DisplayModel smallLightField(int projectors, int outputs) {
    display::DisplayModel d = display::loadDisplay(kConfig / "displays/holovizio-96.json");
    d.lightField.projectors.resize(std::size_t(projectors));
    d.lightField.dvi.outputs = outputs;
    return d;
}

}  // namespace

TEST(PngDirectorySink, WritesEveryDviFrameThatDecodesBack) {
    const compose::FrameComposer c(display::loadDisplay(kConfig / "displays/holovizio-96.json"));
    const fs::path dir = test::scratchDir("png-sink");
    sinks::PngDirectorySink sink(dir / "out");
    const auto outs = composed(c, 9);
    sink.present(outs);
    for (const auto& o : outs) {
        const fs::path p = dir / "out" / (o.spec.name + ".png");
        ASSERT_TRUE(fs::exists(p)) << p;
        const cv::Mat m = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
        EXPECT_EQ(m.cols, 1280);
        EXPECT_EQ(m.rows, 1024);
        EXPECT_EQ(m.channels(), 3);  // DVI is RGB
        const Rgba8Image back = sinks::readPng(p);
        expectSameRgb(back, o.image, p.string());
        const dvi::DviFrame f = dvi::decodeDviFrame(back, c.displayModel().lightField.dvi);
        EXPECT_EQ(f.header.epoch, 9u);
        EXPECT_EQ(f.header.output, o.spec.channel);
        EXPECT_EQ(f.header.batch, o.spec.batch);
    }
    int files = 0;
    for (const auto& e : fs::directory_iterator(dir / "out")) {
        ++files;
        EXPECT_EQ(e.path().filename().string().rfind("dvi-", 0), 0u) << e.path();  // no temp left
    }
    EXPECT_EQ(files, 8);
    EXPECT_TRUE(fs::exists(dir / "out/dvi-3-1.png"));

    auto mixed = outs;
    mixed[2].epoch = 8;
    EXPECT_THROW(sink.present(mixed), sinks::SinkError);
    { std::ofstream(dir / "file") << "x"; }
    EXPECT_THROW(sinks::PngDirectorySink(dir / "file" / "sub"), sinks::SinkError);
    EXPECT_THROW(sinks::readPng(dir / "file"), sinks::SinkError);
    fs::remove_all(dir);
}

TEST(PngDirectorySink, PlainOutputsKeepAlpha) {
    display::DisplayModel d = display::loadDisplay(kConfig / "displays/stereo-1080p.json");
    d.stereo.width = 64;
    d.stereo.height = 40;
    const compose::FrameComposer c(d);
    std::vector<Rgba8Image> images{labelled(0, 64, 40), labelled(1, 64, 40)};
    images[1].at(3, 4)[3] = 17;
    const fs::path dir = test::scratchDir("png-sink-plain");
    sinks::PngDirectorySink sink(dir);
    sink.present(c.compose(2, images));
    EXPECT_EQ(sinks::readPng(dir / "view-000.png"), images[0]);
    EXPECT_EQ(sinks::readPng(dir / "view-001.png"), images[1]);
    fs::remove_all(dir);
}

TEST(LatestFrameSink, ReadersAlwaysSeeOneWholeEpoch) {
    const compose::FrameComposer c(smallLightField(32, 2));
    const display::DviLayout& layout = c.displayModel().lightField.dvi;
    sinks::LatestFrameSink sink;
    EXPECT_FALSE(sink.latest("dvi-0-0"));
    EXPECT_FALSE(sink.jpeg("dvi-0-0"));
    std::vector<std::vector<compose::ComposedOutput>> sets;
    for (int e = 1; e <= 6; ++e) sets.push_back(composed(c, std::uint64_t(e), e));
    sink.present(sets[0]);

    std::atomic<bool> done{false};
    std::atomic<int> checked{0}, bad{0};
    std::thread reader([&] {
        while (!done) {
            for (const std::string& name : sink.names()) {
                const auto f = sink.latest(name);
                if (!f) continue;
                // The image of a frame is the one presented with that epoch.
                const auto h = dvi::decodeDviFrame(*f->image, layout).header;
                if (h.epoch != f->epoch) ++bad;
                ++checked;
            }
        }
    });
    for (std::size_t i = 1; i < sets.size(); ++i) {
        sink.present(sets[i]);
        EXPECT_EQ(sink.waitForEpochAfter(i, std::chrono::milliseconds(1000)), i + 1);
    }
    while (checked < 20) std::this_thread::yield();
    done = true;
    reader.join();
    EXPECT_EQ(bad, 0);
    EXPECT_EQ(sink.epoch(), 6u);
    // 32 projectors on 2 channels of 16: one batch.
    EXPECT_EQ(sink.names(), (std::vector<std::string>{"dvi-0-0", "dvi-1-0"}));
    EXPECT_EQ(*sink.latest("dvi-1-0")->image, sets[5][1].image);
    EXPECT_EQ(sink.latest("dvi-1-0")->epoch, 6u);
    EXPECT_EQ(sink.waitForEpochAfter(6, std::chrono::milliseconds(20)), 6u);  // times out
}

TEST(LatestFrameSink, JpegPreviewDecodesAndKeepsTheHeader) {
    const compose::FrameComposer c(smallLightField(16, 1));
    sinks::LatestFrameSink sink;
    const auto outs = composed(c, 77);
    sink.present(outs);
    const auto jpeg = sink.jpeg("dvi-0-0", 90);
    ASSERT_TRUE(jpeg);
    EXPECT_EQ(sink.jpeg("dvi-0-0", 90)->get(), jpeg->get());  // encoded once for the epoch
    const cv::Mat bgr = cv::imdecode(**jpeg, cv::IMREAD_COLOR);
    ASSERT_EQ(bgr.cols, 1280);
    Rgba8Image im(bgr.cols, bgr.rows);
    cv::Mat dst(im.height, im.width, CV_8UC4, im.rgba.data());
    cv::cvtColor(bgr, dst, cv::COLOR_BGR2RGBA);
    EXPECT_EQ(dvi::decodeDviFrame(im, c.displayModel().lightField.dvi, dvi::DviCheck::HeaderOnly)
                  .header.epoch,
              77u);
    double sum = 0;
    for (std::size_t i = 0; i < im.rgba.size(); i += 4)
        for (int ch = 0; ch < 3; ++ch)
            sum += std::abs(int(im.rgba[i + ch]) - outs[0].image.rgba[i + ch]);
    EXPECT_LT(sum / (im.rgba.size() / 4 * 3), 3.0);  // mean error of q90, 8-bit levels
    EXPECT_THROW(sink.jpeg("dvi-0-0", 0), sinks::SinkError);
}

TEST(GlfwWindowSink, ShowsEveryBatchOfEachChannelOneToOneUnderXvfb) {
    test::XvfbServer x("1280x1024x24");
    ASSERT_TRUE(x.running()) << "Xvfb did not start";
    // 2 channels, 2 batches: channel 0 fullscreen on Xvfb's one monitor, channel 1 windowed.
    const compose::FrameComposer c(smallLightField(64, 2));
    sinks::GlfwWindowSink sink(c.displayModel());
    ASSERT_EQ(sink.channels(), 2);
    const auto outs = composed(c, 5);
    sink.present(outs);
    ASSERT_TRUE(sink.waitUntilShown(std::chrono::seconds(20)));
    auto frameOf = [&](int channel, int batch) -> const Rgba8Image& {
        for (const auto& o : outs)
            if (o.spec.channel == channel && o.spec.batch == batch) return o.image;
        throw std::logic_error("no such output");
    };
    for (int ch = 0; ch < 2; ++ch)
        for (int b = 0; b < 2; ++b)
            expectSameRgb(sink.readBack(ch, b), frameOf(ch, b),
                          "glReadPixels " + std::to_string(ch) + "-" + std::to_string(b));
    // The X server's copy of the fullscreen window shows batch 0 and batch 1 in turn.
    bool seen[2] = {false, false};
    for (int i = 0; i < 400 && !(seen[0] && seen[1]); ++i) {
        const Rgba8Image shown = x.grab(sink.x11Window(0), 1280, 1024);
        ASSERT_FALSE(shown.empty());
        for (int b = 0; b < 2; ++b) {
            const Rgba8Image& f = frameOf(0, b);
            bool same = true;
            for (std::size_t p = 0; p < f.rgba.size() && same; p += 4)
                same = f.rgba[p] == shown.rgba[p] && f.rgba[p + 1] == shown.rgba[p + 1] &&
                       f.rgba[p + 2] == shown.rgba[p + 2];
            if (same) {
                seen[b] = true;
                // What the window shows decodes as the frame of its channel and batch.
                const auto h = dvi::decodeDviFrame(shown, c.displayModel().lightField.dvi).header;
                EXPECT_EQ(h.batch, b);
                EXPECT_EQ(h.output, 0);
                EXPECT_EQ(h.epoch, 5u);
            }
        }
    }
    EXPECT_TRUE(seen[0]) << "batch 0 never shown";
    EXPECT_TRUE(seen[1]) << "batch 1 never shown";

    // A new epoch replaces the old one.
    const auto next = composed(c, 6, 3);
    sink.present(next);
    ASSERT_TRUE(sink.waitUntilShown(std::chrono::seconds(20)));
    expectSameRgb(sink.readBack(1, 1), next[3].image, "epoch 6");
}

TEST(GlfwWindowSink, WithoutAnXServerItIsAOneLineError) {
    const char* old = getenv("DISPLAY");
    const std::string saved = old ? old : "";
    setenv("DISPLAY", ":999", 1);
    const compose::FrameComposer c(smallLightField(16, 1));
    try {
        sinks::GlfwWindowSink sink(c.displayModel());
        ADD_FAILURE() << "opened windows without an X server";
    } catch (const sinks::SinkError& e) {
        EXPECT_NE(std::string(e.what()).find("cannot start GLFW"), std::string::npos) << e.what();
    }
    if (old)
        setenv("DISPLAY", saved.c_str(), 1);
    else
        unsetenv("DISPLAY");
    EXPECT_THROW(sinks::GlfwWindowSink(display::loadDisplay(kConfig / "displays/mono-256.json")),
                 sinks::SinkError);
}
