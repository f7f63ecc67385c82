#include "semmap/core/class_table.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <sstream>

#include "semmap/core/strings.h"

namespace semmap {
namespace {
bool validName(std::string_view name) {
  if (name.empty() || name.size() > 64) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  });
}
}  // namespace

Result<ClassTable> ClassTable::create(std::vector<ClassInfo> classes, int ignore_value,
                                      std::string ignore_name) {
  if (classes.empty()) return invalidArgumentError("class table has no classes");
  if (static_cast<int>(classes.size()) > kMaxClasses) {
    return invalidArgumentError("class table has " + std::to_string(classes.size()) +
                                " classes; at most " + std::to_string(kMaxClasses) +
                                " are supported");
  }
  for (std::size_t i = 0; i < classes.size(); ++i) {
    if (classes[i].index != i) {
      return invalidArgumentError("class indices must be 0..C-1 without gaps; expected " +
                                  std::to_string(i) + ", got " + std::to_string(classes[i].index) +
                                  " (" + classes[i].name + ")");
    }
    if (!validName(classes[i].name)) {
      return invalidArgumentError("class " + std::to_string(i) + " has an invalid name '" +
                                  classes[i].name + "' (letters, digits, _ - . only, at most 64)");
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (equalsIgnoreCase(classes[i].name, classes[j].name)) {
        return invalidArgumentError("class name '" + classes[i].name + "' appears twice");
      }
    }
  }
  if (ignore_value < static_cast<int>(classes.size()) || ignore_value > 65535) {
    return invalidArgumentError("ignore value " + std::to_string(ignore_value) +
                                " must be above the class indices and at most 65535");
  }
  ClassTable table;
  table.classes_ = std::move(classes);
  table.ignore_value_ = ignore_value;
  table.ignore_name_ = std::move(ignore_name);
  return table;
}

Result<ClassTable> ClassTable::parse(std::string_view text, std::string_view source) {
  std::vector<ClassInfo> classes;
  std::optional<int> ignore_value;
  std::string ignore_name = "unlabelled";
  const std::string where(source);
  for (const ContentLine& line : contentLines(text)) {
    std::istringstream fields{std::string(line.text)};
    std::vector<std::string> tok;
    for (std::string t; fields >> t;) tok.push_back(t);
    if (tok.empty()) continue;
    const std::string at = where + ":" + std::to_string(line.number);
    if (tok.size() != 5) {
      return invalidArgumentError(at + ": expected 'index name r g b', got " +
                                  std::to_string(tok.size()) + " fields");
    }
    SEMMAP_ASSIGN_OR_RETURN(long long index, parseInt(tok[0], at + ": class index"));
    std::array<std::uint8_t, 3> rgb{};
    for (int c = 0; c < 3; ++c) {
      SEMMAP_ASSIGN_OR_RETURN(long long v, parseInt(tok[2 + c], at + ": colour"));
      if (v < 0 || v > 255)
        return invalidArgumentError(at + ": colour component " + tok[2 + c] + " not in 0..255");
      rgb[c] = static_cast<std::uint8_t>(v);
    }
    if (index < 0 || index > 65535)
      return invalidArgumentError(at + ": class index " + tok[0] + " not in 0..65535");
    if (index == static_cast<long long>(classes.size())) {
      classes.push_back({static_cast<ClassId>(index), tok[1], rgb});
    } else if (index > static_cast<long long>(classes.size())) {
      // The first index past a gap is the ignore value (e.g. 255), as long as
      // nothing follows it.
      if (ignore_value)
        return invalidArgumentError(at + ": more than one line after a gap in the class indices");
      ignore_value = static_cast<int>(index);
      ignore_name = tok[1];
    } else {
      return invalidArgumentError(at + ": class index " + tok[0] + " is out of order or repeated");
    }
    if (ignore_value && index != *ignore_value) {
      return invalidArgumentError(at + ": class lines after the ignore line " +
                                  std::to_string(*ignore_value));
    }
  }
  int ignore = ignore_value.value_or(classes.size() <= 255 ? 255 : 65535);
  auto table = create(std::move(classes), ignore, ignore_name);
  if (!table.isOk()) return table.status().withContext(where);
  return table;
}

Result<ClassTable> ClassTable::readFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return notFoundError("cannot open class table " + path);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse(buffer.str(), path);
}

std::string ClassTable::toText() const {
  std::ostringstream os;
  os << "# index name r g b\n";
  for (const auto& c : classes_) {
    os << c.index << ' ' << c.name << ' ' << int(c.rgb[0]) << ' ' << int(c.rgb[1]) << ' '
       << int(c.rgb[2]) << '\n';
  }
  os << ignore_value_ << ' ' << ignore_name_ << " 0 0 0\n";
  return os.str();
}

Status ClassTable::writeFile(const std::string& path) const {
  std::ofstream out(path);
  out << toText();
  out.close();
  if (!out) return internalError("cannot write class table " + path);
  return okStatus();
}

const ClassInfo& ClassTable::at(ClassId index) const {
  SEMMAP_CHECK(index < classes_.size())
      << "class index " << index << " out of range " << classes_.size();
  return classes_[index];
}

std::array<std::uint8_t, 3> ClassTable::color(ClassId index) const {
  if (index >= classes_.size()) return {0, 0, 0};
  return classes_[index].rgb;
}

std::optional<ClassId> ClassTable::find(std::string_view name) const {
  for (const auto& c : classes_) {
    if (equalsIgnoreCase(c.name, name)) return c.index;
  }
  return std::nullopt;
}

Result<ClassId> ClassTable::require(std::string_view name, std::string_view what) const {
  if (const std::optional<ClassId> id = find(name)) return *id;
  std::string known;
  for (const auto& c : classes_) known += (known.empty() ? "" : ", ") + c.name;
  return notFoundError(std::string(what) + ": class '" + std::string(name) +
                       "' is not in the classes (" + known + ")");
}

std::optional<ClassId> ClassTable::fromFileValue(int value) const {
  if (value == ignore_value_) return kIgnoreLabel;
  if (value >= 0 && value < size()) return static_cast<ClassId>(value);
  return std::nullopt;
}

bool operator==(const ClassTable& a, const ClassTable& b) {
  if (a.ignore_value_ != b.ignore_value_ || a.classes_.size() != b.classes_.size()) return false;
  for (std::size_t i = 0; i < a.classes_.size(); ++i) {
    if (a.classes_[i].name != b.classes_[i].name || a.classes_[i].rgb != b.classes_[i].rgb)
      return false;
  }
  return true;
}

}  // namespace semmap
