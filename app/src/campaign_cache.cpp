// The campaign's sequence (an existing folder, or simulated once into a cache shared by shards)
// and its decoded frame store; leftover partial folders of interrupted runs.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstdio>

#include "campaign_internal.hpp"
#include "vifault/app/version.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/frame_store.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/rng.hpp"

namespace fs = std::filesystem;

namespace vifault::app::campaign_internal {

namespace {

// An exclusive lock on a file for the lifetime of the object (flock; local file systems).
struct FileLock {
  int fd = -1;
  explicit FileLock(const fs::path& p) {
    fd = ::open(p.c_str(), O_RDWR | O_CREAT, 0644);
    if (fd >= 0) ::flock(fd, LOCK_EX);
  }
  ~FileLock() {
    if (fd >= 0) {
      ::flock(fd, LOCK_UN);
      ::close(fd);
    }
  }
};

}  // namespace

void remove_partials(const fs::path& dir, const std::set<std::string>& names) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  std::vector<fs::path> stale;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    // Exactly ".<name>.partial<pid>": a name may itself hold ".partial".
    const std::string n = e.path().filename().string();
    const auto pos = n.rfind(".partial");
    if (n.size() < 2 || n[0] != '.' || pos == std::string::npos || pos < 1 ||
        n.find_first_not_of("0123456789", pos + 8) != std::string::npos)
      continue;
    if (names.count(n.substr(1, pos - 1)) != 0) stale.push_back(e.path());
  }
  for (const auto& p : stale) fs::remove_all(p, ec);
}

void check_sequence_folder(const fs::path& p) {
  if (!fs::is_directory(p / "mav0"))
    throw InputError(p.string() + ": not a EuRoC ASL folder (no mav0/)");
}

fs::path prepare_sequence(const CampaignSpec& spec, const CampaignOptions& opt) {
  if (spec.sequence.contains("path")) {
    const fs::path p = spec.sequence["path"].get<std::string>();
    check_sequence_folder(p);
    return p;
  }

  const Json cfg = spec.sequence["simulate"];
  // Simulated feature tracks need no images: skip rendering (part of the cache key).
  const bool images = spec.frontend != FrontendMode::kSimulated;
  // kSequenceCacheVersion changes whenever the defaults that shape a simulated sequence change
  // (trajectory, IMU, renderer), so that an older cached sequence is not reused for a new one.
  constexpr const char* kSequenceCacheVersion = "3";  // 2: MSAA 4 by default; 3: stored PNGs
  std::string text = cfg.dump() + (images ? "" : "|no-images") + "|cache " + kSequenceCacheVersion;
  // A rig is part of the key by its files' contents, not only by its folder's name.
  if (cfg.contains("rig") && cfg["rig"].is_string() && !cfg["rig"].get<std::string>().empty()) {
    const fs::path rig = cfg["rig"].get<std::string>();
    for (const char* f : {"camchain-imucam.yaml", "imu.yaml"})
      if (fs::is_regular_file(rig / f)) text += std::string("|") + f + "\n" + read_text_file(rig / f);
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx",
                static_cast<unsigned long long>(fnv1a64(text + "|" + kVersion)));
  const fs::path dir = opt.cache_dir / ("sequence-" + std::string(hex));
  if (fs::is_directory(dir / "mav0")) {
    if (!opt.quiet) std::fprintf(stderr, "campaign: reusing cached sequence %s\n", dir.c_str());
    return dir;
  }
  fs::create_directories(opt.cache_dir);
  // Several shards may start at once: the first simulates, the others wait and reuse.
  FileLock lock(opt.cache_dir / ("sequence-" + std::string(hex) + ".lock"));
  if (fs::is_directory(dir / "mav0")) return dir;
  remove_partials(opt.cache_dir, {"sequence-" + std::string(hex)});
  const fs::path cfg_file = opt.cache_dir / ("sequence-" + std::string(hex) + ".json");
  write_text_file(cfg_file, cfg.dump(2) + "\n");
  if (!opt.quiet) std::fprintf(stderr, "campaign: simulating the sequence into %s\n", dir.c_str());
  const fs::path log = opt.cache_dir / ("sequence-" + std::string(hex) + ".log");
  std::vector<std::string> args = {opt.vifault_exe.string(), "simulate", "--config",
                                   cfg_file.string(), "--out", dir.string()};
  if (!images) args.push_back("--no-images");
  const int rc = exit_code(run_child({args, log, true}));
  if (rc != 0)
    throw RuntimeFailure("simulating the campaign's sequence failed (exit " + std::to_string(rc) +
                         "), see " + log.string());
  return dir;
}

fs::path prepare_frame_store(const fs::path& seq_dir, const CampaignOptions& opt) {
  const bool cached = fs::absolute(seq_dir).parent_path() == fs::absolute(opt.cache_dir);
  const fs::path file = cached ? fs::path(seq_dir.string() + ".frames") : opt.out / "frames.store";
  const Sequence seq = read_euroc(seq_dir);
  if (!seq.has_images) return {};
  auto valid = [&] {
    if (!fs::exists(file)) return false;
    try {
      FrameStore check(seq, file);
      return true;
    } catch (const InputError&) {
      return false;
    }
  };
  if (valid()) return file;
  FileLock lock(file.string() + ".lock");
  if (valid()) return file;
  if (!opt.quiet) std::fprintf(stderr, "campaign: decoding the images once into %s\n", file.c_str());
  FrameStore::build(seq, file);
  return file;
}

}  // namespace vifault::app::campaign_internal
