#include "vifault/render/stereo_renderer.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "gl_context.hpp"
#include "lens_warp.hpp"
#include "photometric.hpp"
#include "vifault/core/error.hpp"

namespace vifault::render {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

constexpr int kMaxLights = 16;

// Lambertian grey shading: value = (albedo * texture * (ambient + sum of point lights) +
// emissive) * scale; surfaces are two-sided (the normal is turned towards the eye). The
// irradiance is computed per vertex (Gouraud) and interpolated: llvmpipe is fragment-bound, and
// the light loop per fragment made a stereo frame cost ~10x more (docs/render.md). The scene's
// geometry is subdivided finely enough that the interpolated falloff stays smooth.
const char* kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_nrm;
layout(location = 2) in vec2 a_uv;
uniform mat4 u_view_proj;
uniform mat4 u_view;
uniform vec4 u_eye;
uniform float u_ambient;
uniform int u_n_lights;
uniform vec4 u_lights[16];       // xyz position [m], w intensity
uniform vec4 u_light_range[16];  // x range [m]
out vec2 v_uv;
out float v_z;
out float v_e;
void main() {
  v_uv = a_uv;
  v_z = (u_view * vec4(a_pos, 1.0)).z;
  vec3 n = normalize(a_nrm);
  if (dot(n, u_eye.xyz - a_pos) < 0.0) n = -n;
  float e = u_ambient;
  for (int i = 0; i < u_n_lights; ++i) {
    vec3 d = u_lights[i].xyz - a_pos;
    float dist = length(d);
    float r = dist / u_light_range[i].x;
    e += u_lights[i].w * max(dot(n, d) / dist, 0.0) / (1.0 + r * r);
  }
  v_e = e;
  gl_Position = u_view_proj * vec4(a_pos, 1.0);
}
)";

const char* kShadeFragment = R"(#version 330 core
in vec2 v_uv;
in float v_z;
in float v_e;
uniform sampler2D u_tex;
uniform int u_has_tex;
uniform float u_albedo;
uniform float u_emissive;
uniform float u_scale;
layout(location = 0) out float o_value;
void main() {
  float a = u_albedo;
  if (u_has_tex != 0) a *= texture(u_tex, v_uv).r;
  o_value = (a * v_e + u_emissive) * u_scale;
}
)";

const char* kDepthFragment = R"(#version 330 core
in vec2 v_uv;
in float v_z;
in float v_e;
layout(location = 0) out float o_z;
void main() { o_z = v_z; }
)";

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

/// Per camera: pinhole render target, warp maps and photometric maps.
struct CameraRig {
  CameraCalib calib;
  PinholeView pin;                  ///< the image drawn: the pinhole, or the atlas of faces
  std::vector<detail::ViewFace> faces;  ///< one (the pinhole, unrotated) or a cube map's
  std::vector<Eigen::Matrix4f> proj;    ///< per face: face frame -> clip space of its viewport
  detail::LensWarp warp;           ///< bilinear warp, warp_samples^2 samples per pixel
  cv::Mat map_x, map_y;            ///< CV_32FC1, for nearest-neighbour depth remap
  cv::Mat vignette;                ///< CV_32FC1 factor per output pixel
  Fbo msaa;     ///< multisampled colour + depth (msaa_samples > 0)
  Fbo resolve;  ///< single-sample colour (+ depth when drawing directly)
  Fbo zbuf;     ///< single-sample R32F camera z + depth (depth maps)
};

}  // namespace

struct StereoRenderer::Impl {
  RenderConfig cfg;
  Scene scene;
  std::unique_ptr<detail::GlContext> ctx;
  std::array<CameraRig, 2> cams;
  std::vector<GpuMesh> meshes;
  std::vector<GLuint> textures;
  Program shade;
  Program depth;
  detail::NoiseModel noise;
  RenderTimings timings;

  Impl(const RenderConfig& c, Scene s, const CameraCalib& cam0, const CameraCalib& cam1)
      : cfg(c), scene(std::move(s)) {
    if (static_cast<int>(scene.lights.size()) > kMaxLights) {
      throw InputError("scene " + scene.source + ": " + std::to_string(scene.lights.size()) +
                       " lights, at most " + std::to_string(kMaxLights) + " are supported");
    }
    noise = detail::NoiseModel(cfg);
    cams[0].calib = cam0;
    cams[1].calib = cam1;
    for (auto& cam : cams) setup_camera(cam);
    ctx = detail::create_gl_context(gl_backend_from_string(cfg.backend));
    const auto& gl = ctx->gl();
    shade = make_program(kVertexShader, kShadeFragment,
                         {"u_view_proj", "u_view", "u_tex", "u_has_tex", "u_albedo",
                          "u_emissive", "u_ambient", "u_scale", "u_eye", "u_n_lights",
                          "u_lights", "u_light_range"});
    depth = make_program(kVertexShader, kDepthFragment, {"u_view_proj", "u_view"});
    // Tightly packed rows (before the textures go up: a width that is not a multiple of 4
    // would otherwise shear them).
    gl.glPixelStorei(GL_PACK_ALIGNMENT, 1);
    gl.glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    upload_scene();
    for (auto& cam : cams) make_targets(cam);
    gl.glEnable(GL_DEPTH_TEST);
    gl.glDepthFunc(GL_LESS);
    gl.glDisable(GL_CULL_FACE);
    check_gl("setting up");
  }

  ~Impl() {
    if (!ctx) return;
    try {
      ctx->make_current();
    } catch (...) {
      return;
    }
    const auto& gl = ctx->gl();
    for (auto& m : meshes) {
      gl.glDeleteVertexArrays(1, &m.vao);
      gl.glDeleteBuffers(1, &m.vbo);
      gl.glDeleteBuffers(1, &m.ebo);
    }
    if (!textures.empty()) {
      gl.glDeleteTextures(static_cast<GLsizei>(textures.size()), textures.data());
    }
    for (auto& cam : cams) {
      for (Fbo* f : {&cam.msaa, &cam.resolve, &cam.zbuf}) {
        if (f->fbo) gl.glDeleteFramebuffers(1, &f->fbo);
        if (f->colour) gl.glDeleteRenderbuffers(1, &f->colour);
        if (f->depth) gl.glDeleteRenderbuffers(1, &f->depth);
      }
    }
    gl.glDeleteProgram(shade.id);
    gl.glDeleteProgram(depth.id);
  }

  void check_gl(const std::string& what) const {
    const GLenum e = ctx->gl().glGetError();
    if (e != GL_NO_ERROR) {
      char buf[16];
      std::snprintf(buf, sizeof buf, "0x%04x", e);
      throw RuntimeFailure("render: OpenGL error " + std::string(buf) + " while " + what + " (" +
                           ctx->description() + ")");
    }
  }

  /// The one pinhole covering the distorted image (plus 2 px for the bilinear warp) at
  /// pinhole_scale times the camera's focal length, from core's unproject(); none where the
  /// view reaches beyond 75 degrees from the axis along an image axis, or beyond 90 anywhere.
  std::optional<PinholeView> covering_pinhole(const CameraModel& model) const {
    const int W = model.width();
    const int H = model.height();
    double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
    bool wide = false;
    auto extend = [&](double u, double v) {
      Vec2 m;
      if (!model.unproject(Vec2(u, v), m) || !m.allFinite()) {
        wide = true;  // beyond 90 degrees, or where undistortion fails: the cube map's rays
        return;
      }
      xmin = std::min(xmin, m.x());
      xmax = std::max(xmax, m.x());
      ymin = std::min(ymin, m.y());
      ymax = std::max(ymax, m.y());
    };
    const double margin = 2.0;
    for (double u = -margin; u <= W - 1 + margin; u += 1.0) {
      extend(u, -margin);
      extend(u, H - 1 + margin);
    }
    for (double v = -margin; v <= H - 1 + margin; v += 1.0) {
      extend(-margin, v);
      extend(W - 1 + margin, v);
    }
    const double max_tan = std::tan(75.0 * M_PI / 180.0);
    if (wide || xmax - xmin > 2 * max_tan || ymax - ymin > 2 * max_tan || xmin < -max_tan ||
        xmax > max_tan || ymin < -max_tan || ymax > max_tan) {
      return std::nullopt;
    }
    const Vec4& k = model.intrinsics();
    PinholeView p;
    p.fx = cfg.pinhole_scale * k[0];
    p.fy = cfg.pinhole_scale * k[1];
    p.cx = -xmin * p.fx + 1.0;
    p.cy = -ymin * p.fy + 1.0;
    p.width = static_cast<int>(std::ceil((xmax - xmin) * p.fx)) + 3;
    p.height = static_cast<int>(std::ceil((ymax - ymin) * p.fy)) + 3;
    return p;
  }

  /// cam.faces and cam.pin: the covering pinhole, or a cube map (detail::plan_cube_faces)
  /// where no pinhole covers the view or where the pinhole would draw more pixels than the
  /// cube's faces (each cropped to the rays on it, at the larger focal length): xr_headset's
  /// pinhole 1391x1046, its cube 756k pixels in five faces, 74 instead of 105 ms per stereo
  /// frame (bench_pipeline). The cube is only planned where the pinhole draws more than three
  /// times the image's (scaled) pixels: EuRoC's draws 1.9 times. Returns whether it is the
  /// pinhole.
  bool choose_views(CameraRig& cam) const {
    const CameraModel& model = cam.calib.model;
    const Vec4& k = model.intrinsics();
    const std::optional<PinholeView> pin = covering_pinhole(model);
    const double pin_px = pin ? static_cast<double>(pin->width) * pin->height : 0.0;
    const double scaled = cfg.pinhole_scale * cfg.pinhole_scale * model.width() * model.height();
    cam.faces.clear();
    if (!pin || pin_px > 3.0 * scaled) {
      cam.faces = detail::plan_cube_faces(model, cfg.pinhole_scale * std::max(k[0], k[1]),
                                          cfg.warp_samples, cam.calib.comment);
      double drawn = 0;
      for (const auto& f : cam.faces) drawn += static_cast<double>(f.pin.width) * f.pin.height;
      if (pin && drawn >= pin_px) cam.faces.clear();
    }
    if (cam.faces.empty()) {
      detail::ViewFace single;
      single.pin = *pin;
      cam.faces.push_back(single);
      cam.pin = *pin;
      return true;
    }
    cam.pin = cam.faces.front().pin;
    cam.pin.width = 0;
    for (const auto& f : cam.faces) cam.pin.width = std::max(cam.pin.width, f.pin.width);
    cam.pin.height = cam.faces.back().y0 + cam.faces.back().pin.height;
    return false;
  }

  // The views of the camera (choose_views), their projections, the vignetting map and the warp
  // maps: through core's unproject() for the pinhole, its ray() for a cube map.
  void setup_camera(CameraRig& cam) const {
    const CameraModel& model = cam.calib.model;
    const int W = model.width();
    const int H = model.height();
    const Vec4& k = model.intrinsics();
    const bool fits = choose_views(cam);
    if (cam.pin.width > 8192 || cam.pin.height > 8192) {
      throw InputError("render: camera '" + cam.calib.comment + "': pinhole image " +
                       std::to_string(cam.pin.width) + "x" + std::to_string(cam.pin.height) +
                       " too large; lower pinhole_scale");
    }
    cam.proj.clear();
    for (const auto& face : cam.faces) cam.proj.push_back(projection(face.pin));

    const double r_corner =
        std::max({Vec2(k[2], k[3]).norm(), Vec2(W - 1 - k[2], k[3]).norm(),
                  Vec2(k[2], H - 1 - k[3]).norm(), Vec2(W - 1 - k[2], H - 1 - k[3]).norm()});
    cam.vignette.create(H, W, CV_32FC1);
    for (int v = 0; v < H; ++v) {
      auto* vg = cam.vignette.ptr<float>(v);
      for (int u = 0; u < W; ++u) {
        const double r = Vec2(u - k[2], v - k[3]).norm() / r_corner;
        vg[u] = static_cast<float>(1.0 - cfg.vignetting * r * r);
      }
    }
    // Warp maps: output pixel -> pinhole pixel through core's unproject (exact to the model),
    // or -> atlas pixel through its ray().
    auto maps = [&](int s, cv::Mat& mx, cv::Mat& my) {
      if (fits) {
        detail::build_warp_maps(model, cam.pin, s, cam.calib.comment, mx, my);
      } else {
        detail::build_cube_warp_maps(model, cam.faces, s, cam.calib.comment, mx, my);
      }
    };
    const cv::Size size(cam.pin.width, cam.pin.height);
    maps(1, cam.map_x, cam.map_y);  // depth: nearest
    if (cfg.warp_samples > 1) {
      cv::Mat sx, sy;
      maps(cfg.warp_samples, sx, sy);
      cam.warp = detail::LensWarp(sx, sy, cfg.warp_samples, size);
    } else {
      cam.warp = detail::LensWarp(cam.map_x, cam.map_y, 1, size);
    }
  }

  /// Camera frame -> clip space of a pinhole image of p (OpenGL's y up: row v of the read-back
  /// image is the pinhole's row v).
  Eigen::Matrix4f projection(const PinholeView& p) const {
    const double n = cfg.near_m;
    const double f = cfg.far_m;
    Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
    P(0, 0) = 2 * p.fx / p.width;
    P(0, 2) = 2 * (p.cx + 0.5) / p.width - 1;
    P(1, 1) = 2 * p.fy / p.height;
    P(1, 2) = 2 * (p.cy + 0.5) / p.height - 1;
    P(2, 2) = (f + n) / (f - n);
    P(2, 3) = -2 * f * n / (f - n);
    P(3, 2) = 1;
    return P.cast<float>();
  }

  Program make_program(const char* vs, const char* fs, const std::vector<std::string>& uniforms) {
    const auto& gl = ctx->gl();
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

  void upload_scene() {
    const auto& gl = ctx->gl();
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
    check_gl("uploading textures");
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
    check_gl("uploading meshes");
  }

  Fbo make_fbo(int w, int h, int samples, GLenum colour_format, bool with_depth) {
    const auto& gl = ctx->gl();
    Fbo f;
    gl.glGenFramebuffers(1, &f.fbo);
    gl.glBindFramebuffer(GL_FRAMEBUFFER, f.fbo);
    gl.glGenRenderbuffers(1, &f.colour);
    gl.glBindRenderbuffer(GL_RENDERBUFFER, f.colour);
    if (samples > 0) {
      gl.glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, colour_format, w, h);
    } else {
      gl.glRenderbufferStorage(GL_RENDERBUFFER, colour_format, w, h);
    }
    gl.glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, f.colour);
    if (with_depth) {
      gl.glGenRenderbuffers(1, &f.depth);
      gl.glBindRenderbuffer(GL_RENDERBUFFER, f.depth);
      if (samples > 0) {
        gl.glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT24, w, h);
      } else {
        gl.glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, w, h);
      }
      gl.glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, f.depth);
    }
    const GLenum status = gl.glCheckFramebufferStatus(GL_FRAMEBUFFER);
    if (status != GL_FRAMEBUFFER_COMPLETE) {
      throw RuntimeFailure("render: framebuffer " + std::to_string(w) + "x" + std::to_string(h) +
                           " with " + std::to_string(samples) +
                           " samples is incomplete (" + ctx->description() + ")");
    }
    return f;
  }

  void make_targets(CameraRig& cam) {
    const int w = cam.pin.width;
    const int h = cam.pin.height;
    if (cfg.msaa_samples > 0) {
      cam.msaa = make_fbo(w, h, cfg.msaa_samples, GL_R8, true);
      cam.resolve = make_fbo(w, h, 0, GL_R8, false);
    } else {
      cam.resolve = make_fbo(w, h, 0, GL_R8, true);
    }
    if (cfg.depth) cam.zbuf = make_fbo(w, h, 0, GL_R32F, true);
    check_gl("creating framebuffers");
  }

  /// Draws every face of the camera at T_W_C into the bound framebuffer, each into its own
  /// viewport of the atlas; v_z is the camera's z, whichever face.
  void draw(const CameraRig& cam, const Pose& T_W_C, const Program& prog, bool shaded) const {
    const auto& gl = ctx->gl();
    const Eigen::Matrix4f view = T_W_C.inverse().matrix().cast<float>();
    gl.glUseProgram(prog.id);
    gl.glUniformMatrix4fv(prog["u_view"], 1, GL_FALSE, view.data());
    if (shaded) {
      const float eye[4] = {static_cast<float>(T_W_C.p.x()), static_cast<float>(T_W_C.p.y()),
                            static_cast<float>(T_W_C.p.z()), 1.f};
      gl.glUniform4fv(prog["u_eye"], 1, eye);
      gl.glUniform1f(prog["u_ambient"], static_cast<float>(scene.ambient));
      gl.glUniform1f(prog["u_scale"], static_cast<float>(cfg.gain * cfg.exposure_s / 0.005));
      std::vector<float> lights;
      std::vector<float> ranges;
      for (const auto& l : scene.lights) {
        lights.insert(lights.end(), {static_cast<float>(l.p_W.x()), static_cast<float>(l.p_W.y()),
                                     static_cast<float>(l.p_W.z()),
                                     static_cast<float>(l.intensity)});
        ranges.insert(ranges.end(), {static_cast<float>(l.range_m), 0.f, 0.f, 0.f});
      }
      const auto n_lights = static_cast<GLsizei>(scene.lights.size());
      gl.glUniform1i(prog["u_n_lights"], n_lights);
      if (n_lights > 0) {
        gl.glUniform4fv(prog["u_lights"], n_lights, lights.data());
        gl.glUniform4fv(prog["u_light_range"], n_lights, ranges.data());
      }
      gl.glUniform1i(prog["u_tex"], 0);
      gl.glActiveTexture(GL_TEXTURE0);
    }
    for (std::size_t i = 0; i < cam.faces.size(); ++i) {
      const detail::ViewFace& face = cam.faces[i];
      const bool rotated = face.R_C_F != Mat3::Identity();
      const Eigen::Matrix4f view_face =
          rotated ? Eigen::Matrix4f(
                        (T_W_C * Pose(face.R_C_F, Vec3::Zero())).inverse().matrix().cast<float>())
                  : view;
      const Eigen::Matrix4f view_proj = cam.proj[i] * view_face;
      gl.glViewport(0, face.y0, face.pin.width, face.pin.height);
      gl.glUniformMatrix4fv(prog["u_view_proj"], 1, GL_FALSE, view_proj.data());
      for (const auto& m : meshes) {
        if (shaded) {
          const SceneMaterial& mat = scene.materials[static_cast<std::size_t>(m.material)];
          gl.glUniform1f(prog["u_albedo"], static_cast<float>(mat.albedo));
          gl.glUniform1f(prog["u_emissive"], static_cast<float>(mat.emissive));
          const bool tex = mat.texture >= 0 && mat.texture < static_cast<int>(textures.size());
          gl.glUniform1i(prog["u_has_tex"], tex ? 1 : 0);
          if (tex) gl.glBindTexture(GL_TEXTURE_2D, textures[static_cast<std::size_t>(mat.texture)]);
        }
        gl.glBindVertexArray(m.vao);
        gl.glDrawElements(GL_TRIANGLES, m.n_indices, GL_UNSIGNED_INT, nullptr);
      }
    }
    gl.glBindVertexArray(0);
  }

  /// Draws the shaded pinhole image of one camera at T_W_C into its resolve framebuffer
  /// (read it with read_pinhole). Drawing both cameras before reading either lets llvmpipe's
  /// raster threads work on the first while the second is set up.
  void draw_pinhole(const CameraRig& cam, const Pose& T_W_C) const {
    const auto& gl = ctx->gl();
    const Fbo& target = cfg.msaa_samples > 0 ? cam.msaa : cam.resolve;
    gl.glBindFramebuffer(GL_FRAMEBUFFER, target.fbo);
    const float bg[4] = {static_cast<float>(scene.background), 0.f, 0.f, 1.f};
    const float one = 1.f;
    gl.glClearBufferfv(GL_COLOR, 0, bg);
    gl.glClearBufferfv(GL_DEPTH, 0, &one);
    draw(cam, T_W_C, shade, true);
    if (cfg.msaa_samples > 0) {
      gl.glBindFramebuffer(GL_READ_FRAMEBUFFER, cam.msaa.fbo);
      gl.glBindFramebuffer(GL_DRAW_FRAMEBUFFER, cam.resolve.fbo);
      gl.glBlitFramebuffer(0, 0, cam.pin.width, cam.pin.height, 0, 0, cam.pin.width,
                           cam.pin.height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    }
  }

  cv::Mat read_pinhole(const CameraRig& cam) const {
    const auto& gl = ctx->gl();
    gl.glBindFramebuffer(GL_READ_FRAMEBUFFER, cam.resolve.fbo);
    cv::Mat img(cam.pin.height, cam.pin.width, CV_8UC1);
    gl.glReadPixels(0, 0, cam.pin.width, cam.pin.height, GL_RED, GL_UNSIGNED_BYTE, img.data);
    check_gl("rendering");
    return img;
  }

  /// Shaded pinhole image (CV_8UC1) of one camera at T_W_C.
  cv::Mat render_pinhole(const CameraRig& cam, const Pose& T_W_C) const {
    draw_pinhole(cam, T_W_C);
    return read_pinhole(cam);
  }

  /// Camera z [m] per pinhole pixel (CV_32FC1), 0 where nothing was hit.
  cv::Mat render_z(const CameraRig& cam, const Pose& T_W_C) const {
    const auto& gl = ctx->gl();
    gl.glBindFramebuffer(GL_FRAMEBUFFER, cam.zbuf.fbo);
    const float zero[4] = {0.f, 0.f, 0.f, 0.f};
    const float one = 1.f;
    gl.glClearBufferfv(GL_COLOR, 0, zero);
    gl.glClearBufferfv(GL_DEPTH, 0, &one);
    draw(cam, T_W_C, depth, false);
    cv::Mat z(cam.pin.height, cam.pin.width, CV_32FC1);
    gl.glReadPixels(0, 0, cam.pin.width, cam.pin.height, GL_RED, GL_FLOAT, z.data);
    check_gl("rendering depth");
    return z;
  }

  StereoImages render(const std::function<Pose(TimeNs)>& pose_at, TimeNs t_ns,
                      std::uint64_t frame_seed, int subframes) {
    ctx->make_current();
    timings = RenderTimings{};
    StereoImages out;
    // Without motion blur both cameras are drawn first, then read back.
    if (subframes <= 1) {
      const auto t0 = Clock::now();
      for (const auto& cam : cams) draw_pinhole(cam, pose_at(t_ns) * cam.calib.T_B_C);
      timings.render_ms += ms_since(t0);
    }
    for (int c = 0; c < 2; ++c) {
      CameraRig& cam = cams[static_cast<std::size_t>(c)];
      auto t0 = Clock::now();
      cv::Mat pinhole;
      if (subframes <= 1) {
        pinhole = read_pinhole(cam);
      } else {
        // Sub-frames at the centres of n equal slices of the exposure [t - T/2, t + T/2].
        cv::Mat sum(cam.pin.height, cam.pin.width, CV_32SC1, cv::Scalar(0));
        const double T_ns = cfg.exposure_s * 1e9;
        for (int i = 0; i < subframes; ++i) {
          const auto dt = static_cast<TimeNs>(std::llround(T_ns * ((i + 0.5) / subframes - 0.5)));
          cv::Mat sub = render_pinhole(cam, pose_at(t_ns + dt) * cam.calib.T_B_C);
          cv::add(sum, sub, sum, cv::noArray(), CV_32S);
        }
        // Integer mean rounded half up: deterministic everywhere.
        sum.convertTo(pinhole, CV_8U, 1.0 / subframes);
      }
      cv::Mat zmap;
      if (cfg.depth) zmap = render_z(cam, pose_at(t_ns) * cam.calib.T_B_C);
      timings.render_ms += ms_since(t0);

      t0 = Clock::now();
      const cv::Mat warped = cam.warp.apply(pinhole);
      cv::Mat depth_mm;
      if (cfg.depth) {
        cv::Mat z;
        cv::remap(zmap, z, cam.map_x, cam.map_y, cv::INTER_NEAREST, cv::BORDER_CONSTANT,
                  cv::Scalar(0));
        depth_mm = detail::depth_to_mm(z);
      }
      timings.warp_ms += ms_since(t0);

      t0 = Clock::now();
      Rng rng = Rng::stream(frame_seed, c == 0 ? "render.noise.cam0" : "render.noise.cam1");
      cv::Mat img = noise.apply(warped, cam.vignette, rng);
      timings.noise_ms += ms_since(t0);
      if (c == 0) {
        out.left = img;
        out.depth0 = depth_mm;
      } else {
        out.right = img;
        out.depth1 = depth_mm;
      }
    }
    return out;
  }
};

StereoRenderer::StereoRenderer(const RenderConfig& config, const CameraCalib& cam0,
                               const CameraCalib& cam1)
    : StereoRenderer(config,
                     load_scene(config.scene.empty() ? default_scene_path()
                                                     : std::filesystem::path(config.scene)),
                     cam0, cam1) {}

StereoRenderer::StereoRenderer(const RenderConfig& config, Scene scene, const CameraCalib& cam0,
                               const CameraCalib& cam1) {
  const auto problems = config.validate();
  if (!problems.empty()) {
    std::string msg = "render config:";
    for (const auto& p : problems) msg += " " + p + ";";
    throw InputError(msg);
  }
  impl_ = std::make_unique<Impl>(config, std::move(scene), cam0, cam1);
}

StereoRenderer::~StereoRenderer() = default;

StereoImages StereoRenderer::render(const Pose& T_W_B, TimeNs t_ns, std::uint64_t frame_seed) {
  return impl_->render([&](TimeNs) { return T_W_B; }, t_ns, frame_seed, 1);
}

StereoImages StereoRenderer::render(const std::function<Pose(TimeNs)>& T_W_B_at, TimeNs t_ns,
                                    std::uint64_t frame_seed) {
  return impl_->render(T_W_B_at, t_ns, frame_seed, impl_->cfg.motion_blur_subframes);
}

const RenderTimings& StereoRenderer::last_timings() const { return impl_->timings; }
const PinholeView& StereoRenderer::pinhole(int cam) const {
  return impl_->cams.at(static_cast<std::size_t>(cam)).pin;
}
const Scene& StereoRenderer::scene() const { return impl_->scene; }
const RenderConfig& StereoRenderer::config() const { return impl_->cfg; }
const std::string& StereoRenderer::gl_description() const { return impl_->ctx->description(); }

std::string probe_gl_backend(GlBackend backend) {
  return detail::create_gl_context(backend)->description();
}

}  // namespace vifault::render
