#pragma once
// Scenes for the renderer tests: a textured box room (written as OBJ + MTL + PNG, so it goes
// through assimp) and in-memory scenes of emissive markers and planes.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vifault/core/rng.hpp"
#include "vifault/render/scene.hpp"

namespace vifault::test {

/// A textured box room x, y in [-half, half], z in [0, height], faces pointing inwards, one
/// light under the ceiling. Writes room.obj, room.mtl, wall.png, floor.png and scene.json into
/// dir and returns the scene JSON's path.
inline std::filesystem::path write_box_room(const std::filesystem::path& dir, double half = 3.0,
                                            double height = 3.0) {
  Rng rng(7);
  auto texture = [&](const std::string& name, int cells) {
    cv::Mat img(512, 512, CV_8UC1, cv::Scalar(128));
    const int s = 512 / cells;
    for (int r = 0; r < cells; ++r) {
      for (int c = 0; c < cells; ++c) {
        const int v = 40 + static_cast<int>(rng.uniform_int(180));
        cv::rectangle(img, cv::Rect(c * s, r * s, s, s), cv::Scalar(v), cv::FILLED);
        cv::circle(img, cv::Point(c * s + s / 2, r * s + s / 2), s / 5,
                   cv::Scalar(255 - v), cv::FILLED);
      }
    }
    cv::imwrite((dir / name).string(), img);
  };
  texture("wall.png", 8);
  texture("floor.png", 12);
  std::ofstream mtl(dir / "room.mtl");
  mtl << "newmtl wall\nKd 1 1 1\nmap_Kd wall.png\n\nnewmtl floor\nKd 1 1 1\nmap_Kd floor.png\n";
  std::ofstream obj(dir / "room.obj");
  obj << "mtllib room.mtl\n";
  const double h = half;
  const double z1 = height;
  // 8 corners; faces listed with UVs repeating every 1.5 m.
  const double rep = 2 * h / 1.5;
  const double zrep = z1 / 1.5;
  obj << "v " << -h << " " << -h << " 0\nv " << h << " " << -h << " 0\nv " << h << " " << h
      << " 0\nv " << -h << " " << h << " 0\n";
  obj << "v " << -h << " " << -h << " " << z1 << "\nv " << h << " " << -h << " " << z1
      << "\nv " << h << " " << h << " " << z1 << "\nv " << -h << " " << h << " " << z1 << "\n";
  obj << "vt 0 0\nvt " << rep << " 0\nvt " << rep << " " << rep << "\nvt 0 " << rep << "\n";
  obj << "vt " << rep << " " << zrep << "\nvt 0 " << zrep << "\n";
  obj << "o floor\nusemtl floor\nf 1/1 2/2 3/3 4/4\n";
  obj << "o ceiling\nusemtl floor\nf 5/1 8/4 7/3 6/2\n";
  obj << "o walls\nusemtl wall\n";
  obj << "f 1/1 2/2 6/5 5/6\nf 2/1 3/2 7/5 6/6\nf 3/1 4/2 8/5 7/6\nf 4/1 1/2 5/5 8/6\n";
  obj.close();
  std::ofstream js(dir / "scene.json");
  js << "{\"model\": \"room.obj\", \"scale\": 1.0, \"up_axis\": \"z\", \"ambient\": 0.35,\n"
        " \"lights\": [{\"position\": [0.5, -0.5, "
     << z1 - 0.3 << "], \"intensity\": 0.6, \"range_m\": 4.0}]}\n";
  return dir / "scene.json";
}

/// Body pose of the EuRoC rig (cameras along body +z, image-down = body -x) at p_W_B looking
/// along yaw [rad] from world +x towards +y, pitched up by pitch [rad], no roll.
inline Pose look_pose(const Vec3& p_W_B, double yaw, double pitch) {
  const Vec3 fwd(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw), std::sin(pitch));
  const Vec3 up = (Vec3::UnitZ() - Vec3::UnitZ().dot(fwd) * fwd).normalized();
  Mat3 R_W_B;
  R_W_B.col(0) = up;                // body x = -image-down
  R_W_B.col(2) = fwd;               // body z = optical axis
  R_W_B.col(1) = fwd.cross(up);     // right-handed
  return Pose(R_W_B, p_W_B);
}

/// FAST corners (threshold 20, non-max suppression) and how many cells of a 4 x 4 grid hold
/// at least one: the texture criterion for the default room.
struct TextureStats {
  int corners = 0;
  int cells = 0;  ///< of 16
};
inline TextureStats fast_texture_stats(const cv::Mat& img) {
  std::vector<cv::KeyPoint> kps;
  cv::FAST(img, kps, 20, true);
  bool occupied[16] = {};
  for (const auto& k : kps) {
    const int cx = std::min(3, static_cast<int>(k.pt.x * 4 / img.cols));
    const int cy = std::min(3, static_cast<int>(k.pt.y * 4 / img.rows));
    occupied[cy * 4 + cx] = true;
  }
  TextureStats s;
  s.corners = static_cast<int>(kps.size());
  for (bool o : occupied) s.cells += o ? 1 : 0;
  return s;
}

/// Appends a flat quad (two triangles) with centre c, half-extent vectors a and b.
inline void add_quad(render::Scene& s, int material, const Vec3& c, const Vec3& a,
                     const Vec3& b) {
  render::SceneMesh m;
  m.material = material;
  const Vec3 n = a.cross(b).normalized();
  const Vec3 corners[4] = {c - a - b, c + a - b, c + a + b, c - a + b};
  const float uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 3; ++k) {
      m.positions.push_back(static_cast<float>(corners[i][k]));
      m.normals.push_back(static_cast<float>(n[k]));
    }
    m.uvs.push_back(uv[i][0]);
    m.uvs.push_back(uv[i][1]);
  }
  m.indices = {0, 1, 2, 0, 2, 3};
  s.meshes.push_back(std::move(m));
}

/// An empty scene (black background, no lights) with material 0 emissive white and material 1
/// grey diffuse (albedo 0.5).
inline render::Scene marker_scene() {
  render::Scene s;
  s.source = "test markers";
  s.ambient = 1.0;
  render::SceneMaterial white;
  white.name = "marker";
  white.albedo = 0.0;
  white.emissive = 1.0;
  render::SceneMaterial grey;
  grey.name = "grey";
  grey.albedo = 0.5;
  s.materials = {white, grey};
  return s;
}

}  // namespace vifault::test
