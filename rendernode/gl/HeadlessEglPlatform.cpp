/// @brief EGL display selection (device or surfaceless), context creation and capabilities.
#include "gl/HeadlessEglPlatform.h"

#include "gl/GlApi.h"
#include "gl/GlError.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdlib>
#include <deque>
#include <sstream>
#include <thread>

namespace lightbox::gl {

namespace {

std::string eglErrorName(EGLint e) {
    switch (e) {
        case EGL_SUCCESS:
            return "EGL_SUCCESS";
        case EGL_NOT_INITIALIZED:
            return "EGL_NOT_INITIALIZED";
        case EGL_BAD_ACCESS:
            return "EGL_BAD_ACCESS";
        case EGL_BAD_ALLOC:
            return "EGL_BAD_ALLOC";
        case EGL_BAD_ATTRIBUTE:
            return "EGL_BAD_ATTRIBUTE";
        case EGL_BAD_CONFIG:
            return "EGL_BAD_CONFIG";
        case EGL_BAD_CONTEXT:
            return "EGL_BAD_CONTEXT";
        case EGL_BAD_DISPLAY:
            return "EGL_BAD_DISPLAY";
        case EGL_BAD_MATCH:
            return "EGL_BAD_MATCH";
        case EGL_BAD_PARAMETER:
            return "EGL_BAD_PARAMETER";
        default: {
            std::ostringstream s;
            s << "EGL error 0x" << std::hex << e;
            return s.str();
        }
    }
}

bool hasWord(const char* list, const char* word) {
    if (!list) return false;
    std::istringstream s(list);
    std::string w;
    while (s >> w)
        if (w == word) return true;
    return false;
}

std::string str(const char* s) {
    return s ? s : "";
}

}  // namespace

struct HeadlessEglPlatform::State {
    EGLDisplay display = EGL_NO_DISPLAY;
    EGLContext context = EGL_NO_CONTEXT;
    std::deque<std::string> debugMessages;
    // Here rather than in the platform's destructor: a constructor that throws after the
    // context exists must still release it.
    ~State() {
        if (display == EGL_NO_DISPLAY) return;
        eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
        if (context != EGL_NO_CONTEXT) eglDestroyContext(display, context);
        eglTerminate(display);
    }
};

bool GlCapabilities::hasExtension(const std::string& name) const {
    return std::find(extensions.begin(), extensions.end(), name) != extensions.end();
}

bool GlCapabilities::cpuRasterizer() const {
    for (const char* cpu : {"llvmpipe", "softpipe", "SwiftShader"})
        if (renderer.find(cpu) != std::string::npos) return true;
    return softwareDevice;
}

nlohmann::json toJson(const GlCapabilities& c) {
    return {{"eglPlatform", c.eglPlatform},
            {"eglDevice", c.eglDevice},
            {"softwareDevice", c.softwareDevice},
            {"eglVendor", c.eglVendor},
            {"eglVersion", c.eglVersion},
            {"vendor", c.vendor},
            {"renderer", c.renderer},
            {"version", c.version},
            {"glslVersion", c.glslVersion},
            {"glVersion", {c.major, c.minor}},
            {"coreProfile", c.coreProfile},
            {"max3DTextureSize", c.max3DTextureSize},
            {"maxTextureImageUnits", c.maxTextureImageUnits},
            {"maxShaderStorageBlockSize", c.maxShaderStorageBlockSize},
            {"maxComputeInvocations", c.maxComputeInvocations},
            {"extensionCount", c.extensions.size()}};
}

std::string GlCapabilities::summary() const {
    return renderer + " | " + vendor + " | " + version + " | " + eglPlatform +
           (eglDevice.empty() ? "" : " " + eglDevice);
}

namespace {

struct Candidate {
    std::string platform, device;
    bool software = false;
    EGLDisplay display = EGL_NO_DISPLAY;
};

/// Creates a GL context on an initialised display, or returns EGL_NO_CONTEXT with `why` set.
EGLContext createContext(EGLDisplay dpy, const HeadlessEglOptions& o, std::string& why) {
    const char* ext = eglQueryString(dpy, EGL_EXTENSIONS);
    if (!hasWord(ext, "EGL_KHR_surfaceless_context")) {
        why = "no EGL_KHR_surfaceless_context";
        return EGL_NO_CONTEXT;
    }
    if (!eglBindAPI(EGL_OPENGL_API)) {
        why = "eglBindAPI(EGL_OPENGL_API): " + eglErrorName(eglGetError());
        return EGL_NO_CONTEXT;
    }
    EGLConfig config = nullptr;  // EGL_NO_CONFIG_KHR: the context never draws to a surface
    if (!hasWord(ext, "EGL_KHR_no_config_context")) {
        const EGLint attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
        EGLint n = 0;
        if (!eglChooseConfig(dpy, attribs, &config, 1, &n) || n < 1) {
            why = "no EGL config renders OpenGL";
            return EGL_NO_CONTEXT;
        }
    }
    const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                              o.glMajor,
                              EGL_CONTEXT_MINOR_VERSION,
                              o.glMinor,
                              EGL_CONTEXT_OPENGL_PROFILE_MASK,
                              EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                              EGL_CONTEXT_OPENGL_DEBUG,
                              o.debugContext ? EGL_TRUE : EGL_FALSE,
                              EGL_NONE};
    EGLContext ctx = eglCreateContext(dpy, config, EGL_NO_CONTEXT, attribs);
    if (ctx == EGL_NO_CONTEXT)
        why = "no OpenGL " + std::to_string(o.glMajor) + "." + std::to_string(o.glMinor) +
              " core context (" + eglErrorName(eglGetError()) + ")";
    return ctx;
}

std::vector<Candidate> enumerateDisplays(const HeadlessEglOptions& o, std::string& tried) {
    std::vector<Candidate> hardware, software, surfaceless;
    const char* clientExt = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (hasWord(clientExt, "EGL_EXT_device_enumeration") ||
        hasWord(clientExt, "EGL_EXT_device_base")) {
        auto queryDevices =
            reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
        auto queryDeviceString = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(
            eglGetProcAddress("eglQueryDeviceStringEXT"));
        EGLint count = 0;
        if (queryDevices && queryDevices(0, nullptr, &count) && count > 0) {
            std::vector<EGLDeviceEXT> devices(static_cast<std::size_t>(count));
            queryDevices(count, devices.data(), &count);
            for (EGLint i = 0; i < count; ++i) {
                const char* dext =
                    queryDeviceString ? queryDeviceString(devices[i], EGL_EXTENSIONS) : nullptr;
                Candidate c;
                c.platform = "device";
                c.software = hasWord(dext, "EGL_MESA_device_software");
#ifdef EGL_DRM_DEVICE_FILE_EXT
                if (hasWord(dext, "EGL_EXT_device_drm") && queryDeviceString)
                    c.device = str(queryDeviceString(devices[i], EGL_DRM_DEVICE_FILE_EXT));
#endif
                if (c.device.empty())
                    c.device = c.software ? "software" : "device " + std::to_string(i);
                c.display = eglGetPlatformDisplay(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
                (c.software ? software : hardware).push_back(c);
            }
        } else {
            tried += " no EGL devices enumerated;";
        }
    } else {
        tried += " no EGL_EXT_device_enumeration;";
    }
    if (hasWord(clientExt, "EGL_MESA_platform_surfaceless")) {
        Candidate c;
        c.platform = "surfaceless";
        c.display =
            eglGetPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
        surfaceless.push_back(c);
    } else {
        tried += " no EGL_MESA_platform_surfaceless;";
    }
    std::vector<Candidate> order;
    if (o.preferHardware) order.insert(order.end(), hardware.begin(), hardware.end());
    order.insert(order.end(), surfaceless.begin(), surfaceless.end());
    order.insert(order.end(), software.begin(), software.end());
    if (!o.preferHardware) order.insert(order.end(), hardware.begin(), hardware.end());
    return order;
}

const char* debugTypeName(GLenum type) {
    switch (type) {
        case GL_DEBUG_TYPE_ERROR:
            return "error";
        case GL_DEBUG_TYPE_DEPRECATED_BEHAVIOR:
            return "deprecated";
        case GL_DEBUG_TYPE_UNDEFINED_BEHAVIOR:
            return "undefined-behaviour";
        case GL_DEBUG_TYPE_PORTABILITY:
            return "portability";
        case GL_DEBUG_TYPE_PERFORMANCE:
            return "performance";
        default:
            return "other";
    }
}

const char* debugSeverityName(GLenum severity) {
    switch (severity) {
        case GL_DEBUG_SEVERITY_HIGH:
            return "high";
        case GL_DEBUG_SEVERITY_MEDIUM:
            return "medium";
        case GL_DEBUG_SEVERITY_LOW:
            return "low";
        default:
            return "note";
    }
}

void APIENTRY onDebugMessage(GLenum, GLenum type, GLuint, GLenum severity, GLsizei length,
                             const GLchar* message, const void* user) {
    auto& queue = *static_cast<std::deque<std::string>*>(const_cast<void*>(user));
    std::string text = std::string(debugTypeName(type)) + " " + debugSeverityName(severity) + ": " +
                       (length >= 0 ? std::string(message, static_cast<std::size_t>(length))
                                    : std::string(message));
    if (type == GL_DEBUG_TYPE_ERROR || severity == GL_DEBUG_SEVERITY_HIGH)
        spdlog::warn("gl debug: {}", text);
    else
        spdlog::debug("gl debug: {}", text);
    queue.push_back(std::move(text));
    if (queue.size() > 256) queue.pop_front();
}

std::string glString(GLenum name) {
    return str(reinterpret_cast<const char*>(glGetString(name)));
}

}  // namespace

HeadlessEglPlatform::HeadlessEglPlatform(const HeadlessEglOptions& options)
    : state_(std::make_unique<State>()) {
    // llvmpipe reads it when eglInitialize creates its screen. The node makes its platform
    // before it starts any other thread, so nothing reads the environment meanwhile.
    if (options.softwareThreadsPerCore > 0 && !std::getenv("LP_NUM_THREADS")) {
        const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
        const unsigned threads = std::min(32u, cores * unsigned(options.softwareThreadsPerCore));
        ::setenv("LP_NUM_THREADS", std::to_string(threads).c_str(), 0);
    }
    std::string tried;
    auto displays = enumerateDisplays(options, tried);
    const std::size_t candidates = displays.size();
    for (Candidate& c : displays) {
        const std::string label = c.platform + (c.device.empty() ? "" : " " + c.device);
        if (c.display == EGL_NO_DISPLAY) {
            tried += " " + label + ": no display (" + eglErrorName(eglGetError()) + ");";
            continue;
        }
        EGLint major = 0, minor = 0;
        if (!eglInitialize(c.display, &major, &minor)) {
            tried += " " + label + ": eglInitialize " + eglErrorName(eglGetError()) + ";";
            continue;
        }
        std::string why;
        EGLContext ctx = createContext(c.display, options, why);
        if (ctx == EGL_NO_CONTEXT ||
            !eglMakeCurrent(c.display, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx)) {
            if (ctx != EGL_NO_CONTEXT) {
                why = "eglMakeCurrent " + eglErrorName(eglGetError());
                eglDestroyContext(c.display, ctx);
            }
            tried += " " + label + ": " + why + ";";
            eglTerminate(c.display);
            continue;
        }
        state_->display = c.display;
        state_->context = ctx;
        caps_.eglPlatform = c.platform;
        caps_.eglDevice = c.device;
        caps_.softwareDevice = c.software;
        caps_.eglVendor = str(eglQueryString(c.display, EGL_VENDOR));
        caps_.eglVersion = str(eglQueryString(c.display, EGL_VERSION));
        break;
    }
    if (state_->context == EGL_NO_CONTEXT) {
        if (!tried.empty() && tried.back() == ';') tried.pop_back();
        throw GlError("no headless OpenGL " + std::to_string(options.glMajor) + "." +
                      std::to_string(options.glMinor) +
                      " core context:" + (tried.empty() ? " no EGL display" : tried) +
                      (candidates == 0 ? " (no EGL driver found: install libegl-mesa0 or a GPU "
                                         "driver)"
                                       : ""));
    }

    caps_.vendor = glString(GL_VENDOR);
    caps_.renderer = glString(GL_RENDERER);
    caps_.version = glString(GL_VERSION);
    caps_.glslVersion = glString(GL_SHADING_LANGUAGE_VERSION);
    glGetIntegerv(GL_MAJOR_VERSION, &caps_.major);
    glGetIntegerv(GL_MINOR_VERSION, &caps_.minor);
    GLint profile = 0;
    glGetIntegerv(GL_CONTEXT_PROFILE_MASK, &profile);
    caps_.coreProfile = (profile & GL_CONTEXT_CORE_PROFILE_BIT) != 0;
    glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &caps_.max3DTextureSize);
    glGetIntegerv(GL_MAX_TEXTURE_IMAGE_UNITS, &caps_.maxTextureImageUnits);
    glGetIntegerv(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &caps_.maxShaderStorageBlockSize);
    glGetIntegerv(GL_MAX_COMPUTE_WORK_GROUP_INVOCATIONS, &caps_.maxComputeInvocations);
    GLint n = 0;
    glGetIntegerv(GL_NUM_EXTENSIONS, &n);
    for (GLint i = 0; i < n; ++i)
        caps_.extensions.push_back(str(
            reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)))));
    checkGlError("querying the GL context");
    // Drivers may return a newer context than asked; an older one is unusable.
    if (caps_.major * 100 + caps_.minor < options.glMajor * 100 + options.glMinor ||
        !caps_.coreProfile)
        throw GlError("EGL gave OpenGL " + caps_.version + ", not " +
                      std::to_string(options.glMajor) + "." + std::to_string(options.glMinor) +
                      " core");
    if (options.debugContext) {
        // Synchronous, so a message arrives on the thread and inside the call that caused it.
        glEnable(GL_DEBUG_OUTPUT);
        glEnable(GL_DEBUG_OUTPUT_SYNCHRONOUS);
        glDebugMessageCallback(onDebugMessage, &state_->debugMessages);
        glDebugMessageControl(GL_DONT_CARE, GL_DONT_CARE, GL_DONT_CARE, 0, nullptr, GL_TRUE);
        checkGlError("enabling GL debug output");
    }
    spdlog::info("gl: {}", caps_.summary());
}

HeadlessEglPlatform::~HeadlessEglPlatform() = default;

void HeadlessEglPlatform::makeCurrent() const {
    if (!eglMakeCurrent(state_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, state_->context))
        throw GlError("eglMakeCurrent failed: " + eglErrorName(eglGetError()));
}

void HeadlessEglPlatform::finish() const {
    glFinish();
}

std::vector<std::string> HeadlessEglPlatform::takeDebugMessages() {
    std::vector<std::string> out(state_->debugMessages.begin(), state_->debugMessages.end());
    state_->debugMessages.clear();
    return out;
}

}  // namespace lightbox::gl
