#pragma once
// Headless OpenGL 3.3 core contexts: OSMesa (default) and EGL surfaceless. Rendering goes to
// framebuffer objects, so a context needs no window surface.
#include <memory>
#include <string>

#include "gl_functions.hpp"
#include "vifault/render/render_config.hpp"

namespace vifault::render::detail {

class GlContext {
 public:
  virtual ~GlContext() = default;
  /// Makes this context current on the calling thread (throws RuntimeFailure on failure).
  virtual void make_current() = 0;
  const GlFunctions& gl() const { return gl_; }
  /// "backend: GL_RENDERER, GL_VERSION".
  const std::string& description() const { return description_; }

 protected:
  /// Loads the function table through `get_proc` and checks for GL 3.3; throws RuntimeFailure.
  void load(void* (*get_proc)(const char*), const std::string& backend_name);
  GlFunctions gl_;
  std::string description_;
};

/// Creates and makes current a context of the given backend; RuntimeFailure with the reason
/// (library missing, no config, version too low) if it cannot.
std::unique_ptr<GlContext> create_gl_context(GlBackend backend);

}  // namespace vifault::render::detail
