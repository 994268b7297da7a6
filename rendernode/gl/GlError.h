/// @brief The one exception type of the GL module, and GL error checks that raise it.
#pragma once

#include <stdexcept>
#include <string>

namespace lightbox::gl {

/// No EGL display or context, a GL call that failed, or a shader that does not build.
/// what() is one line, except for ShaderError, whose info log follows the first line.
class GlError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// A shader that does not compile or link; log() holds the driver's info log.
class ShaderError : public GlError {
public:
    ShaderError(const std::string& summary, std::string log)
        : GlError(summary + "\n" + log), log_(std::move(log)) {}
    const std::string& log() const { return log_; }

private:
    std::string log_;
};

/// Name of a GL error code, e.g. "GL_INVALID_OPERATION".
const char* glErrorName(unsigned int code);

/// Throws GlError naming `what` if glGetError() reports an error; drains the error queue.
void checkGlError(const char* what);

}  // namespace lightbox::gl
