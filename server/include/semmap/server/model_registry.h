#pragma once

/// @file
/// The forests the server can label with: every model file in the model
/// directory, loaded at start and on rescan (ReloadModels, SIGHUP).
///
/// Models are immutable and held by shared_ptr<const Model>: a session keeps
/// the exact model it was created with until it closes, even when a rescan
/// replaces or removes the file. Thread safe (one mutex, held only to swap
/// the table; loading runs outside it, rescans are serialised).

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/forest/fast_labeller.h"
#include "semmap/forest/random_forest.h"
#include "semmap/map/object_calibration.h"

namespace semmap::server {

struct Model {
  std::string name;  ///< file stem: "kitchen" for kitchen.forest
  /// 1 for a name's first load, +1 for each later load of a changed file
  /// under that name (counted per name, for the registry's lifetime).
  std::uint64_t version;
  std::string file;  ///< file name inside the model directory
  std::shared_ptr<const RandomForest> forest;
  /// Compiled once at load; shared by every session and batch (const).
  std::shared_ptr<const FastLabeller> labeller;
  /// The object calibration beside the model file (FILE.calib, written by
  /// `semmap calibrate`); null without one (queries rank by belief).
  std::shared_ptr<const ObjectCalibration> calibration;

  /// Human-readable forest parameters for ListModels.
  std::map<std::string, std::string> parameters() const;
  /// Labels `frame` with the compiled labeller, `threads` threads and
  /// labeller stride `stride` (1 = every pixel). Thread safe; the result's
  /// buffers may go back to `labeller->recycle()` when the caller is done.
  Result<ClassProbabilityImage> label(const RgbdFrame& frame, int threads, int stride) const;
};

struct ModelLoadError {
  std::string file;
  Status status;
};

class ModelRegistry {
 public:
  struct Options {
    std::string model_dir;  ///< empty: no models (sessions need ImportMap)
    std::string extension = ".forest";
    Status validate() const;
  };

  struct ScanReport {
    std::vector<std::shared_ptr<const Model>> models;  ///< after the scan, by name
    std::vector<ModelLoadError> errors;                ///< skipped files
  };

  explicit ModelRegistry(Options options) : options_(std::move(options)) {}

  /// Rescans the directory: new and changed files (size or mtime) are
  /// loaded, unchanged ones keep their Model, vanished ones are dropped. A
  /// file that fails to load is skipped and reported; if it replaced a
  /// working model of the same name, that model stays. A missing directory
  /// is an error in the report, not a failure. Every error is logged here,
  /// once, as "model file F skipped: why" (callers need not log them again).
  ScanReport rescan();

  /// kNotFound naming the model and listing the loaded ones.
  Result<std::shared_ptr<const Model>> find(const std::string& name) const;
  std::vector<std::shared_ptr<const Model>> list() const;
  int size() const;

 private:
  struct Entry {
    std::shared_ptr<const Model> model;
    std::uintmax_t size = 0;
    std::filesystem::file_time_type mtime;
    /// Of FILE.calib; the default value when there is none. A new, changed
    /// or removed calibration reloads the model.
    std::filesystem::file_time_type calib_mtime{};
  };
  Options options_;
  std::mutex scan_mutex_;  // serialises rescans
  mutable std::mutex mutex_;
  std::map<std::string, Entry> models_;
  std::map<std::string, std::uint64_t> last_version_;  // per model name
};

}  // namespace semmap::server
