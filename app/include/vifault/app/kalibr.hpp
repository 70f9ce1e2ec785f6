#pragma once
// Kalibr calibration files from a sequence's sensor.yaml files: camchain-imucam.yaml (both
// cameras: T_cam_imu, intrinsics, distortion, resolution, T_cn_cnm1 for cam1) and imu.yaml
// (noise densities and random walks, rate), the format OpenVINS, Basalt, VINS-Fusion and
// ORB-SLAM3 configurations are made from. `vifault export kalibr` writes them; estimators get
// them through {calib}; vifault::read_kalibr_rig (core/rig.hpp) reads them back.
#include <filesystem>

#include "vifault/core/camera.hpp"
#include "vifault/core/imu.hpp"
#include "vifault/core/sequence.hpp"

namespace vifault::app {

/// Writes DIR/camchain-imucam.yaml and DIR/imu.yaml (DIR is created). Numbers are written in
/// the shortest form that reads back to the same double.
void write_kalibr(const Sequence& seq, const std::filesystem::path& dir);

}  // namespace vifault::app
