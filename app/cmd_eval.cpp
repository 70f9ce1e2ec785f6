// vifault eval --est EST --ref REF [--align M ...] [--align-first N | --align-window t0:t1]
//              [--rpe-delta 1f|0.5s|1m ...] [--all-pairs] [--max-dt S] [--offset S]
//              [--convention vifault|evo] [--faults EVENTS.csv] [--config OPTIONS.json]
//              [--detections DETECTIONS.csv [--detection-grace S]]
//              --out metrics.json [--series errors.csv] [--force]
// With --detections (and --faults) the --est/--ref pair is optional: without it only the
// detection section is scored.
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "vifault/app/command.hpp"
#include "vifault/app/util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/metrics/detection.hpp"
#include "vifault/metrics/evaluate.hpp"

namespace fs = std::filesystem;

namespace vifault::app {

namespace {

struct EvalArgs {
  std::string est, ref, out, series, faults, config, align_window, convention, detections;
  std::vector<std::string> align, rpe_deltas;
  // A number given on the command line overrides the --config file (std::nullopt: not given).
  std::optional<int> align_first;
  bool all_pairs = false, force = false;
  std::optional<double> max_dt_s, offset_s, growth_window_s, divergence_threshold_m;
  std::optional<double> detection_grace_s;
};

void refuse_existing(const std::string& path, bool force, const char* flag) {
  if (!path.empty() && fs::exists(path) && !force)
    throw InputError(std::string(flag) + " " + path + ": exists; use --force to overwrite");
}

metrics::EvalOptions build_options(const EvalArgs& a) {
  metrics::EvalOptions o;
  if (!a.config.empty()) o = metrics::parse_eval_options(load_json_file(a.config), a.config);
  if (a.max_dt_s) o.max_dt_s = *a.max_dt_s;
  if (a.offset_s) o.offset_s = *a.offset_s;
  if (a.growth_window_s) o.growth_window_s = *a.growth_window_s;
  if (a.divergence_threshold_m) o.divergence_threshold_m = *a.divergence_threshold_m;
  if (a.detection_grace_s) o.detection.grace_s = *a.detection_grace_s;
  if (!a.align.empty()) o.align = a.align;
  if (!a.rpe_deltas.empty()) o.rpe_deltas = a.rpe_deltas;
  if (a.all_pairs) o.rpe_all_pairs = true;
  if (!a.convention.empty()) o.convention = a.convention;
  if (a.align_first) {
    o.align_fit.mode = metrics::AlignFit::Mode::kFirstN;
    o.align_fit.first_n = *a.align_first;
  }
  if (!a.align_window.empty()) {
    const auto colon = a.align_window.find(':');
    if (colon == std::string::npos)
      throw InputError("--align-window '" + a.align_window + "': expected t0:t1 in seconds");
    o.align_fit.mode = metrics::AlignFit::Mode::kWindow;
    o.align_fit.t0_s = parse_double(a.align_window.substr(0, colon), "--align-window t0");
    o.align_fit.t1_s = parse_double(a.align_window.substr(colon + 1), "--align-window t1");
  }
  if (!a.faults.empty())
    for (const auto& w : metrics::read_fault_windows(a.faults)) o.fault_windows.push_back(w);
  metrics::require_valid(o, "vifault eval");
  return o;
}

void print_table(const metrics::Evaluation& ev) {
  const auto& as = ev.association;
  std::printf("association: %zu of %zu estimate poses matched (%zu non-finite), coverage %.1f %%\n",
              as.matched, as.est_count, as.nonfinite, 100.0 * as.coverage);
  std::printf("%-12s %10s %10s %10s %10s %12s %12s\n", "metric", "rmse [m]", "mean [m]",
              "median [m]", "max [m]", "rmse [deg]", "mean [deg]");
  for (const auto& a : ev.ate) {
    const std::string name = "ATE " + metrics::to_string(a.alignment.method);
    std::printf("%-12s %10.4f %10.4f %10.4f %10.4f %12.4f %12.4f", name.c_str(),
                a.translation_m.rmse, a.translation_m.mean, a.translation_m.median,
                a.translation_m.max, a.rotation_deg.rmse, a.rotation_deg.mean);
    if (a.alignment.method == metrics::AlignMethod::sim3)
      std::printf("  scale %.6f", a.alignment.scale);
    std::printf("\n");
  }
  if (ev.options.convention != "vifault")
    std::printf("convention %s: RPE after the %s alignment\n", ev.options.convention.c_str(),
                ev.options.align.front().c_str());
  for (const auto& r : ev.rpe) {
    const std::string name = "RPE " + r.delta.label;
    std::printf("%-12s %10.4f %10.4f %10.4f %10.4f %12.4f %12.4f  (%zu pairs)\n", name.c_str(),
                r.translation_m.rmse, r.translation_m.mean, r.translation_m.median,
                r.translation_m.max, r.rotation_deg.rmse, r.rotation_deg.mean, r.pairs);
  }
  std::printf("growth: mean %.4g m/s, peak %.4g m/s at %.2f s, final error %.4f m\n",
              ev.growth.rate_mean_m_per_s, ev.growth.rate_peak_m_per_s, ev.growth.rate_peak_t_s,
              ev.growth.final_error_m);
  for (const auto& f : ev.fault_windows) {
    std::printf("fault %s [%.2f, %.2f] s: before %.4f during %.4f after %.4f peak %.4f m, ",
                f.window.id.c_str(), ns_to_s(f.window.t0_ns - ev.t_ref0_ns),
                ns_to_s(f.window.t1_ns - ev.t_ref0_ns), f.pre_mean_m, f.during_mean_m,
                f.after_mean_m, f.peak_m);
    if (f.recovered) std::printf("recovered after %.2f s\n", f.time_to_recover_s);
    else std::printf("not recovered\n");
  }
  const auto& d = ev.divergence;
  std::printf("divergence: %s (%zu non-finite poses, max error %.4f m, threshold %.3g m)\n",
              d.diverged ? "YES" : "no", d.nonfinite_poses, d.max_translation_error_m,
              d.threshold_m);
}

void print_detection(const metrics::DetectionScore& s) {
  const auto& o = s.overall;
  std::printf("detection: %zu of %zu fault windows detected (grace %.3g s), latency median %.1f ms, "
              "p90 %.1f ms, kind accuracy %.2f\n",
              o.detected, o.windows, s.options.grace_s, o.latency_ms_median, o.latency_ms_p90,
              o.kind_accuracy);
  std::printf("detection: %zu intervals, %zu false alarms (%.2f s) in %.2f s fault-free, "
              "%.3g per min, precision %.3f\n",
              s.intervals, s.false_alarms, s.false_alarm_s, s.fault_free_s,
              s.false_alarms_per_min, s.precision);
}

}  // namespace

void add_eval_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("eval", "Score an estimated trajectory against a reference (ATE, RPE, fault windows)");
  auto a = std::make_shared<EvalArgs>();
  cmd->add_option("--est", a->est, "Estimated trajectory (TUM, or EuRoC ground-truth CSV); required unless --detections");
  cmd->add_option("--ref", a->ref, "Reference trajectory (TUM, or EuRoC ground-truth CSV); required unless --detections");
  cmd->add_option("--align", a->align, "Alignment(s): none|origin|se3|sim3|posyaw (repeatable; the first drives growth and fault windows; default se3; origin = evo's --align_origin)");
  auto* first = cmd->add_option("--align-first", a->align_first,
                                "Fit the alignment on the first N matched poses only")
                    ->transform(integer_in(2, std::numeric_limits<int>::max()));
  auto* win = cmd->add_option("--align-window", a->align_window, "Fit the alignment on poses in t0:t1 [s after the first reference stamp]");
  first->excludes(win);
  cmd->add_option("--rpe-delta", a->rpe_deltas, "RPE step(s): <n>f frames, <x>s seconds, <x>m metres (repeatable; default 1f 1s)");
  cmd->add_flag("--all-pairs", a->all_pairs, "RPE over all (overlapping) pairs instead of consecutive ones");
  cmd->add_option("--max-dt", a->max_dt_s, "Association tolerance [s] (default 0.01)")
      ->transform(real_in(0.0, metrics::kMaxDurationS));
  cmd->add_option("--offset", a->offset_s, "Time offset added to estimate stamps [s] (default 0)")
      ->transform(real_in(-metrics::kMaxOffsetS, metrics::kMaxOffsetS));
  cmd->add_option("--convention", a->convention,
                  "vifault (default) | evo: evo reproduces evo_ape/evo_rpe exactly: the shorter "
                  "trajectory is matched into the longer, the RPE is taken after the first "
                  "--align (as evo_rpe -a / -as / --align_origin, sim3 scale included), and a "
                  "metre delta walks that aligned estimate's path by evo's rule (docs/metrics.md)");
  cmd->add_option("--growth-window", a->growth_window_s,
                  "Error growth regression window [s] (default 2)")
      ->transform(real_in(0.0, metrics::kMaxDurationS, true));
  cmd->add_option("--divergence-threshold", a->divergence_threshold_m,
                  "Error that counts as divergence [m] (default 10)")
      ->transform(real_in(0.0, metrics::kMaxDistanceM, true));
  cmd->add_option("--faults", a->faults, "Fault event log CSV (columns t_ns, fault_id by header)");
  cmd->add_option("--detections", a->detections,
                  "Fault monitor output detections.csv to score against --faults (adds the "
                  "detection section; docs/metrics.md)");
  cmd->add_option("--detection-grace", a->detection_grace_s,
                  "Detections up to this long after a fault window still count [s] (default 0.5)")
      ->transform(real_in(0.0, metrics::kMaxGraceS));
  cmd->add_option("--config", a->config, "Evaluation options JSON (flags given here override it)");
  cmd->add_option("--out", a->out, "Metrics JSON to write")->required();
  cmd->add_option("--series", a->series, "Per-pose error series CSV to write");
  cmd->add_flag("--force", a->force, "Overwrite existing outputs");
  cmd->callback([a, &action] {
    if (a->detections.empty()) {
      if (a->est.empty()) throw CLI::RequiredError("--est");
      if (a->ref.empty()) throw CLI::RequiredError("--ref");
    }
    action = [a] {
      const bool trajectories = !a->est.empty() || !a->ref.empty();
      if (!a->detections.empty() && a->faults.empty())
        throw InputError("--detections needs --faults EVENTS.csv (the fault event log it is scored against)");
      if (trajectories && (a->est.empty() || a->ref.empty()))
        throw InputError(a->est.empty() ? "--ref needs --est" : "--est needs --ref");
      if (!trajectories && !a->series.empty())
        throw InputError("--series needs --est and --ref (detection-only scoring has no error series)");
      refuse_existing(a->out, a->force, "--out");
      refuse_existing(a->series, a->force, "--series");
      const metrics::EvalOptions opts = build_options(*a);
      std::optional<metrics::DetectionScore> det;
      if (!a->detections.empty())
        det = metrics::score_detections(metrics::read_detections(a->detections),
                                        metrics::read_stream_fault_windows(a->faults),
                                        opts.detection);
      std::optional<metrics::Evaluation> ev;
      Json j;
      if (trajectories) {
        const auto est = read_trajectory(a->est);
        const auto ref = read_trajectory(a->ref);
        if (est.empty()) throw InputError(a->est + ": no poses");
        if (ref.empty()) throw InputError(a->ref + ": no poses");
        ev = metrics::evaluate(est, ref, opts);
        j = metrics::to_json(*ev);
      } else {
        j = Json::object();
        j["schema"] = "vifault.metrics/1";
        j["options"] = metrics::to_json(opts);
      }
      j["inputs"] = {{"est", a->est}, {"ref", a->ref}, {"faults", a->faults}};
      if (det) {
        j["inputs"]["detections"] = a->detections;
        j["detection"] = metrics::to_json(*det);
      }
      // --out and --series are one output: both or neither.
      std::vector<std::pair<fs::path, std::string>> files{{a->out, j.dump(2) + "\n"}};
      if (!a->series.empty()) files.emplace_back(a->series, metrics::error_series_csv(*ev));
      write_text_files(files);
      if (ev) print_table(*ev);
      if (det) print_detection(*det);
      return 0;
    };
  });
}

}  // namespace vifault::app
