#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "semmap/core/result.h"

namespace semmap {

/// A class index in label images, forests and maps. Classes are 0..C-1 with
/// 0 the background (SPEC §1).
using ClassId = std::uint16_t;

/// The in-memory marker for "unlabelled / ignore": readers translate each
/// file's own ignore value (255 for uint8 PNGs, 65535 for uint16 unless the
/// class table names another) to this one, writers translate back.
inline constexpr ClassId kIgnoreLabel = 0xFFFF;

/// Upper bound on classes anywhere in the engine. Files that claim more are
/// rejected; the map's own (smaller) limit is documented in the map module.
inline constexpr int kMaxClasses = 256;

struct ClassInfo {
  ClassId index = 0;
  std::string name;
  std::array<std::uint8_t, 3> rgb{0, 0, 0};
};

/// The class table of SPEC §1 (`classes.txt`): `#` comments, then one line
/// per class `index name r g b`. Indices must be 0..C-1 without gaps; one
/// extra line may name the ignore value (`255 unlabelled 0 0 0`).
/// Value type; immutable after construction except through the factories.
class ClassTable {
 public:
  ClassTable() = default;

  /// Builds a table from classes 0..C-1 in order; `ignore_value` is the
  /// value label files use for "ignore" (255 for uint8, 65535 for uint16).
  static Result<ClassTable> create(std::vector<ClassInfo> classes, int ignore_value = 255,
                                   std::string ignore_name = "unlabelled");
  /// Parses the text of a classes.txt. `source` names the file in errors.
  static Result<ClassTable> parse(std::string_view text, std::string_view source = "classes.txt");
  static Result<ClassTable> readFile(const std::string& path);

  std::string toText() const;
  Status writeFile(const std::string& path) const;

  int size() const { return static_cast<int>(classes_.size()); }
  bool empty() const { return classes_.empty(); }
  const std::vector<ClassInfo>& classes() const { return classes_; }
  const ClassInfo& at(ClassId index) const;  ///< index < size(), else CHECK
  const std::string& name(ClassId index) const { return at(index).name; }
  std::array<std::uint8_t, 3> color(ClassId index) const;    ///< black for ignore
  std::optional<ClassId> find(std::string_view name) const;  ///< case-insensitive
  /// find() for a name a user gave: NOT_FOUND naming `what` (the option or
  /// field it came from) and listing the classes there are.
  Result<ClassId> require(std::string_view name, std::string_view what) const;

  /// The value label files use for ignore (255 or 65535 or as named).
  int fileIgnoreValue() const { return ignore_value_; }
  const std::string& ignoreName() const { return ignore_name_; }

  /// Maps a raw label-file value to a ClassId: kIgnoreLabel for the file's
  /// ignore value, nullopt for a value that is neither a class nor ignore.
  std::optional<ClassId> fromFileValue(int value) const;
  /// The inverse, for writers.
  int toFileValue(ClassId id) const { return id == kIgnoreLabel ? ignore_value_ : id; }

  friend bool operator==(const ClassTable& a, const ClassTable& b);

 private:
  std::vector<ClassInfo> classes_;
  int ignore_value_ = 255;
  std::string ignore_name_ = "unlabelled";
};

}  // namespace semmap
