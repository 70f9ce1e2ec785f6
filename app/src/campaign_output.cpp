// The campaign's output folder: what may be written into an existing one, and `campaign merge`
// (shard folders gathered into one campaign folder, atomically).
#include <unistd.h>

#include <cstdio>

#include "campaign_internal.hpp"
#include "vifault/app/campaign.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"

namespace fs = std::filesystem;

namespace vifault::app {

using namespace campaign_internal;

namespace {

// What a campaign writes at the top of its folder (docs/campaigns.md, "Output"), the report's
// folder included; `name.tmp<pid>` is write_text_file's temporary file of one of them.
bool campaign_made(const std::string& n) {
  static const std::set<std::string> kNames = {
      "campaign.json",        "sequence.txt", "runs",         "plans",        "logs",
      "vs_baseline",          "results.csv",  "results.json", "frames.store", "frames.store.lock",
      "frames.store.partial", "report"};
  if (kNames.count(n) != 0) return true;
  const auto tmp = n.rfind(".tmp");
  if (tmp != std::string::npos && tmp + 4 < n.size() && kNames.count(n.substr(0, tmp)) != 0 &&
      n.find_first_not_of("0123456789", tmp + 4) == std::string::npos)
    return true;
  return n.rfind(".report.partial", 0) == 0;
}

std::string campaign_name_of(const std::string& text) {
  try {
    const Json j = Json::parse(text);
    if (j.is_object() && j.contains("name") && j["name"].is_string())
      return " '" + j["name"].get<std::string>() + "'";
  } catch (const std::exception&) {
  }
  return "";
}

// A shard folder's campaign.json, or InputError when the folder is not a campaign output.
std::string shard_campaign_text(const fs::path& sd) {
  std::error_code ec;
  if (!fs::is_directory(sd, ec))
    throw InputError(sd.string() + ": not a campaign output folder (" +
                     (fs::exists(sd, ec) ? "not a folder" : "no such folder") + ")");
  if (!fs::is_regular_file(sd / "campaign.json", ec))
    throw InputError(sd.string() + ": not a campaign output folder (no campaign.json)");
  if (!fs::is_directory(sd / "runs", ec))
    throw InputError(sd.string() + ": not a campaign output folder (no runs/)");
  return read_text_file(sd / "campaign.json");
}

// Copies a folder or file to `dst` through a temporary sibling and a rename, so that `dst`
// appears complete or not at all.
void copy_atomically(const fs::path& src, const fs::path& dst) {
  const fs::path tmp =
      dst.parent_path() / ("." + dst.filename().string() + ".partial" + std::to_string(::getpid()));
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::copy(src, tmp, fs::copy_options::recursive, ec);
  if (!ec) fs::rename(tmp, dst, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove_all(tmp, ignored);
    throw RuntimeFailure("cannot copy " + src.string() + " to " + dst.string() + ": " +
                         ec.message());
  }
}

// Adds to `out` what the shards hold and `out` lacks: every complete run of the campaign, the
// logs, sequence.txt.
void gather_shards(const CampaignSpec& spec, const std::vector<fs::path>& shards,
                   const fs::path& out) {
  std::set<std::string> names;
  for (const auto& r : spec.runs) names.insert(run_dir_name(r));
  fs::create_directories(out / "runs");
  fs::create_directories(out / "logs");
  std::error_code ec;
  for (const fs::path& sd : shards) {
    if (fs::exists(out, ec) && fs::equivalent(sd, out, ec)) continue;
    for (const auto& e : fs::directory_iterator(sd / "runs")) {
      const std::string n = e.path().filename().string();
      if (names.count(n) == 0 || !fs::is_regular_file(e.path() / "metrics.json", ec)) continue;
      const fs::path dst = out / "runs" / n;
      if (!fs::exists(dst / "metrics.json", ec)) copy_atomically(e.path(), dst);
    }
    if (fs::is_directory(sd / "logs", ec))
      for (const auto& e : fs::directory_iterator(sd / "logs")) {
        const fs::path dst = out / "logs" / e.path().filename();
        if (e.is_regular_file(ec) && !fs::exists(dst, ec)) copy_atomically(e.path(), dst);
      }
    if (fs::is_regular_file(sd / "sequence.txt", ec) && !fs::exists(out / "sequence.txt", ec))
      write_text_file(out / "sequence.txt", read_text_file(sd / "sequence.txt"));
  }
}

}  // namespace

namespace campaign_internal {

bool lies_within(const fs::path& p, const fs::path& dir) {
  std::error_code ec;
  const fs::path rel =
      fs::weakly_canonical(p, ec).lexically_relative(fs::weakly_canonical(dir, ec));
  return !rel.empty() && *rel.begin() != "..";
}

}  // namespace campaign_internal

void check_campaign_output(const fs::path& out, const fs::path& campaign_file,
                           const fs::path& cache_dir) {
  std::error_code ec;
  if (!fs::exists(out, ec)) return;
  if (!fs::is_directory(out, ec))
    throw InputError(out.string() + ": not a folder; use another --out or --force");
  if (fs::exists(out / "campaign.json", ec)) {
    if (read_text_file(out / "campaign.json") != read_text_file(campaign_file))
      throw InputError(out.string() + ": holds a different campaign" +
                       campaign_name_of(read_text_file(out / "campaign.json")) + " than " +
                       campaign_file.string() + "; use another --out or --force");
    return;
  }
  // No campaign.json yet: an empty folder, or one that another shard has just started on (it
  // makes its folders, and the sequence cache when --cache is inside OUT, before campaign.json).
  const fs::path cache = fs::absolute(cache_dir).lexically_normal();
  for (const auto& e : fs::directory_iterator(out)) {
    const std::string n = e.path().filename().string();
    if (campaign_made(n) || fs::absolute(e.path()).lexically_normal() == cache ||
        fs::equivalent(e.path(), cache_dir, ec))
      continue;
    throw InputError(out.string() + ": not a campaign output folder (it holds '" + n +
                     "' and no campaign.json); use another --out or --force");
  }
}

fs::path merge_campaign(const std::vector<fs::path>& shards, const fs::path& out, bool force) {
  if (shards.empty()) throw InputError("campaign merge: no shard folders given");
  // Every input is checked before anything is written.
  const std::string text = shard_campaign_text(shards.front());
  const fs::path reference = shards.front() / "campaign.json";
  for (std::size_t i = 1; i < shards.size(); ++i)
    if (shard_campaign_text(shards[i]) != text)
      throw InputError((shards[i] / "campaign.json").string() + ": holds another campaign" +
                       campaign_name_of(read_text_file(shards[i] / "campaign.json")) + " than " +
                       reference.string() + campaign_name_of(text) +
                       " (a shard of another campaign, or of an edited campaign file)");
  const CampaignSpec spec = load_campaign(reference);

  std::error_code ec;
  bool in_place = false;
  if (fs::exists(out, ec)) {
    const bool folder = fs::is_directory(out, ec);
    if (folder && fs::exists(out / "campaign.json", ec)) {
      in_place = read_text_file(out / "campaign.json") == text;
      if (!in_place && !force)
        throw InputError(out.string() + ": holds another campaign" +
                         campaign_name_of(read_text_file(out / "campaign.json")) + " than " +
                         reference.string() + campaign_name_of(text) +
                         "; use another --out or --force");
    } else if (!force && (!folder || !fs::is_empty(out, ec))) {
      throw InputError(out.string() + ": not a campaign output folder (" +
                       (folder ? "no campaign.json" : "not a folder") +
                       "); use another --out or --force");
    }
  }
  // Replacing OUT must not delete a shard inside it.
  if (!in_place && fs::exists(out, ec))
    for (const fs::path& sd : shards)
      if (lies_within(sd, out))
        throw InputError(out.string() + ": holds the shard folder " + sd.string() +
                         ", which replacing it would delete; use another --out");
  // Every run must be complete somewhere (checked here, so that the message names OUT and not
  // the temporary folder).
  std::vector<std::string> missing;
  for (const auto& r : spec.runs) {
    bool have =
        in_place && fs::is_regular_file(out / "runs" / run_dir_name(r) / "metrics.json", ec);
    for (const fs::path& sd : shards)
      have = have || fs::is_regular_file(sd / "runs" / run_dir_name(r) / "metrics.json", ec);
    if (!have) missing.push_back(r.id);
  }
  if (!missing.empty()) {
    std::string list;
    for (std::size_t i = 0; i < missing.size() && i < 5; ++i) list += (i ? ", " : "") + missing[i];
    throw InputError(out.string() + ": " + std::to_string(missing.size()) +
                     " runs are not complete in the shard folders (" + list +
                     (missing.size() > 5 ? ", ..." : "") + "); run or merge all shards first");
  }
  if (in_place) {
    // OUT is a folder of this campaign (often one of the shards, all of them writing into it):
    // only complete runs are added, each renamed into place, and the tables are rewritten. The
    // temporary folders of runs in progress there are left alone.
    gather_shards(spec, shards, out);
    collect_results(spec, out);
    return out;
  }
  // A new folder: built beside it and renamed into place when scored, so that a failed merge
  // leaves nothing (an empty or, with --force, any existing OUT is replaced).
  AtomicOutputDir dir(out, true);
  write_text_file(dir.path() / "campaign.json", text);
  gather_shards(spec, shards, dir.path());
  collect_results(spec, dir.path());
  dir.commit();
  return out;
}

}  // namespace vifault::app
