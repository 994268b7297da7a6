/// @brief Keeps the latest frame of every output with its epoch, thread-safe, and encodes it
/// as JPEG on demand (cached per epoch): what the web preview (issue 5) serves.
#pragma once

#include "lightbox/sinks/FrameSink.h"

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace lightbox::sinks {

class LatestFrameSink : public FrameSink {
public:
    struct Frame {
        compose::OutputSpec spec;
        std::uint64_t epoch = 0;
        std::shared_ptr<const dvi::Rgba8Image> image;  ///< shared, never modified
    };

    void present(const std::vector<compose::ComposedOutput>& outputs) override;

    /// Output names seen so far, sorted.
    std::vector<std::string> names() const;
    std::optional<Frame> latest(const std::string& name) const;
    /// The latest frame as JPEG (quality 1..100); encoded once per epoch and quality.
    /// nullopt for an output not seen yet.
    std::optional<std::shared_ptr<const std::vector<std::uint8_t>>> jpeg(const std::string& name,
                                                                         int quality = 85) const;
    /// The latest epoch presented (0 before the first).
    std::uint64_t epoch() const;
    /// Waits until an epoch newer than `after` was presented; returns the latest epoch (which
    /// is `after` on timeout).
    std::uint64_t waitForEpochAfter(std::uint64_t after, std::chrono::milliseconds timeout) const;

private:
    struct Entry {
        Frame frame;
        mutable std::map<int, std::shared_ptr<const std::vector<std::uint8_t>>> jpegs;
    };
    mutable std::mutex mutex_;
    mutable std::condition_variable changed_;
    std::map<std::string, Entry> entries_;
    std::uint64_t epoch_ = 0;
};

}  // namespace lightbox::sinks
