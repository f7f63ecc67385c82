#include "semmap/args/arg_parser.h"

#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <sstream>

#include "semmap/core/check.h"

namespace semmap {

ArgParser::ArgParser(std::string program, std::string summary)
    : program_(std::move(program)), summary_(std::move(summary)) {
  flag("help", "show this help and exit");
}

ArgParser& ArgParser::option(std::string name, std::string placeholder, std::string help,
                             std::optional<std::string> default_value) {
  order_.push_back(name);
  specs_[std::move(name)] =
      Spec{std::move(placeholder), std::move(help), std::move(default_value), false};
  return *this;
}

ArgParser& ArgParser::flag(std::string name, std::string help) {
  order_.push_back(name);
  specs_[std::move(name)] = Spec{"", std::move(help), std::nullopt, true};
  return *this;
}

ArgParser& ArgParser::alias(std::string old_name, const std::string& name) {
  SEMMAP_CHECK(specs_.count(name) == 1);
  SEMMAP_CHECK(specs_.count(old_name) == 0);
  aliases_[std::move(old_name)] = name;
  return *this;
}

ArgParser& ArgParser::positional(std::string name, std::string help, bool required) {
  positional_specs_.push_back({std::move(name), std::move(help), required});
  return *this;
}

Status ArgParser::parse(const std::vector<std::string>& args) {
  values_.clear();
  positionals_.clear();
  help_requested_ = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg.size() > 2 && arg.rfind("--", 0) == 0) {
      std::string name = arg.substr(2);
      std::optional<std::string> inline_value;
      if (auto eq = name.find('='); eq != std::string::npos) {
        inline_value = name.substr(eq + 1);
        name = name.substr(0, eq);
      }
      if (const auto a = aliases_.find(name); a != aliases_.end()) name = a->second;
      auto it = specs_.find(name);
      if (it == specs_.end()) {
        return invalidArgumentError("unknown option --" + name + " (see " + program_ + " --help)");
      }
      if (it->second.is_flag) {
        if (inline_value) return invalidArgumentError("option --" + name + " takes no value");
        if (name == "help") help_requested_ = true;
        values_[name].push_back("1");
        continue;
      }
      if (inline_value) {
        values_[name].push_back(*inline_value);
      } else {
        if (i + 1 >= args.size()) {
          return invalidArgumentError("option --" + name + " needs a value " +
                                      it->second.placeholder);
        }
        values_[name].push_back(args[++i]);
      }
    } else {
      positionals_.push_back(arg);
    }
  }
  if (help_requested_) return okStatus();
  std::size_t required = 0;
  for (const auto& p : positional_specs_) required += p.required ? 1 : 0;
  if (positionals_.size() < required) {
    return invalidArgumentError("missing argument " + positional_specs_[positionals_.size()].name +
                                " (see " + program_ + " --help)");
  }
  if (positionals_.size() > positional_specs_.size()) {
    return invalidArgumentError("unexpected argument '" + positionals_[positional_specs_.size()] +
                                "' (see " + program_ + " --help)");
  }
  return okStatus();
}

std::string ArgParser::helpText() const {
  std::ostringstream os;
  os << "usage: " << program_;
  for (const auto& p : positional_specs_)
    os << (p.required ? " " : " [") << p.name << (p.required ? "" : "]");
  os << " [options]\n\n" << summary_ << "\n";
  if (!positional_specs_.empty()) {
    os << "\narguments:\n";
    for (const auto& p : positional_specs_) os << "  " << p.name << "\n      " << p.help << "\n";
  }
  os << "\noptions:\n";
  for (const auto& name : order_) {
    const Spec& s = specs_.at(name);
    os << "  --" << name;
    if (!s.is_flag) os << " " << s.placeholder;
    for (const auto& [old_name, target] : aliases_) {
      if (target == name) os << "  (also --" << old_name << ")";
    }
    os << "\n      " << s.help;
    if (s.default_value) os << " (default: " << *s.default_value << ")";
    os << "\n";
  }
  return os.str();
}

bool ArgParser::has(std::string_view name) const {
  if (values_.count(name)) return true;
  auto it = specs_.find(name);
  return it != specs_.end() && it->second.default_value.has_value();
}

bool ArgParser::flagSet(std::string_view name) const {
  return values_.count(name) > 0;
}

std::string ArgParser::get(std::string_view name) const {
  if (auto it = values_.find(name); it != values_.end()) return it->second.back();
  if (auto it = specs_.find(name); it != specs_.end() && it->second.default_value) {
    return *it->second.default_value;
  }
  return "";
}

std::vector<std::string> ArgParser::getAll(std::string_view name) const {
  if (auto it = values_.find(name); it != values_.end()) return it->second;
  if (auto it = specs_.find(name); it != specs_.end() && it->second.default_value) {
    return {*it->second.default_value};
  }
  return {};
}

Result<int> ArgParser::getInt(std::string_view name) const {
  SEMMAP_ASSIGN_OR_RETURN(long long v, parseInt(get(name), "--" + std::string(name)));
  if (v < INT32_MIN || v > INT32_MAX) {
    return invalidArgumentError("--" + std::string(name) + " is out of range: " + get(name));
  }
  return static_cast<int>(v);
}

Result<double> ArgParser::getDouble(std::string_view name) const {
  return parseDouble(get(name), "--" + std::string(name));
}

}  // namespace semmap
