#include "vifault/faults/faulted_sequence.hpp"

#include <map>

#include <opencv2/imgcodecs.hpp>

#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/faults/injector.hpp"

namespace fs = std::filesystem;

namespace vifault::faults {

namespace {

void link_or_copy(const fs::path& src, const fs::path& dst) {
  std::error_code ec;
  fs::create_hard_link(src, dst, ec);
  if (ec) {
    std::error_code ec2;
    fs::copy_file(src, dst, fs::copy_options::overwrite_existing, ec2);
    if (ec2)
      throw RuntimeFailure("cannot copy " + src.string() + " to " + dst.string() + ": " +
                           ec2.message());
  }
}

// Copies a folder tree, hard-linking files where the file system allows.
void link_tree(const fs::path& src, const fs::path& dst) {
  fs::create_directories(dst);
  for (const auto& e : fs::recursive_directory_iterator(src)) {
    const fs::path rel = fs::relative(e.path(), src);
    if (e.is_directory()) {
      fs::create_directories(dst / rel);
    } else if (e.is_regular_file()) {
      fs::create_directories((dst / rel).parent_path());
      link_or_copy(e.path(), dst / rel);
    }
  }
}

void write_png(const fs::path& file, const cv::Mat& img) {
  if (!cv::imwrite(file.string(), img, {cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_RLE}))
    throw RuntimeFailure(file.string() + ": cannot write PNG");
}

/// Every frame through the injector into mav/cam0|cam1/data, the timestamps and file names into
/// cams (the faulted streams). Frames no pixel fault touches are checked but not kept: they go
/// through the injector as 1x1 placeholders (one per frame and camera, kept alive so that their
/// addresses stay distinct), and whatever placeholder comes out (the frame itself, or a held or
/// delayed earlier one) is a link to that frame's file. Only changed images are encoded.
void write_frames(const Sequence& seq, FaultInjector& inj, const fs::path& mav, bool images,
                  CameraStream* cams[2]) {
  const std::size_t n = seq.cam0.t_ns.size();
  std::vector<cv::Mat> placeholders;
  placeholders.reserve(2 * n);
  std::map<const uchar*, fs::path> source_of;  // an unchanged image's data -> its file
  for (std::size_t i = 0; i < n; ++i) {
    StereoFrame f;
    f.index = static_cast<std::int64_t>(i);
    f.t_ns = seq.cam0.t_ns[i];
    const bool pixels = images && inj.needs_pixels(f.index);
    cv::Mat in[2];
    for (int c = 0; c < 2; ++c) {
      if (pixels) {
        in[c] = seq.load_image(c, i);
      } else {
        // Still read (as every image the VIOs will read must be a valid one, and a damaged file
        // is an error naming it), but not kept.
        if (images) (void)seq.load_image(c, i);
        placeholders.emplace_back(1, 1, CV_8UC1, cv::Scalar(0));
        in[c] = placeholders.back();
      }
      if (images) source_of[in[c].data] = seq.image_path(c, i);
    }
    f.left = in[0];
    f.right = in[1];
    inj.apply_frame(f, pixels);
    const cv::Mat* outm[2] = {&f.left, &f.right};
    for (int c = 0; c < 2; ++c) {
      if (outm[c]->empty()) continue;
      const CameraStream& src = c == 0 ? seq.cam0 : seq.cam1;
      const bool same_time = f.t_ns == seq.cam0.t_ns[i];
      const std::string name =
          same_time ? src.filenames[i]
                    : std::to_string(camera_stamp_ns(src.calib, f.t_ns)) + ".png";
      cams[c]->t_ns.push_back(f.t_ns);
      cams[c]->filenames.push_back(name);
      if (!images) continue;
      const fs::path dst = mav / (c == 0 ? "cam0" : "cam1") / "data" / name;
      const auto it = source_of.find(outm[c]->data);
      if (it != source_of.end()) {
        link_or_copy(it->second, dst);
      } else {
        write_png(dst, *outm[c]);
      }
    }
    // Decoded images are only remembered by the injector as long as it needs them.
    if (pixels)
      for (int c = 0; c < 2; ++c) source_of.erase(in[c].data);
  }
}

/// The CSVs and, for an in-memory sequence, the sensor files and ground truth; from a folder,
/// its sensor files and everything else in mav0/ (ground truth, depth, Leica, ...) unchanged.
void write_sequence_files(const Sequence& seq, const Sequence& faulted, const fs::path& out,
                          const fs::path& mav) {
  Sequence meta = faulted;
  if (!seq.root.empty()) meta.groundtruth.clear();
  write_euroc_metadata(out, meta);
  if (seq.root.empty()) return;
  const fs::path in_mav = seq.root / "mav0";
  for (const char* f : {"cam0/sensor.yaml", "cam1/sensor.yaml", "imu0/sensor.yaml", "body.yaml"}) {
    if (!fs::exists(in_mav / f)) continue;
    fs::remove(mav / f);
    fs::copy_file(in_mav / f, mav / f);
  }
  for (const auto& e : fs::directory_iterator(in_mav)) {
    const std::string name = e.path().filename().string();
    if (!e.is_directory() || name == "cam0" || name == "cam1" || name == "imu0") continue;
    fs::remove_all(mav / name);
    link_tree(e.path(), mav / name);
  }
  const fs::path gt = mav / "state_groundtruth_estimate0";
  std::error_code ec;
  if (seq.groundtruth.empty() && fs::is_empty(gt, ec)) fs::remove(gt);
}

/// vifault.json (the source's, with the fault injection recorded), the plan, the event log and
/// the summary.
Json write_fault_records(const Sequence& seq, const FaultPlan& plan, const FaultInjector& inj,
                         const fs::path& out) {
  Json vj = Json::object();
  if (!seq.root.empty() && fs::exists(seq.root / "vifault.json")) {
    vj = load_json_file(seq.root / "vifault.json");
    if (!vj.is_object()) vj = Json::object();
  }
  vj["has_images"] = seq.has_images;
  vj["fault_injection"] = {{"source", seq.root.string()},
                           {"plan", "fault_plan.json"},
                           {"events", "fault_events.csv"},
                           {"summary", "fault_summary.json"}};
  write_text_file(out / "vifault.json", vj.dump(2) + "\n");
  write_text_file(out / "fault_plan.json", to_json(plan).dump(2) + "\n");
  write_text_file(out / "fault_events.csv", inj.events_csv());
  Json summary = inj.summary();
  write_text_file(out / "fault_summary.json", summary.dump(2) + "\n");
  return summary;
}

}  // namespace

FaultedSequence write_faulted_sequence(const Sequence& seq, const FaultPlan& plan,
                                       const fs::path& out_dir, bool force,
                                       const std::string& plan_source) {
  FaultInjector inj = FaultInjector::for_sequence(plan, seq, plan_source);
  AtomicOutputDir out(out_dir, force);
  const fs::path mav = out.path() / "mav0";
  const bool images = seq.has_images && !seq.root.empty();

  Sequence res = seq;
  res.imu = inj.apply_imu(seq.imu);
  CameraStream* cams[2] = {&res.cam0, &res.cam1};
  for (auto* c : cams) {
    c->t_ns.clear();
    c->filenames.clear();
  }
  for (int c = 0; c < 2; ++c) fs::create_directories(mav / (c == 0 ? "cam0" : "cam1") / "data");
  write_frames(seq, inj, mav, images, cams);
  write_sequence_files(seq, res, out.path(), mav);
  FaultedSequence r;
  r.summary = write_fault_records(seq, plan, inj, out.path());
  out.commit();
  r.out_dir = out_dir;
  return r;
}

FaultedSequence write_faulted_sequence_files(const fs::path& seq_dir, const fs::path& plan_file,
                                             const fs::path& out_dir, bool force) {
  const FaultPlan plan = load_fault_plan(plan_file);
  const Sequence seq = read_euroc(seq_dir);
  return write_faulted_sequence(seq, plan, out_dir, force, plan_file.string());
}

}  // namespace vifault::faults
