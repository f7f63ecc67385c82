// Reads the .ot files of every node size through
// octomap::AbstractOcTree::read and nothing else: no symbol of the semmap
// map library is referenced, exactly like a tool that only loads maps. If
// the engine's static registration of the tree types was dropped by the
// linker (TOOLCHAIN.md pitfall 7: static archives, or --as-needed dropping
// the shared library), OctoMap returns NULL and this program fails.
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include <octomap/AbstractOcTree.h>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s IN_PREFIX\n", argv[0]);
    return 2;
  }
  for (const int slots : {4, 8, 16, 32}) {
    const std::string base = std::string(argv[1]) + "." + std::to_string(slots);
    const std::string type = "SemanticOcTree" + std::to_string(slots) + "_v2";
    std::unique_ptr<octomap::AbstractOcTree> tree(octomap::AbstractOcTree::read(base + ".ot"));
    if (tree == nullptr) {
      std::fprintf(stderr, "AbstractOcTree::read returned NULL: %s is not registered\n",
                   type.c_str());
      return 1;
    }
    if (tree->getTreeType() != type) {
      std::fprintf(stderr, "read a %s, expected %s\n", tree->getTreeType().c_str(), type.c_str());
      return 1;
    }
    std::size_t expected = 0;
    std::ifstream count(base + ".count");
    if (!(count >> expected) || expected != tree->size()) {
      std::fprintf(stderr, "%s has %zu nodes, the writer wrote %zu\n", type.c_str(), tree->size(),
                   expected);
      return 1;
    }
    std::printf("read %s with %zu nodes\n", type.c_str(), tree->size());
  }
  return 0;
}
