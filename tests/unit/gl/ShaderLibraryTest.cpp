/// @brief Shader assembly: includes resolved once, #line markers, defines, clear refusals.
#include "gl/GlError.h"
#include "gl/ShaderLibrary.h"

#include <gtest/gtest.h>

#include <sstream>

using namespace lightbox;

namespace {

const gl::EmbeddedShader kFiles[] = {
    {"main.comp",
     "// leading comment\n#version 450 core\n#include \"a.glsl\"\nint m;\n"
     "  #include \"b.glsl\"\nint n;\n"},
    {"a.glsl", "#include \"b.glsl\"\nint a;\n"},
    {"b.glsl", "int b;\n"},
    {"noversion.comp", "int x;\n#version 450 core\n"},
    {"badinclude.comp", "#version 450 core\n#include \"missing.glsl\"\n"},
};

std::vector<std::string> lines(const std::string& s) {
    std::vector<std::string> out;
    std::istringstream in(s);
    for (std::string l; std::getline(in, l);) out.push_back(l);
    return out;
}

}  // namespace

TEST(ShaderLibrary, ResolvesIncludesOnceWithLineMarkers) {
    gl::ShaderLibrary lib({kFiles});
    const auto s = lib.assemble("main.comp", {"LB_TEST 3", "LB_FLAG"});
    ASSERT_EQ(s.files, (std::vector<std::string>{"main.comp", "a.glsl", "b.glsl"}));
    EXPECT_EQ(s.fileLegend(), "0 = main.comp, 1 = a.glsl, 2 = b.glsl");
    // b.glsl is included by a.glsl first; main.comp's own include of it becomes a marker only.
    const std::vector<std::string> expected{"#version 450 core",
                                            "#define LB_TEST 3",
                                            "#define LB_FLAG",
                                            "#line 3 0",
                                            "#line 1 1",
                                            "#line 1 2",
                                            "int b;",
                                            "#line 2 1",
                                            "int a;",
                                            "#line 4 0",
                                            "int m;",
                                            "#line 6 0",
                                            "int n;"};
    EXPECT_EQ(lines(s.text), expected);
}

TEST(ShaderLibrary, NamedLineMarkersNameTheFiles) {
    gl::ShaderLibrary lib({kFiles});
    const auto s = lib.assemble("main.comp", {}, true);
    const auto l = lines(s.text);
    ASSERT_GE(l.size(), 5u);
    EXPECT_EQ(l[0], "#version 450 core");
    EXPECT_EQ(l[1], "#extension GL_ARB_shading_language_include : require");
    EXPECT_EQ(l[2], "#line 3 \"main.comp\"");
    EXPECT_EQ(l[3], "#line 1 \"a.glsl\"");
    EXPECT_EQ(l[4], "#line 1 \"b.glsl\"");
}

TEST(ShaderLibrary, RefusesMissingVersionAndUnknownIncludes) {
    gl::ShaderLibrary lib({kFiles});
    EXPECT_THROW(lib.assemble("noversion.comp"), gl::GlError);
    try {
        lib.assemble("badinclude.comp");
        FAIL();
    } catch (const gl::GlError& e) {
        EXPECT_STREQ(e.what(), "shader badinclude.comp:2 includes unknown file missing.glsl");
    }
    EXPECT_THROW(lib.assemble("nothere.comp"), gl::GlError);
    EXPECT_THROW(gl::ShaderLibrary({kFiles, kFiles}), gl::GlError);
}

TEST(ShaderLibrary, EmbedsTheBuiltInShaderFilesUnchanged) {
    gl::ShaderLibrary lib;
    ASSERT_TRUE(lib.contains("brick_pool.glsl"));
    ASSERT_TRUE(lib.contains("BrickPoolLayout.h"));
    // The embedded text is the file: its @brief line opens it.
    EXPECT_TRUE(
        lib.text("brick_pool.glsl").starts_with("/// @brief GLSL access to the brick pool"));
    EXPECT_NE(lib.text("BrickPoolLayout.h").find("struct BrickInfo {"), std::string::npos);
}
