// Writes a SemanticOcTree .ot file and its node count for read_tree, which
// runs as a separate process (ctest fixture), so the reader's only link to
// the tree type is OctoMap's factory.
#include <cstdio>
#include <fstream>

#include "semmap/map/semantic_octree.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s OUT.ot OUT.count\n", argv[0]);
    return 2;
  }
  semmap::SemanticOcTree tree(0.05, 3);
  for (int i = 0; i < 40; ++i) {
    const octomap::OcTreeKey key(static_cast<octomap::key_type>(32768 + i), 32768,
                                 static_cast<octomap::key_type>(32768 + i / 3));
    semmap::SemanticOcTreeNode* node = tree.setNodeValue(key, 2.0f, true);
    node->setQuantisedLogBelief(0, static_cast<std::int16_t>(-10 * i));
    node->setObservationCount(static_cast<std::uint32_t>(i));
  }
  tree.updateInnerOccupancy();
  if (!tree.write(argv[1])) {
    std::fprintf(stderr, "cannot write %s\n", argv[1]);
    return 1;
  }
  std::ofstream count(argv[2]);
  count << tree.size() << "\n";
  return count ? 0 : 1;
}
