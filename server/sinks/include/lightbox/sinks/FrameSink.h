/// @brief Where composed outputs go: one call per complete epoch, so a sink never shows a mix.
#pragma once

#include "lightbox/compose/FrameComposer.h"

#include <stdexcept>
#include <vector>

namespace lightbox::sinks {

/// A sink that cannot deliver (unwritable folder, no display, no GL): one line.
class SinkError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

class FrameSink {
public:
    virtual ~FrameSink() = default;
    /// One epoch's complete set of outputs (FrameComposer::compose), all of the same epoch.
    /// Called from one thread at a time; throws SinkError when it cannot deliver.
    virtual void present(const std::vector<compose::ComposedOutput>& outputs) = 0;
};

/// Throws SinkError unless every output carries the same epoch (and there is at least one).
std::uint64_t commonEpoch(const std::vector<compose::ComposedOutput>& outputs);

}  // namespace lightbox::sinks
