// libFuzzer harness: campaign files (app::load_campaign, which takes a path).
#include "fuzz_util.hpp"
#include "vifault/app/campaign.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static vifault::fuzz::InputFile file("campaign.json");
  const auto& p = file.write(data, size);
  vifault::fuzz::expect_input_error_only([&] { (void)vifault::app::load_campaign(p); });
  return 0;
}
