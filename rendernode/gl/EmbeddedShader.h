/// @brief A shader file embedded in the binary at build time (see EmbedShaders.cmake).
#pragma once

#include <span>
#include <string_view>

namespace lightbox::gl {

struct EmbeddedShader {
    std::string_view name;  ///< file name, e.g. "brick_pool.glsl"
    std::string_view text;  ///< the file's bytes, unchanged
};

}  // namespace lightbox::gl

namespace lightbox::shaders {
/// The files of rendernode/shaders/.
std::span<const gl::EmbeddedShader> builtinShaders();
}  // namespace lightbox::shaders
