#include "gl_resources.hpp"

#include <cstdint>
#include <map>
#include <utility>

#include <opencv2/core/mat.hpp>

#include "vifault/core/error.hpp"

namespace vifault::render::detail {

Program make_program(const GlFunctions& gl, const char* vs, const char* fs,
                     const std::vector<std::string>& uniforms) {
  auto compile = [&](GLenum type, const char* src) {
    GLuint s = gl.glCreateShader(type);
    gl.glShaderSource(s, 1, &src, nullptr);
    gl.glCompileShader(s);
    GLint ok = 0;
    gl.glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
      char log[2048];
      gl.glGetShaderInfoLog(s, sizeof log, nullptr, log);
      throw RuntimeFailure(std::string("render: shader compilation failed: ") + log);
    }
    return s;
  };
  Program p;
  const GLuint v = compile(GL_VERTEX_SHADER, vs);
  const GLuint f = compile(GL_FRAGMENT_SHADER, fs);
  p.id = gl.glCreateProgram();
  gl.glAttachShader(p.id, v);
  gl.glAttachShader(p.id, f);
  gl.glLinkProgram(p.id);
  gl.glDeleteShader(v);
  gl.glDeleteShader(f);
  GLint ok = 0;
  gl.glGetProgramiv(p.id, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048];
    gl.glGetProgramInfoLog(p.id, sizeof log, nullptr, log);
    throw RuntimeFailure(std::string("render: shader link failed: ") + log);
  }
  for (const auto& u : uniforms) p.loc[u] = gl.glGetUniformLocation(p.id, u.c_str());
  return p;
}

std::vector<GLuint> upload_textures(const GlFunctions& gl, const Scene& scene) {
  std::vector<GLuint> textures;
  for (const auto& t : scene.textures) {
    cv::Mat img = t.grey.isContinuous() ? t.grey : t.grey.clone();
    GLuint id = 0;
    gl.glGenTextures(1, &id);
    gl.glBindTexture(GL_TEXTURE_2D, id);
    gl.glTexImage2D(GL_TEXTURE_2D, 0, GL_R8, img.cols, img.rows, 0, GL_RED, GL_UNSIGNED_BYTE,
                    img.data);
    gl.glGenerateMipmap(GL_TEXTURE_2D);
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_NEAREST);
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
    textures.push_back(id);
  }
  return textures;
}

std::vector<GpuMesh> upload_meshes(const GlFunctions& gl, const Scene& scene) {
  std::vector<GpuMesh> meshes;
  // One vertex buffer per material (fewer draw calls): interleaved pos, normal, uv.
  std::map<int, std::pair<std::vector<float>, std::vector<std::uint32_t>>> by_material;
  for (const auto& m : scene.meshes) {
    if (m.material < 0 || m.material >= static_cast<int>(scene.materials.size())) {
      throw InputError("scene " + scene.source + ": mesh refers to material " +
                       std::to_string(m.material) + " of " +
                       std::to_string(scene.materials.size()));
    }
    auto& [verts, idx] = by_material[m.material];
    const auto base = static_cast<std::uint32_t>(verts.size() / 8);
    const std::size_t nv = m.positions.size() / 3;
    for (std::size_t i = 0; i < nv; ++i) {
      for (int k = 0; k < 3; ++k) verts.push_back(m.positions[3 * i + k]);
      for (int k = 0; k < 3; ++k) verts.push_back(m.normals[3 * i + k]);
      verts.push_back(m.uvs[2 * i]);
      verts.push_back(m.uvs[2 * i + 1]);
    }
    for (auto i : m.indices) {
      if (i >= nv) throw InputError("scene " + scene.source + ": vertex index out of range");
      idx.push_back(base + i);
    }
  }
  for (auto& [mat, data] : by_material) {
    GpuMesh g;
    g.material = mat;
    g.n_indices = static_cast<GLsizei>(data.second.size());
    gl.glGenVertexArrays(1, &g.vao);
    gl.glBindVertexArray(g.vao);
    gl.glGenBuffers(1, &g.vbo);
    gl.glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
    gl.glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(data.first.size() * sizeof(float)),
                    data.first.data(), GL_STATIC_DRAW);
    gl.glGenBuffers(1, &g.ebo);
    gl.glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ebo);
    gl.glBufferData(GL_ELEMENT_ARRAY_BUFFER,
                    static_cast<GLsizeiptr>(data.second.size() * sizeof(std::uint32_t)),
                    data.second.data(), GL_STATIC_DRAW);
    const GLsizei stride = 8 * sizeof(float);
    gl.glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride, nullptr);
    gl.glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride,
                             reinterpret_cast<void*>(3 * sizeof(float)));
    gl.glVertexAttribPointer(2, 2, GL_FLOAT, GL_FALSE, stride,
                             reinterpret_cast<void*>(6 * sizeof(float)));
    for (GLuint a = 0; a < 3; ++a) gl.glEnableVertexAttribArray(a);
    gl.glBindVertexArray(0);
    meshes.push_back(g);
  }
  return meshes;
}

namespace {

/// A renderbuffer of w x h in `format` (multisampled when samples > 0), attached to the bound
/// framebuffer at `attachment`.
GLuint attach_renderbuffer(const GlFunctions& gl, GLenum attachment, GLenum format, int w, int h,
                           int samples) {
  GLuint id = 0;
  gl.glGenRenderbuffers(1, &id);
  gl.glBindRenderbuffer(GL_RENDERBUFFER, id);
  if (samples > 0) {
    gl.glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, format, w, h);
  } else {
    gl.glRenderbufferStorage(GL_RENDERBUFFER, format, w, h);
  }
  gl.glFramebufferRenderbuffer(GL_FRAMEBUFFER, attachment, GL_RENDERBUFFER, id);
  return id;
}

}  // namespace

Fbo make_fbo(const GlFunctions& gl, int w, int h, int samples, GLenum colour_format,
             bool with_depth, const std::string& context) {
  Fbo f;
  gl.glGenFramebuffers(1, &f.fbo);
  gl.glBindFramebuffer(GL_FRAMEBUFFER, f.fbo);
  f.colour = attach_renderbuffer(gl, GL_COLOR_ATTACHMENT0, colour_format, w, h, samples);
  if (with_depth)
    f.depth = attach_renderbuffer(gl, GL_DEPTH_ATTACHMENT, GL_DEPTH_COMPONENT24, w, h, samples);
  const GLenum status = gl.glCheckFramebufferStatus(GL_FRAMEBUFFER);
  if (status != GL_FRAMEBUFFER_COMPLETE) {
    throw RuntimeFailure("render: framebuffer " + std::to_string(w) + "x" + std::to_string(h) +
                         " with " + std::to_string(samples) +
                         " samples is incomplete (" + context + ")");
  }
  return f;
}

}  // namespace vifault::render::detail
