// libFuzzer harness: frame stores (FrameStore: the magic line, the JSON header checked against
// the sequence, the size, then every image read back). The sequence is a small simulated one
// with 8x6-pixel cameras; when the first byte is odd the harness writes a valid header itself
// and the fuzzer's bytes follow it, so that the size check and the image reads are reached.
#include "fuzz_sequence_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/frame_store.hpp"

namespace {

const vifault::Sequence& tiny() {
  static const vifault::Sequence seq = [] {
    vifault::Sequence s = vifault::fuzz::small_sequence();
    s.root = vifault::fuzz::sequence_folder();
    s.cam0.t_ns.resize(3);
    s.cam0.filenames.resize(3);
    s.cam1.t_ns.resize(3);
    s.cam1.filenames.resize(3);
    for (auto* c : {&s.cam0.calib, &s.cam1.calib}) {
      const vifault::CameraModel& m = c->model;
      c->model = vifault::CameraModel(8, 6, m.intrinsics(), m.model(), m.distortion());
    }
    return s;
  }();
  return seq;
}

// What FrameStore::build writes before the pixels: the magic line, the header, zeros to 4096.
std::string valid_header(const vifault::Sequence& s) {
  vifault::Json j;
  j["frames"] = s.cam0.t_ns.size();
  j["width"] = {s.cam0.calib.model.width(), s.cam1.calib.model.width()};
  j["height"] = {s.cam0.calib.model.height(), s.cam1.calib.model.height()};
  j["key"] = vifault::FrameStore::key(s);
  std::string h = "vifault-frames 1\n" + j.dump() + "\n";
  h.resize(4096, '\0');
  return h;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static vifault::fuzz::InputFile file("frames.bin");
  if (size < 1) return 0;
  const vifault::Sequence& seq = tiny();
  std::string bytes = (data[0] & 1) ? valid_header(seq) : std::string();
  bytes += vifault::fuzz::as_text(data + 1, size - 1);
  const auto& p = file.write(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  vifault::fuzz::expect_input_error_only([&] {
    const vifault::FrameStore store(seq, p);
    for (std::size_t i = 0; i < seq.cam0.t_ns.size(); ++i)
      for (int c = 0; c < 2; ++c)
        if (store.image(c, i).total() != 48) __builtin_trap();
  });
  return 0;
}
