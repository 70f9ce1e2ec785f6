#pragma once
// The parameters of the IMU fault types, one struct per type (docs/faults.md lists their keys).
// Each type's descriptor (name, keys, parsing, effective-plan JSON, effect) is defined in
// faults/src/imu_faults.cpp; ImuFaultTypes fixes the order of the types.
#include "vifault/core/lie.hpp"
#include "vifault/faults/fault_params.hpp"

namespace vifault::faults {

/// The `sensors` key: which of the gyroscope and the accelerometer the fault acts on.
struct ImuSensors {
  bool gyro = true;
  bool accel = true;
};

// From the paper.
/// imu_noise: extra white noise, total per-sample std = factor x nominal (vifault::ImuNoise is
/// the nominal noise model).
struct ImuNoiseFault {
  double factor = 1.0;  ///< total std / nominal std (>= 1)
  ImuSensors sensors;
  static const FaultDescriptor& descriptor();
};
struct ImuScale {
  double factor = 1.0;  ///< gain on the measurements
  ImuSensors sensors;
  static const FaultDescriptor& descriptor();
};
struct ImuDropout {
  static const FaultDescriptor& descriptor();
};
struct ImuBiasDrift {
  Vec3 gyro_rate = Vec3::Zero();   ///< [rad/s^2]
  Vec3 accel_rate = Vec3::Zero();  ///< [m/s^3]
  static const FaultDescriptor& descriptor();
};
// Beyond the paper.
struct ImuSaturation {
  double gyro_limit = 0.0;   ///< |omega| clipped per axis [rad/s]; 0 = off
  double accel_limit = 0.0;  ///< |a| clipped per axis [m/s^2]; 0 = off
  static const FaultDescriptor& descriptor();
};
struct ImuSpike {
  double probability = 0.0;      ///< per sample [0, 1]
  double gyro_magnitude = 0.0;   ///< outlier size [rad/s]
  double accel_magnitude = 0.0;  ///< outlier size [m/s^2]
  static const FaultDescriptor& descriptor();
};
struct ImuFreeze {
  ImuSensors sensors;
  static const FaultDescriptor& descriptor();
};
struct ImuBiasStep {
  Vec3 gyro_offset = Vec3::Zero();   ///< [rad/s]
  Vec3 accel_offset = Vec3::Zero();  ///< [m/s^2]
  static const FaultDescriptor& descriptor();
};
struct ImuTimeOffset : TimeOffsetParams {
  static const FaultDescriptor& descriptor();
};
struct ImuJitter : JitterParams {
  static const FaultDescriptor& descriptor();
};

using ImuFaultTypes = TypeList<ImuNoiseFault, ImuScale, ImuDropout, ImuBiasDrift, ImuSaturation,
                               ImuSpike, ImuFreeze, ImuBiasStep, ImuTimeOffset, ImuJitter>;

}  // namespace vifault::faults
