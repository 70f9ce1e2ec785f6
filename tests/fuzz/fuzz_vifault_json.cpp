// libFuzzer harness: a sequence's vifault.json (read_euroc: an object, `has_images` a boolean).
#include "fuzz_sequence_util.hpp"
#include "vifault/core/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path& dir = vifault::fuzz::sequence_folder();
  vifault::write_text_file(dir / "vifault.json", vifault::fuzz::as_text(data, size));
  vifault::fuzz::expect_input_error_only([&] { (void)vifault::read_euroc(dir); });
  return 0;
}
