#include <cmath>
#include <cstdio>

#include "vifault/core/config_keys.hpp"
#include "vifault/vio/frontend.hpp"

namespace vifault::vio {

namespace {

/// Every key of FrontendConfig, in the order of to_json.
const ConfigKeys<FrontendConfig>& frontend_keys() {
  using C = FrontendConfig;
  static const ConfigKeys<C> keys = [] {
    ConfigKeys<C> k;
    k.text("detector", &C::detector, {"fast", "gftt"})
        .integer("max_features", &C::max_features, Bounds::in(1, 5000))
        .integer("grid_cols", &C::grid_cols, Bounds::in(1, 64))
        .integer("grid_rows", &C::grid_rows, Bounds::in(1, 64))
        .integer("min_distance_px", &C::min_distance_px, Bounds::in(1, 200))
        .integer("border_px", &C::border_px, Bounds::in(0, 100))
        .integer("fast_threshold", &C::fast_threshold, Bounds::in(1, 254))
        .number("gftt_quality", &C::gftt_quality, Bounds::in_open(0.0, 1.0))
        .integer("pyramid_levels", &C::pyramid_levels, Bounds::in(0, 6))
        .integer("klt_window_px", &C::klt_window_px, Bounds::in(5, 61))
        .integer("klt_max_iterations", &C::klt_max_iterations, Bounds::in(1, 200))
        .number("klt_epsilon_px", &C::klt_epsilon_px, Bounds::above_to(0.0, 1.0), "px")
        .number("klt_min_eigen", &C::klt_min_eigen, Bounds::from_below(0.0, 1.0))
        .number("klt_fb_check_px", &C::klt_fb_check_px, Bounds::at_least(0.0).with_note("0 = off"),
                "px")
        .integer("klt_prior_levels", &C::klt_prior_levels, Bounds::in(0, 6))
        .flag("stereo", &C::stereo)
        .number("stereo_epipolar_px", &C::stereo_epipolar_px, Bounds::above_to(0.0, 50.0), "px")
        .number("stereo_min_depth_m", &C::stereo_min_depth_m, Bounds::positive(), "m")
        .number("stereo_fb_check_px", &C::stereo_fb_check_px,
                Bounds::at_least(0.0).with_note("0 = off"), "px")
        .number("stereo_guess_depth_m", &C::stereo_guess_depth_m, Bounds::positive(), "m")
        .integer("stereo_guided_levels", &C::stereo_guided_levels)
        .number("stereo_max_residual_dn", &C::stereo_max_residual_dn,
                Bounds::in(0.0, 255.0).with_note("0 = off"), "DN")
        .flag("ransac", &C::ransac)
        .number("ransac_threshold_px", &C::ransac_threshold_px, Bounds::above_to(0.0, 50.0), "px")
        .number("ransac_confidence", &C::ransac_confidence, Bounds::in_open(0.0, 1.0))
        .text("equalize", &C::equalize, {"none", "hist", "clahe"})
        .number("clahe_clip_limit", &C::clahe_clip_limit, Bounds::positive())
        .integer("clahe_tiles", &C::clahe_tiles, Bounds::in(1, 64))
        .number("black_max_mean", &C::black_max_mean, Bounds::from_below(0.0, 255.0), "DN")
        .integer("saturated_level", &C::saturated_level, Bounds::in(1, 255))
        .number("frozen_max_abs_diff", &C::frozen_max_abs_diff, Bounds::from_below(0.0, 255.0),
                "DN")
        .number("blank_max_std", &C::blank_max_std, Bounds::from_below(0.0, 128.0), "DN")
        .flag("blank_as_missing", &C::blank_as_missing)
        .flag("frozen_as_missing", &C::frozen_as_missing);
    return k;
  }();
  return keys;
}

}  // namespace

std::vector<std::string> FrontendConfig::validate() const {
  std::vector<std::string> p;
  frontend_keys().check(*this, p);
  if (!(stereo_guided_levels >= 0 && stereo_guided_levels <= pyramid_levels))
    p.push_back("stereo_guided_levels must be in 0 .. pyramid_levels");
  return p;
}

void require_valid(const FrontendConfig& c, const std::string& source) {
  throw_if_invalid(c.validate(), source, "frontend config");
}

FrontendConfig parse_frontend_config(const Json& j, const std::string& source) {
  JsonReader r(j, source);
  FrontendConfig c;
  frontend_keys().read(r, c);
  r.finish();
  require_valid(c, source);
  return c;
}

Json to_json(const FrontendConfig& c) {
  Json j;
  frontend_keys().write(c, j);
  return j;
}

std::string frontend_stats_csv_header() {
  return "t_ns,index,missing0,missing1,black0,black1,blank0,blank1,frozen0,frozen1,mean0,"
         "mean1,std0,std1,saturated0,saturated1,used0,used1,tracked,lost,ransac_rejected,new_features,features,"
         "stereo_matched,stereo_rejected,noise0,noise1,sharpness0,sharpness1,"
         "smooth_cells0,smooth_cells1";
}

std::string frontend_stats_csv_row(const FrontendStats& s) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "%lld,%lld,%d,%d,%d,%d,%d,%d,%d,%d,%.3f,%.3f,%.3f,%.3f,%.6f,%.6f,%d,%d,%d,%d,%d,%d,%d,%d,%d,%.3f,%.3f,%.4f,%.4f,%.4f,%.4f",
                static_cast<long long>(s.t_ns), static_cast<long long>(s.index),
                int(s.missing[0]), int(s.missing[1]), int(s.black[0]), int(s.black[1]),
                int(s.blank[0]), int(s.blank[1]),
                int(s.frozen[0]), int(s.frozen[1]), s.mean_intensity[0], s.mean_intensity[1],
                s.std_intensity[0], s.std_intensity[1],
                s.saturated_fraction[0], s.saturated_fraction[1], int(s.used[0]),
                int(s.used[1]), s.tracked, s.lost, s.ransac_rejected, s.new_features, s.features,
                s.stereo_matched, s.stereo_rejected, s.noise_dn[0], s.noise_dn[1],
                s.sharpness[0], s.sharpness[1], s.smooth_cells[0], s.smooth_cells[1]);
  return buf;
}

}  // namespace vifault::vio
