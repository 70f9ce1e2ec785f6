// The campaign's result tables: every run scored against its estimator's baseline,
// results.csv and results.json.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "campaign_internal.hpp"
#include "vifault/app/command.hpp"
#include "vifault/app/util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"

namespace fs = std::filesystem;

namespace vifault::app {

using campaign_internal::run_and_wait;

namespace {

const Json* pointer(const Json& j, const std::string& ptr) {
  try {
    const Json::json_pointer p(ptr);
    if (!j.contains(p)) return nullptr;
    return &j.at(p);
  } catch (const std::exception&) {
    return nullptr;
  }
}

double number_at(const Json& j, const std::string& ptr) {
  const Json* v = pointer(j, ptr);
  if (v && v->is_number()) return v->get<double>();
  return std::nan("");
}

std::string csv_num(double v) {
  if (!std::isfinite(v)) return std::isnan(v) ? "" : (v > 0 ? "inf" : "-inf");
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += (c == '"') ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace

void collect_results(const CampaignSpec& spec, const fs::path& out, const fs::path& vifault_exe) {
  const fs::path runs = out / "runs";
  std::vector<std::string> missing;
  for (const auto& r : spec.runs)
    if (!fs::exists(runs / run_dir_name(r) / "metrics.json")) missing.push_back(r.id);
  if (!missing.empty()) {
    std::string list;
    for (std::size_t i = 0; i < missing.size() && i < 5; ++i) list += (i ? ", " : "") + missing[i];
    throw InputError(out.string() + ": " + std::to_string(missing.size()) +
                     " runs are not complete (" + list + (missing.size() > 5 ? ", ..." : "") +
                     "); run or merge all shards first");
  }
  fs::create_directories(out / "vs_baseline");
  const std::string align = spec.metrics.value("align", "se3");
  const std::string rpe = spec.metrics.value("rpe_delta", "1s");
  // The nominal camera times, for every run's pose coverage and time to its first pose.
  std::vector<TimeNs> cam_t;
  if (fs::exists(out / "sequence.txt")) {
    std::string p = read_text_file(out / "sequence.txt");
    while (!p.empty() && (p.back() == '\n' || p.back() == '\r')) p.pop_back();
    if (fs::is_directory(fs::path(p) / "mav0")) cam_t = read_euroc(p).cam0.t_ns;
  }
  // A run's poses are compared with its estimator's baseline at the same camera frame. Time
  // faults (camera_time_offset, camera_jitter) move a frame's stamp, so the association
  // tolerance is half the nominal frame spacing, not eval's default 10 ms (which the 20 ms
  // offset of camera_time_offset x2 exceeded: no pose matched).
  auto max_dt_for = [&](const std::vector<StampedPose>& b) {
    std::vector<TimeNs> d;
    for (std::size_t i = 1; i < b.size(); ++i) d.push_back(b[i].t_ns - b[i - 1].t_ns);
    std::string max_dt = "0.01";
    if (!d.empty()) {
      std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.6f", std::max(0.01, 0.5 * ns_to_s(d[d.size() / 2])));
      max_dt = buf;
    }
    return max_dt;
  };

  Json timing = Json::object();
  std::error_code ec;
  if (fs::is_directory(out / "logs", ec))
    for (const auto& e : fs::directory_iterator(out / "logs")) {
      const std::string n = e.path().filename().string();
      if (n.rfind("timing-shard", 0) != 0 || e.path().extension() != ".json") continue;
      const Json t = load_json_file(e.path());
      if (!t.is_object())
        throw InputError(e.path().string() + ": expected a JSON object (run id -> seconds)");
      for (auto it = t.begin(); it != t.end(); ++it) timing[it.key()] = it.value();
    }

  Json rows = Json::array();
  // The column `resilience` (after `estimator`) only with the campaign key: without it the
  // tables keep their columns.
  const bool with_resilience = !spec.resilience.empty();
  std::string csv =
      std::string("id,family,label,seed,params,ate_m,ate_rmse_m,ate_rot_deg,rpe_m,rpe_rot_deg,"
                  "ate_vs_baseline_m,rpe_vs_baseline_m,growth_mean_m_s,growth_peak_m_s,"
                  "final_error_m,recovery_s,diverged,coverage,estimator,") +
      (with_resilience ? "resilience," : "") + (spec.family_init ? "init," : "") +
      "status,pose_coverage,first_pose_s\n";
  for (const auto& r : spec.runs) {
    const std::string name = run_dir_name(r);
    const EstimatorSpec& est = spec.estimators[r.estimator];
    const Json m = load_json_file(runs / name / "metrics.json");
    if (!m.is_object())
      throw InputError((runs / name / "metrics.json").string() + ": expected a JSON object");
    const Json* st = pointer(m, "/estimator/status");
    if (st != nullptr && !st->is_string())
      throw InputError((runs / name / "metrics.json").string() +
                       ": key 'estimator.status': expected a string");
    const std::string status = st != nullptr ? st->get<std::string>() : "ok";
    const fs::path base_est = runs / safe_file_name(baseline_id(spec, r)) / "estimate.tum";
    const std::vector<StampedPose> poses = read_tum(runs / name / "estimate.tum");
    const std::vector<StampedPose> base_poses = read_tum(base_est);
    const fs::path vs = out / "vs_baseline" / (name + ".json");
    // An estimator without poses (in the run or its baseline) has nothing to compare.
    const bool comparable = poses.size() >= 2 && base_poses.size() >= 2;
    if (comparable && !fs::exists(vs)) {
      const fs::path tmp_log = out / "logs" / (name + ".vs_baseline.log");
      const int rc = run_and_wait({vifault_exe.string(), "eval", "--est",
                                   (runs / name / "estimate.tum").string(), "--ref",
                                   base_est.string(), "--align", align, "--rpe-delta", rpe,
                                   "--max-dt", max_dt_for(base_poses), "--out", vs.string(),
                                   "--force"},
                                  tmp_log);
      // An internal run is always comparable; an external one may share no time with its
      // baseline (e.g. it initialized after the baseline had stopped): then no numbers.
      if (rc != 0 && est.internal)
        throw RuntimeFailure("scoring " + r.id + " against the baseline failed, see " + tmp_log.string());
    }
    const Json b = fs::exists(vs) ? load_json_file(vs) : Json::object();
    if (!b.is_object()) throw InputError(vs.string() + ": expected a JSON object");
    const std::string a = "/ate/" + align;
    const std::string rp = "/rpe/" + rpe;
    Json row;
    row["id"] = r.id;
    row["family"] = r.family;
    row["label"] = r.label;
    row["seed"] = r.seed;
    row["params"] = r.params;
    auto put = [&](const char* key, double v) {
      row[key] = std::isfinite(v) ? Json(v) : Json(nullptr);
      return v;
    };
    std::vector<double> v = {
        put("ate_m", number_at(m, a + "/translation_m/mean")),
        put("ate_rmse_m", number_at(m, a + "/translation_m/rmse")),
        put("ate_rot_deg", number_at(m, a + "/rotation_deg/mean")),
        put("rpe_m", number_at(m, rp + "/translation_m/mean")),
        put("rpe_rot_deg", number_at(m, rp + "/rotation_deg/mean")),
        put("ate_vs_baseline_m", number_at(b, a + "/translation_m/mean")),
        put("rpe_vs_baseline_m", number_at(b, rp + "/translation_m/mean")),
        put("growth_mean_m_s", number_at(m, "/growth/rate_mean_m_per_s")),
        put("growth_peak_m_s", number_at(m, "/growth/rate_peak_m_per_s")),
        put("final_error_m", number_at(m, "/growth/final_error_m")),
        put("recovery_s", number_at(m, "/fault_windows/0/time_to_recover_s")),
    };
    const Json* div = pointer(m, "/divergence/diverged");
    const bool diverged = div && div->is_boolean() && div->get<bool>();
    row["diverged"] = diverged;
    const double cov = put("coverage", number_at(m, "/association/coverage"));
    const PoseCoverage pc = pose_coverage(poses, cam_t);
    row["estimator"] = est.name;
    if (with_resilience) row["resilience"] = r.resilience;
    // The start a run used: only when some family sets its own (the tables keep their columns
    // otherwise); an external estimator starts itself.
    const std::string init = est.internal ? run_init(spec, r) : "own";
    if (spec.family_init) row["init"] = init;
    row["status"] = status;
    const double pose_cov = put("pose_coverage", cam_t.empty() ? std::nan("") : pc.coverage);
    const double first = put("first_pose_s", cam_t.empty() ? std::nan("") : pc.time_to_first_pose_s);
    row["run_time_s"] = timing.contains(r.id) ? timing[r.id] : Json(nullptr);
    rows.push_back(row);
    csv += csv_field(r.id) + "," + csv_field(r.family) + "," + csv_field(r.label) + "," +
           std::to_string(r.seed) + "," + csv_field(r.params.dump());
    for (double x : v) csv += "," + csv_num(x);
    csv += std::string(",") + (diverged ? "true" : "false") + "," + csv_num(cov) + "," +
           csv_field(est.name) + "," + (with_resilience ? r.resilience + "," : "") +
           (spec.family_init ? init + "," : "") + csv_field(status) + "," + csv_num(pose_cov) + "," + csv_num(first) + "\n";
  }
  // results.csv holds only what the runs determine, so a rerun reproduces it byte for byte;
  // run times (which vary) go to results.json only.
  Json res;
  res["campaign"] = spec.name;
  res["description"] = spec.description;
  res["metrics"] = spec.metrics;
  res["choices"] = spec.choices;
  res["paper"] = spec.paper;
  res["init"] = spec.init;
  res["frontend"] = spec.frontend;
  res["estimators"] = Json::array();
  for (const auto& e : spec.estimators) res["estimators"].push_back(to_json(e));
  if (with_resilience) res["resilience"] = spec.resilience;
  res["runs"] = rows;
  // The two tables are one output: both are written, or neither.
  write_text_files({{out / "results.csv", csv}, {out / "results.json", res.dump(2) + "\n"}});
}

}  // namespace vifault::app
