/// @brief A linked GLSL compute program; compile and link failures throw with the info log.
#pragma once

#include "gl/GlApi.h"
#include "gl/ShaderLibrary.h"

#include <array>
#include <string>

namespace lightbox::gl {

class ComputeProgram {
public:
    /// Compiles and links `shader`. Throws ShaderError whose first line names the shader and
    /// whose log() is the driver's info log followed by the #line file legend.
    explicit ComputeProgram(const AssembledShader& shader);
    ComputeProgram(const ShaderLibrary& library, const std::string& name,
                   const std::vector<std::string>& defines = {});
    ~ComputeProgram();
    ComputeProgram(ComputeProgram&& o) noexcept;
    ComputeProgram& operator=(ComputeProgram&& o) noexcept;
    ComputeProgram(const ComputeProgram&) = delete;
    ComputeProgram& operator=(const ComputeProgram&) = delete;

    GLuint id() const { return program_; }
    const std::string& name() const { return name_; }
    /// The layout(local_size_x/y/z) the shader declared.
    const std::array<int, 3>& localSize() const { return localSize_; }

    void use() const;
    /// Location of a uniform; throws GlError if the program has no active uniform of that name
    /// (a typo or a uniform the compiler removed would otherwise be set silently into nothing).
    GLint uniformLocation(const char* uniform) const;
    void set(const char* uniform, int v) const;
    void set(const char* uniform, unsigned v) const;
    void set(const char* uniform, float v) const;
    void set(const char* uniform, std::array<int, 3> v) const;
    void set(const char* uniform, std::array<float, 3> v) const;

    /// Dispatches enough groups to cover `threads` invocations per axis (uses the program).
    void dispatchCovering(std::array<int, 3> threads) const;

private:
    GLuint program_ = 0;
    std::string name_;
    std::array<int, 3> localSize_{1, 1, 1};
};

}  // namespace lightbox::gl
