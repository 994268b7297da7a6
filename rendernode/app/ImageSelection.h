/// @brief The `--images 0,3,8-15` list of display images to render.
#pragma once

#include <string>
#include <vector>

namespace lightbox::node {

/// Every image 0..count-1 when spec is empty; else the listed indices and inclusive ranges,
/// sorted, each once. Throws std::invalid_argument (one line) on a malformed list or an
/// index outside [0, count).
std::vector<int> parseImageSelection(const std::string& spec, int count);

}  // namespace lightbox::node
