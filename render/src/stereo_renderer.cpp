#include "vifault/render/stereo_renderer.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "camera_views.hpp"
#include "gl_context.hpp"
#include "gl_resources.hpp"
#include "lens_warp.hpp"
#include "photometric.hpp"
#include "vifault/core/error.hpp"

namespace vifault::render {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

using detail::Fbo;
using detail::GpuMesh;
using detail::Program;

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

/// Per camera: its views (pinhole or cube faces, warp and photometric maps) and render targets.
struct CameraRig : detail::CameraViews {
  CameraCalib calib;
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
    for (auto& cam : cams)
      static_cast<detail::CameraViews&>(cam) = detail::plan_camera_views(cam.calib, cfg);
    ctx = detail::create_gl_context(gl_backend_from_string(cfg.backend));
    const auto& gl = ctx->gl();
    shade = detail::make_program(gl, kVertexShader, kShadeFragment,
                         {"u_view_proj", "u_view", "u_tex", "u_has_tex", "u_albedo",
                          "u_emissive", "u_ambient", "u_scale", "u_eye", "u_n_lights",
                          "u_lights", "u_light_range"});
    depth = detail::make_program(gl, kVertexShader, kDepthFragment, {"u_view_proj", "u_view"});
    // Tightly packed rows (before the textures go up: a width that is not a multiple of 4
    // would otherwise shear them).
    gl.glPixelStorei(GL_PACK_ALIGNMENT, 1);
    gl.glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    textures = detail::upload_textures(gl, scene);
    check_gl("uploading textures");
    meshes = detail::upload_meshes(gl, scene);
    check_gl("uploading meshes");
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

  void make_targets(CameraRig& cam) {
    const auto& gl = ctx->gl();
    const int w = cam.pin.width;
    const int h = cam.pin.height;
    if (cfg.msaa_samples > 0) {
      cam.msaa = detail::make_fbo(gl, w, h, cfg.msaa_samples, GL_R8, true, ctx->description());
      cam.resolve = detail::make_fbo(gl, w, h, 0, GL_R8, false, ctx->description());
    } else {
      cam.resolve = detail::make_fbo(gl, w, h, 0, GL_R8, true, ctx->description());
    }
    if (cfg.depth) cam.zbuf = detail::make_fbo(gl, w, h, 0, GL_R32F, true, ctx->description());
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
