#pragma once
// What the camera and IMU fault parameters share: the parameters of the time faults, and the
// type lists that camera_faults.hpp and imu_faults.hpp fill and plan.hpp turns into a variant.
#include <variant>

namespace vifault::faults {

struct FaultDescriptor;

/// camera_time_offset, imu_time_offset.
struct TimeOffsetParams {
  double offset_s = 0.0;  ///< added to the time stamps [s]
};
/// camera_jitter, imu_jitter.
struct JitterParams {
  double sigma_s = 0.0;  ///< time stamp noise std [s]
};

template <class... T>
struct TypeList {};

template <class A, class B>
struct JoinTypes;
template <class... A, class... B>
struct JoinTypes<TypeList<A...>, TypeList<B...>> {
  using type = TypeList<A..., B...>;
};

template <class L>
struct VariantOf;
template <class... T>
struct VariantOf<TypeList<T...>> {
  using type = std::variant<T...>;
};

}  // namespace vifault::faults
