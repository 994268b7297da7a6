/// @brief Include resolution and #line markers for embedded GLSL files.
#include "gl/ShaderLibrary.h"

#include "gl/GlError.h"

#include <functional>
#include <set>
#include <sstream>

namespace lightbox::gl {

namespace {

std::vector<std::string_view> splitLines(std::string_view text) {
    std::vector<std::string_view> lines;
    std::size_t start = 0;
    while (start <= text.size()) {
        const std::size_t end = text.find('\n', start);
        if (end == std::string_view::npos) {
            if (start < text.size()) lines.push_back(text.substr(start));
            break;
        }
        lines.push_back(text.substr(start, end - start));
        start = end + 1;
    }
    return lines;
}

std::string_view trimLeft(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
    return s;
}

/// The file name of `#include "name"`, or empty. Angle-bracket includes are left to the
/// preprocessor: they only occur in the C++ half of shared headers, inside #ifdef __cplusplus.
std::string_view quotedInclude(std::string_view line) {
    line = trimLeft(line);
    if (!line.starts_with('#')) return {};
    line = trimLeft(line.substr(1));
    if (!line.starts_with("include")) return {};
    line = trimLeft(line.substr(7));
    if (!line.starts_with('"')) return {};
    const std::size_t close = line.find('"', 1);
    if (close == std::string_view::npos) return {};
    return line.substr(1, close - 1);
}

}  // namespace

std::string AssembledShader::fileLegend() const {
    std::string s;
    for (std::size_t i = 0; i < files.size(); ++i)
        s += (i ? ", " : "") + std::to_string(i) + " = " + files[i];
    return s;
}

ShaderLibrary::ShaderLibrary() {
    add(shaders::builtinShaders());
}

ShaderLibrary::ShaderLibrary(std::vector<std::span<const EmbeddedShader>> extra) : ShaderLibrary() {
    for (const auto& set : extra) add(set);
}

void ShaderLibrary::add(std::span<const EmbeddedShader> set) {
    for (const auto& f : set)
        if (!files_.emplace(std::string(f.name), f.text).second)
            throw GlError("shader file " + std::string(f.name) + " is embedded twice");
}

std::string_view ShaderLibrary::text(const std::string& name) const {
    const auto it = files_.find(name);
    if (it == files_.end()) throw GlError("no embedded shader file named " + name);
    return it->second;
}

AssembledShader ShaderLibrary::assemble(const std::string& name,
                                        const std::vector<std::string>& defines,
                                        bool namedLines) const {
    AssembledShader out;
    out.name = name;
    out.namedLines = namedLines;
    const auto marker = [&](std::size_t line, int id) {
        return "#line " + std::to_string(line) + ' ' +
               (namedLines ? '"' + out.files[static_cast<std::size_t>(id)] + '"'
                           : std::to_string(id)) +
               '\n';
    };
    std::set<std::string, std::less<>> included{name};
    std::ostringstream s;

    std::function<void(const std::string&, bool)> emit = [&](const std::string& file, bool root) {
        const int id = static_cast<int>(out.files.size());
        out.files.push_back(file);
        const auto lines = splitLines(text(file));
        std::size_t first = 0;
        if (root) {
            // GLSL demands #version before anything but comments and blank lines.
            while (first < lines.size() && !trimLeft(lines[first]).starts_with("#version")) {
                const auto t = trimLeft(lines[first]);
                if (!t.empty() && !t.starts_with("//"))
                    throw GlError("shader " + file + " does not start with #version");
                ++first;
            }
            if (first == lines.size()) throw GlError("shader " + file + " has no #version line");
            s << lines[first] << '\n';
            if (namedLines) s << "#extension GL_ARB_shading_language_include : require\n";
            for (const auto& d : defines) {
                const auto space = d.find(' ');
                s << "#define " << (space == std::string::npos ? d : d.substr(0, space))
                  << (space == std::string::npos ? "" : d.substr(space)) << '\n';
            }
            ++first;
        }
        s << marker(first + 1, id);
        for (std::size_t i = first; i < lines.size(); ++i) {
            const auto inc = quotedInclude(lines[i]);
            if (inc.empty()) {
                s << lines[i] << '\n';
                continue;
            }
            const std::string incName(inc);
            if (!files_.count(incName))
                throw GlError("shader " + file + ":" + std::to_string(i + 1) +
                              " includes unknown file " + incName);
            if (included.insert(incName).second) emit(incName, false);
            s << marker(i + 2, id);
        }
    };
    emit(name, true);
    out.text = s.str();
    return out;
}

}  // namespace lightbox::gl
