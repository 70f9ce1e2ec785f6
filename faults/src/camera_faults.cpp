// The camera fault types (docs/faults.md): one descriptor each.
#include "vifault/faults/camera_faults.hpp"

#include <algorithm>

#include "fault_descriptor.hpp"
#include "image_ops.hpp"

namespace vifault::faults {

namespace {

constexpr std::int64_t kStaticIndex = -1;  ///< "index" of draws made once per fault window

std::string drop(CameraImage& c) {
  c.image = cv::Mat();
  return "dropped";
}

/// Desync: keeps the frames from lag_frames before frame i on.
void remember_recent(CameraFaultState& st, std::int64_t i, const cv::Mat& im, int lag_frames) {
  st.history.emplace_back(i, im);
  while (!st.history.empty() && st.history.front().first < i - lag_frames)
    st.history.erase(st.history.begin());
}

}  // namespace

const FaultDescriptor& CameraDrop::descriptor() {
  static const FaultDescriptor d = describe<CameraDrop>({
      .name = "camera_drop",
      .keys = {"streams"},
      .apply_camera = [](const CameraDrop&, CameraImage& c) { return drop(c); },
  });
  return d;
}

const FaultDescriptor& CameraRandomDrop::descriptor() {
  static const FaultDescriptor d = describe<CameraRandomDrop>({
      .name = "camera_random_drop",
      .keys = {"streams", "probability", "independent"},
      .parse =
          [](JsonReader& r, Problems& p, const FaultSpec&, CameraRandomDrop& f) {
            p.run([&] {
              require(r, "probability", "the drop probability per frame in [0, 1]");
              r.get_in("probability", f.probability, 0.0, 1.0);
            });
            p.run([&] { r.get("independent", f.independent); });
          },
      .to_json =
          [](const CameraRandomDrop& f, Json& o) {
            o["probability"] = f.probability;
            o["independent"] = f.independent;
          },
      // The stereo pair draws once per frame (the fault's key) unless `independent`.
      .apply_camera = [](const CameraRandomDrop& f, CameraImage& c) -> std::string {
        Rng rng = indexed_rng(f.independent ? c.camera_key : c.key, c.index);
        return rng.bernoulli(f.probability) ? drop(c) : "";
      },
  });
  return d;
}

const FaultDescriptor& CameraNoise::descriptor() {
  static const FaultDescriptor d = describe<CameraNoise>({
      .name = "camera_noise",
      .pixel = true,
      .keys = {"streams", "sigma"},
      .parse =
          [](JsonReader& r, Problems& p, const FaultSpec&, CameraNoise& f) {
            p.run([&] {
              require(r, "sigma", "the noise std in grey levels (>= 0)");
              r.get("sigma", f.sigma);
              if (f.sigma < 0.0)
                r.fail("sigma", "negative sigma " + std::to_string(f.sigma) + ", expected >= 0");
            });
          },
      .to_json = [](const CameraNoise& f, Json& o) { o["sigma"] = f.sigma; },
      .apply_camera = [](const CameraNoise& f, CameraImage& c) -> std::string {
        if (c.pixels) {
          Rng rng = indexed_rng(c.camera_key, c.index);
          c.image = detail::add_gaussian_noise(c.image, f.sigma, rng);
        }
        return "noise";
      },
  });
  return d;
}

const FaultDescriptor& CameraOcclusion::descriptor() {
  static const FaultDescriptor d = describe<CameraOcclusion>({
      .name = "camera_occlusion",
      .pixel = true,
      .keys = {"streams", "fraction", "blobs", "mode", "value", "blur_sigma_px", "per_frame"},
      .parse =
          [](JsonReader& r, Problems& p, const FaultSpec&, CameraOcclusion& f) {
            p.run([&] {
              r.get("fraction", f.fraction);
              if (!(f.fraction > 0.0 && f.fraction <= 1.0))
                r.fail("fraction", "expected 0 < fraction <= 1");
            });
            p.run([&] { r.get_in("blobs", f.blobs, 1, 1000); });
            p.run([&] { r.get_enum("mode", f.mode, {"opaque", "blur"}); });
            p.run([&] { r.get_in("value", f.value, 0.0, 255.0); });
            p.run([&] {
              r.get("blur_sigma_px", f.blur_sigma_px);
              if (!(f.blur_sigma_px > 0.0)) r.fail("blur_sigma_px", "expected > 0");
            });
            p.run([&] { r.get("per_frame", f.per_frame); });
          },
      .to_json =
          [](const CameraOcclusion& f, Json& o) {
            o["fraction"] = f.fraction;
            o["blobs"] = f.blobs;
            o["mode"] = f.mode;
            o["value"] = f.value;
            o["blur_sigma_px"] = f.blur_sigma_px;
            o["per_frame"] = f.per_frame;
          },
      // The mask is drawn once for the window (state.held) unless per_frame.
      .apply_camera = [](const CameraOcclusion& f, CameraImage& c) -> std::string {
        if (c.pixels) {
          cv::Mat& mask = c.state.held;
          if (f.per_frame || mask.empty() || mask.size() != c.image.size()) {
            Rng rng = indexed_rng(c.camera_key, f.per_frame ? c.index : kStaticIndex);
            mask = detail::occlusion_mask(c.image.cols, c.image.rows, f.fraction, f.blobs, rng);
          }
          c.image =
              detail::apply_occlusion(c.image, mask, f.mode == "opaque", f.value, f.blur_sigma_px);
        }
        return "occluded";
      },
  });
  return d;
}

const FaultDescriptor& CameraExposure::descriptor() {
  static const FaultDescriptor d = describe<CameraExposure>({
      .name = "camera_exposure",
      .pixel = true,
      .keys = {"streams", "gain", "offset"},
      .parse =
          [](JsonReader& r, Problems& p, const FaultSpec&, CameraExposure& f) {
            p.run([&] {
              if (!r.has("gain") && !r.has("offset")) r.fail("gain", "give 'gain' and/or 'offset'");
              r.get("gain", f.gain);
              if (f.gain < 0.0) r.fail("gain", "expected >= 0");
            });
            p.run([&] { r.get_in("offset", f.offset, -255.0, 255.0); });
          },
      .to_json =
          [](const CameraExposure& f, Json& o) {
            o["gain"] = f.gain;
            o["offset"] = f.offset;
          },
      .apply_camera = [](const CameraExposure& f, CameraImage& c) -> std::string {
        if (c.pixels) c.image = detail::apply_exposure(c.image, f.gain, f.offset);
        return "exposure";
      },
  });
  return d;
}

const FaultDescriptor& CameraBlur::descriptor() {
  static const FaultDescriptor d = describe<CameraBlur>({
      .name = "camera_blur",
      .pixel = true,
      .keys = {"streams", "kernel", "length_px", "angle_deg", "radius_px"},
      .parse =
          [](JsonReader& r, Problems& p, const FaultSpec&, CameraBlur& f) {
            p.run([&] { r.get_enum("kernel", f.kernel, {"motion", "defocus"}); });
            p.run([&] { r.get_in("length_px", f.length_px, 1.0, 201.0); });
            p.run([&] { r.get("angle_deg", f.angle_deg); });
            p.run([&] { r.get_in("radius_px", f.radius_px, 0.5, 100.0); });
          },
      .to_json =
          [](const CameraBlur& f, Json& o) {
            o["kernel"] = f.kernel;
            o["length_px"] = f.length_px;
            o["angle_deg"] = f.angle_deg;
            o["radius_px"] = f.radius_px;
          },
      // The kernel is built once (state.held).
      .apply_camera = [](const CameraBlur& f, CameraImage& c) -> std::string {
        if (c.pixels) {
          cv::Mat& kernel = c.state.held;
          if (kernel.empty())
            kernel = f.kernel == "motion" ? detail::motion_kernel(f.length_px, f.angle_deg)
                                          : detail::defocus_kernel(f.radius_px);
          c.image = detail::convolve(c.image, kernel);
        }
        return "blurred";
      },
  });
  return d;
}

const FaultDescriptor& CameraFreeze::descriptor() {
  static const FaultDescriptor d = describe<CameraFreeze>({
      .name = "camera_freeze",
      .pixel = true,
      .keys = {"streams"},
      .remember =
          [](const CameraFreeze&, CameraFaultState& st, std::int64_t, const cv::Mat& im) {
            st.held = im;
            st.has_held = true;
          },
      .apply_camera = [](const CameraFreeze&, CameraImage& c) -> std::string {
        if (!c.state.has_held) {  // nothing before the window: the first frame in it is held
          c.state.held = c.image;
          c.state.has_held = true;
          return "";
        }
        c.image = c.state.held;
        return "frozen";
      },
  });
  return d;
}

const FaultDescriptor& CameraDesync::descriptor() {
  static const FaultDescriptor d = describe<CameraDesync>({
      .name = "camera_desync",
      .pixel = true,
      .keys = {"streams", "lag_frames"},
      .parse =
          [](JsonReader& r, Problems& p, const FaultSpec& s, CameraDesync& f) {
            p.run([&] {
              if (s.cam0 == s.cam1)
                r.fail("streams",
                       "camera_desync delays exactly one camera: give [\"cam0\"] or [\"cam1\"]");
            });
            p.run([&] { r.get_in("lag_frames", f.lag_frames, 1, 1000); });
          },
      .to_json = [](const CameraDesync& f, Json& o) { o["lag_frames"] = f.lag_frames; },
      .remember = [](const CameraDesync& f, CameraFaultState& st, std::int64_t i,
                     const cv::Mat& im) { remember_recent(st, i, im, f.lag_frames); },
      .apply_camera = [](const CameraDesync& f, CameraImage& c) -> std::string {
        auto& h = c.state.history;
        remember_recent(c.state, c.index, c.image, f.lag_frames);
        const auto it = std::find_if(
            h.begin(), h.end(), [&](const auto& e) { return e.first == c.index - f.lag_frames; });
        if (it == h.end()) {
          c.image = cv::Mat();
          return "dropped_no_delayed_frame";
        }
        c.image = it->second;
        return "delayed_frames=" + std::to_string(f.lag_frames);
      },
  });
  return d;
}

const FaultDescriptor& CameraTimeOffset::descriptor() {
  static const FaultDescriptor d = describe<CameraTimeOffset>({
      .name = "camera_time_offset",
      .keys = {"offset_s"},
      .parse = [](JsonReader& r, Problems& p, const FaultSpec&,
                  CameraTimeOffset& f) { parse_time_offset(r, p, f.offset_s); },
      .to_json = [](const CameraTimeOffset& f, Json& o) { o["offset_s"] = f.offset_s; },
      .time_shift = [](const CameraTimeOffset& f, std::uint64_t, std::int64_t,
                       const std::vector<TimeNs>&) { return s_to_ns(f.offset_s); },
  });
  return d;
}

const FaultDescriptor& CameraJitter::descriptor() {
  static const FaultDescriptor d = describe<CameraJitter>({
      .name = "camera_jitter",
      .keys = {"sigma_s"},
      .parse = [](JsonReader& r, Problems& p, const FaultSpec&,
                  CameraJitter& f) { parse_jitter(r, p, f.sigma_s); },
      .to_json = [](const CameraJitter& f, Json& o) { o["sigma_s"] = f.sigma_s; },
      .time_shift =
          [](const CameraJitter& f, std::uint64_t key, std::int64_t i,
             const std::vector<TimeNs>& t) {
            Rng rng = indexed_rng(key, i);
            return jitter_ns(rng, f.sigma_s, neighbour_gap(t, static_cast<std::size_t>(i)));
          },
  });
  return d;
}

}  // namespace vifault::faults
