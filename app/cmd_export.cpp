// vifault export: a sequence's calibration in other tools' formats (Kalibr, for the
// configurations of OpenVINS, Basalt, VINS-Fusion and ORB-SLAM3).
#include <cstdio>
#include <memory>
#include <string>

#include "vifault/app/command.hpp"
#include "vifault/app/kalibr.hpp"
#include "vifault/core/io.hpp"

namespace vifault::app {

void add_export_command(CLI::App& app, Action& action) {
  struct Options {
    std::string in, out;
    bool force = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand("export", "Write a sequence's calibration in another format");
  sub->require_subcommand(1);
  CLI::App* k = sub->add_subcommand(
      "kalibr", "Kalibr camchain-imucam.yaml and imu.yaml from the sequence's sensor.yaml files");
  k->add_option("--in", o->in, "EuRoC ASL sequence folder (holding mav0/)")->required();
  k->add_option("--out", o->out, "output folder")->required();
  k->add_flag("--force", o->force, "replace an existing output folder");
  k->callback([o, &action] {
    action = [o] {
      const Sequence seq = read_euroc(o->in);
      AtomicOutputDir dir(o->out, o->force);
      write_kalibr(seq, dir.path());
      dir.commit();
      std::printf("vifault export kalibr: %s/camchain-imucam.yaml, %s/imu.yaml\n", o->out.c_str(),
                  o->out.c_str());
      return 0;
    };
  });
}

}  // namespace vifault::app
