// Opens semmap's exports as a tool built on stock OctoMap would: this
// program links liboctomap alone (nothing of semmap, so no custom tree type
// is registered; see read_tree.cpp for the opposite case).
//   read_exports_stock PREFIX EXPECT   PREFIX.ot and PREFIX.bt must hold the
//                                      voxels EXPECT lists (write_exports)
//   read_exports_stock --any OT BT     the files must open and hold occupied
//                                      voxels (exports of a real session)
// It also checks that PREFIX.semantic-ot is refused, i.e. that the format
// named "semantic-ot" is the one stock tools cannot open and "ot" is not.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include <octomap/AbstractOcTree.h>
#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>

namespace {

int fail(const std::string& what) {
  std::fprintf(stderr, "FAIL: %s\n", what.c_str());
  return 1;
}

std::size_t occupiedLeafVoxels(const octomap::OcTree& tree) {
  std::size_t n = 0;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it)
    if (tree.isNodeOccupied(*it)) n += static_cast<std::size_t>(1) << (3 * (16 - it.getDepth()));
  return n;
}

}  // namespace

int main(int argc, char** argv) {
  const bool any = argc == 4 && std::string(argv[1]) == "--any";
  if (!any && argc != 3) {
    std::fprintf(stderr, "usage: %s PREFIX EXPECT | --any OT BT\n", argv[0]);
    return 2;
  }
  const std::string ot = any ? argv[2] : std::string(argv[1]) + ".ot";
  const std::string bt = any ? argv[3] : std::string(argv[1]) + ".bt";

  std::unique_ptr<octomap::AbstractOcTree> read(octomap::AbstractOcTree::read(ot));
  if (read == nullptr) return fail("AbstractOcTree::read(" + ot + ") returned NULL");
  auto* color = dynamic_cast<octomap::ColorOcTree*>(read.get());
  if (color == nullptr) return fail(ot + " holds a " + read->getTreeType() + ", not a ColorOcTree");
  std::size_t color_voxels = 0;
  for (auto it = color->begin_leafs(), end = color->end_leafs(); it != end; ++it)
    if (color->isNodeOccupied(*it))
      color_voxels += static_cast<std::size_t>(1) << (3 * (16 - it.getDepth()));

  octomap::OcTree binary(0.1);
  if (!binary.readBinary(bt)) return fail("OcTree::readBinary(" + bt + ") failed");
  const std::size_t binary_voxels = occupiedLeafVoxels(binary);

  if (any) {
    if (color_voxels == 0 || binary_voxels != color_voxels) {
      return fail("ot has " + std::to_string(color_voxels) + " occupied voxels, bt " +
                  std::to_string(binary_voxels));
    }
    std::printf("stock OctoMap read %zu occupied voxels from %s and %s\n", color_voxels, ot.c_str(),
                bt.c_str());
    return 0;
  }

  std::ifstream expect(argv[2]);
  double resolution = 0;
  std::size_t occupied = 0;
  if (!(expect >> resolution >> occupied)) return fail("cannot read " + std::string(argv[2]));
  if (occupied == 0) return fail("the writer wrote no occupied voxel");
  if (std::abs(color->getResolution() - resolution) > 1e-9)
    return fail("ot resolution " + std::to_string(color->getResolution()));
  if (std::abs(binary.getResolution() - resolution) > 1e-9)
    return fail("bt resolution " + std::to_string(binary.getResolution()));
  if (color_voxels != occupied)
    return fail("ot has " + std::to_string(color_voxels) + " occupied voxels, expected " +
                std::to_string(occupied));
  if (binary_voxels != occupied)
    return fail("bt has " + std::to_string(binary_voxels) + " occupied voxels, expected " +
                std::to_string(occupied));
  unsigned kx, ky, kz;
  int r, g, b;
  std::size_t checked = 0;
  while (expect >> kx >> ky >> kz >> r >> g >> b) {
    const octomap::OcTreeKey key(static_cast<octomap::key_type>(kx),
                                 static_cast<octomap::key_type>(ky),
                                 static_cast<octomap::key_type>(kz));
    const octomap::ColorOcTreeNode* node = color->search(key);
    if (node == nullptr || !color->isNodeOccupied(node))
      return fail("voxel " + std::to_string(kx) + "," + std::to_string(ky) + "," +
                  std::to_string(kz) + " is not occupied in the ot");
    const octomap::ColorOcTreeNode::Color c = node->getColor();
    if (c.r != r || c.g != g || c.b != b) return fail("voxel colour differs from its class colour");
    const octomap::OcTreeNode* bin = binary.search(key);
    if (bin == nullptr || !binary.isNodeOccupied(bin)) return fail("voxel missing from the bt");
    ++checked;
  }
  if (checked != occupied) return fail("the expect file lists " + std::to_string(checked));

  // The full semantic tree is a type stock OctoMap does not know.
  std::unique_ptr<octomap::AbstractOcTree> semantic(
      octomap::AbstractOcTree::read(std::string(argv[1]) + ".semantic-ot"));
  if (semantic != nullptr) return fail("stock OctoMap opened the semantic-ot export");
  std::printf("stock OctoMap read %zu occupied voxels in class colours from .ot and .bt\n",
              occupied);
  return 0;
}
