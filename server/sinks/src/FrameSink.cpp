/// @brief The coherence check every sink applies to a set it is given.
#include "lightbox/sinks/FrameSink.h"

#include <string>

namespace lightbox::sinks {

std::uint64_t commonEpoch(const std::vector<compose::ComposedOutput>& outputs) {
    if (outputs.empty()) throw SinkError("sink given an empty set of outputs");
    for (const auto& o : outputs)
        if (o.epoch != outputs.front().epoch)
            throw SinkError("sink given outputs of epochs " +
                            std::to_string(outputs.front().epoch) + " and " +
                            std::to_string(o.epoch) + " in one set");
    return outputs.front().epoch;
}

}  // namespace lightbox::sinks
