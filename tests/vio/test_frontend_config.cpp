#include <doctest/doctest.h>

#include <algorithm>

#include <string>

#include "vifault/core/error.hpp"
#include "vifault/vio/frontend.hpp"

using namespace vifault;
using vifault::vio::FrontendConfig;

TEST_CASE("frontend config: defaults are valid and round-trip through JSON") {
  const FrontendConfig d;
  CHECK(d.validate().empty());
  const Json j = vio::to_json(d);
  const FrontendConfig c = vio::parse_frontend_config(j, "t.json");
  CHECK(vio::to_json(c) == j);
  CHECK(c.max_features == 200);
  CHECK(c.pyramid_levels == 3);
}

TEST_CASE("frontend config: strict parsing names the key") {
  auto parse = [](const std::string& text) {
    return vio::parse_frontend_config(parse_json_text(text, "f.json"), "f.json");
  };
  CHECK(parse(R"({"max_features": 150, "equalize": "clahe"})").max_features == 150);
  auto msg = [&](const std::string& text) {
    try {
      parse(text);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(msg(R"({"max_feature": 150})").find("max_feature") != std::string::npos);
  CHECK(msg(R"({"max_features": 0})").find("max_features") != std::string::npos);
  CHECK(msg(R"({"detector": "orb"})").find("detector") != std::string::npos);
  CHECK(msg(R"({"equalize": "gamma"})").find("equalize") != std::string::npos);
  const std::string m = msg(R"({"ransac_threshold_px": -1, "stereo_min_depth_m": 0})");
  CHECK(m.find("f.json") != std::string::npos);
  CHECK(m.find("ransac_threshold_px") != std::string::npos);
  CHECK(m.find("stereo_min_depth_m") != std::string::npos);
  // The short stereo search may not reach above the pyramid.
  CHECK(msg(R"({"pyramid_levels": 2, "stereo_guided_levels": 3})").find("stereo_guided_levels") !=
        std::string::npos);
  CHECK(msg(R"({"pyramid_levels": 2, "stereo_guided_levels": 2})").empty());
  CHECK(msg(R"({"stereo_max_residual_dn": -1})").find("stereo_max_residual_dn") !=
        std::string::npos);
  CHECK(msg(R"({"klt_prior_levels": 7})").find("klt_prior_levels") != std::string::npos);
  // Above pyramid_levels it is capped there, not an error.
  CHECK(msg(R"({"pyramid_levels": 0, "klt_prior_levels": 1})").empty());
}

TEST_CASE("frontend config: the tracker refuses an invalid config") {
  FrontendConfig c;
  c.klt_window_px = 2;
  CHECK_THROWS_AS(vio::StereoTracker(c, euroc_cam0(), euroc_cam1()), InputError);
}

TEST_CASE("frontend stats CSV row has the header's columns") {
  const std::string h = vio::frontend_stats_csv_header();
  const std::string r = vio::frontend_stats_csv_row(vio::FrontendStats{});
  auto commas = [](const std::string& s) { return std::count(s.begin(), s.end(), ','); };
  CHECK(commas(h) == commas(r));
}

TEST_CASE("camera_rotation_from_body conjugates by the extrinsic rotation") {
  const CameraCalib c0 = euroc_cam0();
  const Mat3 R_B = so3_exp(Vec3(0.1, -0.2, 0.3));
  const Mat3 R_C = vio::camera_rotation_from_body(R_B, c0.T_B_C);
  // A direction fixed in the world: seen in C at r and k it must rotate by R_C.
  const Vec3 d_Br(0.3, 0.5, -0.8);
  const Vec3 d_Cr = c0.T_B_C.R().transpose() * d_Br;
  const Vec3 d_Ck = c0.T_B_C.R().transpose() * (R_B * d_Br);
  CHECK((R_C * d_Cr - d_Ck).norm() < 1e-12);
}
