// libFuzzer harness: the Kalibr rig reader (simulate --rig DIR, core/rig.hpp). The first byte
// picks the file the rest of the input becomes (even: camchain-imucam.yaml, odd: imu.yaml); the
// other file is a valid one.
#include <unistd.h>

#include <fstream>

#include "fuzz_util.hpp"
#include "vifault/core/rig.hpp"

namespace {

const char* kCams = R"(cam0:
  T_cam_imu:
    - [1.0, 0.0, 0.0, 0.05]
    - [0.0, 1.0, 0.0, 0.0]
    - [0.0, 0.0, 1.0, 0.0]
    - [0.0, 0.0, 0.0, 1.0]
  camera_model: pinhole
  distortion_coeffs: [0.0, 0.0, 0.0, 0.0]
  distortion_model: equidistant
  intrinsics: [300.0, 300.0, 319.5, 239.5]
  resolution: [640, 480]
cam1:
  T_cam_imu:
    - [1.0, 0.0, 0.0, -0.05]
    - [0.0, 1.0, 0.0, 0.0]
    - [0.0, 0.0, 1.0, 0.0]
    - [0.0, 0.0, 0.0, 1.0]
  camera_model: pinhole
  distortion_coeffs: [0.0, 0.0, 0.0, 0.0]
  distortion_model: radtan
  intrinsics: [300.0, 300.0, 319.5, 239.5]
  resolution: [640, 480]
)";
const char* kImu = R"(imu0:
  accelerometer_noise_density: 0.002
  accelerometer_random_walk: 0.003
  gyroscope_noise_density: 0.00017
  gyroscope_random_walk: 0.00002
  update_rate: 200.0
)";

void put(const std::filesystem::path& p, const char* data, std::size_t size) {
  std::ofstream(p, std::ios::binary | std::ios::trunc).write(data, static_cast<std::streamsize>(size));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("vifault_fuzz_rig_" + std::to_string(::getpid()));
  static const bool made = std::filesystem::create_directories(dir) || true;
  (void)made;
  if (size == 0) return 0;
  const bool cams = (data[0] & 1) == 0;
  const char* rest = reinterpret_cast<const char*>(data + 1);
  put(dir / "camchain-imucam.yaml", cams ? rest : kCams,
      cams ? size - 1 : std::char_traits<char>::length(kCams));
  put(dir / "imu.yaml", cams ? kImu : rest, cams ? std::char_traits<char>::length(kImu) : size - 1);
  vifault::fuzz::expect_input_error_only([&] { (void)vifault::read_kalibr_rig(dir); });
  return 0;
}
