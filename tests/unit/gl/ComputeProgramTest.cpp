/// @brief Compute programs: a dispatch against a CPU computation; errors carry the info log.
#include "GlTestShaders.h"
#include "gl/ComputeProgram.h"
#include "gl/GlError.h"
#include "gl/GlObjects.h"
#include "gl/HeadlessEglPlatform.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

using namespace lightbox;

namespace {

/// GLSL float sin/cos against double: GLSL leaves their precision to the implementation;
/// llvmpipe and NVIDIA stay far inside this for arguments below 4 radians.
constexpr double kTrigTolerance = 1e-4;

std::uint32_t hash32(std::uint32_t x) {
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

class ComputeProgramTest : public ::testing::Test {
protected:
    gl::HeadlessEglPlatform platform_;
};

}  // namespace

TEST_F(ComputeProgramTest, FilledImageEqualsTheCpuComputation) {
    const auto lib = test::glTestLibrary();
    gl::ComputeProgram program(lib, "fill_image.comp");
    EXPECT_EQ(program.localSize(), (std::array<int, 3>{8, 8, 1}));
    // Sizes that are not multiples of the group size exercise the bounds check.
    const int w = 37, h = 29;
    const std::uint32_t seed = 12345;
    gl::Texture hashes(GL_TEXTURE_2D, GL_R32UI, {w, h, 1});
    gl::Texture waves(GL_TEXTURE_2D, GL_R32F, {w, h, 1});
    glBindImageTexture(0, hashes.id(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_R32UI);
    glBindImageTexture(1, waves.id(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_R32F);
    program.set("seed", seed);
    program.dispatchCovering({w, h, 1});

    std::vector<std::uint32_t> gotHash(static_cast<std::size_t>(w * h));
    std::vector<float> gotWave(static_cast<std::size_t>(w * h));
    hashes.read(GL_RED_INTEGER, GL_UNSIGNED_INT, std::as_writable_bytes(std::span(gotHash)));
    waves.read(GL_RED, GL_FLOAT, std::as_writable_bytes(std::span(gotWave)));
    int hashMismatches = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const auto i = static_cast<std::size_t>(y * w + x);
            const std::uint32_t expected = hash32(static_cast<std::uint32_t>(x) +
                                                  static_cast<std::uint32_t>(y) * 65536u + seed);
            hashMismatches += gotHash[i] != expected;
            const double wave = std::sin(0.1 * x) * std::cos(0.07 * y);
            ASSERT_NEAR(gotWave[i], wave, kTrigTolerance) << x << "," << y;
        }
    EXPECT_EQ(hashMismatches, 0);
}

TEST_F(ComputeProgramTest, CompileErrorsCarryTheLogAndPointIntoTheRightFile) {
    // The error sits on line 2 of helper.glsl, which main.comp includes on its line 2.
    static const gl::EmbeddedShader files[] = {
        {"broken_main.comp",
         "#version 450 core\n#include \"broken_helper.glsl\"\nlayout(local_size_x = 1) in;\n"
         "void main() { helper(); }\n"},
        {"broken_helper.glsl", "void helper() {\n    undeclaredVariable = 1;\n}\n"},
    };
    gl::ShaderLibrary lib({files});
    try {
        gl::ComputeProgram program(lib, "broken_main.comp");
        FAIL() << "a broken shader compiled";
    } catch (const gl::ShaderError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("shader broken_main.comp does not compile"), std::string::npos);
        EXPECT_NE(what.find("1 = broken_helper.glsl"), std::string::npos) << what;
        EXPECT_NE(e.log().find("undeclaredVariable"), std::string::npos) << e.log();
        const auto has = [&](const char* s) { return e.log().find(s) != std::string::npos; };
        if (platform_.capabilities().hasExtension("GL_ARB_shading_language_include")) {
            // Named markers: Mesa writes "\"broken_helper.glsl\":2(5)", NVIDIA "...glsl(2)".
            EXPECT_TRUE(has("broken_helper.glsl\":2(") || has("broken_helper.glsl(2)")) << e.log();
        } else {
            // Numbered markers: source string 1, line 2, as "1:2(5)" or "1(2)".
            EXPECT_TRUE(has("1:2(") || has("1(2)")) << e.log();
        }
    }
}

TEST_F(ComputeProgramTest, UnknownUniformsAreRefused) {
    const auto lib = test::glTestLibrary();
    gl::ComputeProgram program(lib, "fill_image.comp");
    EXPECT_THROW(program.set("sead", 1u), gl::GlError);
    gl::ComputeProgram moved = std::move(program);
    EXPECT_EQ(program.id(), 0u);
    EXPECT_NE(moved.id(), 0u);
    EXPECT_NO_THROW(moved.set("seed", 1u));
}

TEST_F(ComputeProgramTest, SubgroupsAreRunsOfConsecutiveInvocations) {
    // The ray caster packs each subgroup's pixels into one compact block on this assumption.
    const auto& caps = platform_.capabilities();
    if (!caps.hasExtension("GL_ARB_shader_ballot"))
        GTEST_SKIP() << "no GL_ARB_shader_ballot to ask the driver (" << caps.renderer << ")";
    const auto lib = test::glTestLibrary();
    gl::ComputeProgram program(lib, "subgroup_layout.comp");
    gl::Buffer out(256 * 8);
    out.bindBase(GL_SHADER_STORAGE_BUFFER, 0);
    program.dispatchCovering({16, 16, 1});
    std::vector<std::uint32_t> got(512);
    out.read(0, std::as_writable_bytes(std::span(got)));
    const std::uint32_t size = got[0];
    ASSERT_GE(size, 1u);
    ASSERT_EQ(256 % size, 0u) << size;
    for (std::uint32_t i = 0; i < 256; ++i) {
        ASSERT_EQ(got[2 * i], size) << "invocation " << i;
        ASSERT_EQ(got[2 * i + 1], i % size) << "invocation " << i;
    }
}
