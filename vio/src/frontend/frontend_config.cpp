#include <cmath>
#include <cstdio>

#include "vifault/core/error.hpp"
#include "vifault/vio/frontend.hpp"

namespace vifault::vio {

std::vector<std::string> FrontendConfig::validate() const {
  std::vector<std::string> p;
  auto need = [&p](bool ok, const std::string& what) {
    if (!ok) p.push_back(what);
  };
  need(detector == "fast" || detector == "gftt", "detector must be 'fast' or 'gftt'");
  need(max_features >= 1 && max_features <= 5000, "max_features must be in 1 .. 5000");
  need(grid_cols >= 1 && grid_cols <= 64, "grid_cols must be in 1 .. 64");
  need(grid_rows >= 1 && grid_rows <= 64, "grid_rows must be in 1 .. 64");
  need(min_distance_px >= 1 && min_distance_px <= 200, "min_distance_px must be in 1 .. 200");
  need(border_px >= 0 && border_px <= 100, "border_px must be in 0 .. 100");
  need(fast_threshold >= 1 && fast_threshold <= 254, "fast_threshold must be in 1 .. 254");
  need(gftt_quality > 0.0 && gftt_quality < 1.0, "gftt_quality must be in (0, 1)");
  need(pyramid_levels >= 0 && pyramid_levels <= 6, "pyramid_levels must be in 0 .. 6");
  need(klt_window_px >= 5 && klt_window_px <= 61, "klt_window_px must be in 5 .. 61");
  need(klt_max_iterations >= 1 && klt_max_iterations <= 200,
       "klt_max_iterations must be in 1 .. 200");
  need(klt_epsilon_px > 0.0 && klt_epsilon_px <= 1.0, "klt_epsilon_px must be in (0, 1]");
  need(klt_min_eigen >= 0.0 && klt_min_eigen < 1.0, "klt_min_eigen must be in [0, 1)");
  need(klt_fb_check_px >= 0.0, "klt_fb_check_px must be >= 0 (0 = off)");
  need(klt_prior_levels >= 0 && klt_prior_levels <= 6, "klt_prior_levels must be in 0 .. 6");
  need(stereo_epipolar_px > 0.0 && stereo_epipolar_px <= 50.0,
       "stereo_epipolar_px must be in (0, 50]");
  need(stereo_min_depth_m > 0.0, "stereo_min_depth_m must be > 0");
  need(stereo_fb_check_px >= 0.0, "stereo_fb_check_px must be >= 0 (0 = off)");
  need(stereo_guess_depth_m > 0.0, "stereo_guess_depth_m must be > 0");
  need(stereo_guided_levels >= 0 && stereo_guided_levels <= pyramid_levels,
       "stereo_guided_levels must be in 0 .. pyramid_levels");
  need(stereo_max_residual_dn >= 0.0 && stereo_max_residual_dn <= 255.0,
       "stereo_max_residual_dn must be in [0, 255] (0 = off)");
  need(ransac_threshold_px > 0.0 && ransac_threshold_px <= 50.0,
       "ransac_threshold_px must be in (0, 50]");
  need(ransac_confidence > 0.0 && ransac_confidence < 1.0, "ransac_confidence must be in (0, 1)");
  need(equalize == "none" || equalize == "hist" || equalize == "clahe",
       "equalize must be 'none', 'hist' or 'clahe'");
  need(clahe_clip_limit > 0.0, "clahe_clip_limit must be > 0");
  need(clahe_tiles >= 1 && clahe_tiles <= 64, "clahe_tiles must be in 1 .. 64");
  need(black_max_mean >= 0.0 && black_max_mean < 255.0, "black_max_mean must be in [0, 255)");
  need(blank_max_std >= 0.0 && blank_max_std < 128.0, "blank_max_std must be in [0, 128)");
  need(saturated_level >= 1 && saturated_level <= 255, "saturated_level must be in 1 .. 255");
  need(frozen_max_abs_diff >= 0.0 && frozen_max_abs_diff < 255.0,
       "frozen_max_abs_diff must be in [0, 255)");
  return p;
}

void require_valid(const FrontendConfig& c, const std::string& source) {
  const auto p = c.validate();
  if (p.empty()) return;
  std::string msg = source + ": invalid frontend config:";
  for (const auto& s : p) msg += "\n  " + s;
  throw InputError(msg);
}

FrontendConfig parse_frontend_config(const Json& j, const std::string& source) {
  JsonReader r(j, source);
  FrontendConfig c;
  r.get_enum("detector", c.detector, {"fast", "gftt"});
  r.get_in("max_features", c.max_features, 1, 5000);
  r.get_in("grid_cols", c.grid_cols, 1, 64);
  r.get_in("grid_rows", c.grid_rows, 1, 64);
  r.get_in("min_distance_px", c.min_distance_px, 1, 200);
  r.get_in("border_px", c.border_px, 0, 100);
  r.get_in("fast_threshold", c.fast_threshold, 1, 254);
  r.get("gftt_quality", c.gftt_quality);
  r.get_in("pyramid_levels", c.pyramid_levels, 0, 6);
  r.get_in("klt_window_px", c.klt_window_px, 5, 61);
  r.get_in("klt_max_iterations", c.klt_max_iterations, 1, 200);
  r.get("klt_epsilon_px", c.klt_epsilon_px);
  r.get("klt_min_eigen", c.klt_min_eigen);
  r.get("klt_fb_check_px", c.klt_fb_check_px);
  r.get_in("klt_prior_levels", c.klt_prior_levels, 0, 6);
  r.get("stereo", c.stereo);
  r.get("stereo_epipolar_px", c.stereo_epipolar_px);
  r.get("stereo_min_depth_m", c.stereo_min_depth_m);
  r.get("stereo_fb_check_px", c.stereo_fb_check_px);
  r.get("stereo_guess_depth_m", c.stereo_guess_depth_m);
  r.get("stereo_guided_levels", c.stereo_guided_levels);
  r.get("stereo_max_residual_dn", c.stereo_max_residual_dn);
  r.get("ransac", c.ransac);
  r.get("ransac_threshold_px", c.ransac_threshold_px);
  r.get("ransac_confidence", c.ransac_confidence);
  r.get_enum("equalize", c.equalize, {"none", "hist", "clahe"});
  r.get("clahe_clip_limit", c.clahe_clip_limit);
  r.get_in("clahe_tiles", c.clahe_tiles, 1, 64);
  r.get("black_max_mean", c.black_max_mean);
  r.get_in("saturated_level", c.saturated_level, 1, 255);
  r.get("frozen_max_abs_diff", c.frozen_max_abs_diff);
  r.get("blank_max_std", c.blank_max_std);
  r.get("blank_as_missing", c.blank_as_missing);
  r.get("frozen_as_missing", c.frozen_as_missing);
  r.finish();
  require_valid(c, source);
  return c;
}

Json to_json(const FrontendConfig& c) {
  Json j;
  j["detector"] = c.detector;
  j["max_features"] = c.max_features;
  j["grid_cols"] = c.grid_cols;
  j["grid_rows"] = c.grid_rows;
  j["min_distance_px"] = c.min_distance_px;
  j["border_px"] = c.border_px;
  j["fast_threshold"] = c.fast_threshold;
  j["gftt_quality"] = c.gftt_quality;
  j["pyramid_levels"] = c.pyramid_levels;
  j["klt_window_px"] = c.klt_window_px;
  j["klt_max_iterations"] = c.klt_max_iterations;
  j["klt_epsilon_px"] = c.klt_epsilon_px;
  j["klt_min_eigen"] = c.klt_min_eigen;
  j["klt_fb_check_px"] = c.klt_fb_check_px;
  j["klt_prior_levels"] = c.klt_prior_levels;
  j["stereo"] = c.stereo;
  j["stereo_epipolar_px"] = c.stereo_epipolar_px;
  j["stereo_min_depth_m"] = c.stereo_min_depth_m;
  j["stereo_fb_check_px"] = c.stereo_fb_check_px;
  j["stereo_guess_depth_m"] = c.stereo_guess_depth_m;
  j["stereo_guided_levels"] = c.stereo_guided_levels;
  j["stereo_max_residual_dn"] = c.stereo_max_residual_dn;
  j["ransac"] = c.ransac;
  j["ransac_threshold_px"] = c.ransac_threshold_px;
  j["ransac_confidence"] = c.ransac_confidence;
  j["equalize"] = c.equalize;
  j["clahe_clip_limit"] = c.clahe_clip_limit;
  j["clahe_tiles"] = c.clahe_tiles;
  j["black_max_mean"] = c.black_max_mean;
  j["saturated_level"] = c.saturated_level;
  j["frozen_max_abs_diff"] = c.frozen_max_abs_diff;
  j["blank_max_std"] = c.blank_max_std;
  j["blank_as_missing"] = c.blank_as_missing;
  j["frozen_as_missing"] = c.frozen_as_missing;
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
