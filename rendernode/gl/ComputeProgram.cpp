/// @brief Compute program compile, link, uniforms and dispatch.
#include "gl/ComputeProgram.h"

#include "gl/GlError.h"

#include <string_view>
#include <utility>
#include <vector>

namespace lightbox::gl {

namespace {

std::string shaderLog(GLuint shader) {
    GLint length = 0;
    glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
    std::string log(static_cast<std::size_t>(length > 0 ? length : 0), '\0');
    if (length > 0) glGetShaderInfoLog(shader, length, nullptr, log.data());
    while (!log.empty() && (log.back() == '\0' || log.back() == '\n')) log.pop_back();
    return log;
}

std::string programLog(GLuint program) {
    GLint length = 0;
    glGetProgramiv(program, GL_INFO_LOG_LENGTH, &length);
    std::string log(static_cast<std::size_t>(length > 0 ? length : 0), '\0');
    if (length > 0) glGetProgramInfoLog(program, length, nullptr, log.data());
    while (!log.empty() && (log.back() == '\0' || log.back() == '\n')) log.pop_back();
    return log;
}

/// Whether the current context accepts `#line n "file"` (see ShaderLibrary).
bool contextNamesLines() {
    GLint n = 0;
    glGetIntegerv(GL_NUM_EXTENSIONS, &n);
    for (GLint i = 0; i < n; ++i) {
        const auto* e =
            reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)));
        if (e && std::string_view(e) == "GL_ARB_shading_language_include") return true;
    }
    return false;
}

}  // namespace

ComputeProgram::ComputeProgram(const AssembledShader& shader) : name_(shader.name) {
    const GLuint cs = glCreateShader(GL_COMPUTE_SHADER);
    if (!cs) throw GlError("shader " + name_ + ": glCreateShader failed (no current context?)");
    const char* text = shader.text.c_str();
    const auto length = static_cast<GLint>(shader.text.size());
    glShaderSource(cs, 1, &text, &length);
    glCompileShader(cs);
    GLint ok = GL_FALSE;
    glGetShaderiv(cs, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        std::string log = shaderLog(cs);
        glDeleteShader(cs);
        throw ShaderError(
            "shader " + name_ + " does not compile (files: " + shader.fileLegend() + ")",
            std::move(log));
    }
    program_ = glCreateProgram();
    glAttachShader(program_, cs);
    glLinkProgram(program_);
    glDetachShader(program_, cs);
    glDeleteShader(cs);
    glGetProgramiv(program_, GL_LINK_STATUS, &ok);
    if (!ok) {
        std::string log = programLog(program_);
        glDeleteProgram(program_);
        program_ = 0;
        throw ShaderError("shader " + name_ + " does not link (files: " + shader.fileLegend() + ")",
                          std::move(log));
    }
    glGetProgramiv(program_, GL_COMPUTE_WORK_GROUP_SIZE, localSize_.data());
    checkGlError(("building shader " + name_).c_str());
}

ComputeProgram::ComputeProgram(const ShaderLibrary& library, const std::string& name,
                               const std::vector<std::string>& defines)
    : ComputeProgram(library.assemble(name, defines, contextNamesLines())) {}

ComputeProgram::~ComputeProgram() {
    if (program_) glDeleteProgram(program_);
}

ComputeProgram::ComputeProgram(ComputeProgram&& o) noexcept
    : program_(std::exchange(o.program_, 0)), name_(std::move(o.name_)), localSize_(o.localSize_) {}

ComputeProgram& ComputeProgram::operator=(ComputeProgram&& o) noexcept {
    if (this != &o) {
        if (program_) glDeleteProgram(program_);
        program_ = std::exchange(o.program_, 0);
        name_ = std::move(o.name_);
        localSize_ = o.localSize_;
    }
    return *this;
}

void ComputeProgram::use() const {
    glUseProgram(program_);
}

GLint ComputeProgram::uniformLocation(const char* uniform) const {
    const GLint loc = glGetUniformLocation(program_, uniform);
    if (loc < 0) throw GlError("shader " + name_ + " has no active uniform " + uniform);
    return loc;
}

void ComputeProgram::set(const char* u, int v) const {
    glProgramUniform1i(program_, uniformLocation(u), v);
}
void ComputeProgram::set(const char* u, unsigned v) const {
    glProgramUniform1ui(program_, uniformLocation(u), v);
}
void ComputeProgram::set(const char* u, float v) const {
    glProgramUniform1f(program_, uniformLocation(u), v);
}
void ComputeProgram::set(const char* u, std::array<int, 3> v) const {
    glProgramUniform3i(program_, uniformLocation(u), v[0], v[1], v[2]);
}
void ComputeProgram::set(const char* u, std::array<float, 3> v) const {
    glProgramUniform3f(program_, uniformLocation(u), v[0], v[1], v[2]);
}

void ComputeProgram::dispatchCovering(std::array<int, 3> threads) const {
    use();
    GLuint groups[3];
    for (int a = 0; a < 3; ++a)
        groups[a] = static_cast<GLuint>((threads[a] + localSize_[a] - 1) / localSize_[a]);
    glDispatchCompute(groups[0], groups[1], groups[2]);
    checkGlError(("dispatching " + name_).c_str());
}

}  // namespace lightbox::gl
