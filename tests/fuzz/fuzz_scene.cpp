// libFuzzer harness: scene JSON files (render::load_scene: the spec's keys and ranges, and the
// model it names). The JSON sits in a folder of its own beside a one-triangle `tri.obj`, so a
// spec naming that model is loaded through assimp to the end.
#include <cstdlib>

#include "fuzz_util.hpp"
#include "vifault/core/io.hpp"
#include "vifault/render/scene.hpp"

namespace {

const std::filesystem::path& folder() {
  static const std::filesystem::path dir = [] {
    const auto d = std::filesystem::temp_directory_path() /
                   ("vifault_fuzz_scene_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    vifault::write_text_file(d / "tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(std::filesystem::temp_directory_path() /
                                      ("vifault_fuzz_scene_" + std::to_string(::getpid())),
                                  ec);
    });
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path p = folder() / "scene.json";
  vifault::write_text_file(p, vifault::fuzz::as_text(data, size));
  vifault::fuzz::expect_input_error_only([&] { (void)vifault::render::load_scene(p); });
  return 0;
}
