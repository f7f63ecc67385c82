// Writes one .ot file per node size (PREFIX.<slots>.ot) and its node count
// (PREFIX.<slots>.count) for read_tree, which runs as a separate process
// (ctest fixture), so the reader's only link to the tree types is OctoMap's
// factory.
#include <cstdio>
#include <fstream>
#include <string>

#include "semmap/map/semantic_octree.h"

namespace {

template <int N>
bool writeTree(const std::string& prefix) {
  semmap::SemanticOcTreeT<N> tree(0.05, 3);
  for (int i = 0; i < 40; ++i) {
    const octomap::OcTreeKey key(static_cast<octomap::key_type>(32768 + i), 32768,
                                 static_cast<octomap::key_type>(32768 + i / 3));
    auto* node = tree.setNodeValue(key, 2.0f, true);
    node->setQuantisedLogBelief(0, static_cast<std::int16_t>(-10 * i));
    node->setObservationCount(static_cast<std::uint32_t>(i));
  }
  tree.updateInnerOccupancy();
  const std::string base = prefix + "." + std::to_string(N);
  if (!tree.write(base + ".ot")) {
    std::fprintf(stderr, "cannot write %s.ot\n", base.c_str());
    return false;
  }
  std::ofstream count(base + ".count");
  count << tree.size() << "\n";
  return static_cast<bool>(count);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_PREFIX\n", argv[0]);
    return 2;
  }
  const std::string prefix = argv[1];
  const bool ok = writeTree<4>(prefix) && writeTree<8>(prefix) && writeTree<16>(prefix) &&
                  writeTree<32>(prefix);
  return ok ? 0 : 1;
}
