/// @brief PNG files via OpenCV, written through an exclusive temporary and a rename.
#include "lightbox/sinks/PngDirectorySink.h"

#include "lightbox/brick/AtomicFile.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <string_view>

namespace fs = std::filesystem;

namespace lightbox::sinks {

PngDirectorySink::PngDirectorySink(fs::path dir) : dir_(std::move(dir)) {
    std::error_code ec;
    fs::create_directories(dir_, ec);
    if (ec || !fs::is_directory(dir_))
        throw SinkError("cannot create output folder " + dir_.string() + ": " + ec.message());
}

fs::path PngDirectorySink::pathOf(const std::string& outputName) const {
    return dir_ / (outputName + ".png");
}

void PngDirectorySink::present(const std::vector<compose::ComposedOutput>& outputs) {
    commonEpoch(outputs);
    for (const auto& o : outputs) {
        const dvi::Rgba8Image& im = o.image;
        cv::Mat rgba(im.height, im.width, CV_8UC4, const_cast<std::uint8_t*>(im.rgba.data()));
        cv::Mat out;
        cv::cvtColor(
            rgba, out,
            o.spec.kind == compose::OutputKind::Dvi ? cv::COLOR_RGBA2BGR : cv::COLOR_RGBA2BGRA);
        const fs::path path = pathOf(o.spec.name);
        // Encoded in memory, then an exclusive, unguessable temporary renamed into place.
        std::vector<std::uint8_t> png;
        bool ok = false;
        std::string why = "the PNG encoder failed";
        try {
            ok = cv::imencode(".png", out, png);
        } catch (const cv::Exception& e) {
            why = e.what();
        }
        if (!ok) throw SinkError("cannot write " + path.string() + ": " + why);
        try {
            brick::writeFileAtomically(
                path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
        } catch (const std::runtime_error& e) {
            throw SinkError(e.what());
        }
    }
}

dvi::Rgba8Image readPng(const fs::path& path) {
    cv::Mat m;
    try {
        m = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception& e) {
        throw SinkError("cannot read " + path.string() + ": " + e.what());
    }
    if (m.empty() || m.depth() != CV_8U || (m.channels() != 3 && m.channels() != 4))
        throw SinkError("cannot read " + path.string() + ": not an 8-bit RGB or RGBA image");
    dvi::Rgba8Image im(m.cols, m.rows);
    cv::Mat dst(im.height, im.width, CV_8UC4, im.rgba.data());
    cv::cvtColor(m, dst, m.channels() == 3 ? cv::COLOR_BGR2RGBA : cv::COLOR_BGRA2RGBA);
    return im;
}

}  // namespace lightbox::sinks
