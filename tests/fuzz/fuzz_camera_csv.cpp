// libFuzzer harness: a camera's data.csv inside a EuRoC folder (read_euroc: timestamps, and
// file names, which must be plain names: never a path out of cam0/data/).
#include <cstdlib>

#include "fuzz_sequence_util.hpp"
#include "vifault/core/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path& dir = vifault::fuzz::sequence_folder();
  const std::filesystem::path csv = dir / "mav0" / "cam0" / "data.csv";
  vifault::write_text_file(csv, vifault::fuzz::as_text(data, size));
  vifault::fuzz::expect_input_error_only([&] {
    const vifault::Sequence seq = vifault::read_euroc(dir);
    for (std::size_t i = 0; i < seq.cam0.filenames.size(); ++i) {
      // Every accepted name stays inside the data folder.
      const std::filesystem::path p = seq.image_path(0, i);
      if (p.parent_path() != dir / "mav0" / "cam0" / "data") __builtin_trap();
    }
  });
  return 0;
}
