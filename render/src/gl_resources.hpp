#pragma once
// OpenGL objects of the renderer: shader programs, the scene's textures and meshes on the GPU,
// framebuffers. Each function needs the context current; the caller deletes what it made.
#include <map>
#include <string>
#include <vector>

#include "gl_functions.hpp"
#include "vifault/render/scene.hpp"

namespace vifault::render::detail {

/// One material's geometry: interleaved position, normal and uv per vertex.
struct GpuMesh {
  GLuint vao = 0;
  GLuint vbo = 0;
  GLuint ebo = 0;
  GLsizei n_indices = 0;
  int material = 0;
};

struct Program {
  GLuint id = 0;
  std::map<std::string, GLint> loc;
  GLint operator[](const std::string& name) const {
    auto it = loc.find(name);
    return it == loc.end() ? -1 : it->second;
  }
};

struct Fbo {
  GLuint fbo = 0;
  GLuint colour = 0;
  GLuint depth = 0;
};

/// Compiles and links a program; `uniforms` are looked up into Program::loc. Throws
/// RuntimeFailure with the compiler's log.
Program make_program(const GlFunctions& gl, const char* vs, const char* fs,
                     const std::vector<std::string>& uniforms);
/// The scene's textures (R8, mipmapped, repeating), in the order of scene.textures.
std::vector<GLuint> upload_textures(const GlFunctions& gl, const Scene& scene);
/// The scene's meshes, one vertex buffer per material (fewer draw calls). Throws InputError
/// for a mesh whose material or vertex index is out of range.
std::vector<GpuMesh> upload_meshes(const GlFunctions& gl, const Scene& scene);
/// A framebuffer of w x h with a colour renderbuffer (and a 24-bit depth one), multisampled when
/// samples > 0. Throws RuntimeFailure naming `context` when it is incomplete.
Fbo make_fbo(const GlFunctions& gl, int w, int h, int samples, GLenum colour_format,
             bool with_depth, const std::string& context);

}  // namespace vifault::render::detail
