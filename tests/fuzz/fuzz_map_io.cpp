// The map file reader: bytes -> SemanticMap, and a round trip of what it
// accepts.
#include "fuzz_target.h"
#include "semmap/core/check.h"
#include "semmap/map/semantic_map.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace semmap;
  Result<SemanticMap> map = SemanticMap::deserialize(fuzz::asText(data, size), "fuzz");
  if (!map.isOk()) return 0;
  const std::string again = map->serialize();
  Result<SemanticMap> reread = SemanticMap::deserialize(again, "fuzz round trip");
  SEMMAP_CHECK(reread.isOk()) << "a map that loaded does not reload: "
                              << reread.status().toString();
  return 0;
}
