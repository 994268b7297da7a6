/// @brief The test-only shader files of tests/unit/gl/shaders, embedded at build time.
#pragma once

#include "gl/EmbeddedShader.h"
#include "gl/ShaderLibrary.h"

namespace lightbox::test {
std::span<const gl::EmbeddedShader> glTestShaders();

/// The built-in shaders plus the test shaders.
inline gl::ShaderLibrary glTestLibrary() {
    return gl::ShaderLibrary({glTestShaders()});
}
}  // namespace lightbox::test
