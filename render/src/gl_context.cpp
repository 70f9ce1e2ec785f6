#include "gl_context.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/osmesa.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <vector>

#include "vifault/core/error.hpp"

namespace vifault::render::detail {

void GlContext::load(void* (*get_proc)(const char*), const std::string& backend_name) {
#define VIFAULT_GL_LOAD(name, type)                                                   \
  gl_.name = reinterpret_cast<type>(get_proc(#name));                                 \
  if (gl_.name == nullptr) {                                                          \
    throw RuntimeFailure("render: " + backend_name + " GL context lacks function " #name); \
  }
  VIFAULT_GL_FUNCTIONS(VIFAULT_GL_LOAD)
#undef VIFAULT_GL_LOAD
  GLint major = 0;
  GLint minor = 0;
  gl_.glGetIntegerv(GL_MAJOR_VERSION, &major);
  gl_.glGetIntegerv(GL_MINOR_VERSION, &minor);
  const auto* renderer = reinterpret_cast<const char*>(gl_.glGetString(GL_RENDERER));
  const auto* version = reinterpret_cast<const char*>(gl_.glGetString(GL_VERSION));
  description_ = backend_name + ": " + (renderer ? renderer : "?") + ", OpenGL " +
                 (version ? version : "?");
  if (major * 10 + minor < 33) {
    throw RuntimeFailure("render: " + backend_name + " gives OpenGL " + std::to_string(major) +
                         "." + std::to_string(minor) + ", need 3.3 core (" + description_ + ")");
  }
}

namespace {

void* osmesa_proc(const char* name) {
  return reinterpret_cast<void*>(OSMesaGetProcAddress(name));
}
void* egl_proc(const char* name) { return reinterpret_cast<void*>(eglGetProcAddress(name)); }

class OsmesaContext final : public GlContext {
 public:
  OsmesaContext() {
    const int attribs[] = {OSMESA_FORMAT,
                           OSMESA_RGBA,
                           OSMESA_DEPTH_BITS,
                           0,
                           OSMESA_STENCIL_BITS,
                           0,
                           OSMESA_PROFILE,
                           OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION,
                           3,
                           OSMESA_CONTEXT_MINOR_VERSION,
                           3,
                           0};
    ctx_ = OSMesaCreateContextAttribs(attribs, nullptr);
    if (ctx_ == nullptr) {
      throw RuntimeFailure(
          "render: OSMesa could not create an OpenGL 3.3 core context (is Mesa's libOSMesa "
          ">= 12 with llvmpipe installed? try render backend 'egl')");
    }
    make_current();
    load(&osmesa_proc, "osmesa");
  }
  ~OsmesaContext() override { OSMesaDestroyContext(ctx_); }
  OsmesaContext(const OsmesaContext&) = delete;
  OsmesaContext& operator=(const OsmesaContext&) = delete;

  void make_current() override {
    // The default framebuffer is unused (we draw into FBOs); it only has to exist.
    if (!OSMesaMakeCurrent(ctx_, buffer_.data(), GL_UNSIGNED_BYTE, kSide, kSide)) {
      throw RuntimeFailure("render: OSMesaMakeCurrent failed");
    }
  }

 private:
  static constexpr int kSide = 4;
  OSMesaContext ctx_ = nullptr;
  std::array<std::uint8_t, kSide * kSide * 4> buffer_{};
};

std::string egl_error_text() {
  return "EGL error 0x" + [] {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%04x", static_cast<unsigned>(eglGetError()));
    return std::string(buf);
  }();
}

class EglContext final : public GlContext {
 public:
  EglContext() {
    const char* client_ext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    const std::string ext = client_ext ? client_ext : "";
    auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
        eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (get_platform_display == nullptr) {
      throw RuntimeFailure("render: EGL lacks eglGetPlatformDisplayEXT (EGL_EXT_platform_base)");
    }
    // Surfaceless first (Mesa: llvmpipe or a GPU render node), then a device display.
    if (ext.find("EGL_MESA_platform_surfaceless") != std::string::npos) {
      dpy_ = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    }
    if (dpy_ == EGL_NO_DISPLAY && ext.find("EGL_EXT_platform_device") != std::string::npos) {
      auto query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(
          eglGetProcAddress("eglQueryDevicesEXT"));
      EGLDeviceEXT devices[8];
      EGLint n = 0;
      if (query_devices != nullptr && query_devices(8, devices, &n) && n > 0) {
        dpy_ = get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[0], nullptr);
      }
    }
    if (dpy_ == EGL_NO_DISPLAY) {
      throw RuntimeFailure(
          "render: EGL has no surfaceless or device display (need EGL_MESA_platform_surfaceless "
          "or EGL_EXT_platform_device; client extensions: '" + ext + "')");
    }
    EGLint major = 0;
    EGLint minor = 0;
    if (!eglInitialize(dpy_, &major, &minor)) {
      throw RuntimeFailure("render: eglInitialize failed (" + egl_error_text() + ")");
    }
    if (!eglBindAPI(EGL_OPENGL_API)) {
      eglTerminate(dpy_);
      throw RuntimeFailure("render: EGL cannot bind the desktop OpenGL API");
    }
    const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLConfig config = nullptr;
    EGLint n_configs = 0;
    const bool have_config =
        eglChooseConfig(dpy_, config_attribs, &config, 1, &n_configs) && n_configs > 0;
    const EGLint ctx_attribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                                  3,
                                  EGL_CONTEXT_MINOR_VERSION,
                                  3,
                                  EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                  EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                  EGL_NONE};
    ctx_ = eglCreateContext(dpy_, have_config ? config : EGLConfig{nullptr}, EGL_NO_CONTEXT,
                            ctx_attribs);
    if (ctx_ == EGL_NO_CONTEXT) {
      const std::string err = egl_error_text();
      eglTerminate(dpy_);
      throw RuntimeFailure("render: EGL could not create an OpenGL 3.3 core context (" + err +
                           ")");
    }
    make_current();
    load(&egl_proc, "egl");
  }
  ~EglContext() override {
    eglMakeCurrent(dpy_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(dpy_, ctx_);
    eglTerminate(dpy_);
  }
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  void make_current() override {
    if (!eglMakeCurrent(dpy_, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx_)) {
      throw RuntimeFailure("render: eglMakeCurrent (surfaceless) failed (" + egl_error_text() +
                           ")");
    }
  }

 private:
  EGLDisplay dpy_ = EGL_NO_DISPLAY;
  EGLContext ctx_ = EGL_NO_CONTEXT;
};

}  // namespace

std::unique_ptr<GlContext> create_gl_context(GlBackend backend) {
  switch (backend) {
    case GlBackend::kOsmesa:
      return std::make_unique<OsmesaContext>();
    case GlBackend::kEgl:
      return std::make_unique<EglContext>();
  }
  throw RuntimeFailure("render: unknown GL backend");
}

}  // namespace vifault::render::detail
