// Reads a .ot file through octomap::AbstractOcTree::read and nothing else:
// no symbol of the semmap map library is referenced, exactly like a tool
// that only loads maps. If the engine's static registration of
// SemanticOcTree was dropped by the linker (TOOLCHAIN.md pitfall 7: static
// archives, or --as-needed dropping the shared library), OctoMap returns
// NULL and this program fails.
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include <octomap/AbstractOcTree.h>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s IN.ot IN.count\n", argv[0]);
    return 2;
  }
  std::unique_ptr<octomap::AbstractOcTree> tree(octomap::AbstractOcTree::read(argv[1]));
  if (tree == nullptr) {
    std::fprintf(stderr, "AbstractOcTree::read returned NULL: SemanticOcTree is not registered\n");
    return 1;
  }
  if (tree->getTreeType() != "SemanticOcTree_v1") {
    std::fprintf(stderr, "read a %s, expected SemanticOcTree_v1\n", tree->getTreeType().c_str());
    return 1;
  }
  std::size_t expected = 0;
  std::ifstream count(argv[2]);
  if (!(count >> expected) || expected != tree->size()) {
    std::fprintf(stderr, "tree has %zu nodes, the writer wrote %zu\n", tree->size(), expected);
    return 1;
  }
  std::printf("read SemanticOcTree_v1 with %zu nodes\n", tree->size());
  return 0;
}
