#include "vifault/metrics/evaluate.hpp"

#include <cmath>
#include <cstdio>
#include <limits>

#include "vifault/core/error.hpp"

namespace vifault::metrics {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// NaN/Inf -> null, so the JSON stays valid and "no value" is explicit.
Json num(double x) { return std::isfinite(x) ? Json(x) : Json(nullptr); }

Json stats_json(const Stats& s) {
  Json j = Json::object();
  j["rmse"] = num(s.rmse);
  j["mean"] = num(s.mean);
  j["median"] = num(s.median);
  j["std"] = num(s.std);
  j["min"] = num(s.min);
  j["max"] = num(s.max);
  j["count"] = s.count;
  return j;
}

/// The finite matched poses (used by every fit and statistic): estimate P, reference Q, their
/// reference times and indices into the full matched series (whose times go to ev.t_ns).
struct Matched {
  std::vector<Pose> P, Q;
  std::vector<Vec3> p_ref;
  std::vector<TimeNs> t_fin;
  std::vector<std::size_t> fin_to_all;
};

Matched matched_poses(const std::vector<StampedPose>& est, const std::vector<StampedPose>& ref,
                      Evaluation& ev) {
  const Association& as = ev.association;
  Matched m;
  for (auto* v : {&m.P, &m.Q}) v->reserve(as.pairs.size());
  m.p_ref.reserve(as.pairs.size());
  m.t_fin.reserve(as.pairs.size());
  m.fin_to_all.reserve(as.pairs.size());
  ev.t_ns.reserve(as.pairs.size());
  for (std::size_t k = 0; k < as.pairs.size(); ++k) {
    const MatchedPair& mp = as.pairs[k];
    ev.t_ns.push_back(ref[mp.ref_index].t_ns);
    if (!mp.finite) continue;
    m.P.push_back(est[mp.est_index].T);
    m.Q.push_back(ref[mp.ref_index].T);
    m.p_ref.push_back(m.Q.back().p);
    m.t_fin.push_back(ref[mp.ref_index].t_ns);
    m.fin_to_all.push_back(k);
  }
  return m;
}

/// ATE per alignment method of opts.align, fitted on the poses align_fit selects; returns the
/// estimate under the first alignment.
std::vector<Pose> absolute_results(const Matched& m, const EvalOptions& opts, Evaluation& ev) {
  std::vector<Pose> fit_e, fit_r;
  for (std::size_t i = 0; i < m.P.size(); ++i) {
    const double t_s = ns_to_s(m.t_fin[i] - ev.t_ref0_ns);
    const bool use =
        opts.align_fit.mode == AlignFit::Mode::kAll ||
        (opts.align_fit.mode == AlignFit::Mode::kFirstN &&
         i < static_cast<std::size_t>(opts.align_fit.first_n)) ||
        (opts.align_fit.mode == AlignFit::Mode::kWindow && t_s >= opts.align_fit.t0_s &&
         t_s <= opts.align_fit.t1_s);
    if (use) {
      fit_e.push_back(m.P[i]);
      fit_r.push_back(m.Q[i]);
    }
  }
  std::vector<Pose> P_first_aligned;
  const std::size_t n_all = ev.association.pairs.size();
  for (const std::string& name : opts.align) {
    const AlignMethod method = parse_align_method(name, "align");
    AteResult a;
    try {
      a.alignment = fit_alignment(method, fit_e, fit_r);
    } catch (const InputError& e) {
      throw InputError(std::string(e.what()) + " (fit on align_fit mode '" + to_string(opts.align_fit.mode) +
                       "')");
    }
    std::vector<Pose> P_aligned(m.P.size());
    for (std::size_t i = 0; i < m.P.size(); ++i) P_aligned[i] = a.alignment.apply(m.P[i]);
    const PoseErrors fin = absolute_errors(P_aligned, m.Q);
    if (ev.ate.empty()) P_first_aligned = P_aligned;
    a.translation_m = compute_stats(fin.translation_m);
    a.rotation_deg = compute_stats(fin.rotation_deg);
    a.errors.translation_m.assign(n_all, kNaN);
    a.errors.rotation_deg.assign(n_all, kNaN);
    for (std::size_t i = 0; i < m.fin_to_all.size(); ++i) {
      a.errors.translation_m[m.fin_to_all[i]] = fin.translation_m[i];
      a.errors.rotation_deg[m.fin_to_all[i]] = fin.rotation_deg[i];
    }
    ev.ate.push_back(std::move(a));
  }
  return P_first_aligned;
}

/// RPE per delta. vifault: on the unaligned estimate (invariant to an SE(3) alignment, not to a
/// scale), metre steps along the reference path. evo: on the estimate under align[0] (scale
/// included), metre steps along that estimate's path, with evo's pair rules.
void relative_results(const Matched& m, const std::vector<Pose>& P_first_aligned,
                      Convention convention, const EvalOptions& opts, Evaluation& ev) {
  const bool evo = convention == Convention::evo;
  const std::vector<Pose>& P_rpe = evo ? P_first_aligned : m.P;
  std::vector<Vec3> p_path = m.p_ref;
  if (evo)
    for (std::size_t i = 0; i < P_rpe.size(); ++i) p_path[i] = P_rpe[i].p;
  for (const std::string& d : opts.rpe_deltas) {
    RpeResult r;
    r.delta = parse_rpe_delta(d, "rpe_deltas");
    r.all_pairs = opts.rpe_all_pairs;
    if (evo) r.alignment = ev.ate.front().alignment.method;
    const auto pairs = select_rpe_pairs(m.t_fin, p_path, r.delta, r.all_pairs, convention);
    r.pairs = pairs.size();
    const PoseErrors e = relative_errors(P_rpe, m.Q, pairs);
    r.translation_m = compute_stats(e.translation_m);
    r.rotation_deg = compute_stats(e.rotation_deg);
    ev.rpe.push_back(r);
  }
}

/// Divergence from the first alignment's errors e0 at times t_s.
Divergence divergence_of(const Evaluation& ev, const std::vector<double>& e0,
                         const std::vector<double>& t_s, double threshold_m) {
  Divergence dv;
  dv.threshold_m = threshold_m;
  dv.nonfinite_poses = ev.association.nonfinite;
  dv.first_nonfinite_t_s = dv.first_exceed_t_s = kNaN;
  dv.max_translation_error_m = ev.ate.front().translation_m.max;
  for (std::size_t k = 0; k < e0.size(); ++k) {
    if (!ev.association.pairs[k].finite && !std::isfinite(dv.first_nonfinite_t_s))
      dv.first_nonfinite_t_s = t_s[k];
    if (std::isfinite(e0[k]) && e0[k] > dv.threshold_m && !std::isfinite(dv.first_exceed_t_s))
      dv.first_exceed_t_s = t_s[k];
  }
  dv.diverged = dv.nonfinite_poses > 0 || std::isfinite(dv.first_exceed_t_s);
  return dv;
}

}  // namespace

Evaluation evaluate(const std::vector<StampedPose>& est, const std::vector<StampedPose>& ref,
                    const EvalOptions& opts) {
  require_valid(opts, "evaluation options");
  if (est.empty()) throw InputError("estimate trajectory is empty");
  if (ref.empty()) throw InputError("reference trajectory is empty");
  Evaluation ev;
  ev.options = opts;
  ev.options.fault.divergence_threshold_m = opts.divergence_threshold_m;
  ev.t_ref0_ns = ref.front().t_ns;
  const Convention convention = parse_convention(opts.convention, "convention");
  ev.association = associate(est, ref, {opts.max_dt_s, opts.offset_s, convention});
  const Association& as = ev.association;
  if (as.matched == as.nonfinite) {
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "no finite estimate pose lies within %.6g s of a reference pose (estimate "
                  "spans %.9f..%.9f s, reference %.9f..%.9f s, offset %.6g s); check --offset "
                  "and --max-dt",
                  opts.max_dt_s, ns_to_s(est.front().t_ns), ns_to_s(est.back().t_ns),
                  ns_to_s(ref.front().t_ns), ns_to_s(ref.back().t_ns), opts.offset_s);
    throw InputError(buf);
  }
  const Matched m = matched_poses(est, ref, ev);
  const std::vector<Pose> P_first_aligned = absolute_results(m, opts, ev);
  relative_results(m, P_first_aligned, convention, opts, ev);

  const std::vector<double>& e0 = ev.ate.front().errors.translation_m;
  std::vector<double> t_s(ev.t_ns.size());
  for (std::size_t k = 0; k < t_s.size(); ++k) t_s[k] = ns_to_s(ev.t_ns[k] - ev.t_ref0_ns);
  ev.growth = error_growth(t_s, e0, opts.growth_window_s);
  ev.fault_windows =
      fault_window_metrics(ev.t_ns, e0, opts.fault_windows, ev.options.fault, ev.t_ref0_ns);
  ev.divergence = divergence_of(ev, e0, t_s, opts.divergence_threshold_m);
  return ev;
}

Json to_json(const Evaluation& ev) {
  Json j = Json::object();
  j["schema"] = "vifault.metrics/1";
  j["options"] = to_json(ev.options);
  const Association& as = ev.association;
  j["association"] = {{"est_count", as.est_count},   {"ref_count", as.ref_count},
                      {"matched", as.matched},       {"nonfinite", as.nonfinite},
                      {"coverage", num(as.coverage)}, {"max_dt_s", ev.options.max_dt_s},
                      {"offset_s", ev.options.offset_s}, {"t_ref0_ns", ev.t_ref0_ns}};
  Json ate = Json::object();
  for (const AteResult& a : ev.ate) {
    const Quat q(a.alignment.R);
    Json al = {{"fit", to_string(ev.options.align_fit.mode)},
               {"n_fit", a.alignment.n_fit},
               {"scale", a.alignment.scale},
               {"q_wxyz", {q.w(), q.x(), q.y(), q.z()}},
               {"t_m", {a.alignment.t.x(), a.alignment.t.y(), a.alignment.t.z()}}};
    ate[to_string(a.alignment.method)] = {{"alignment", al},
                                          {"translation_m", stats_json(a.translation_m)},
                                          {"rotation_deg", stats_json(a.rotation_deg)}};
  }
  j["ate"] = ate;
  Json rpe = Json::object();
  for (const RpeResult& r : ev.rpe) {
    const char* unit = r.delta.unit == DeltaUnit::frames    ? "frames"
                       : r.delta.unit == DeltaUnit::seconds ? "seconds"
                                                            : "metres";
    rpe[r.delta.label] = {{"delta", r.delta.value},
                          {"unit", unit},
                          {"all_pairs", r.all_pairs},
                          {"pairs", r.pairs},
                          {"translation_m", stats_json(r.translation_m)},
                          {"rotation_deg", stats_json(r.rotation_deg)}};
    if (ev.options.convention != "vifault")
      rpe[r.delta.label]["alignment"] = to_string(r.alignment);
  }
  j["rpe"] = rpe;
  const Growth& g = ev.growth;
  j["growth"] = {{"alignment", ev.options.align.front()},
                 {"window_s", g.window_s},
                 {"windows", g.rate_m_per_s.size()},
                 {"rate_mean_m_per_s", num(g.rate_mean_m_per_s)},
                 {"rate_peak_m_per_s", num(g.rate_peak_m_per_s)},
                 {"rate_peak_t_s", num(g.rate_peak_t_s)},
                 {"final_error_m", num(g.final_error_m)},
                 {"final_t_s", num(g.final_t_s)}};
  Json fw = Json::array();
  for (const FaultWindowResult& r : ev.fault_windows) {
    fw.push_back({{"id", r.window.id},
                  {"type", r.window.type},
                  {"t0_ns", r.window.t0_ns},
                  {"t1_ns", r.window.t1_ns},
                  {"t0_s", ns_to_s(r.window.t0_ns - ev.t_ref0_ns)},
                  {"t1_s", ns_to_s(r.window.t1_ns - ev.t_ref0_ns)},
                  {"pre_mean_m", num(r.pre_mean_m)},
                  {"during_mean_m", num(r.during_mean_m)},
                  {"after_mean_m", num(r.after_mean_m)},
                  {"pre_count", r.pre_count},
                  {"during_count", r.during_count},
                  {"after_count", r.after_count},
                  {"peak_m", num(r.peak_m)},
                  {"peak_t_s", num(r.peak_t_s)},
                  {"threshold_m", num(r.threshold_m)},
                  {"recovered", r.recovered},
                  {"time_to_recover_s", num(r.time_to_recover_s)},
                  {"diverged", r.diverged}});
  }
  j["fault_windows"] = fw;
  const Divergence& d = ev.divergence;
  j["divergence"] = {{"diverged", d.diverged},
                     {"nonfinite_poses", d.nonfinite_poses},
                     {"first_nonfinite_t_s", num(d.first_nonfinite_t_s)},
                     {"threshold_m", d.threshold_m},
                     {"max_translation_error_m", num(d.max_translation_error_m)},
                     {"first_exceed_t_s", num(d.first_exceed_t_s)}};
  return j;
}

std::string error_series_csv(const Evaluation& ev) {
  std::string s = "t_ns,t_s,finite";
  for (const AteResult& a : ev.ate) {
    const std::string m = to_string(a.alignment.method);
    s += "," + m + "_translation_m," + m + "_rotation_deg";
  }
  s += "\n";
  s.reserve(ev.t_ns.size() * (32 + 32 * ev.ate.size()));
  char buf[64];
  for (std::size_t k = 0; k < ev.t_ns.size(); ++k) {
    std::snprintf(buf, sizeof buf, "%lld,%.9f,%d", static_cast<long long>(ev.t_ns[k]),
                  ns_to_s(ev.t_ns[k] - ev.t_ref0_ns), ev.association.pairs[k].finite ? 1 : 0);
    s += buf;
    for (const AteResult& a : ev.ate) {
      const double e[2] = {a.errors.translation_m[k], a.errors.rotation_deg[k]};
      for (double x : e) {
        if (std::isfinite(x)) std::snprintf(buf, sizeof buf, ",%.9g", x);
        else std::snprintf(buf, sizeof buf, ",nan");
        s += buf;
      }
    }
    s += "\n";
  }
  return s;
}

}  // namespace vifault::metrics
