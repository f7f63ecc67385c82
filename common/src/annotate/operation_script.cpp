#include "semmap/annotate/operation_script.h"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

namespace semmap::annotate {
namespace {

using nlohmann::json;

std::string typeName(const json& j) {
  return j.type_name();
}

/// Field access that names the operation and the field in every error.
class Fields {
 public:
  Fields(const json& object, std::string where) : j_(object), where_(std::move(where)) {}

  Status checkKnown(const std::set<std::string>& allowed) const {
    for (const auto& [key, value] : j_.items()) {
      if (!allowed.count(key)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        return invalidArgumentError(where_ + ": unknown field \"" + key + "\" (allowed: " + list +
                                    ")");
      }
    }
    return okStatus();
  }
  bool has(const std::string& key) const { return j_.contains(key); }
  Status missing(const std::string& key) const {
    return invalidArgumentError(where_ + ": field \"" + key + "\" is required");
  }
  Status wrong(const std::string& key, const std::string& expected) const {
    return invalidArgumentError(where_ + ": field \"" + key + "\" must be " + expected + ", got " +
                                typeName(j_.at(key)) + " " + j_.at(key).dump());
  }

  Result<std::string> string(const std::string& key) const {
    if (!has(key)) return missing(key);
    if (!j_.at(key).is_string()) return wrong(key, "a string");
    return j_.at(key).get<std::string>();
  }
  Result<long long> integer(const std::string& key) const {
    if (!has(key)) return missing(key);
    const json& v = j_.at(key);
    if (!v.is_number_integer()) return wrong(key, "an integer");
    return v.get<long long>();
  }
  Status number(const std::string& key, float& out) const {
    if (!has(key)) return okStatus();
    const json& v = j_.at(key);
    if (!v.is_number()) return wrong(key, "a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) return wrong(key, "a finite number");
    out = static_cast<float>(d);
    return okStatus();
  }
  Status optionalInt(const std::string& key, int& out) const {
    if (!has(key)) return okStatus();
    const json& v = j_.at(key);
    if (!v.is_number_integer()) return wrong(key, "an integer");
    const long long x = v.get<long long>();
    if (x < -1000000 || x > 1000000) return wrong(key, "an integer within ±1e6");
    out = static_cast<int>(x);
    return okStatus();
  }
  Result<Eigen::Vector2i> pixel(const std::string& key) const {
    if (!has(key)) return missing(key);
    const json& v = j_.at(key);
    if (!v.is_array() || v.size() != 2 || !v[0].is_number_integer() || !v[1].is_number_integer())
      return wrong(key, "a pixel [u, v] of two integers");
    const long long u = v[0].get<long long>(), w = v[1].get<long long>();
    if (std::llabs(u) > 100000 || std::llabs(w) > 100000)
      return wrong(key, "a pixel [u, v] within the image");
    return Eigen::Vector2i(static_cast<int>(u), static_cast<int>(w));
  }
  Status triple(const std::string& key, std::array<float, 3>& out) const {
    if (!has(key)) return okStatus();
    const json& v = j_.at(key);
    if (v.is_number()) {
      const double d = v.get<double>();
      out = {static_cast<float>(d), static_cast<float>(d), static_cast<float>(d)};
      return okStatus();
    }
    if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() ||
        !v[2].is_number())
      return wrong(key, "a number or [r, g, b] of three numbers");
    for (int c = 0; c < 3; ++c) out[c] = static_cast<float>(v[c].get<double>());
    return okStatus();
  }
  const std::string& where() const { return where_; }

 private:
  const json& j_;
  std::string where_;
};

Result<ClassTable> parseClasses(const json& j, const std::string& where) {
  if (!j.is_array() || j.empty())
    return invalidArgumentError(where + ": \"classes\" must be a non-empty array");
  std::vector<ClassInfo> classes;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string w = where + ": classes[" + std::to_string(i) + "]";
    if (!j[i].is_object()) return invalidArgumentError(w + " must be an object");
    Fields f(j[i], w);
    SEMMAP_RETURN_IF_ERROR(f.checkKnown({"index", "name", "color"}));
    ClassInfo info;
    SEMMAP_ASSIGN_OR_RETURN(const long long index, f.integer("index"));
    if (index != static_cast<long long>(i))
      return invalidArgumentError(w + ": field \"index\" must be " + std::to_string(i) +
                                  " (classes are 0..C-1 in order)");
    info.index = static_cast<ClassId>(index);
    SEMMAP_ASSIGN_OR_RETURN(info.name, f.string("name"));
    if (f.has("color")) {
      std::array<float, 3> rgb{0, 0, 0};
      SEMMAP_RETURN_IF_ERROR(f.triple("color", rgb));
      for (int c = 0; c < 3; ++c) {
        if (rgb[c] < 0 || rgb[c] > 255) return f.wrong("color", "[r, g, b] in 0..255");
        info.rgb[c] = static_cast<std::uint8_t>(rgb[c]);
      }
    }
    classes.push_back(std::move(info));
  }
  auto table = ClassTable::create(std::move(classes));
  if (!table.isOk()) return table.status().withContext(where + ": classes");
  return table;
}

Result<Operation> parseOperation(const json& j, std::size_t k, const std::string& source,
                                 const ClassTable& classes, const FrameNameResolver& frames) {
  std::string where = source + ": operation " + std::to_string(k);
  if (!j.is_object()) return invalidArgumentError(where + " must be an object, got " + j.dump());
  Fields f0(j, where);
  SEMMAP_ASSIGN_OR_RETURN(const std::string tool_name, f0.string("tool"));
  const auto tool = parseTool(tool_name);
  if (!tool) {
    return invalidArgumentError(where + ": field \"tool\": unknown tool \"" + tool_name +
                                "\" (rectangle, extract_plane, color_grow, depth_grow, "
                                "assign_class, pixel)");
  }
  where += " (" + tool_name + ")";
  Fields f(j, where);
  std::set<std::string> allowed{"image", "frame", "tool", "comment"};
  switch (*tool) {
    case Tool::kRectangle:
      allowed.insert({"from", "to"});
      break;
    case Tool::kExtractPlane:
      allowed.insert({"seed", "target", "distance_m", "angle_deg", "block_px"});
      break;
    case Tool::kColorGrow:
      allowed.insert({"seed", "target", "low", "high"});
      break;
    case Tool::kDepthGrow:
      allowed.insert({"seed", "target", "low_m", "high_m", "step_m"});
      break;
    case Tool::kAssignClass:
      allowed.insert({"class"});
      break;
    case Tool::kPixel:
      allowed.insert({"seed", "target", "radius_px"});
      break;
  }
  SEMMAP_RETURN_IF_ERROR(f.checkKnown(allowed));
  Operation op;
  op.tool = *tool;
  if (*tool == Tool::kExtractPlane) op.target = Target::kBackground;
  if (f.has("image")) {
    SEMMAP_ASSIGN_OR_RETURN(const long long image, f.integer("image"));
    if (image < 0) return f.wrong("image", "a frame index ≥ 0");
    op.image = static_cast<std::size_t>(image);
    if (f.has("frame")) {
      return invalidArgumentError(where + ": give \"image\" or \"frame\", not both");
    }
  } else if (f.has("frame")) {
    SEMMAP_ASSIGN_OR_RETURN(const std::string name, f.string("frame"));
    const auto index = frames ? frames(name) : std::nullopt;
    if (!index)
      return invalidArgumentError(where + ": field \"frame\": no frame named \"" + name + "\"");
    op.image = *index;
  } else {
    return f.missing("image");
  }
  if (*tool == Tool::kRectangle) {
    SEMMAP_ASSIGN_OR_RETURN(op.seed_px, f.pixel("from"));
    SEMMAP_ASSIGN_OR_RETURN(op.corner_px, f.pixel("to"));
  } else if (hasSeed(*tool)) {
    SEMMAP_ASSIGN_OR_RETURN(op.seed_px, f.pixel("seed"));
  }
  if (f.has("target")) {
    SEMMAP_ASSIGN_OR_RETURN(const std::string t, f.string("target"));
    const auto target = parseTarget(t);
    if (!target)
      return invalidArgumentError(where + ": field \"target\": \"" + t +
                                  "\" is neither foreground nor background");
    op.target = *target;
  } else if (*tool == Tool::kColorGrow || *tool == Tool::kDepthGrow || *tool == Tool::kPixel) {
    return f.missing("target");
  }
  SEMMAP_RETURN_IF_ERROR(f.triple("low", op.color_low));
  SEMMAP_RETURN_IF_ERROR(f.triple("high", op.color_high));
  SEMMAP_RETURN_IF_ERROR(f.number("low_m", op.depth_low_m));
  SEMMAP_RETURN_IF_ERROR(f.number("high_m", op.depth_high_m));
  SEMMAP_RETURN_IF_ERROR(f.number("step_m", op.depth_step_m));
  SEMMAP_RETURN_IF_ERROR(f.number("distance_m", op.plane_distance_m));
  SEMMAP_RETURN_IF_ERROR(f.number("angle_deg", op.plane_angle_deg));
  SEMMAP_RETURN_IF_ERROR(f.optionalInt("block_px", op.normal_block_px));
  SEMMAP_RETURN_IF_ERROR(f.optionalInt("radius_px", op.radius_px));
  if (*tool == Tool::kAssignClass) {
    if (!f.has("class")) return f.missing("class");
    const json& c = j.at("class");
    if (c.is_string()) {
      const auto id = classes.find(c.get<std::string>());
      if (!id) {
        std::string names;
        for (const auto& info : classes.classes()) names += (names.empty() ? "" : ", ") + info.name;
        return invalidArgumentError(where + ": field \"class\": unknown class \"" +
                                    c.get<std::string>() + "\" (classes: " + names + ")");
      }
      op.class_id = *id;
    } else if (c.is_number_integer()) {
      const long long id = c.get<long long>();
      if (id < 0 || id >= classes.size())
        return invalidArgumentError(where + ": field \"class\": class " + std::to_string(id) +
                                    " is not in the class table (0.." +
                                    std::to_string(classes.size() - 1) + ")");
      op.class_id = static_cast<ClassId>(id);
    } else {
      return f.wrong("class", "a class name or index");
    }
  }
  if (const Status s = op.validate(); !s.isOk()) return s.withContext(where);
  return op;
}

json pixelJson(const Eigen::Vector2i& p) {
  return json::array({p.x(), p.y()});
}
json tripleJson(const std::array<float, 3>& t) {
  return json::array({t[0], t[1], t[2]});
}

}  // namespace

Result<OperationScript> parseOperationScript(std::string_view text, std::string_view source_view,
                                             const ClassTable* fallback_classes,
                                             const FrameNameResolver& frames) {
  const std::string source(source_view);
  json root;
  try {
    root = json::parse(text.begin(), text.end());
  } catch (const json::exception& e) {
    return invalidArgumentError(source + ": not valid JSON: " + e.what());
  }
  if (!root.is_object())
    return invalidArgumentError(source + ": the top level must be an object, got " +
                                typeName(root));
  Fields top(root, source);
  SEMMAP_RETURN_IF_ERROR(top.checkKnown(
      {"version", "classes", "propagation", "color_offset_px", "unset", "operations", "comment"}));
  if (top.has("version")) {
    SEMMAP_ASSIGN_OR_RETURN(const long long version, top.integer("version"));
    if (version != 1)
      return invalidArgumentError(source + ": field \"version\": " + std::to_string(version) +
                                  " is not supported (this build reads version 1)");
  }
  OperationScript script;
  if (top.has("classes")) {
    SEMMAP_ASSIGN_OR_RETURN(script.classes, parseClasses(root.at("classes"), source));
  }
  if (top.has("propagation")) {
    SEMMAP_ASSIGN_OR_RETURN(const std::string p, top.string("propagation"));
    script.propagation = parsePropagation(p);
    if (!script.propagation)
      return invalidArgumentError(source + ": field \"propagation\": \"" + p +
                                  "\" is not seeds, map or seeds+map");
  }
  if (top.has("color_offset_px")) {
    SEMMAP_ASSIGN_OR_RETURN(script.color_offset_px, top.pixel("color_offset_px"));
  }
  if (top.has("unset")) {
    SEMMAP_ASSIGN_OR_RETURN(const std::string u, top.string("unset"));
    if (u != "background" && u != "unlabelled")
      return invalidArgumentError(source + ": field \"unset\": \"" + u +
                                  "\" is not background or unlabelled");
    script.unset_is_background = u == "background";
  }
  const ClassTable* classes = script.classes ? &*script.classes : fallback_classes;
  if (!top.has("operations")) return top.missing("operations");
  const json& ops = root.at("operations");
  if (!ops.is_array()) return top.wrong("operations", "an array");
  if (!classes) {
    for (const json& op : ops) {
      if (op.is_object() && op.contains("class"))
        return invalidArgumentError(source +
                                    ": operations name classes but there is no class table "
                                    "(give \"classes\" in the file or a labelled dataset)");
    }
  }
  static const ClassTable kEmpty;
  for (std::size_t k = 0; k < ops.size(); ++k) {
    SEMMAP_ASSIGN_OR_RETURN(Operation op,
                            parseOperation(ops[k], k, source, classes ? *classes : kEmpty, frames));
    script.operations.push_back(op);
  }
  return script;
}

Result<OperationScript> readOperationScript(const std::string& path,
                                            const ClassTable* fallback_classes,
                                            const FrameNameResolver& frames) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return notFoundError("cannot open operation file " + path);
  std::stringstream text;
  text << in.rdbuf();
  return parseOperationScript(text.str(), path, fallback_classes, frames);
}

std::string operationScriptToJson(const OperationScript& script, const ClassTable& classes) {
  json root;
  root["version"] = 1;
  if (script.classes) {
    json cs = json::array();
    for (const ClassInfo& c : script.classes->classes())
      cs.push_back(
          {{"index", c.index}, {"name", c.name}, {"color", {c.rgb[0], c.rgb[1], c.rgb[2]}}});
    root["classes"] = cs;
  }
  if (script.propagation) root["propagation"] = std::string(toString(*script.propagation));
  if (script.color_offset_px) root["color_offset_px"] = pixelJson(*script.color_offset_px);
  if (script.unset_is_background)
    root["unset"] = *script.unset_is_background ? "background" : "unlabelled";
  json ops = json::array();
  for (const Operation& op : script.operations) {
    json o;
    o["image"] = op.image;
    o["tool"] = std::string(toString(op.tool));
    switch (op.tool) {
      case Tool::kRectangle:
        o["from"] = pixelJson(op.seed_px);
        o["to"] = pixelJson(op.corner_px);
        break;
      case Tool::kExtractPlane:
        o["target"] = std::string(toString(op.target));
        o["seed"] = pixelJson(op.seed_px);
        o["distance_m"] = op.plane_distance_m;
        o["angle_deg"] = op.plane_angle_deg;
        o["block_px"] = op.normal_block_px;
        break;
      case Tool::kColorGrow:
        o["target"] = std::string(toString(op.target));
        o["seed"] = pixelJson(op.seed_px);
        o["low"] = tripleJson(op.color_low);
        o["high"] = tripleJson(op.color_high);
        break;
      case Tool::kDepthGrow:
        o["target"] = std::string(toString(op.target));
        o["seed"] = pixelJson(op.seed_px);
        o["low_m"] = op.depth_low_m;
        o["high_m"] = op.depth_high_m;
        o["step_m"] = op.depth_step_m;
        break;
      case Tool::kAssignClass:
        o["class"] =
            op.class_id < classes.size() ? json(classes.name(op.class_id)) : json(op.class_id);
        break;
      case Tool::kPixel:
        o["target"] = std::string(toString(op.target));
        o["seed"] = pixelJson(op.seed_px);
        o["radius_px"] = op.radius_px;
        break;
    }
    ops.push_back(o);
  }
  root["operations"] = ops;
  return root.dump(1) + "\n";
}

}  // namespace semmap::annotate
