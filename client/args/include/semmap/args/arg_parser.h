#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/core/strings.h"

namespace semmap {

/// A small command-line parser shared by `semmap` and `semmap-server`
/// (client/args: the engine has no command line; it uses only the string
/// helpers of semmap/core/strings.h).
///
/// Accepts `--name value`, `--name=value`, repeated options (`--data a
/// --data b`), boolean flags (`--verbose`) and positional arguments. Every
/// option is declared first so that unknown options and missing values are
/// reported with the option's name instead of being silently ignored. Parsing
/// never throws; conversion errors come back as kInvalidArgument.
class ArgParser {
 public:
  ArgParser(std::string program, std::string summary);

  /// An option that takes a value. `placeholder` appears in --help.
  ArgParser& option(std::string name, std::string placeholder, std::string help,
                    std::optional<std::string> default_value = std::nullopt);
  /// A boolean flag (no value).
  ArgParser& flag(std::string name, std::string help);
  /// `--old_name` is accepted as `--name` (declared before): an old
  /// spelling kept working after a rename; --help lists it beside the name.
  ArgParser& alias(std::string old_name, const std::string& name);
  /// A named positional argument (documentation only; order matters).
  ArgParser& positional(std::string name, std::string help, bool required = true);

  /// Parses argv-style arguments (without the program/subcommand name).
  /// `--help` sets helpRequested() and returns OK.
  Status parse(const std::vector<std::string>& args);

  bool helpRequested() const { return help_requested_; }
  std::string helpText() const;

  bool has(std::string_view name) const;  ///< given or defaulted
  bool flagSet(std::string_view name) const;
  std::string get(std::string_view name) const;  ///< "" if absent
  std::vector<std::string> getAll(std::string_view name) const;
  Result<int> getInt(std::string_view name) const;
  Result<double> getDouble(std::string_view name) const;
  const std::vector<std::string>& positionals() const { return positionals_; }

 private:
  struct Spec {
    std::string placeholder;
    std::string help;
    std::optional<std::string> default_value;
    bool is_flag = false;
  };
  struct PositionalSpec {
    std::string name;
    std::string help;
    bool required;
  };
  std::string program_;
  std::string summary_;
  std::vector<std::string> order_;
  std::map<std::string, Spec, std::less<>> specs_;
  std::map<std::string, std::string, std::less<>> aliases_;  // old name -> name
  std::vector<PositionalSpec> positional_specs_;
  std::map<std::string, std::vector<std::string>, std::less<>> values_;
  std::vector<std::string> positionals_;
  bool help_requested_ = false;
};

}  // namespace semmap
