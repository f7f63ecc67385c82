#include "semmap/server/model_registry.h"

#include <system_error>

#include <spdlog/spdlog.h>

#include "semmap/forest/forest_io.h"

namespace semmap::server {

namespace fs = std::filesystem;

std::map<std::string, std::string> Model::parameters() const {
  std::map<std::string, std::string> p;
  const RandomForest& f = *forest;
  p["trees"] = std::to_string(f.numTrees());
  int depth = 0;
  std::size_t nodes = 0;
  for (const auto& t : f.trees()) {
    depth = std::max(depth, t.depth());
    nodes += t.nodes.size();
  }
  p["max_depth"] = std::to_string(depth);
  p["nodes"] = std::to_string(nodes);
  p["classes"] = std::to_string(f.numClasses());
  const auto& fp = f.featureParams();
  p["features"] = std::string(toString(fp.families));
  p["depth_normalized"] = fp.depth_normalized ? "true" : "false";
  p["max_offset"] = std::to_string(fp.max_offset);
  p["max_region"] = std::to_string(fp.max_region);
  const auto& tp = f.trainingParams();
  p["sampling"] = std::string(toString(tp.sampling));
  p["prior"] = std::string(toString(tp.prior));
  p["training_images"] = std::to_string(f.trainingStats().num_images);
  return p;
}

Result<ClassProbabilityImage> Model::label(const RgbdFrame& frame, int threads, int stride) const {
  FastLabellerOptions options = labeller->options();
  options.threads = threads;
  options.stride = stride;
  return labeller->label(frame, options);
}

Status ModelRegistry::Options::validate() const {
  if (extension.empty() || extension[0] != '.') {
    return invalidArgumentError("model extension '" + extension + "' must start with '.'");
  }
  return okStatus();
}

ModelRegistry::ScanReport ModelRegistry::rescan() {
  std::lock_guard<std::mutex> scan_lock(scan_mutex_);
  ScanReport report;
  std::map<std::string, Entry> next;
  if (!options_.model_dir.empty()) {
    std::error_code ec;
    fs::directory_iterator it(options_.model_dir, ec);
    if (ec) {
      report.errors.push_back(
          {options_.model_dir, notFoundError("model directory " + options_.model_dir +
                                             " cannot be read: " + ec.message())});
    } else {
      std::map<std::string, Entry> current;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        current = models_;
      }
      for (const fs::directory_entry& entry : it) {
        std::error_code fec;
        if (!entry.is_regular_file(fec) || entry.path().extension() != options_.extension) continue;
        const std::string name = entry.path().stem().string();
        const std::string file = entry.path().filename().string();
        const auto size = entry.file_size(fec);
        const auto mtime = entry.last_write_time(fec);
        if (fec) {
          report.errors.push_back(
              {file, notFoundError("model file " + file + ": " + fec.message())});
          continue;
        }
        std::filesystem::file_time_type calib_mtime{};
        {
          std::error_code cec;
          const auto t = fs::last_write_time(calibrationPathFor(entry.path().string()), cec);
          if (!cec) calib_mtime = t;
        }
        const auto old = current.find(name);
        if (old != current.end() && old->second.size == size && old->second.mtime == mtime &&
            old->second.calib_mtime == calib_mtime) {
          next[name] = old->second;
          continue;
        }
        Result<std::shared_ptr<const RandomForest>> forest = loadForest(entry.path().string());
        if (!forest.isOk()) {
          report.errors.push_back({file, forest.status()});
          if (old != current.end()) next[name] = old->second;
          continue;
        }
        Result<FastLabeller> labeller = FastLabeller::create(*forest);
        if (!labeller.isOk()) {
          report.errors.push_back({file, labeller.status()});
          if (old != current.end()) next[name] = old->second;
          continue;
        }
        auto model = std::make_shared<Model>();
        model->name = name;
        model->file = file;
        model->forest = std::move(forest).value();
        model->labeller = std::make_shared<const FastLabeller>(std::move(labeller).value());
        {
          // A broken calibration is reported and the model serves without
          // one (ranking by belief), rather than not at all.
          const std::string calib = calibrationPathFor(entry.path().string());
          std::error_code cec;
          if (std::filesystem::exists(calib, cec)) {
            Result<ObjectCalibration> cal = ObjectCalibration::load(calib);
            if (cal.isOk()) {
              model->calibration =
                  std::make_shared<const ObjectCalibration>(std::move(cal).value());
            } else {
              report.errors.push_back({file + ".calib", cal.status()});
            }
          }
        }
        {
          std::lock_guard<std::mutex> lock(mutex_);
          model->version = ++last_version_[name];
        }
        spdlog::info("model {} version {} loaded from {} ({} classes, {} trees)", name,
                     model->version, entry.path().string(), model->forest->numClasses(),
                     model->forest->numTrees());
        next[name] = Entry{std::move(model), size, mtime, calib_mtime};
      }
    }
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    models_ = next;
  }
  for (const auto& [name, e] : next) report.models.push_back(e.model);
  // One warning per problem, in one wording, at start and on every reload.
  for (const auto& e : report.errors)
    spdlog::warn("model file {} skipped: {}", e.file, e.status.toString());
  return report;
}

Result<std::shared_ptr<const Model>> ModelRegistry::find(const std::string& name) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = models_.find(name);
  if (it != models_.end()) return it->second.model;
  std::string known;
  for (const auto& [n, e] : models_) known += (known.empty() ? "" : ", ") + n;
  return notFoundError("model '" + name +
                       "' is not loaded (loaded: " + (known.empty() ? "none" : known) + ")");
}

std::vector<std::shared_ptr<const Model>> ModelRegistry::list() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::shared_ptr<const Model>> out;
  for (const auto& [n, e] : models_) out.push_back(e.model);
  return out;
}

int ModelRegistry::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(models_.size());
}

}  // namespace semmap::server
