#pragma once
// A sensor rig read from Kalibr's calibration files: DIR/camchain-imucam.yaml (the stereo pair,
// cam0 and cam1) and DIR/imu.yaml (imu0), as Kalibr and `vifault export kalibr` write them.
// The IMU is the body frame (T_B_S identity), as in Kalibr.
#include <filesystem>

#include "vifault/core/camera.hpp"
#include "vifault/core/imu.hpp"

namespace vifault {

struct Rig {
  CameraCalib cam0, cam1;  ///< T_B_C with the IMU as the body; rate_hz left at its default
  ImuCalib imu;            ///< noise densities, random walks and update_rate of imu.yaml
};

/// Reads and checks a rig. InputError "FILE: camN: key 'K' ..." for a missing or malformed
/// key, an unknown camera or distortion model, a coefficient count other than 4, zero or
/// negative resolution or intrinsics, a T_cam_imu that is not rigid, a T_cn_cnm1 that
/// disagrees with the two T_cam_imu (1e-6 rad, 1e-6 m), a timeshift_cam_imu beyond 0.1 s or
/// different in the two cameras, non-positive IMU noise or rate, or two cameras that see
/// nothing in common.
Rig read_kalibr_rig(const std::filesystem::path& dir);

/// Whether two cameras share any view: bearings on a 9x9 grid of cam0's image, at 1, 3 and
/// 10 m, checked against cam1's image (and the other way round).
bool cameras_overlap(const CameraCalib& c0, const CameraCalib& c1);

}  // namespace vifault
