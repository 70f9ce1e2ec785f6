#pragma once
// A renderable scene: triangle meshes in world coordinates (z up, metres), grey materials
// with optional textures, point lights. Loaded through assimp from any model file it reads
// (glTF 2.0, OBJ, ...), optionally through a scene JSON that gives scale, up axis and lights.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vifault/core/lie.hpp"

namespace vifault::render {

/// Point light: irradiance intensity / (1 + (d / range_m)^2) times cos(incidence).
struct SceneLight {
  Vec3 p_W = Vec3::Zero();
  double intensity = 1.0;
  double range_m = 10.0;
};

struct SceneMaterial {
  std::string name;
  double albedo = 0.7;    ///< diffuse reflectance (grey), multiplies the texture
  double emissive = 0.0;  ///< self-emitted value added after lighting (markers, lamps)
  int texture = -1;       ///< index into Scene::textures, -1 for none
};

struct SceneTexture {
  std::string source;  ///< file (or "embedded:<n>") it came from
  cv::Mat grey;        ///< CV_8UC1, row 0 is the top of the image
};

/// Non-indexed attributes are per vertex: position and normal in W, uv in texture units.
struct SceneMesh {
  std::vector<float> positions;  ///< x y z per vertex [m]
  std::vector<float> normals;    ///< unit normal per vertex
  std::vector<float> uvs;        ///< u v per vertex (v = 0 at the top row of the texture)
  std::vector<std::uint32_t> indices;  ///< triangles
  int material = 0;
};

struct Scene {
  std::string source;
  std::vector<SceneMesh> meshes;
  std::vector<SceneMaterial> materials;
  std::vector<SceneTexture> textures;
  std::vector<SceneLight> lights;
  double ambient = 0.3;  ///< irradiance from everywhere [same unit as light intensity]
  double background = 0.0;  ///< value where no geometry is hit

  std::size_t triangle_count() const;
  /// Axis-aligned bounds of all vertices in W.
  void bounds(Vec3& lo, Vec3& hi) const;
};

/// Scene JSON (all keys but "model" optional):
///   {"model": "room.obj", "scale": 1.0, "up_axis": "z" | "y", "ambient": 0.3,
///    "background": 0.0, "lights": [{"position": [x, y, z], "intensity": 1.0, "range_m": 10}]}
/// "model" is relative to the JSON's folder. Light positions are in the output frame (z up, m).
/// A model file given directly is loaded with scale 1, z up, ambient 1 and no lights.
/// Throws InputError for a missing or unreadable file, bad JSON, or an unreadable texture.
Scene load_scene(const std::filesystem::path& file);

}  // namespace vifault::render
