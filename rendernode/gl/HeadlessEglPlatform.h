/// @brief The headless EGL platform: an OpenGL 4.5 core context with no window, on any GPU.
#pragma once

#include <nlohmann/json.hpp>

#include <memory>
#include <string>
#include <vector>

namespace lightbox::gl {

/// What the context turned out to be: logged at start and reported to the cluster later.
struct GlCapabilities {
    std::string eglPlatform;  ///< "device" (EGL_EXT_platform_device) or "surfaceless" (Mesa)
    std::string eglDevice;    ///< the device's DRM node or extension hint, if any
    bool softwareDevice = false;
    std::string eglVendor, eglVersion;
    std::string vendor, renderer, version, glslVersion;  ///< glGetString
    int major = 0, minor = 0;
    bool coreProfile = false;
    int max3DTextureSize = 0;
    int maxTextureImageUnits = 0;
    int maxShaderStorageBlockSize = 0;
    int maxComputeInvocations = 0;
    std::vector<std::string> extensions;  ///< GL extensions
    bool hasExtension(const std::string& name) const;
    /// The driver rasterizes on the CPU (Mesa's llvmpipe or softpipe, SwiftShader, or an EGL
    /// software device).
    bool cpuRasterizer() const;
    /// "llvmpipe (LLVM 15.0.6, 256 bits) | Mesa | 4.5 (Core Profile) Mesa 22.3.6 | device"
    std::string summary() const;
};

/// The capability report as JSON (extensions as a count), for logs and the cluster's registry.
nlohmann::json toJson(const GlCapabilities& caps);

struct HeadlessEglOptions {
    /// Prefer a hardware EGL device over Mesa's software one when both exist.
    bool preferHardware = true;
    int glMajor = 4, glMinor = 5;
    /// A KHR_debug context whose messages are logged and kept (slower; for diagnosing drivers).
    bool debugContext = false;
    /// Mesa's llvmpipe splits a compute dispatch into one fixed run of workgroups per thread,
    /// so one core slowed by other load holds up the whole frame. This many threads per core
    /// (LP_NUM_THREADS, set before the first EGL call unless the environment has it already)
    /// let the OS balance them. 0 keeps llvmpipe's one per core; hardware drivers ignore it.
    int softwareThreadsPerCore = 4;
};

/// Owns the EGL display and context and keeps the context current on the creating thread.
/// Tries, in order: hardware devices of EGL_EXT_platform_device, EGL_MESA_platform_surfaceless,
/// software devices. Throws GlError with one line saying what was tried when none gives a
/// context. Nothing else in Lightbox touches EGL.
class HeadlessEglPlatform {
public:
    explicit HeadlessEglPlatform(const HeadlessEglOptions& options = {});
    ~HeadlessEglPlatform();
    HeadlessEglPlatform(const HeadlessEglPlatform&) = delete;
    HeadlessEglPlatform& operator=(const HeadlessEglPlatform&) = delete;

    const GlCapabilities& capabilities() const { return caps_; }
    /// Makes the context current on the calling thread (it is current on the creator already).
    void makeCurrent() const;
    /// Blocks until every GL command issued so far has completed.
    void finish() const;
    /// The driver's KHR_debug messages since the last call (debug contexts only; the newest
    /// 256 are kept), each as "<type> <severity>: <text>".
    std::vector<std::string> takeDebugMessages();

private:
    struct State;
    std::unique_ptr<State> state_;
    GlCapabilities caps_;
};

}  // namespace lightbox::gl
