// The evaluation options (EvalOptions): validation, parsing and JSON.
#include <string>
#include <vector>

#include "vifault/core/config_keys.hpp"
#include "vifault/core/error.hpp"
#include "vifault/metrics/evaluate.hpp"

namespace vifault::metrics {

namespace {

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

const char* to_string(AlignFit::Mode m) {
  switch (m) {
    case AlignFit::Mode::kFirstN: return "first_n";
    case AlignFit::Mode::kWindow: return "window";
    case AlignFit::Mode::kAll: break;
  }
  return "all";
}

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
  if (align_fit.mode == AlignFit::Mode::kFirstN && align_fit.first_n < 2)
    p.push_back("align_fit.first_n must be >= 2 (>= 3 for se3/sim3)");
  if (align_fit.mode == AlignFit::Mode::kWindow &&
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
  throw_if_invalid(o.validate(), source, "evaluation options");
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
    std::string mode = to_string(o.align_fit.mode);
    f.get_enum("mode", mode, {"all", "first_n", "window"});
    for (const auto m : {AlignFit::Mode::kAll, AlignFit::Mode::kFirstN, AlignFit::Mode::kWindow})
      if (mode == to_string(m)) o.align_fit.mode = m;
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
  j["align_fit"] = {{"mode", to_string(o.align_fit.mode)},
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

}  // namespace vifault::metrics
