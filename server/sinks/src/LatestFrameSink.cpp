/// @brief LatestFrameSink: a map of shared images under one mutex; JPEG by OpenCV outside it.
#include "lightbox/sinks/LatestFrameSink.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace lightbox::sinks {

void LatestFrameSink::present(const std::vector<compose::ComposedOutput>& outputs) {
    const std::uint64_t e = commonEpoch(outputs);
    std::vector<std::pair<std::string, Entry>> fresh;
    for (const auto& o : outputs)
        fresh.push_back(
            {o.spec.name,
             Entry{Frame{o.spec, o.epoch, std::make_shared<const dvi::Rgba8Image>(o.image)}, {}}});
    {
        std::lock_guard lock(mutex_);
        for (auto& [name, entry] : fresh) entries_[name] = std::move(entry);
        epoch_ = e;
    }
    changed_.notify_all();
}

std::vector<std::string> LatestFrameSink::names() const {
    std::lock_guard lock(mutex_);
    std::vector<std::string> v;
    for (const auto& [name, e] : entries_) v.push_back(name);
    return v;
}

std::optional<LatestFrameSink::Frame> LatestFrameSink::latest(const std::string& name) const {
    std::lock_guard lock(mutex_);
    const auto it = entries_.find(name);
    if (it == entries_.end()) return std::nullopt;
    return it->second.frame;
}

std::optional<std::shared_ptr<const std::vector<std::uint8_t>>> LatestFrameSink::jpeg(
    const std::string& name, int quality) const {
    if (quality < 1 || quality > 100)
        throw SinkError("JPEG quality " + std::to_string(quality) + " outside 1..100");
    Frame f;
    {
        std::lock_guard lock(mutex_);
        const auto it = entries_.find(name);
        if (it == entries_.end()) return std::nullopt;
        const auto j = it->second.jpegs.find(quality);
        if (j != it->second.jpegs.end()) return j->second;
        f = it->second.frame;
    }
    // Encoded without the lock: presenting a new epoch meanwhile just drops this one.
    const dvi::Rgba8Image& im = *f.image;
    cv::Mat rgba(im.height, im.width, CV_8UC4, const_cast<std::uint8_t*>(im.rgba.data()));
    cv::Mat bgr;
    cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
    auto bytes = std::make_shared<std::vector<std::uint8_t>>();
    bool ok = false;
    try {
        ok = cv::imencode(".jpg", bgr, *bytes, {cv::IMWRITE_JPEG_QUALITY, quality});
    } catch (const cv::Exception& e) {
        throw SinkError("cannot encode " + name + " as JPEG: " + e.what());
    }
    if (!ok) throw SinkError("cannot encode " + name + " as JPEG");
    std::shared_ptr<const std::vector<std::uint8_t>> result = bytes;
    std::lock_guard lock(mutex_);
    const auto it = entries_.find(name);
    if (it != entries_.end() && it->second.frame.epoch == f.epoch)
        it->second.jpegs[quality] = result;
    return result;
}

std::uint64_t LatestFrameSink::epoch() const {
    std::lock_guard lock(mutex_);
    return epoch_;
}

std::uint64_t LatestFrameSink::waitForEpochAfter(std::uint64_t after,
                                                 std::chrono::milliseconds timeout) const {
    std::unique_lock lock(mutex_);
    changed_.wait_for(lock, timeout, [&] { return epoch_ > after; });
    return epoch_ > after ? epoch_ : after;
}

}  // namespace lightbox::sinks
