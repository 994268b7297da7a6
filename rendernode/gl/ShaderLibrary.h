/// @brief Embedded shader files by name, assembled into one GLSL source with #line markers.
#pragma once

#include "gl/EmbeddedShader.h"

#include <map>
#include <string>
#include <vector>

namespace lightbox::gl {

/// A GLSL source ready to compile, and which file each `#line` source-string number names.
struct AssembledShader {
    std::string name;
    std::string text;
    std::vector<std::string> files;  ///< files[i] is GLSL source-string number i
    bool namedLines = false;         ///< markers name the files (`#line n "file"`)

    /// "0 = a.comp, 1 = brick_pool.glsl": the key to read a compiler log.
    std::string fileLegend() const;
};

/// Resolves `#include "file"` (each file once, like #pragma once) from the embedded files and
/// inserts `#line` markers around every included file, so compile errors point into the real
/// files. `#define`s are inserted after the `#version` line.
/// Markers are `#line <n> <file number>` by default. Mesa prints every error as source string
/// 0 whatever the marker says, so where the context has GL_ARB_shading_language_include
/// (Mesa and NVIDIA do) `namedLines` writes `#line <n> "file"` and the log names the file.
class ShaderLibrary {
public:
    /// The built-in files of rendernode/shaders.
    ShaderLibrary();
    /// The built-in files plus more (later sets may not reuse a name).
    explicit ShaderLibrary(std::vector<std::span<const EmbeddedShader>> extra);

    bool contains(const std::string& name) const { return files_.count(name) != 0; }
    std::string_view text(const std::string& name) const;
    AssembledShader assemble(const std::string& name, const std::vector<std::string>& defines = {},
                             bool namedLines = false) const;

private:
    void add(std::span<const EmbeddedShader> set);
    std::map<std::string, std::string_view, std::less<>> files_;
};

}  // namespace lightbox::gl
