// Campaign files: parsing and validation (strict), run ids and folder names, --shard.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "campaign_internal.hpp"
#include "vifault/app/campaign.hpp"
#include "vifault/app/command.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/faults/plan.hpp"

namespace fs = std::filesystem;

namespace vifault::app {

using campaign_internal::draw_random_plans;
using campaign_internal::parse_random_study;
using campaign_internal::RandomPlan;
using campaign_internal::RandomStudy;

std::string run_dir_name(const CampaignRun& r) { return safe_file_name(r.id); }

namespace {

// What a run's id starts with: its estimator's name when the campaign names its estimators,
// then its resilience value when the campaign gives the key.
std::string id_prefix(const CampaignSpec& spec, std::size_t estimator,
                      const std::string& resilience) {
  std::string p;
  if (spec.estimators_given) p += spec.estimators[estimator].name + "/";
  if (!resilience.empty()) p += "resilience-" + resilience + "/";
  return p;
}

// A run's folder runs/<name>, plan plans/<name>.json and log logs/<name>.log are named by
// run_dir_name(), which maps every character other than [A-Za-z0-9._-] to '_': two ids that
// differ only there ("a b" and "a_b") would share one folder, and the second run would be
// skipped as already complete and reported with the first one's numbers. So the names must be
// distinct, must not start with '.' (the runner's temporary folders do, and merge skips them)
// and must leave room in a file name (NAME_MAX 255) for the longest suffix the runner adds
// (".<name>.partial<pid>", "<name>.vs_baseline.log", "<name>.json.tmp<pid>").
constexpr std::size_t kMaxRunDirName = 200;

void check_run_dir_names(const CampaignSpec& spec, const std::vector<std::string>& origin,
                         const std::string& src) {
  std::map<std::string, std::size_t> seen;
  for (std::size_t i = 0; i < spec.runs.size(); ++i) {
    const CampaignRun& run = spec.runs[i];
    const std::string name = run_dir_name(run);
    const std::string& from = origin[i];
    if (name.size() > kMaxRunDirName)
      throw InputError(src + ": run '" + run.id + "' (" + from + "): its folder name has " +
                       std::to_string(name.size()) + " characters, at most " +
                       std::to_string(kMaxRunDirName) + " fit; shorten the family or label");
    if (name.front() == '.')
      throw InputError(src + ": run '" + run.id + "' (" + from +
                       "): its folder name starts with '.' (a hidden folder); rename the family");
    const auto [it, fresh] = seen.emplace(name, i);
    if (!fresh) {
      const CampaignRun& other = spec.runs[it->second];
      throw InputError(src + ": runs '" + other.id + "' (" + origin[it->second] +
                       ") and '" + run.id + "' (" + from + ") would share the run folder '" + name +
                       "' (characters other than letters, digits, '-', '_' and '.' "
                       "become '_'); rename one of them");
    }
  }
}

// One entry of `families`: its runs (one per seed when stochastic) appended to spec.runs, with
// where each comes from in `origin`; a family init other than the campaign's into extra_inits.
void parse_family(const Json& fam, const std::string& src, const std::string& fpath,
                  CampaignSpec& spec, std::vector<std::string>& origin,
                  std::set<std::string>& ids, std::set<std::string>& extra_inits) {
  JsonReader fr(fam, src, fpath);
  std::string family, paper_family, note, init;
  bool stochastic = false;
  fr.get("family", family);
  if (family.empty() || family == "baseline") fr.fail("family", "needs a name other than 'baseline'");
  fr.get("paper_family", paper_family);
  fr.get("note", note);
  fr.get("stochastic", stochastic);
  if (fr.raw("init") != nullptr) {
    fr.get_enum("init", init, {"static", "truth", "auto", "dynamic"});
    spec.family_init = true;
    if (init == spec.init) init.clear();
    else extra_inits.insert(init);
  }
  const Json* runs = fr.raw("runs");
  if (!runs || !runs->is_array() || runs->empty()) fr.fail("runs", "expected a non-empty array");
  for (std::size_t ri = 0; ri < runs->size(); ++ri) {
    JsonReader rr((*runs)[ri], src, fpath + ".runs[" + std::to_string(ri) + "]");
    std::string label;
    rr.get("label", label);
    if (label.empty()) rr.fail("label", "every run needs a label");
    Json params = Json::object();
    if (const Json* p = rr.raw("params")) params = *p;
    const Json* faults = rr.raw("faults");
    if (!faults || !faults->is_array()) rr.fail("faults", "expected an array of faults (a fault plan's faults)");
    rr.finish();
    const std::vector<std::uint64_t> seeds =
        stochastic ? spec.seeds : std::vector<std::uint64_t>{spec.seeds.front()};
    for (std::uint64_t seed : seeds) {
      CampaignRun run;
      run.family = family;
      run.label = label;
      run.params = params;
      run.seed = stochastic ? seed : 0;
      run.init = init;
      run.id = family + "/" + label + (stochastic ? "-s" + std::to_string(seed) : "");
      if (!ids.insert(run.id).second) rr.fail("label", "duplicate run '" + run.id + "'");
      run.plan = Json{{"seed", seed}, {"faults", *faults}};
      if (!paper_family.empty()) run.params["paper_family"] = paper_family;
      spec.runs.push_back(std::move(run));
      origin.push_back("key '" + fpath + ".runs[" + std::to_string(ri) + "].label'");
    }
  }
  fr.finish();
}

/// Key `random`: the drawn plans as the runs of the family "random", each checked as a fault
/// plan. The default span is the simulated sequence's duration less 2 s at each end.
void add_random_runs(const Json& j, const std::string& src, CampaignSpec& spec,
                     std::vector<std::string>& origin, std::set<std::string>& ids) {
  double t1 = std::nan("");
  if (spec.sequence.contains("simulate") && spec.sequence["simulate"].is_object()) {
    const Json& sim = spec.sequence["simulate"];
    const Json d = sim.value("duration_s", Json(campaign_internal::kDefaultSimulateDurationS));
    if (d.is_number()) t1 = d.get<double>() - 2.0;
  }
  const RandomStudy study = parse_random_study(j, src, t1);
  for (const RandomPlan& p : draw_random_plans(study)) {
    faults::parse_fault_plan(p.plan, src + ": random " + p.label);
    CampaignRun run;
    run.family = "random";
    run.label = p.label;
    run.params = p.params;
    run.plan = p.plan;
    run.id = "random/" + p.label;
    if (!ids.insert(run.id).second)
      throw InputError(src + ": key 'random': run '" + run.id + "' is also a family's run");
    spec.runs.push_back(std::move(run));
    origin.push_back("key 'random' (" + p.label + ")");
  }
}

// A family started otherwise than the campaign is scored against a baseline started as it is:
// one more baseline per such init, after the campaign's.
void add_init_baselines(CampaignSpec& spec, std::vector<std::string>& origin,
                        const std::set<std::string>& extra_inits) {
  std::size_t at = 1;
  for (const std::string& m : extra_inits) {
    CampaignRun b = spec.runs.front();
    b.id = "baseline-init-" + m;
    b.label = "fault-free, init " + m;
    b.init = m;
    spec.runs.insert(spec.runs.begin() + static_cast<std::ptrdiff_t>(at), std::move(b));
    origin.insert(origin.begin() + static_cast<std::ptrdiff_t>(at++),
                  "the baseline with init " + m);
  }
}

// With the keys `estimators` or `resilience`, every run once per estimator and value, its id
// prefixed (id_prefix).
void expand_passes(CampaignSpec& spec, std::vector<std::string>& origin) {
  if (!spec.estimators_given && spec.resilience.empty()) return;
  const std::vector<std::string> passes =
      spec.resilience.empty() ? std::vector<std::string>{""} : spec.resilience;
  std::vector<CampaignRun> all;
  std::vector<std::string> all_origin;
  for (std::size_t ei = 0; ei < spec.estimators.size(); ++ei) {
    for (const std::string& res : passes) {
      for (std::size_t i = 0; i < spec.runs.size(); ++i) {
        CampaignRun run = spec.runs[i];
        // An external estimator starts itself: a family's init does not apply to it.
        if (!spec.estimators[ei].internal) {
          if (!run.init.empty() && run.family == "baseline") continue;
          run.init.clear();
        }
        run.estimator = ei;
        run.resilience = res;
        run.id = id_prefix(spec, ei, res) + run.id;
        all.push_back(std::move(run));
        all_origin.push_back(origin[i]);
      }
    }
  }
  spec.runs = std::move(all);
  origin = std::move(all_origin);
}

}  // namespace

std::pair<int, int> parse_shard(const std::string& s) {
  // Strict: two decimal integers, N at most kMaxShards (a shard per run is already more than a
  // cluster needs), so that nothing wraps when narrowed to int ("0/4294967296" was 0/0).
  const std::string want =
      "--shard: '" + s + "' must be I/N with integers 0 <= I < N <= " + std::to_string(kMaxShards);
  const auto slash = s.find('/');
  if (slash == std::string::npos) throw InputError(want);
  long long i = 0, n = 0;
  try {
    i = parse_int64(s.substr(0, slash), "--shard");
    n = parse_int64(s.substr(slash + 1), "--shard");
  } catch (const InputError&) {
    throw InputError(want);
  }
  if (n < 1 || n > kMaxShards || i < 0 || i >= n) throw InputError(want);
  return {static_cast<int>(i), static_cast<int>(n)};
}

// obj[key], a non-empty relative path string, made absolute against base_dir.
static void resolve_path_key(Json& obj, const char* key, const fs::path& base_dir) {
  if (!obj.contains(key) || !obj[key].is_string()) return;
  const fs::path p = obj[key].get<std::string>();
  if (!p.empty() && !p.is_absolute()) obj[key] = fs::absolute(base_dir / p).lexically_normal().string();
}

namespace {

/// Key `sequence`: {"path": DIR} (relative to the campaign file) or {"simulate": {...}}, whose
/// rig folder and trajectory file are relative to the campaign file too; default a simulated
/// sequence with the defaults.
void parse_sequence_key(JsonReader& r, const std::string& src, const fs::path& base_dir,
                        CampaignSpec& spec) {
  const Json* s = r.raw("sequence");
  if (!s) {
    spec.sequence = Json{{"simulate", Json::object()}};
    return;
  }
  if (!s->is_object() || (s->contains("path") == s->contains("simulate")))
    r.fail("sequence", "expected {\"path\": DIR} or {\"simulate\": {...}}");
  JsonReader sr(*s, src, "sequence");
  std::string path;
  sr.get("path", path);
  sr.raw("simulate");
  sr.finish();
  spec.sequence = *s;
  if (s->contains("path") && !fs::path(path).is_absolute())
    spec.sequence["path"] = (base_dir / path).lexically_normal().string();
  if (spec.sequence.contains("simulate") && spec.sequence["simulate"].is_object()) {
    Json& sim = spec.sequence["simulate"];
    resolve_path_key(sim, "rig", base_dir);
    if (sim.contains("trajectory") && sim["trajectory"].is_object())
      resolve_path_key(sim["trajectory"], "file", base_dir);
  }
}

/// Key `metrics`. The results table reads the scores `vifault run --eval` writes (se3; RPE over
/// 1 frame and 1 s): other settings would leave its columns empty, so they are refused here;
/// score a campaign's runs with other settings through `vifault eval`.
void parse_metrics_key(JsonReader& r, const std::string& src, CampaignSpec& spec) {
  if (const Json* m = r.raw("metrics")) {
    if (!m->is_object()) r.fail("metrics", "expected an object");
    JsonReader mr(*m, src, "metrics");
    std::string align = "se3", rpe = "1s";
    mr.get_enum("align", align, {"se3"});
    mr.get_enum("rpe_delta", rpe, {"1f", "1s"});
    mr.finish();
    spec.metrics = *m;
  }
  if (!spec.metrics.contains("align")) spec.metrics["align"] = "se3";
  if (!spec.metrics.contains("rpe_delta")) spec.metrics["rpe_delta"] = "1s";
}

/// Key `seeds`: a non-empty array of non-negative integers.
void parse_seeds_key(JsonReader& r, CampaignSpec& spec) {
  const Json* s = r.raw("seeds");
  if (!s) return;
  if (!s->is_array() || s->empty()) r.fail("seeds", "expected a non-empty array of seeds");
  spec.seeds.clear();
  for (const auto& e : *s) {
    if (!e.is_number_unsigned()) r.fail("seeds", "every seed must be a non-negative integer");
    spec.seeds.push_back(e.get<std::uint64_t>());
  }
}

/// Key `estimators`: names of shipped estimators or files (relative to the campaign file),
/// each once; default our filter alone.
void parse_estimators_key(JsonReader& r, const fs::path& base_dir, CampaignSpec& spec) {
  const Json* e = r.raw("estimators");
  if (!e) {
    spec.estimators.push_back(load_estimator(kInternalEstimator));
    return;
  }
  if (!e->is_array() || e->empty())
    r.fail("estimators", "expected a non-empty array of estimator names or files");
  std::set<std::string> names;
  for (const auto& v : *e) {
    if (!v.is_string()) r.fail("estimators", "every element must be a string, got " + v.dump());
    std::string ref = v.get<std::string>();
    // A file path is relative to the campaign file; a bare name is a shipped estimator.
    const bool is_file = ref.find('/') != std::string::npos || fs::path(ref).extension() == ".json";
    if (is_file && !fs::path(ref).is_absolute()) ref = (base_dir / ref).lexically_normal().string();
    EstimatorSpec est;
    try {
      est = load_estimator(ref);
    } catch (const InputError& err) {
      r.fail("estimators", err.what());
    }
    if (!names.insert(est.name).second)
      r.fail("estimators", "estimator '" + est.name + "' is listed twice");
    spec.estimators.push_back(std::move(est));
  }
  spec.estimators_given = true;
}

/// Key `resilience`: "off" and/or "on", each once; only with internal estimators (the
/// mitigation is our filter's, msckf.resilience.mitigation).
void parse_resilience_key(JsonReader& r, CampaignSpec& spec) {
  const Json* v = r.raw("resilience");
  if (!v) return;
  const std::string want = "expected a non-empty array of \"off\" and/or \"on\"";
  if (!v->is_array() || v->empty()) r.fail("resilience", want + ", got " + v->dump());
  for (const auto& e : *v) {
    if (!e.is_string() || (e != "off" && e != "on"))
      r.fail("resilience", want + "; got the element " + e.dump());
    const std::string s = e.get<std::string>();
    if (std::find(spec.resilience.begin(), spec.resilience.end(), s) != spec.resilience.end())
      r.fail("resilience", "'" + s + "' is listed twice");
    spec.resilience.push_back(s);
  }
  for (const auto& est : spec.estimators)
    if (!est.internal)
      r.fail("resilience", "applies to the internal estimator only; estimator '" + est.name +
                               "' in 'estimators' is external (run it in a campaign without "
                               "'resilience')");
}

}  // namespace

CampaignSpec parse_campaign(const Json& j, const std::string& source, const fs::path& base_dir) {
  const std::string& src = source;
  JsonReader r(j, src);
  CampaignSpec spec;
  r.get("name", spec.name);
  if (spec.name.empty()) r.fail("name", "a campaign needs a non-empty name");
  r.get("description", spec.description);
  parse_sequence_key(r, src, base_dir, spec);
  std::string frontend = to_string(spec.frontend);
  r.get_enum("frontend", frontend, {"images", "simulated"});
  spec.frontend = parse_frontend_mode(frontend, r.source());
  r.get_enum("init", spec.init, {"static", "truth", "auto", "dynamic"});
  if (const Json* v = r.raw("vio")) {
    if (!v->is_object()) r.fail("vio", "expected an object (a VIO config)");
    spec.vio = *v;
  }
  parse_metrics_key(r, src, spec);
  parse_seeds_key(r, spec);
  parse_estimators_key(r, base_dir, spec);
  parse_resilience_key(r, spec);
  if (const Json* c = r.raw("choices")) spec.choices = *c;
  if (const Json* p = r.raw("paper")) spec.paper = *p;

  spec.runs.push_back({"baseline", "baseline", "fault-free", Json::object(),
                       Json{{"seed", 0}, {"faults", Json::array()}}, 0, 0, "", ""});
  // Where each run of one pass comes from in the file, for the folder-name check below.
  std::vector<std::string> origin{"the baseline"};
  std::set<std::string> ids{"baseline"};
  std::set<std::string> extra_inits;
  const Json* fams = r.raw("families");
  const Json* random = r.raw("random");
  if ((!fams && !random) || (fams && !fams->is_array()))
    r.fail("families", "expected an array of fault families (or the key 'random')");
  if (fams)
    for (std::size_t fi = 0; fi < fams->size(); ++fi)
      parse_family((*fams)[fi], src, "families[" + std::to_string(fi) + "]", spec, origin, ids,
                   extra_inits);
  if (random) add_random_runs(*random, src, spec, origin, ids);
  r.finish();
  add_init_baselines(spec, origin, extra_inits);
  expand_passes(spec, origin);
  check_run_dir_names(spec, origin, src);
  return spec;
}

std::string run_init(const CampaignSpec& spec, const CampaignRun& run) {
  return run.init.empty() ? spec.init : run.init;
}

CampaignSpec load_campaign(const fs::path& file) {
  return parse_campaign(load_json_file(file), file.string(), file.parent_path());
}

std::string baseline_id(const CampaignSpec& spec, const CampaignRun& run) {
  return id_prefix(spec, run.estimator, run.resilience) +
         (run.init.empty() ? "baseline" : "baseline-init-" + run.init);
}

}  // namespace vifault::app
