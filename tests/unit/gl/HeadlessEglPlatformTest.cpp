/// @brief The headless EGL platform: a 4.5 core context, its capability report, clear failures.
#include "gl/GlApi.h"
#include "gl/GlError.h"
#include "gl/HeadlessEglPlatform.h"

#include <gtest/gtest.h>

#include <unistd.h>
#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <thread>

using namespace lightbox;

TEST(HeadlessEglPlatform, CreatesAnOpenGl45CoreContextAndReportsIt) {
    gl::HeadlessEglPlatform platform;
    const auto& caps = platform.capabilities();
    RecordProperty("gl", caps.summary());
    EXPECT_GE(caps.major * 100 + caps.minor, 405) << caps.version;
    EXPECT_TRUE(caps.coreProfile);
    EXPECT_FALSE(caps.renderer.empty());
    EXPECT_FALSE(caps.vendor.empty());
    EXPECT_FALSE(caps.glslVersion.empty());
    EXPECT_TRUE(caps.eglPlatform == "device" || caps.eglPlatform == "surfaceless")
        << caps.eglPlatform;
    // The report must be what the context itself says, not a cached guess.
    GLint major = 0, minor = 0, profile = 0;
    glGetIntegerv(GL_MAJOR_VERSION, &major);
    glGetIntegerv(GL_MINOR_VERSION, &minor);
    glGetIntegerv(GL_CONTEXT_PROFILE_MASK, &profile);
    EXPECT_EQ(major, caps.major);
    EXPECT_EQ(minor, caps.minor);
    EXPECT_NE(profile & GL_CONTEXT_CORE_PROFILE_BIT, 0);
    EXPECT_EQ(caps.renderer, reinterpret_cast<const char*>(glGetString(GL_RENDERER)));
    EXPECT_NE(caps.version.find(std::to_string(caps.major) + "." + std::to_string(caps.minor)),
              std::string::npos)
        << caps.version;
    // What the brick pool and the compute passes rely on.
    EXPECT_GE(caps.max3DTextureSize, 2048);
    EXPECT_GE(caps.maxComputeInvocations, 1024);
    EXPECT_TRUE(caps.hasExtension("GL_ARB_compute_shader") || caps.major * 100 + caps.minor >= 403);
    EXPECT_GT(caps.extensions.size(), 10u);
    const auto j = gl::toJson(caps);
    EXPECT_EQ(j.at("renderer"), caps.renderer);
    EXPECT_EQ(j.at("glVersion"), nlohmann::json::array({caps.major, caps.minor}));
    EXPECT_EQ(j.at("extensionCount"), caps.extensions.size());
    EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
}

TEST(HeadlessEglPlatform, AnUnavailableVersionFailsWithOneClearLine) {
    gl::HeadlessEglOptions o;
    o.glMajor = 9;
    o.glMinor = 9;
    try {
        gl::HeadlessEglPlatform platform(o);
        FAIL() << "an OpenGL 9.9 context was created";
    } catch (const gl::GlError& e) {
        const std::string what = e.what();
        EXPECT_EQ(what.find('\n'), std::string::npos) << what;
        EXPECT_NE(what.find("OpenGL 9.9 core"), std::string::npos) << what;
    }
}

TEST(HeadlessEglPlatform, SoftwareFirstAndRecreationBothWork) {
    std::string renderer;
    {
        gl::HeadlessEglPlatform first;
        renderer = first.capabilities().renderer;
    }
    gl::HeadlessEglOptions o;
    o.preferHardware = false;
    gl::HeadlessEglPlatform second(o);
    EXPECT_GE(second.capabilities().major * 100 + second.capabilities().minor, 405);
    second.makeCurrent();
    // The context is usable after the first platform was torn down.
    GLuint buffer = 0;
    glCreateBuffers(1, &buffer);
    EXPECT_NE(buffer, 0u);
    glDeleteBuffers(1, &buffer);
    EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
    EXPECT_FALSE(renderer.empty());
}

TEST(HeadlessEglPlatform, DebugContextsCollectDriverMessages) {
    gl::HeadlessEglOptions o;
    o.debugContext = true;
    gl::HeadlessEglPlatform platform(o);
    GLint flags = 0;
    glGetIntegerv(GL_CONTEXT_FLAGS, &flags);
    EXPECT_NE(flags & GL_CONTEXT_FLAG_DEBUG_BIT, 0);
    platform.takeDebugMessages();
    // A name glGenTextures never made cannot be bound in a core context.
    glBindTexture(GL_TEXTURE_3D, 987654);
    EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_INVALID_OPERATION));
    const auto messages = platform.takeDebugMessages();
    ASSERT_FALSE(messages.empty());
    EXPECT_TRUE(messages.back().starts_with("error ")) << messages.back();
    EXPECT_TRUE(platform.takeDebugMessages().empty());
}

// Run in a child process: libglvnd reads its vendor list once per process.
TEST(HeadlessEglPlatform, NoEglDriverFailsWithOneClearLine) {
    if (std::getenv("LIGHTBOX_GL_TEST_CHILD")) {
        try {
            gl::HeadlessEglPlatform platform;
            std::printf("CHILD-MADE-A-CONTEXT\n");
        } catch (const gl::GlError& e) {
            std::printf("CHILD-ERROR[%s]\n", e.what());
        }
        std::fflush(stdout);
        std::_Exit(0);
    }
    std::array<char, 4096> self{};
    const auto n = ::readlink("/proc/self/exe", self.data(), self.size() - 1);
    ASSERT_GT(n, 0);
    // glvnd loads only the EGL vendors listed here; a missing file means none at all.
    const std::string cmd =
        "LIGHTBOX_GL_TEST_CHILD=1 "
        "__EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent/egl_vendor.json '" +
        std::string(self.data()) +
        "' --gtest_filter=HeadlessEglPlatform.NoEglDriverFailsWithOneClearLine";
    FILE* p = ::popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::string out;
    std::array<char, 512> buf{};
    while (std::fgets(buf.data(), static_cast<int>(buf.size()), p)) out += buf.data();
    ::pclose(p);
    const auto start = out.find("CHILD-ERROR[");
    ASSERT_NE(start, std::string::npos) << out;
    const auto end = out.find("]\n", start);
    ASSERT_NE(end, std::string::npos) << out;
    const std::string what = out.substr(start + 12, end - start - 12);
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    EXPECT_TRUE(what.starts_with("no headless OpenGL 4.5 core context:")) << what;
    EXPECT_NE(what.find("no EGL driver found"), std::string::npos) << what;
}

namespace {

/// Runs this test binary as a child with `env` before it, returns its standard output.
std::string runChild(const std::string& env, const std::string& filter) {
    std::array<char, 4096> self{};
    const auto n = ::readlink("/proc/self/exe", self.data(), self.size() - 1);
    if (n <= 0) return {};
    const std::string cmd =
        env + " '" + std::string(self.data()) + "' --gtest_filter=" + filter + " 2>/dev/null";
    FILE* p = ::popen(cmd.c_str(), "r");
    if (!p) return {};
    std::string out;
    std::array<char, 512> buf{};
    while (std::fgets(buf.data(), static_cast<int>(buf.size()), p)) out += buf.data();
    ::pclose(p);
    return out;
}

long taskCount() {
    long n = 0;
    for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator("/proc/self/task"))
        ++n;
    return n;
}

}  // namespace

// In a child process: llvmpipe reads LP_NUM_THREADS once, when its screen is created.
TEST(HeadlessEglPlatform, LlvmpipeGetsSeveralThreadsPerCoreUnlessTheEnvironmentSaysOtherwise) {
    const std::string self = "HeadlessEglPlatform.LlvmpipeGetsSeveralThreadsPerCoreUnlessTheEnvironmentSaysOtherwise";
    if (std::getenv("LIGHTBOX_GL_TEST_CHILD")) {
        const long before = taskCount();
        gl::HeadlessEglPlatform platform;
        const long started = taskCount() - before;
        const char* env = std::getenv("LP_NUM_THREADS");
        std::printf("CHILD[%ld %s %d]\n", started, env ? env : "-",
                    platform.capabilities().cpuRasterizer());
        std::fflush(stdout);
        std::_Exit(0);
    }
    const auto parse = [](const std::string& out, long& started, std::string& env, int& soft) {
        const auto at = out.find("CHILD[");
        if (at == std::string::npos) return false;
        std::istringstream in(out.substr(at + 6));
        in >> started >> env >> soft;
        if (!env.empty() && env.back() == ']') env.pop_back();
        return bool(in);
    };
    long byDefault = 0, byUser = 0;
    std::string envDefault, envUser;
    int soft = 0, soft2 = 0;
    const std::string outDefault = runChild("env -u LP_NUM_THREADS LIGHTBOX_GL_TEST_CHILD=1", self);
    ASSERT_TRUE(parse(outDefault, byDefault, envDefault, soft)) << outDefault;
    const std::string outUser = runChild("LP_NUM_THREADS=3 LIGHTBOX_GL_TEST_CHILD=1", self);
    ASSERT_TRUE(parse(outUser, byUser, envUser, soft2)) << outUser;
    const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
    EXPECT_EQ(envDefault, std::to_string(std::min(32u, 4 * cores)));
    EXPECT_EQ(envUser, "3");  // the user's setting stands
    if (soft) {
        // llvmpipe starts its worker threads with the screen: at least the number asked for,
        // and more than for the user's 3.
        EXPECT_GE(byDefault, long(std::min(32u, 4 * cores))) << outDefault;
        EXPECT_GT(byDefault, byUser) << outDefault << outUser;
    }
}
