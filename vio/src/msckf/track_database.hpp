#pragma once
// The feature tracks of the window that are not SLAM landmarks: per feature id, its
// observations in time order (at most one per camera and frame).
#include <algorithm>
#include <cstdint>
#include <iterator>
#include <map>
#include <vector>

#include "vifault/core/lie.hpp"
#include "vifault/core/time.hpp"

namespace vifault::vio {

struct TrackObs {
  TimeNs t_ns;
  int cam;
  Vec2 uv;  ///< distorted pixel [px]
  Vec2 m;   ///< undistorted normalized coordinates
};

class TrackDatabase {
 public:
  using Map = std::map<std::uint64_t, std::vector<TrackObs>>;

  /// Appends an observation of feature `id`; ignored (false) when the track already has one
  /// of this frame from this camera or a later one.
  bool add(std::uint64_t id, const TrackObs& o) {
    auto& v = tracks_[id];
    if (!v.empty() && v.back().t_ns == o.t_ns && v.back().cam >= o.cam) return false;
    v.push_back(o);
    return true;
  }
  /// Drops the observations at t_ns (a marginalized clone) and the tracks left empty.
  void remove_time(TimeNs t_ns) {
    for (auto it = tracks_.begin(); it != tracks_.end();) {
      auto& v = it->second;
      v.erase(std::remove_if(v.begin(), v.end(), [&](const TrackObs& o) { return o.t_ns == t_ns; }),
              v.end());
      it = v.empty() ? tracks_.erase(it) : std::next(it);
    }
  }
  void erase(std::uint64_t id) { tracks_.erase(id); }
  void clear() { tracks_.clear(); }

  /// The track of a feature in the database.
  const std::vector<TrackObs>& track(std::uint64_t id) const { return tracks_.at(id); }
  const Map& tracks() const { return tracks_; }
  std::size_t size() const { return tracks_.size(); }

 private:
  Map tracks_;
};

}  // namespace vifault::vio
