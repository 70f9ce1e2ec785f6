#pragma once
// Stereo feature-tracking frontend: grid FAST (or Shi-Tomasi) detection, pyramidal KLT frame to
// frame on the left camera, KLT stereo matching left -> right with an epipolar and cheirality
// check against the calibrated rig, and RANSAC (fundamental matrix on undistorted normalized
// points) on the frame-to-frame tracks. Output: core's FrameObservations (distorted pixels).
// See docs/frontend.md for the behaviour on missing, black, frozen and noisy frames.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vifault/core/camera.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/measurements.hpp"

namespace vifault::vio {

/// Frontend configuration. JSON keys equal the member names; unknown keys are errors.
struct FrontendConfig {
  // Detection.
  std::string detector = "fast";  ///< "fast" or "gftt" (Shi-Tomasi)
  int max_features = 200;         ///< target number of left features per frame
  int grid_cols = 8;              ///< detection grid (new features only in cells below quota)
  int grid_rows = 5;
  int min_distance_px = 15;  ///< minimum spacing between features [px]
  int border_px = 8;         ///< no detection closer than this to the image border [px]
  int fast_threshold = 15;   ///< FAST intensity threshold [grey levels]
  double gftt_quality = 0.01;  ///< Shi-Tomasi quality level (relative to the cell's best)
  // KLT.
  int pyramid_levels = 3;  ///< levels above the base image (0 = no pyramid)
  int klt_window_px = 13;  ///< KLT window side [px]
  int klt_max_iterations = 30;
  double klt_epsilon_px = 0.01;        ///< KLT convergence threshold [px]
  double klt_min_eigen = 1e-4;         ///< reject windows with a flatter gradient than this
  double klt_fb_check_px = 0.0;        ///< forward-backward check threshold [px]; 0 = off
  /// Pyramid levels of the frame-to-frame KLT where a rotation prior predicts the tracks (what
  /// the prediction leaves is the translation's parallax); the smaller of this and
  /// pyramid_levels. Without a prior every level.
  int klt_prior_levels = 1;
  // Stereo.
  bool stereo = true;                  ///< match left features into the right image
  double stereo_epipolar_px = 2.0;     ///< epipolar distance threshold [px of cam1]
  double stereo_min_depth_m = 0.1;     ///< reject matches that triangulate nearer than this
  double stereo_fb_check_px = 0.0;     ///< right -> left back-match threshold [px]; 0 = off
  double stereo_guess_depth_m = 2.0;   ///< depth assumed for a new feature's first stereo guess
  /// Pyramid levels for the stereo KLT of a track matched in the previous frame, which starts
  /// from that frame's disparity (new features use pyramid_levels); at most pyramid_levels.
  int stereo_guided_levels = 0;
  /// Reject a stereo match whose KLT windows differ by more than this mean absolute residual
  /// [grey levels], or 3 x the two images' combined pixel noise (FrontendStats::noise_dn) where
  /// that is larger; 0 = off.
  double stereo_max_residual_dn = 20.0;
  // Outlier rejection.
  bool ransac = true;                  ///< fundamental-matrix RANSAC on frame-to-frame tracks
  double ransac_threshold_px = 1.0;    ///< RANSAC inlier threshold [px of cam0]
  double ransac_confidence = 0.99;
  // Photometric preprocessing and frame health.
  std::string equalize = "none";  ///< "none", "hist" (global) or "clahe"
  double clahe_clip_limit = 2.0;
  int clahe_tiles = 8;
  double black_max_mean = 8.0;     ///< a frame with mean intensity <= this is "black"
  double blank_max_std = 2.0;      ///< a frame with intensity std <= this is "blank" (uniform)
  int saturated_level = 250;       ///< pixels >= this count as saturated [grey levels]
  double frozen_max_abs_diff = 0;  ///< a frame this close (max |diff|) to the previous is frozen
  bool blank_as_missing = true;    ///< treat a black or blank frame like a missing one
  bool frozen_as_missing = true;   ///< treat a frozen (repeated) frame like a missing one

  /// Every problem with the values (empty if valid); cross-field checks included.
  std::vector<std::string> validate() const;
};

/// Parses `j` strictly (keys as the members; unknown keys throw InputError naming `source` and
/// the key), then validates; throws InputError naming `source` and listing every problem.
FrontendConfig parse_frontend_config(const Json& j, const std::string& source);
Json to_json(const FrontendConfig& c);
/// Throws the InputError of parse_frontend_config for a config built in code that validate()
/// finds problems with.
void require_valid(const FrontendConfig& c, const std::string& source = "frontend config");

/// What the frontend saw at one stereo frame (for the health output).
struct FrontendStats {
  TimeNs t_ns = 0;
  std::int64_t index = 0;
  // Image health, per camera (0 left, 1 right). Mean and saturation are of the raw image.
  bool missing[2] = {false, false};
  bool black[2] = {false, false};
  bool blank[2] = {false, false};              ///< uniform (black, white, grey): no texture
  bool frozen[2] = {false, false};
  double mean_intensity[2] = {0.0, 0.0};       ///< [grey levels]; 0 when missing
  double std_intensity[2] = {0.0, 0.0};        ///< [grey levels]; 0 when missing
  double saturated_fraction[2] = {0.0, 0.0};   ///< fraction of pixels >= saturated_level
  /// Pixel noise std estimated from the raw image [grey levels]: the median absolute response
  /// of the 3x3 mask [1 -2 1; -2 4 -2; 1 -2 1] (which cancels planar intensity) over every
  /// fourth pixel of every fourth row, / (0.6745 x 6). 0 when missing.
  double noise_dn[2] = {0.0, 0.0};
  /// Sharpness of the raw image's edges: mean |Laplacian| / mean |gradient| (L1) over the 10 %
  /// of the same sampled pixels with the strongest gradient. Blur lowers it; 0 when missing.
  double sharpness[2] = {0.0, 0.0};
  /// Share of a 16 x 12 grid of cells (saturated cells, mean > 247, left out) whose mean mask
  /// response is below half the image's median: smooth patches without pixel noise, such as a
  /// covering or a smear on the lens. 0 when missing.
  double smooth_cells[2] = {0.0, 0.0};
  bool used[2] = {false, false};               ///< the image was used for tracking
  // Tracking.
  int tracked = 0;            ///< left tracks continued from the reference frame
  int lost = 0;               ///< left tracks lost by KLT (incl. forward-backward, border)
  int ransac_rejected = 0;    ///< left tracks removed by RANSAC
  int new_features = 0;       ///< tracks started at this frame
  int features = 0;           ///< left features in the output
  int stereo_matched = 0;     ///< of which also observed in the right image
  int stereo_rejected = 0;    ///< stereo KLT results rejected by the residual/FB/epipolar/depth checks
};

/// Statistics of an 8-bit grey image for the fault monitors (FrontendStats::noise_dn,
/// sharpness, smooth_cells), from every fourth pixel of every fourth row; all 0 for an empty
/// image, another type or one under 3 x 3 pixels.
struct ImageStatistics {
  double noise_dn = 0.0;
  double sharpness = 0.0;
  double smooth_cells = 0.0;
};
ImageStatistics image_statistics(const cv::Mat& img);

/// The image health of the frontend's frames (FrontendStats' per-camera fields): judged per
/// camera before tracking; keeps each camera's last raw image for the frozen check.
class ImageHealth {
 public:
  explicit ImageHealth(const FrontendConfig& cfg) : cfg_(cfg) {}
  /// Camera `cam`'s image (empty: missing) into `stats`. Throws InputError for an image that
  /// is not 8-bit grey at the model's resolution.
  void judge(int cam, const cv::Mat& img, const CameraModel& m, FrontendStats& stats);

 private:
  FrontendConfig cfg_;
  cv::Mat last_raw_[2];  ///< last non-empty raw image per camera (frozen check)
};

/// CSV helpers for the health output: header (no newline) and one row with the same columns.
std::string frontend_stats_csv_header();
std::string frontend_stats_csv_row(const FrontendStats& s);

/// Rotation of camera C between two times from the body rotation: with R_Bk_Br (maps vectors
/// of the body frame at the reference time r into the body frame at time k) and T_B_C,
/// R_Ck_Cr = R_C_B * R_Bk_Br * R_B_C.
Mat3 camera_rotation_from_body(const Mat3& R_Bk_Br, const Pose& T_B_C);

/// The stereo tracker. Not thread-safe; one per image stream. Deterministic: the same frames
/// give the same output whatever cv::setNumThreads says (every KLT point is independent and
/// OpenCV's RANSAC uses a fixed seed); the tracker never changes OpenCV's global thread count.
class StereoTracker {
 public:
  /// Throws InputError if `config` is invalid or the image sizes of the calibrations are not
  /// positive.
  StereoTracker(const FrontendConfig& config, const CameraCalib& cam0, const CameraCalib& cam1);

  /// Tracks one stereo frame (CV_8UC1 images; an empty Mat means that camera's frame is
  /// missing). `R_prior` = R_C0k_C0r, the left camera's rotation from the reference frame
  /// (reference_t_ns()) to this frame, e.g. integrated from the gyro; it predicts the KLT
  /// initial guesses. Throws InputError for a non-empty image of the wrong type or size.
  FrameObservations track(const StereoFrame& frame, const std::optional<Mat3>& R_prior = {});

  /// Stats of the last track() call.
  const FrontendStats& stats() const { return stats_; }
  /// Time of the reference frame (the last frame whose left image was used); the next
  /// frame is tracked against it. Empty before the first usable left frame.
  std::optional<TimeNs> reference_t_ns() const { return ref_t_ns_; }
  const FrontendConfig& config() const { return cfg_; }
  std::uint64_t next_id() const { return next_id_; }

 private:
  struct Track {
    std::uint64_t id = 0;
    cv::Point2f uv0;        ///< left pixel in the reference frame
    bool has_uv1 = false;   ///< matched in the right image of the reference frame
    cv::Point2f uv1;        ///< right pixel in the reference frame
    /// CameraModel::unproject of uv0 when m0_state is 1 (0: not computed, -1: failed), kept
    /// so that one pixel is undistorted once for the prior, RANSAC and the stereo check.
    Vec2 m0 = Vec2::Zero();
    int m0_state = 0;
  };
  /// Track::m0 of `t`, computed on first use; false where uv0 cannot be undistorted.
  bool undistorted(Track& t) const;

  void preprocess(const cv::Mat& in, cv::Mat& out) const;
  void track_left(const std::vector<cv::Mat>& pyr, const std::optional<Mat3>& R_prior);
  void reject_ransac(std::vector<Track>& prev, std::vector<Track>& cur);
  void detect(const cv::Mat& img);
  void match_stereo(const std::vector<cv::Mat>& pyr0, const std::vector<cv::Mat>& pyr1);
  /// First right-image guess for the left ray `m0` (normalized): its point at
  /// stereo_guess_depth_m seen by cam1 where that lies in the image (else `uv` is left as
  /// given). False where no depth between infinity and stereo_min_depth_m puts the ray in
  /// cam1's image: outside the stereo overlap, as much of a canted pair's view is.
  bool stereo_guess(const Vec2& m0, Vec2& uv) const;
  /// The right pixel p1 of the left ray m0 lies on the calibrated rig's epipolar line (within
  /// stereo_epipolar_px) at an inverse depth from just beyond infinity to 1 / stereo_min_depth_m.
  bool on_rig_geometry(const Vec2& m0, const cv::Point2f& p1) const;

  FrontendConfig cfg_;
  CameraCalib cam_[2];
  Mat3 R_C1_C0_ = Mat3::Identity();
  Vec3 p_C1_C0_ = Vec3::Zero();
  Mat3 E_C1_C0_ = Mat3::Zero();  ///< essential matrix: m1^T E m0 = 0 (homogeneous normalized)

  std::vector<Track> tracks_;      ///< tracks at the reference frame, ascending id
  std::vector<cv::Mat> ref_pyr_;   ///< left pyramid of the reference frame (with derivatives)
  std::vector<cv::Mat> cur_pyr_;   ///< scratch: left pyramid of this frame (buffers reused)
  std::vector<cv::Mat> right_pyr_; ///< scratch: right pyramid of this frame
  cv::Mat eq_[2];                  ///< scratch: equalized images
  std::optional<TimeNs> ref_t_ns_;
  ImageHealth health_;             ///< the frames' image health (stats_)
  std::uint64_t next_id_ = 1;
  FrontendStats stats_;
  cv::Mat mask_;                   ///< detection mask scratch
};

}  // namespace vifault::vio
