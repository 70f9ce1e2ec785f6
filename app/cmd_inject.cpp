// vifault inject: writes a faulted copy of a EuRoC sequence (see docs/faults.md).
#include <cstdio>
#include <memory>
#include <string>

#include "vifault/app/command.hpp"
#include "vifault/faults/faulted_sequence.hpp"

namespace vifault::app {

void add_inject_command(CLI::App& app, Action& action) {
  struct Options {
    std::string in, plan, out;
    bool force = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "inject", "Apply a fault plan to a EuRoC sequence and write the faulted sequence");
  sub->add_option("--in", o->in, "input EuRoC ASL folder (holding mav0/)")->required();
  sub->add_option("--faults", o->plan, "fault plan (JSON, see docs/faults.md)")->required();
  sub->add_option("--out", o->out, "output folder (EuRoC ASL + fault_events.csv, "
                                    "fault_summary.json, fault_plan.json)")->required();
  sub->add_flag("--force", o->force, "replace an existing output folder");
  sub->callback([o, &action] {
    action = [o] {
      const faults::FaultedSequence r =
          faults::write_faulted_sequence_files(o->in, o->plan, o->out, o->force);
      const Json& s = r.summary;
      std::printf("vifault inject: %s: %lld events; frames cam0 %lld/%lld, cam1 %lld/%lld; IMU %lld/%lld samples\n",
                  r.out_dir.string().c_str(), static_cast<long long>(s["events"].get<long long>()),
                  s["cam0_frames_out"].get<long long>(), s["frames_in"].get<long long>(),
                  s["cam1_frames_out"].get<long long>(), s["frames_in"].get<long long>(),
                  s["imu_samples_out"].get<long long>(), s["imu_samples_in"].get<long long>());
      return 0;
    };
  });
}

}  // namespace vifault::app
