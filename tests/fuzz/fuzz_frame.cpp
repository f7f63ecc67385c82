// A serialised semmap.v1.Frame as a client sends it -> frameFromProto:
// message parsing, image decoding (header checks first) and validation,
// with and without the pose requirement.
#include "convert/convert.h"
#include "fuzz_target.h"
#include "semmap/core/check.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace semmap;
  v1::Frame frame;
  if (!frame.ParseFromArray(data, static_cast<int>(size))) return 0;
  convert::FrameOptions options;
  for (bool require_pose : {true, false}) {
    options.require_pose = require_pose;
    Result<RgbdFrame> out = convert::frameFromProto(frame, options);
    if (out.isOk()) SEMMAP_CHECK(out->validate().isOk()) << "accepted frame does not validate";
  }
  return 0;
}
