/// @brief GL error names and checks.
#include "gl/GlError.h"

#include "gl/GlApi.h"

namespace lightbox::gl {

const char* glErrorName(unsigned int code) {
    switch (code) {
        case GL_INVALID_ENUM:
            return "GL_INVALID_ENUM";
        case GL_INVALID_VALUE:
            return "GL_INVALID_VALUE";
        case GL_INVALID_OPERATION:
            return "GL_INVALID_OPERATION";
        case GL_INVALID_FRAMEBUFFER_OPERATION:
            return "GL_INVALID_FRAMEBUFFER_OPERATION";
        case GL_OUT_OF_MEMORY:
            return "GL_OUT_OF_MEMORY";
        case GL_STACK_OVERFLOW:
            return "GL_STACK_OVERFLOW";
        case GL_STACK_UNDERFLOW:
            return "GL_STACK_UNDERFLOW";
        default:
            return "unknown GL error";
    }
}

void checkGlError(const char* what) {
    const GLenum first = glGetError();
    if (first == GL_NO_ERROR) return;
    // Older errors would otherwise be blamed on the next call.
    for (int i = 0; i < 16 && glGetError() != GL_NO_ERROR; ++i) {
    }
    throw GlError(std::string(what) + " failed: " + glErrorName(first));
}

}  // namespace lightbox::gl
