// The model file reader: bytes -> RandomForest, and a round trip of what it
// accepts.
#include <vector>

#include "fuzz_target.h"
#include "semmap/core/check.h"
#include "semmap/forest/forest_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace semmap;
  const std::vector<std::uint8_t> bytes(data, data + size);
  Result<RandomForest> forest = deserializeForest(bytes, "fuzz");
  if (!forest.isOk()) return 0;
  const std::vector<std::uint8_t> again = serializeForest(*forest);
  Result<RandomForest> reread = deserializeForest(again, "fuzz round trip");
  SEMMAP_CHECK(reread.isOk()) << "a forest that loaded does not reload: "
                              << reread.status().toString();
  return 0;
}
