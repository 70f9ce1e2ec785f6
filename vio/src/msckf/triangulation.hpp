#pragma once
// Multi-view triangulation of a feature from the window's clone poses: linear initial guess
// from the bearings, then Levenberg-Marquardt on the inverse depth in the first observing
// camera. Every constant of the solver is named in TriangulationOptions.
#include <vector>

#include "feature_model.hpp"
#include "vifault/vio/config.hpp"

namespace vifault::vio {

struct TriangulationOptions {
  // From the filter's config (triangulation_options()).
  int iterations = 8;          ///< Levenberg-Marquardt iterations at most
  double min_depth_m = 0.2;    ///< a point nearer to any observing camera is refused [m]
  double max_depth_m = 60.0;   ///< a point farther from the anchor camera is refused [m]
  double max_condition = 1e5;  ///< largest condition number of the linear system [-]

  // Levenberg-Marquardt on (alpha, beta, rho) = (x / z, y / z, 1 / z) in the anchor camera; the
  // cost is the sum of squared normalized-coordinate residuals (unitless, 1 ~ 45 deg).
  double initial_lambda = 1e-6;   ///< damping of the first step, relative to the diagonal [-]
  double min_lambda = 1e-9;       ///< damping never drops below this after an accepted step [-]
  double lambda_decrease = 0.1;   ///< damping factor after an accepted step [-]
  double lambda_increase = 10.0;  ///< damping factor after a rejected step [-]
  double max_lambda = 1e6;        ///< above this damping the solver gives up improving [-]
  /// Converged when the step is below this fraction of (1 + |x|) [-] ...
  double relative_step_tolerance = 1e-10;
  /// ... or the cost decreased by less than this [normalized coordinates^2].
  double cost_decrease_tolerance = 1e-14;
  /// Cost of a candidate that puts the point behind an observing camera (always rejected).
  double behind_camera_cost = 1e30;
};

/// The options of the filter's config.
TriangulationOptions triangulation_options(const MsckfConfig& cfg);

enum class TriangulationStatus { kOk, kTooFewViews, kIllConditioned, kBadDepth, kLargeError };

/// Triangulates the feature seen in `obs` (normalized coordinates) from the clone poses (the
/// current estimates) into p_W.
TriangulationStatus triangulate(const std::vector<Clone>& clones, const Rig& rig,
                                const std::vector<WindowObservation>& obs,
                                const TriangulationOptions& opt, Vec3& p_W);

}  // namespace vifault::vio
