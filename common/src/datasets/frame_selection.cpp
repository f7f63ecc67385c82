#include "semmap/datasets/frame_source.h"

#include <cmath>

#include "semmap/core/strings.h"

namespace semmap {

bool globMatch(const std::string& pattern, const std::string& text) {
  // Iterative matcher with single-star backtracking: linear in practice and
  // no recursion depth to exploit.
  std::size_t p = 0, t = 0, star = std::string::npos, mark = 0;
  while (t < text.size()) {
    if (p < pattern.size() && (pattern[p] == '?' || pattern[p] == text[t])) {
      ++p;
      ++t;
    } else if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      mark = t;
    } else if (star != std::string::npos) {
      p = star + 1;
      t = ++mark;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

Result<FrameSelection> FrameSelection::parse(const std::string& text) {
  FrameSelection selection;
  selection.text_ = text;
  if (trim(text).empty()) return selection;
  for (const std::string& raw : split(text, ',')) {
    const std::string item(trim(raw));
    if (item.empty())
      return invalidArgumentError("frame selection '" + text + "' has an empty item");
    Item parsed;
    const bool numeric = item.find_first_not_of("0123456789: ") == std::string::npos;
    if (!numeric) {
      parsed.is_pattern = true;
      parsed.pattern = item;
    } else if (auto colon = item.find(':'); colon != std::string::npos) {
      const std::string a(trim(item.substr(0, colon)));
      const std::string b(trim(item.substr(colon + 1)));
      if (b.find(':') != std::string::npos)
        return invalidArgumentError("frame range '" + item + "' has two ':'");
      if (!a.empty()) {
        SEMMAP_ASSIGN_OR_RETURN(long long first, parseInt(a, "frame range start"));
        parsed.first = static_cast<std::size_t>(first);
      }
      parsed.last = SIZE_MAX;
      if (!b.empty()) {
        SEMMAP_ASSIGN_OR_RETURN(long long last, parseInt(b, "frame range end"));
        parsed.last = static_cast<std::size_t>(last);
      }
      if (parsed.last < parsed.first)
        return invalidArgumentError("frame range '" + item + "' ends before it starts");
    } else {
      SEMMAP_ASSIGN_OR_RETURN(long long index, parseInt(item, "frame index"));
      parsed.first = parsed.last = static_cast<std::size_t>(index);
    }
    selection.items_.push_back(std::move(parsed));
  }
  return selection;
}

bool FrameSelection::matches(std::size_t index, const std::string& name) const {
  if (items_.empty()) return true;
  for (const Item& item : items_) {
    if (item.is_pattern ? globMatch(item.pattern, name)
                        : (index >= item.first && index <= item.last))
      return true;
  }
  return false;
}

Status DatasetOptions::validate() const {
  SEMMAP_RETURN_IF_ERROR(depth_range.validate());
  if (depth_units_per_m < 0.0 || !std::isfinite(depth_units_per_m)) {
    return invalidArgumentError("depth units per metre must be >= 0 (0 = the layout's default)");
  }
  if (!scheme.empty() && scheme != "shape" && scheme != "object") {
    return invalidArgumentError("scheme '" + scheme + "' is not one of: shape, object");
  }
  if (!(max_time_difference_s > 0.0))
    return invalidArgumentError("max time difference must be positive");
  return okStatus();
}

}  // namespace semmap
