// The campaign's result tables: every run scored against its estimator's baseline,
// results.csv and results.json.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <utility>

#include "campaign_internal.hpp"
#include "vifault/app/command.hpp"
#include "vifault/app/util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/metrics/evaluate.hpp"

namespace fs = std::filesystem;

namespace vifault::app {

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

/// The columns of results.csv and of each row of results.json, in order, declared once.
/// `resilience` and `init` only with their campaign keys (`resilience`, a family's `init`), so
/// campaigns without them keep their tables; results.json adds `run_time_s` to each row.
enum class Only { kAlways, kResilience, kInit };
struct Column {
  const char* name;
  Only only = Only::kAlways;
};
constexpr Column kColumns[] = {
    {"id"}, {"family"}, {"label"}, {"seed"}, {"params"}, {"ate_m"}, {"ate_rmse_m"},
    {"ate_rot_deg"}, {"rpe_m"}, {"rpe_rot_deg"}, {"ate_vs_baseline_m"}, {"rpe_vs_baseline_m"},
    {"growth_mean_m_s"}, {"growth_peak_m_s"}, {"final_error_m"}, {"recovery_s"}, {"diverged"},
    {"coverage"}, {"estimator"}, {"resilience", Only::kResilience}, {"init", Only::kInit},
    {"status"}, {"pose_coverage"}, {"first_pose_s"}};

bool column_used(const Column& c, const CampaignSpec& spec) {
  switch (c.only) {
    case Only::kResilience: return !spec.resilience.empty();
    case Only::kInit: return spec.family_init;
    case Only::kAlways: break;
  }
  return true;
}

/// One run's cells, each as JSON and as CSV text, by column name.
class ResultRow {
 public:
  void text(const std::string& key, const std::string& s) { put(key, Json(s), csv_field(s)); }
  /// A number; not finite: null in JSON, "" / "inf" in CSV.
  void number(const std::string& key, double v) {
    put(key, std::isfinite(v) ? Json(v) : Json(nullptr), csv_num(v));
  }
  void put(const std::string& key, Json j, std::string csv) {
    cells_[key] = {std::move(j), std::move(csv)};
  }
  /// The row in column order: its JSON object and its CSV line.
  std::pair<Json, std::string> emit(const CampaignSpec& spec, const std::string& id) const {
    Json row = Json::object();
    std::string line;
    for (const Column& c : kColumns) {
      if (!column_used(c, spec)) continue;
      const auto it = cells_.find(c.name);
      if (it == cells_.end())
        throw RuntimeFailure("results of " + id + ": no value for column '" + c.name + "'");
      row[c.name] = it->second.first;
      line += (line.empty() ? "" : ",") + it->second.second;
    }
    return {row, line + "\n"};
  }

 private:
  std::map<std::string, std::pair<Json, std::string>> cells_;
};

std::string results_header(const CampaignSpec& spec) {
  std::string h;
  for (const Column& c : kColumns)
    if (column_used(c, spec)) h += (h.empty() ? "" : ",") + std::string(c.name);
  return h + "\n";
}

/// Every run must have its metrics before the tables are written.
void require_complete(const CampaignSpec& spec, const fs::path& out) {
  std::vector<std::string> missing;
  for (const auto& r : spec.runs)
    if (!fs::exists(out / "runs" / run_dir_name(r) / "metrics.json")) missing.push_back(r.id);
  if (missing.empty()) return;
  std::string list;
  for (std::size_t i = 0; i < missing.size() && i < 5; ++i) list += (i ? ", " : "") + missing[i];
  throw InputError(out.string() + ": " + std::to_string(missing.size()) +
                   " runs are not complete (" + list + (missing.size() > 5 ? ", ..." : "") +
                   "); run or merge all shards first");
}

/// The nominal camera times of the campaign's sequence, for every run's pose coverage and time
/// to its first pose; empty when the sequence is not at hand.
std::vector<TimeNs> nominal_camera_times(const fs::path& out) {
  if (!fs::exists(out / "sequence.txt")) return {};
  std::string p = read_text_file(out / "sequence.txt");
  while (!p.empty() && (p.back() == '\n' || p.back() == '\r')) p.pop_back();
  if (!fs::is_directory(fs::path(p) / "mav0")) return {};
  return read_euroc(p).cam0.t_ns;
}

/// A run's poses are compared with its estimator's baseline at the same camera frame. Time
/// faults (camera_time_offset, camera_jitter) move a frame's stamp, so the association
/// tolerance is half the baseline's median spacing (at least 10 ms), not eval's default 10 ms
/// (which the 20 ms offset of camera_time_offset x2 exceeded: no pose matched). Rounded as
/// "%.6f" prints it and strtold reads it back: the value the scores had when they came from
/// `vifault eval --max-dt`.
double max_dt_for(const std::vector<StampedPose>& b) {
  std::vector<TimeNs> d;
  for (std::size_t i = 1; i < b.size(); ++i) d.push_back(b[i].t_ns - b[i - 1].t_ns);
  if (d.empty()) return 0.01;
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6f", std::max(0.01, 0.5 * ns_to_s(d[d.size() / 2])));
  return static_cast<double>(std::strtold(buf, nullptr));
}

/// Run times per run id from the shards' logs/timing-shard*.json.
Json shard_timing(const fs::path& out) {
  Json timing = Json::object();
  std::error_code ec;
  if (!fs::is_directory(out / "logs", ec)) return timing;
  for (const auto& e : fs::directory_iterator(out / "logs")) {
    const std::string n = e.path().filename().string();
    if (n.rfind("timing-shard", 0) != 0 || e.path().extension() != ".json") continue;
    const Json t = load_json_file(e.path());
    if (!t.is_object())
      throw InputError(e.path().string() + ": expected a JSON object (run id -> seconds)");
    for (auto it = t.begin(); it != t.end(); ++it) timing[it.key()] = it.value();
  }
  return timing;
}

/// What collect_results needs for every run.
struct Scoring {
  const CampaignSpec& spec;
  fs::path out;
  std::string align, rpe;
  std::vector<TimeNs> cam_t;
};

/// The run's metrics against its estimator's baseline (vs_baseline/<run>.json, scored once,
/// as `vifault eval` would); an empty object where there is nothing to compare.
Json score_against_baseline(const Scoring& sc, const CampaignRun& r,
                            const std::vector<StampedPose>& poses) {
  const std::string name = run_dir_name(r);
  const fs::path runs = sc.out / "runs";
  const fs::path base_est = runs / safe_file_name(baseline_id(sc.spec, r)) / "estimate.tum";
  const std::vector<StampedPose> base_poses = read_tum(base_est);
  const fs::path vs = sc.out / "vs_baseline" / (name + ".json");
  // An estimator without poses (in the run or its baseline) has nothing to compare.
  const bool comparable = poses.size() >= 2 && base_poses.size() >= 2;
  if (comparable && !fs::exists(vs)) {
    // What `vifault eval --est RUN --ref BASELINE --align A --rpe-delta D --max-dt T` writes.
    const fs::path est = runs / name / "estimate.tum";
    metrics::EvalOptions o;
    o.align = {sc.align};
    o.rpe_deltas = {sc.rpe};
    o.max_dt_s = max_dt_for(base_poses);
    try {
      metrics::require_valid(o, "campaign metrics");
      Json j = metrics::to_json(metrics::evaluate(read_trajectory(est), read_trajectory(base_est), o));
      j["inputs"] = {{"est", est.string()}, {"ref", base_est.string()}, {"faults", ""}};
      write_text_file(vs, j.dump(2) + "\n");
    } catch (const InputError& e) {
      // An internal run is always comparable; an external one may share no time with its
      // baseline (e.g. it initialized after the baseline had stopped): then no numbers.
      if (sc.spec.estimators[r.estimator].internal)
        throw RuntimeFailure("scoring " + r.id + " against the baseline failed: " + e.what());
    }
  }
  const Json b = fs::exists(vs) ? load_json_file(vs) : Json::object();
  if (!b.is_object()) throw InputError(vs.string() + ": expected a JSON object");
  return b;
}

/// One run's row of the tables.
ResultRow result_row(const Scoring& sc, const CampaignRun& r) {
  const fs::path run = sc.out / "runs" / run_dir_name(r);
  const EstimatorSpec& est = sc.spec.estimators[r.estimator];
  const fs::path metrics = run / "metrics.json";
  const Json m = load_json_file(metrics);
  if (!m.is_object()) throw InputError(metrics.string() + ": expected a JSON object");
  const Json* st = pointer(m, "/estimator/status");
  if (st != nullptr && !st->is_string())
    throw InputError(metrics.string() + ": key 'estimator.status': expected a string");
  const std::vector<StampedPose> poses = read_tum(run / "estimate.tum");
  const Json b = score_against_baseline(sc, r, poses);
  const std::string a = "/ate/" + sc.align;
  const std::string rp = "/rpe/" + sc.rpe;
  ResultRow row;
  row.text("id", r.id);
  row.text("family", r.family);
  row.text("label", r.label);
  row.put("seed", Json(r.seed), std::to_string(r.seed));
  row.put("params", r.params, csv_field(r.params.dump()));
  row.number("ate_m", number_at(m, a + "/translation_m/mean"));
  row.number("ate_rmse_m", number_at(m, a + "/translation_m/rmse"));
  row.number("ate_rot_deg", number_at(m, a + "/rotation_deg/mean"));
  row.number("rpe_m", number_at(m, rp + "/translation_m/mean"));
  row.number("rpe_rot_deg", number_at(m, rp + "/rotation_deg/mean"));
  row.number("ate_vs_baseline_m", number_at(b, a + "/translation_m/mean"));
  row.number("rpe_vs_baseline_m", number_at(b, rp + "/translation_m/mean"));
  row.number("growth_mean_m_s", number_at(m, "/growth/rate_mean_m_per_s"));
  row.number("growth_peak_m_s", number_at(m, "/growth/rate_peak_m_per_s"));
  row.number("final_error_m", number_at(m, "/growth/final_error_m"));
  row.number("recovery_s", number_at(m, "/fault_windows/0/time_to_recover_s"));
  const Json* div = pointer(m, "/divergence/diverged");
  const bool diverged = div && div->is_boolean() && div->get<bool>();
  row.put("diverged", Json(diverged), diverged ? "true" : "false");
  row.number("coverage", number_at(m, "/association/coverage"));
  row.text("estimator", est.name);
  row.put("resilience", Json(r.resilience), r.resilience);
  // The start a run used (shown only when some family sets its own); an external estimator
  // starts itself.
  const std::string init = est.internal ? run_init(sc.spec, r) : "own";
  row.put("init", Json(init), init);
  row.text("status", st != nullptr ? st->get<std::string>() : "ok");
  const PoseCoverage pc = pose_coverage(poses, sc.cam_t);
  row.number("pose_coverage", sc.cam_t.empty() ? std::nan("") : pc.coverage);
  row.number("first_pose_s", sc.cam_t.empty() ? std::nan("") : pc.time_to_first_pose_s);
  return row;
}

Json results_json(const CampaignSpec& spec, Json rows) {
  Json res;
  res["campaign"] = spec.name;
  res["description"] = spec.description;
  res["metrics"] = spec.metrics;
  res["choices"] = spec.choices;
  res["paper"] = spec.paper;
  res["init"] = spec.init;
  res["frontend"] = to_string(spec.frontend);
  res["estimators"] = Json::array();
  for (const auto& e : spec.estimators) res["estimators"].push_back(to_json(e));
  if (!spec.resilience.empty()) res["resilience"] = spec.resilience;
  res["runs"] = std::move(rows);
  return res;
}

}  // namespace

void collect_results(const CampaignSpec& spec, const fs::path& out) {
  require_complete(spec, out);
  fs::create_directories(out / "vs_baseline");
  const Scoring sc{spec, out, spec.metrics.value("align", "se3"),
                   spec.metrics.value("rpe_delta", "1s"), nominal_camera_times(out)};
  const Json timing = shard_timing(out);
  Json rows = Json::array();
  std::string csv = results_header(spec);
  for (const auto& r : spec.runs) {
    auto [row, line] = result_row(sc, r).emit(spec, r.id);
    row["run_time_s"] = timing.contains(r.id) ? timing[r.id] : Json(nullptr);
    rows.push_back(std::move(row));
    csv += line;
  }
  // results.csv holds only what the runs determine, so a rerun reproduces it byte for byte;
  // run times (which vary) go to results.json only. The two tables are one output: both are
  // written, or neither.
  write_text_files({{out / "results.csv", csv},
                    {out / "results.json", results_json(spec, std::move(rows)).dump(2) + "\n"}});
}

}  // namespace vifault::app
