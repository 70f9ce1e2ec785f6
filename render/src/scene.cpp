#include "vifault/render/scene.hpp"

#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <assimp/Importer.hpp>
#include <limits>
#include <map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vifault/core/config.hpp"
#include "vifault/core/error.hpp"

namespace vifault::render {

std::size_t Scene::triangle_count() const {
  std::size_t n = 0;
  for (const auto& m : meshes) n += m.indices.size() / 3;
  return n;
}

void Scene::bounds(Vec3& lo, Vec3& hi) const {
  lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  hi = -lo;
  for (const auto& m : meshes) {
    for (std::size_t i = 0; i + 2 < m.positions.size(); i += 3) {
      const Vec3 p(m.positions[i], m.positions[i + 1], m.positions[i + 2]);
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  }
}

namespace {

struct SceneSpec {
  std::filesystem::path model;
  double scale = 1.0;
  std::string up_axis = "z";
  double ambient = 1.0;
  double background = 0.0;
  std::vector<SceneLight> lights;
};

SceneSpec read_spec(const std::filesystem::path& file) {
  const Json j = load_json_file(file);
  const std::string src = file.string();
  SceneSpec s;
  s.ambient = 0.3;
  JsonReader r(j, src);
  std::string model;
  if (!r.has("model")) r.fail("model", "missing, expected the model file (relative to the JSON)");
  r.get("model", model);
  s.model = file.parent_path() / model;
  r.get_in("scale", s.scale, 1e-6, 1e6);
  r.get_enum("up_axis", s.up_axis, {"z", "y"});
  r.get_in("ambient", s.ambient, 0.0, 100.0);
  r.get_in("background", s.background, 0.0, 100.0);
  if (const Json* lights = r.raw("lights")) {
    if (!lights->is_array()) r.fail("lights", "must be an array of {position, intensity, range_m}");
    for (std::size_t i = 0; i < lights->size(); ++i) {
      JsonReader lr((*lights)[i], src, "lights[" + std::to_string(i) + "]");
      SceneLight l;
      std::vector<double> p;
      lr.get("position", p);
      if (p.size() != 3) lr.fail("position", "expected [x, y, z] in metres");
      l.p_W = Vec3(p[0], p[1], p[2]);
      lr.get_in("intensity", l.intensity, 0.0, 1e6);
      lr.get_in("range_m", l.range_m, 1e-3, 1e6);
      lr.finish();
      s.lights.push_back(l);
    }
  }
  r.finish();
  return s;
}

double luminance(const aiColor3D& c) { return 0.299 * c.r + 0.587 * c.g + 0.114 * c.b; }

cv::Mat to_grey(const cv::Mat& img) {
  cv::Mat grey;
  if (img.channels() == 1) {
    grey = img;
  } else if (img.channels() == 3) {
    cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
  } else {
    cv::cvtColor(img, grey, cv::COLOR_BGRA2GRAY);
  }
  if (grey.depth() != CV_8U) {
    cv::Mat g8;
    grey.convertTo(g8, CV_8U, grey.depth() == CV_16U ? 1.0 / 257.0 : 1.0);
    grey = g8;
  }
  return grey;
}

cv::Mat load_texture(const aiScene* ai, const std::string& ref, const std::filesystem::path& dir,
                     const std::string& scene_name, const std::string& material) {
  const std::string where = scene_name + ": material '" + material + "': texture '" + ref + "'";
  if (const aiTexture* t = ai->GetEmbeddedTexture(ref.c_str())) {
    cv::Mat img;
    if (t->mHeight == 0) {  // compressed (PNG/JPEG bytes)
      const cv::Mat bytes(1, static_cast<int>(t->mWidth), CV_8UC1,
                          const_cast<aiTexel*>(t->pcData));
      img = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
    } else {  // raw BGRA texels
      const cv::Mat bgra(static_cast<int>(t->mHeight), static_cast<int>(t->mWidth), CV_8UC4,
                         const_cast<aiTexel*>(t->pcData));
      img = bgra.clone();
    }
    if (img.empty()) throw InputError(where + ": embedded image cannot be decoded");
    return to_grey(img);
  }
  std::filesystem::path p = ref;
  if (p.is_relative()) p = dir / p;
  if (!std::filesystem::is_regular_file(p)) {
    throw InputError(where + ": file " + p.string() + " does not exist");
  }
  cv::Mat img = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
  if (img.empty()) throw InputError(where + ": file " + p.string() + " cannot be read as an image");
  return to_grey(img);
}

/// The scene's materials (albedo and emission as luminance, the diffuse or base-colour
/// texture in grey, each texture loaded once); one default material if it has none.
void read_materials(const aiScene* ai, const std::filesystem::path& dir, const std::string& name,
                    Scene& scene) {
  std::map<std::string, int> texture_index;
  for (unsigned i = 0; i < ai->mNumMaterials; ++i) {
    const aiMaterial* am = ai->mMaterials[i];
    SceneMaterial m;
    aiString mname;
    if (am->Get(AI_MATKEY_NAME, mname) == AI_SUCCESS) m.name = mname.C_Str();
    aiColor3D c(0.7f, 0.7f, 0.7f);
    aiColor4D base;
    if (am->Get(AI_MATKEY_BASE_COLOR, base) == AI_SUCCESS) {
      m.albedo = luminance(aiColor3D(base.r, base.g, base.b));
    } else if (am->Get(AI_MATKEY_COLOR_DIFFUSE, c) == AI_SUCCESS) {
      m.albedo = luminance(c);
    }
    aiColor3D e(0.f, 0.f, 0.f);
    if (am->Get(AI_MATKEY_COLOR_EMISSIVE, e) == AI_SUCCESS) m.emissive = luminance(e);
    aiString tex;
    bool has_tex = am->GetTexture(aiTextureType_DIFFUSE, 0, &tex) == AI_SUCCESS;
    if (!has_tex) has_tex = am->GetTexture(aiTextureType_BASE_COLOR, 0, &tex) == AI_SUCCESS;
    if (has_tex && tex.length > 0) {
      const std::string ref = tex.C_Str();
      auto it = texture_index.find(ref);
      if (it == texture_index.end()) {
        SceneTexture t;
        t.source = ref;
        t.grey = load_texture(ai, ref, dir, name, m.name);
        scene.textures.push_back(std::move(t));
        it = texture_index.emplace(ref, static_cast<int>(scene.textures.size()) - 1).first;
      }
      m.texture = it->second;
    }
    scene.materials.push_back(m);
  }
  if (scene.materials.empty()) scene.materials.push_back(SceneMaterial{});
}

/// One triangle mesh in W: positions through M (scale and up axis), normals through R.
SceneMesh read_mesh(const aiMesh* am, const Mat3& M, const Mat3& R) {
  SceneMesh mesh;
  mesh.material = static_cast<int>(am->mMaterialIndex);
  mesh.positions.reserve(am->mNumVertices * 3);
  mesh.normals.reserve(am->mNumVertices * 3);
  mesh.uvs.reserve(am->mNumVertices * 2);
  for (unsigned v = 0; v < am->mNumVertices; ++v) {
    const aiVector3D& a = am->mVertices[v];
    const Vec3 p = M * Vec3(a.x, a.y, a.z);
    Vec3 n = Vec3::UnitZ();
    if (am->HasNormals()) {
      const aiVector3D& an = am->mNormals[v];
      n = (R * Vec3(an.x, an.y, an.z)).normalized();
      if (!n.allFinite()) n = Vec3::UnitZ();
    }
    for (int k = 0; k < 3; ++k) {
      mesh.positions.push_back(static_cast<float>(p[k]));
      mesh.normals.push_back(static_cast<float>(n[k]));
    }
    float u = 0.f;
    float w = 0.f;
    if (am->HasTextureCoords(0)) {
      u = am->mTextureCoords[0][v].x;
      w = am->mTextureCoords[0][v].y;
    }
    mesh.uvs.push_back(u);
    mesh.uvs.push_back(w);
  }
  for (unsigned f = 0; f < am->mNumFaces; ++f) {
    const aiFace& face = am->mFaces[f];
    if (face.mNumIndices != 3) continue;
    for (int k = 0; k < 3; ++k) mesh.indices.push_back(face.mIndices[k]);
  }
  return mesh;
}

}  // namespace

Scene load_scene(const std::filesystem::path& file) {
  if (!std::filesystem::is_regular_file(file)) {
    throw InputError("scene " + file.string() + " does not exist (expected a scene JSON or a "
                     "model file assimp reads: .gltf, .glb, .obj, ...)");
  }
  SceneSpec spec;
  if (file.extension() == ".json") {
    spec = read_spec(file);
    if (!std::filesystem::is_regular_file(spec.model)) {
      throw InputError(file.string() + ": key 'model': file " + spec.model.string() +
                       " does not exist");
    }
  } else {
    spec.model = file;
  }
  const std::string name = spec.model.string();

  Assimp::Importer importer;
  const unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                         aiProcess_PreTransformVertices | aiProcess_GenNormals |
                         aiProcess_FlipUVs | aiProcess_SortByPType;
  const aiScene* ai = importer.ReadFile(name, flags);
  if (ai == nullptr || (ai->mFlags & AI_SCENE_FLAGS_INCOMPLETE) != 0 || ai->mRootNode == nullptr) {
    throw InputError("scene " + name + " cannot be loaded: " + importer.GetErrorString());
  }

  Scene scene;
  scene.source = file.string();
  scene.ambient = spec.ambient;
  scene.background = spec.background;
  scene.lights = spec.lights;

  // Up axis and scale into W (z up).
  Mat3 R = Mat3::Identity();
  if (spec.up_axis == "y") R << 1, 0, 0, 0, 0, -1, 0, 1, 0;  // (x, y, z) -> (x, -z, y)
  const Mat3 M = spec.scale * R;

  read_materials(ai, spec.model.parent_path(), name, scene);
  for (unsigned i = 0; i < ai->mNumMeshes; ++i) {
    const aiMesh* am = ai->mMeshes[i];
    if ((am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) == 0) continue;  // points, lines
    SceneMesh mesh = read_mesh(am, M, R);
    if (!mesh.indices.empty()) scene.meshes.push_back(std::move(mesh));
  }
  if (scene.meshes.empty()) throw InputError("scene " + name + " has no triangle meshes");
  return scene;
}

}  // namespace vifault::render
