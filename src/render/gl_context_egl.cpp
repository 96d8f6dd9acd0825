// Headless OpenGL through EGL: the surfaceless platform or an EGL device, no window system.
#include <EGL/egl.h>
#include <EGL/eglext.h>
#define GL_GLEXT_PROTOTYPES
#include <GL/glcorearb.h>

#include <string>
#include <vector>

#include "render/gl_context.hpp"

namespace flowput::render {

namespace {

std::string egl_error_name(EGLint e) {
  switch (e) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    default: return "EGL error " + std::to_string(e);
  }
}

class EglContext final : public GlContext {
 public:
  EglContext(EGLDisplay d, EGLContext c, std::string what) : display_(d), context_(c), what_(std::move(what)) {}
  ~EglContext() override {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
    eglTerminate(display_);
  }
  void make_current() override { eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_); }
  std::string description() const override { return what_; }

 private:
  EGLDisplay display_;
  EGLContext context_;
  std::string what_;
};

bool has_extension(const char* list, const std::string& name) {
  if (!list) return false;
  const std::string s = std::string(" ") + list + " ";
  return s.find(" " + name + " ") != std::string::npos;
}

}  // namespace

ContextResult create_egl_context(bool use_device, int device) {
  ContextResult r;
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  auto get_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (!get_display || !has_extension(client, "EGL_EXT_platform_base")) {
    r.error = "EGL has no platform displays (EGL_EXT_platform_base missing; client extensions: " +
              std::string(client ? client : "none") + ")";
    return r;
  }
  EGLDisplay display = EGL_NO_DISPLAY;
  std::string what;
  if (use_device) {
    auto query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
    if (!query_devices || !has_extension(client, "EGL_EXT_platform_device")) {
      r.error = "EGL devices are not supported here (EGL_EXT_device_enumeration / EGL_EXT_platform_device missing)";
      return r;
    }
    EGLint n = 0;
    query_devices(0, nullptr, &n);
    std::vector<EGLDeviceEXT> devices(static_cast<size_t>(std::max(n, 0)));
    if (n > 0) query_devices(n, devices.data(), &n);
    auto query_string = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(eglGetProcAddress("eglQueryDeviceStringEXT"));
    std::string found;
    for (EGLint i = 0; i < n; ++i) {
      const char* ext = query_string ? query_string(devices[static_cast<size_t>(i)], EGL_EXTENSIONS) : nullptr;
      found += (found.empty() ? "" : "; ") + std::to_string(i) + ": " + (ext ? ext : "?");
    }
    if (device < 0 || device >= n) {
      r.error = "no EGL device " + std::to_string(device) + ": found " + std::to_string(n) + " device(s)" +
                (found.empty() ? "" : " (" + found + ")");
      return r;
    }
    display = get_display(EGL_PLATFORM_DEVICE_EXT, devices[static_cast<size_t>(device)], nullptr);
    what = "EGL device " + std::to_string(device);
  } else {
    if (!has_extension(client, "EGL_MESA_platform_surfaceless")) {
      r.error = "EGL has no surfaceless platform (EGL_MESA_platform_surfaceless missing: is Mesa's libegl-mesa0 installed?)";
      return r;
    }
    display = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    what = "EGL surfaceless";
  }
  EGLint major = 0, minor = 0;
  if (display == EGL_NO_DISPLAY || !eglInitialize(display, &major, &minor)) {
    r.error = what + ": eglInitialize failed (" + egl_error_name(eglGetError()) + ")";
    return r;
  }
  auto fail = [&](const std::string& step) {
    r.error = what + ": " + step + " failed (" + egl_error_name(eglGetError()) + ")";
    eglTerminate(display);
    return std::move(r);
  };
  if (!eglBindAPI(EGL_OPENGL_API)) return fail("eglBindAPI(EGL_OPENGL_API)");
  // No config is needed without surfaces (EGL_KHR_no_config_context); take one when there is.
  const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
  EGLConfig config = nullptr;
  EGLint num = 0;
  eglChooseConfig(display, config_attribs, &config, 1, &num);
  const EGLint ctx_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3, EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
  EGLContext ctx = eglCreateContext(display, num > 0 ? config : EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, ctx_attribs);
  if (ctx == EGL_NO_CONTEXT) return fail("creating an OpenGL 3.3 core context");
  if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx)) {
    eglDestroyContext(display, ctx);
    return fail("eglMakeCurrent without a surface");
  }
  const auto* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  what += ": " + std::string(renderer ? renderer : "?") + ", OpenGL " + (version ? version : "?");
  r.context = std::make_unique<EglContext>(display, ctx, what);
  return r;
}

}  // namespace flowput::render
