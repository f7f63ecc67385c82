#include "cli/inspect_model.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>

#include "cli/cli_util.h"
#include "semmap/forest/feature_image.h"
#include "semmap/forest/forest_io.h"

namespace semmap::cli {

int inspectModelFile(const std::string& path, bool json) {
  auto loaded = loadForest(path);
  if (!loaded.isOk()) return reportError("inspect", loaded.status());
  const RandomForest& f = **loaded;
  const int C = f.numClasses();
  // The file's own format version (bytes 8..11 after the magic): loading
  // checked it is one this build reads.
  std::uint32_t format_version = 0;
  {
    std::ifstream in(path, std::ios::binary);
    char header[12] = {};
    if (in.read(header, sizeof(header))) std::memcpy(&format_version, header + 8, 4);
  }
  const double time_s = f.trainingStats().training_time_s;
  const bool has_time = std::isfinite(time_s);
  std::ostringstream os;
  int kind_use[kNumFeatureKinds] = {};
  struct TreeInfo {
    int nodes, leaves, depth;
  };
  std::vector<TreeInfo> infos;
  for (const DecisionTree& t : f.trees()) {
    for (const ForestNode& n : t.nodes) {
      if (!n.isLeaf()) ++kind_use[static_cast<int>(n.feature.kind)];
    }
    infos.push_back({t.numNodes(), t.numLeaves(C), t.depth()});
  }
  const FeatureParams& fp = f.featureParams();
  const TreeTrainingParams& tp = f.trainingParams();
  const TrainingStats& st = f.trainingStats();
  // The geometric families (issue 23): the normal options the forest was
  // trained with (a labeller computes its normals with the same ones) and
  // the geometry planes its splits read.
  const bool geometric = geometryPlanesOf(fp.families) != 0;
  const unsigned planes = f.geometryPlanes();
  std::string plane_names;
  for (const auto& [bit, name] :
       {std::pair{kGeometryNormalCamera, "camera-normal"},
        std::pair{kGeometryNormalWorld, "world-normal"}, std::pair{kGeometryHeight, "height"},
        std::pair{kGeometryVariation, "variation"}}) {
    if ((planes & bit) == 0) continue;
    if (!plane_names.empty()) plane_names += ",";
    plane_names += name;
  }
  const bool pose = (planes & kGeometryWorldFrame) != 0;
  if (json) {
    os << "{\n  \"path\": \"" << path << "\",\n  \"format_version\": " << format_version
       << ",\n  \"classes\": [";
    for (int c = 0; c < C; ++c) {
      const auto rgb = f.classes().color(static_cast<ClassId>(c));
      os << (c ? ", " : "") << "{\"index\": " << c << ", \"name\": \""
         << f.classes().name(static_cast<ClassId>(c)) << "\", \"rgb\": [" << int{rgb[0]} << ", "
         << int{rgb[1]} << ", " << int{rgb[2]}
         << "], \"prior\": " << f.prior()[static_cast<std::size_t>(c)] << "}";
    }
    os << "],\n  \"trees\": [";
    for (std::size_t t = 0; t < infos.size(); ++t) {
      os << (t ? ", " : "") << "{\"nodes\": " << infos[t].nodes
         << ", \"leaves\": " << infos[t].leaves << ", \"depth\": " << infos[t].depth << "}";
    }
    os << "],\n  \"feature_kind_splits\": {";
    for (int k = 0; k < kNumFeatureKinds; ++k) {
      os << (k ? ", " : "") << "\"" << toString(static_cast<FeatureKind>(k))
         << "\": " << kind_use[k];
    }
    os << "},\n  \"features\": {\"depth_normalized\": " << (fp.depth_normalized ? "true" : "false")
       << ", \"families\": \"" << toString(fp.families) << "\", \"max_offset\": " << fp.max_offset
       << ", \"max_region\": " << fp.max_region << "},\n";
    os << "  \"geometry\": ";
    if (geometric) {
      os << "{\"normal_block_px\": " << fp.normals.block_px
         << ", \"normal_step_px\": " << fp.normals.step_px
         << ", \"normal_max_relative_jump\": " << fp.normals.max_relative_jump << ", \"planes\": \""
         << plane_names << "\", \"needs_pose\": " << (pose ? "true" : "false") << "},\n";
    } else {
      os << "null,\n";
    }
    os << "  \"training\": {\"num_trees\": " << tp.num_trees
       << ", \"pixels_per_image\": " << tp.pixels_per_image
       << ", \"candidates_per_family\": " << tp.candidates_per_family
       << ", \"thresholds_per_feature\": " << tp.thresholds_per_feature
       << ", \"threshold_sample_pixels\": " << tp.threshold_sample_pixels
       << ", \"min_support\": " << tp.min_support << ", \"max_depth\": " << tp.max_depth
       << ", \"sampling\": \"" << toString(tp.sampling)
       << "\", \"class_weights\": " << (tp.class_weights ? "true" : "false") << ", \"prior\": \""
       << toString(tp.prior) << "\", \"seed\": " << tp.seed << ", \"images\": " << st.num_images
       << ", \"samples\": " << st.num_samples << ", \"time_s\": ";
    if (has_time) {
      os << time_s;
    } else {
      os << "null";
    }
    os << "}\n}\n";
  } else {
    os << "model " << path << " (format version " << format_version << ")\n";
    os << "classes (" << C << "), with the prior pi the outputs carry:\n";
    for (int c = 0; c < C; ++c) {
      char buf[128];
      std::snprintf(buf, sizeof(buf), "  %3d %-20s pi = %.4f\n", c,
                    f.classes().name(static_cast<ClassId>(c)).c_str(),
                    f.prior()[static_cast<std::size_t>(c)]);
      os << buf;
    }
    os << "trees (" << f.numTrees() << "):\n";
    for (std::size_t t = 0; t < infos.size(); ++t) {
      os << "  tree " << t << ": " << infos[t].nodes << " nodes, " << infos[t].leaves
         << " leaves, depth " << infos[t].depth << "\n";
    }
    os << "splits by feature kind:";
    for (int k = 0; k < kNumFeatureKinds; ++k)
      os << " " << toString(static_cast<FeatureKind>(k)) << " " << kind_use[k];
    os << "\nfeatures: " << (fp.depth_normalized ? "depth-normalised" : "unnormalised")
       << ", families " << toString(fp.families) << ", max offset " << fp.max_offset
       << ", max region " << fp.max_region << "\n";
    if (geometric) {
      os << "geometry: normals over " << fp.normals.block_px << "x" << fp.normals.block_px
         << " px blocks, step " << fp.normals.step_px << " px, max relative jump "
         << fp.normals.max_relative_jump << "; planes read "
         << (plane_names.empty() ? std::string("none") : plane_names)
         << (pose ? " (needs the frame's pose)" : "") << "\n";
    }
    os << "training: pixels/image " << tp.pixels_per_image << ", candidates/family "
       << tp.candidates_per_family << " (" << tp.thresholds_per_feature
       << " thresholds per feature, min/max over " << tp.threshold_sample_pixels
       << " pixels), min support " << tp.min_support << ", max depth " << tp.max_depth
       << ", sampling " << toString(tp.sampling) << ", class weights "
       << (tp.class_weights ? "on" : "off") << ", prior " << toString(tp.prior) << ", seed "
       << tp.seed << "\n";
    os << "trained on " << st.num_images << " images, " << st.num_samples << " pixels";
    if (has_time) {
      os << ", in " << time_s << " s\n";
    } else {
      os << " (the file does not record the training time)\n";
    }
  }
  std::fputs(os.str().c_str(), stdout);
  return kExitOk;
}

}  // namespace semmap::cli
