#include "semmap/eval/truth_list.h"

#include <algorithm>
#include <fstream>
#include <limits>
#include <optional>

#include "semmap/core/strings.h"
#include "semmap/eval/object_eval.h"

namespace semmap {

Result<std::vector<ListedTruthObject>> readTruthObjectsCsv(const std::string& path) {
  std::ifstream f(path);
  if (!f) return notFoundError("--truth: cannot read " + path);
  std::string line;
  if (!std::getline(f, line)) return invalidArgumentError("--truth " + path + ": empty file");
  const std::vector<std::string> header = split(trim(line), ',');
  auto column = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (trim(header[i]) == name) return static_cast<int>(i);
    }
    return -1;
  };
  const int ci = column("class"), xi = column("cx"), yi = column("cy"), zi = column("cz"),
            ii = column("instance");
  if (ci < 0 || xi < 0 || yi < 0 || zi < 0) {
    return invalidArgumentError("--truth " + path + ": header must name class, cx, cy, cz (got '" +
                                line + "')");
  }
  std::vector<ListedTruthObject> out;
  int line_no = 1;
  while (std::getline(f, line)) {
    ++line_no;
    if (trim(line).empty()) continue;
    const std::vector<std::string> cells = split(trim(line), ',');
    const std::string where = "--truth " + path + ":" + std::to_string(line_no);
    if (static_cast<int>(cells.size()) <= std::max({ci, xi, yi, zi}))
      return invalidArgumentError(where + ": too few cells");
    ListedTruthObject t;
    t.class_name = std::string(trim(cells[static_cast<std::size_t>(ci)]));
    t.id = ii >= 0 && ii < static_cast<int>(cells.size())
               ? std::string(trim(cells[static_cast<std::size_t>(ii)]))
               : std::to_string(out.size() + 1);
    const int cols[3] = {xi, yi, zi};
    for (int k = 0; k < 3; ++k) {
      SEMMAP_ASSIGN_OR_RETURN(t.centroid_W[k],
                              parseDouble(trim(cells[static_cast<std::size_t>(cols[k])]), where));
    }
    out.push_back(std::move(t));
  }
  return out;
}

Result<std::vector<ListedTruthObject>> truthObjectsFromLabels(
    const std::vector<std::unique_ptr<FrameSource>>& sources, const std::string& class_name,
    const LabelTruthOptions& label_options) {
  if (label_options.count < 1) return invalidArgumentError("--truth-count: must be ≥ 1");
  TruthObjectOptions options;
  options.cell_m = label_options.cell_m;
  options.stride = label_options.stride;
  options.min_frames = label_options.min_frames;
  options.min_cells = 1;
  options.use_instances = false;
  SEMMAP_RETURN_IF_ERROR(options.validate());
  TruthObjectAccumulator truth(options);
  std::optional<ClassId> cls;
  for (const auto& source : sources) {
    const auto& table = source->classTable();
    if (!table) return invalidArgumentError("--truth-data " + source->path() + ": no labels");
    cls = table->find(class_name);
    if (!cls)
      return invalidArgumentError("--truth-data " + source->path() + ": no class '" + class_name +
                                  "'");
    for (std::size_t i = 0; i < source->size(); ++i) {
      SEMMAP_ASSIGN_OR_RETURN(RgbdFrame f, source->read(i));
      truth.add(f);
    }
  }
  std::vector<ListedTruthObject> out;
  if (!cls) return out;
  const std::vector<TruthObject> objects = truth.objects(*cls);
  for (std::size_t i = 0; i < objects.size() && static_cast<int>(i) < label_options.count; ++i) {
    ListedTruthObject t;
    // Appended, not "L" + to_string(): GCC 12's -Wstringop-overflow misfires
    // on the operator+ of a literal and a temporary here.
    t.id = "L";
    t.id += std::to_string(i + 1);
    t.class_name = class_name;
    t.centroid_W = objects[i].centroid_W;
    out.push_back(std::move(t));
  }
  return out;
}

std::pair<const ListedTruthObject*, double> nearestListedTruth(
    const std::vector<ListedTruthObject>& truth, std::string_view class_name,
    const Eigen::Vector3d& centroid_W) {
  const ListedTruthObject* best = nullptr;
  double best_d = std::numeric_limits<double>::infinity();
  for (const auto& t : truth) {
    if (!equalsIgnoreCase(t.class_name, class_name)) continue;
    const double d = (t.centroid_W - centroid_W).norm();
    if (d < best_d) {
      best_d = d;
      best = &t;
    }
  }
  return {best, best_d};
}

}  // namespace semmap
