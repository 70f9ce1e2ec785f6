#pragma once
// The parameters of the camera fault types, one struct per type (docs/faults.md lists their
// keys). Each type's descriptor (name, keys, parsing, effective-plan JSON, effect) is defined in
// faults/src/camera_faults.cpp; CameraFaultTypes fixes the order of the types.
#include <string>

#include "vifault/faults/fault_params.hpp"

namespace vifault::faults {

// From the paper.
struct CameraDrop {
  static const FaultDescriptor& descriptor();
};
struct CameraRandomDrop {
  double probability = 0.0;  ///< per frame [0, 1]
  bool independent = false;  ///< draw each camera separately
  static const FaultDescriptor& descriptor();
};
struct CameraNoise {
  double sigma = 0.0;  ///< additive Gaussian std [grey levels]
  static const FaultDescriptor& descriptor();
};
// Beyond the paper.
struct CameraOcclusion {
  double fraction = 0.1;        ///< image area covered (0, 1]
  int blobs = 1;                ///< number of discs sharing the area
  std::string mode = "opaque";  ///< "opaque" or "blur"
  double value = 0.0;           ///< opaque grey level [0, 255]
  double blur_sigma_px = 8.0;   ///< blur mode Gaussian std [px]
  bool per_frame = false;       ///< new blob positions every frame (else fixed for the window)
  static const FaultDescriptor& descriptor();
};
/// out = gain * in + offset, saturated to 0..255.
struct CameraExposure {
  double gain = 1.0;
  double offset = 0.0;  ///< [grey levels]
  static const FaultDescriptor& descriptor();
};
struct CameraBlur {
  std::string kernel = "motion";  ///< "motion" or "defocus"
  double length_px = 9.0;         ///< motion blur length [px]
  double angle_deg = 0.0;         ///< motion direction, 0 = along +u [deg]
  double radius_px = 3.0;         ///< defocus disc radius [px]
  static const FaultDescriptor& descriptor();
};
struct CameraFreeze {
  static const FaultDescriptor& descriptor();
};
struct CameraDesync {
  int lag_frames = 1;  ///< the camera delivers the image of lag_frames earlier
  static const FaultDescriptor& descriptor();
};
struct CameraTimeOffset : TimeOffsetParams {
  static const FaultDescriptor& descriptor();
};
struct CameraJitter : JitterParams {
  static const FaultDescriptor& descriptor();
};

using CameraFaultTypes =
    TypeList<CameraDrop, CameraRandomDrop, CameraNoise, CameraOcclusion, CameraExposure, CameraBlur,
             CameraFreeze, CameraDesync, CameraTimeOffset, CameraJitter>;

}  // namespace vifault::faults
