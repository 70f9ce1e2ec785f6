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

std::vector<std::string> string_list(JsonReader& r, const std::string& key,
                                     std::vector<std::string> def) {
  const Json* v = r.raw(key);
  if (!v) return def;
  if (!v->is_array()) r.fail(key, "must be a list of strings");
  std::vector<std::string> out;
  for (const auto& x : *v) {
    if (!x.is_string()) r.fail(key, "must be a list of strings");
    out.push_back(x.get<std::string>());
  }
  return out;
}

}  // namespace

std::vector<std::string> EvalOptions::validate() const {
  std::vector<std::string> p;
  auto finite_ge0 = [&](double x, const char* key, double hi) {
    if (!std::isfinite(x) || x < 0.0)
      p.push_back(std::string(key) + " must be a finite number >= 0");
    else if (x > hi) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%g", hi);
      p.push_back(std::string(key) + " must be at most " + buf);
    }
  };
  finite_ge0(max_dt_s, "max_dt_s", kMaxDurationS);
  if (!std::isfinite(offset_s)) p.push_back("offset_s must be finite");
  else if (std::abs(offset_s) > kMaxOffsetS)
    p.push_back("offset_s must lie within +-4e9 s");
  if (align.empty())
    p.push_back("align must name at least one method (none|origin|se3|sim3|posyaw)");
  for (std::size_t i = 0; i < align.size(); ++i) {
    const auto& a = align[i];
    for (std::size_t k = 0; k < i; ++k)
      if (align[k] == a) p.push_back("align lists '" + a + "' twice");
    try {
      parse_align_method(a, "align");
    } catch (const InputError& e) {
      p.push_back(e.what());
    }
  }
  if (align_fit.mode != "all" && align_fit.mode != "first_n" && align_fit.mode != "window")
    p.push_back("align_fit.mode '" + align_fit.mode + "' is not valid, expected all|first_n|window");
  if (align_fit.mode == "first_n" && align_fit.first_n < 2)
    p.push_back("align_fit.first_n must be >= 2 (>= 3 for se3/sim3)");
  if (align_fit.mode == "window" &&
      !(std::isfinite(align_fit.t0_s) && std::isfinite(align_fit.t1_s) &&
        align_fit.t1_s > align_fit.t0_s))
    p.push_back("align_fit window needs finite t0_s < t1_s");
  std::vector<std::string> labels;
  for (const auto& d : rpe_deltas) {
    try {
      const std::string l = parse_rpe_delta(d, "rpe_deltas").label;
      for (const auto& x : labels)
        if (x == l) p.push_back("rpe_deltas lists '" + l + "' twice");
      labels.push_back(l);
    } catch (const InputError& e) {
      p.push_back(e.what());
    }
  }
  if (!(growth_window_s > 0.0) || !(growth_window_s <= kMaxDurationS))
    p.push_back("growth_window_s must be > 0 and at most 1e9 s");
  if (!(divergence_threshold_m > 0.0) || !(divergence_threshold_m <= kMaxDistanceM))
    p.push_back("divergence_threshold_m must be > 0 and at most 1e9 m");
  finite_ge0(fault.pre_window_s, "fault.pre_window_s", kMaxDurationS);
  finite_ge0(fault.post_window_s, "fault.post_window_s", kMaxDurationS);
  finite_ge0(fault.recover_add_m, "fault.recover_add_m", kMaxDistanceM);
  finite_ge0(fault.recover_hold_s, "fault.recover_hold_s", kMaxDurationS);
  if (!(fault.recover_factor >= 1.0) || !std::isfinite(fault.recover_factor))
    p.push_back("fault.recover_factor must be >= 1");
  for (const auto& w : fault_windows)
    if (w.t1_ns < w.t0_ns) p.push_back("fault window '" + w.id + "' ends before it starts");
  try {
    parse_convention(convention, "convention");
  } catch (const InputError& e) {
    p.push_back(e.what());
  }
  for (const auto& s : detection.validate()) p.push_back("detection." + s);
  return p;
}

void require_valid(const EvalOptions& o, const std::string& source) {
  const auto p = o.validate();
  if (p.empty()) return;
  std::string msg = source + ": invalid evaluation options:";
  for (const auto& s : p) msg += "\n  " + s;
  throw InputError(msg);
}

EvalOptions parse_eval_options(const Json& j, const std::string& source) {
  if (!j.is_object()) throw InputError(source + ": evaluation options must be a JSON object");
  EvalOptions o;
  JsonReader r(j, source);
  r.get("max_dt_s", o.max_dt_s);
  r.get("offset_s", o.offset_s);
  o.align = string_list(r, "align", o.align);
  if (r.has("align_fit")) {
    JsonReader f = r.child("align_fit");
    f.get_enum("mode", o.align_fit.mode, {"all", "first_n", "window"});
    f.get("first_n", o.align_fit.first_n);
    f.get("t0_s", o.align_fit.t0_s);
    f.get("t1_s", o.align_fit.t1_s);
    f.finish();
  }
  o.rpe_deltas = string_list(r, "rpe_deltas", o.rpe_deltas);
  r.get("rpe_all_pairs", o.rpe_all_pairs);
  r.get("growth_window_s", o.growth_window_s);
  r.get("divergence_threshold_m", o.divergence_threshold_m);
  if (r.has("fault")) {
    JsonReader f = r.child("fault");
    f.get("pre_window_s", o.fault.pre_window_s);
    f.get("post_window_s", o.fault.post_window_s);
    f.get("recover_factor", o.fault.recover_factor);
    f.get("recover_add_m", o.fault.recover_add_m);
    f.get("recover_hold_s", o.fault.recover_hold_s);
    f.finish();
  }
  if (const Json* w = r.raw("fault_windows")) {
    if (!w->is_array()) r.fail("fault_windows", "must be a list of {id, type, t0_ns, t1_ns}");
    for (std::size_t i = 0; i < w->size(); ++i) {
      JsonReader wr((*w)[i], source, r.key_path("fault_windows") + "[" + std::to_string(i) + "]");
      FaultWindow fw;
      wr.get("id", fw.id);
      wr.get("type", fw.type);
      if (!wr.has("t0_ns") || !wr.has("t1_ns")) wr.fail("t0_ns", "t0_ns and t1_ns are required");
      long long t0 = 0, t1 = 0;
      wr.get("t0_ns", t0);
      wr.get("t1_ns", t1);
      fw.t0_ns = t0;
      fw.t1_ns = t1;
      wr.finish();
      o.fault_windows.push_back(fw);
    }
  }
  r.get_enum("convention", o.convention, {"vifault", "evo"});
  if (const Json* d = r.raw("detection")) o.detection = parse_detection_score_options(*d, source, "detection");
  r.finish();
  require_valid(o, source);
  return o;
}

Json to_json(const EvalOptions& o) {
  Json j = Json::object();
  j["max_dt_s"] = o.max_dt_s;
  j["offset_s"] = o.offset_s;
  j["align"] = o.align;
  j["align_fit"] = {{"mode", o.align_fit.mode},
                    {"first_n", o.align_fit.first_n},
                    {"t0_s", o.align_fit.t0_s},
                    {"t1_s", o.align_fit.t1_s}};
  j["rpe_deltas"] = o.rpe_deltas;
  j["rpe_all_pairs"] = o.rpe_all_pairs;
  j["growth_window_s"] = o.growth_window_s;
  j["divergence_threshold_m"] = o.divergence_threshold_m;
  j["fault"] = {{"pre_window_s", o.fault.pre_window_s},
                {"post_window_s", o.fault.post_window_s},
                {"recover_factor", o.fault.recover_factor},
                {"recover_add_m", o.fault.recover_add_m},
                {"recover_hold_s", o.fault.recover_hold_s}};
  Json w = Json::array();
  for (const auto& f : o.fault_windows)
    w.push_back({{"id", f.id}, {"type", f.type}, {"t0_ns", f.t0_ns}, {"t1_ns", f.t1_ns}});
  j["fault_windows"] = w;
  if (o.convention != "vifault") j["convention"] = o.convention;
  if (to_json(o.detection) != to_json(DetectionScoreOptions{})) j["detection"] = to_json(o.detection);
  return j;
}

namespace {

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
        opts.align_fit.mode == "all" ||
        (opts.align_fit.mode == "first_n" && i < static_cast<std::size_t>(opts.align_fit.first_n)) ||
        (opts.align_fit.mode == "window" && t_s >= opts.align_fit.t0_s && t_s <= opts.align_fit.t1_s);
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
      throw InputError(std::string(e.what()) + " (fit on align_fit mode '" + opts.align_fit.mode +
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
    Json al = {{"fit", ev.options.align_fit.mode},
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
