#pragma once

#include <string>
#include <vector>

#include "semmap/core/check.h"
#include "semmap/core/class_table.h"

namespace semmap::testing {

/// background, floor, box, mug, ... with distinct colours; n ≤ 16.
inline ClassTable mapTestClasses(int n = 3) {
  static const char* kNames[] = {"background", "floor", "box", "mug", "chair", "table",
                                 "book",       "cup",   "c8",  "c9",  "c10",   "c11",
                                 "c12",        "c13",   "c14", "c15"};
  std::vector<ClassInfo> classes;
  for (int c = 0; c < n; ++c) {
    classes.push_back(
        {static_cast<ClassId>(c),
         kNames[c],
         {static_cast<std::uint8_t>(40 * c % 256), static_cast<std::uint8_t>(255 - 30 * c),
          static_cast<std::uint8_t>(90 + 10 * c)}});
  }
  auto table = ClassTable::create(classes);
  SEMMAP_CHECK(table.isOk()) << table.status().toString();
  return *table;
}

}  // namespace semmap::testing
