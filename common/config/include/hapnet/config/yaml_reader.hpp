#pragma once
/// @file
/// Strict, typed reading of YAML configuration files. Every error names the file, the line and
/// column, the key path and the offending value. Keys that are present but never read are
/// reported as unknown by Finish(), so a typo never silently falls back to a default. Nothing
/// here implements an equation of Shimono, Hatta and Motoi (2013). Numbers are read as written;
/// their units are those the caller's key names (e.g. `_s`, `_m`, `_N`).

#include <yaml-cpp/yaml.h>

#include <functional>
#include <limits>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace hapnet::config {

/// A configuration error. what() is "FILE:LINE:COL: key 'a.b': message".
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Inclusive numeric range.
struct Range {
  /// Lower bound; included unless exclusive_min.
  double min = -std::numeric_limits<double>::infinity();
  /// Upper bound, included.
  double max = std::numeric_limits<double>::infinity();
  /// Whether min itself is excluded (for "must be > 0").
  bool exclusive_min = false;
};

/// Strictly positive numbers.
inline constexpr Range kPositive{0.0, std::numeric_limits<double>::infinity(), true};
/// Numbers >= 0.
inline constexpr Range kNonNegative{0.0, std::numeric_limits<double>::infinity(), false};

/// A YAML mapping being read. Records which keys were read. No equation of the paper.
class MapReader {
 public:
  /// Loads @p path. @throws ConfigError if unreadable, not YAML, or not a mapping at top level.
  static MapReader LoadFile(const std::string& path);
  /// Parses @p text as if it were the file @p name (for tests and embedded defaults).
  /// @throws ConfigError if @p text is not YAML or not a mapping at top level.
  static MapReader LoadString(const std::string& text, const std::string& name);

  /// Reads an already parsed mapping that came from file @p name.
  /// @throws ConfigError if @p node is not a mapping.
  static MapReader FromNode(YAML::Node node, const std::string& name);
  /// The underlying YAML node.
  const YAML::Node& node() const noexcept { return node_; }

  /// Whether @p key is present.
  bool Has(const std::string& key) const;

  /// A number; @p fallback when absent. @throws ConfigError on a wrong type or out of range.
  double Number(const std::string& key, double fallback, Range range = {});
  /// A number that must be present. @throws ConfigError if absent, of a wrong type or out of
  ///   range.
  double RequiredNumber(const std::string& key, Range range = {});
  /// An integer; @p fallback when absent. @throws ConfigError if not an integer or outside
  ///   [min, max].
  long Integer(const std::string& key, long fallback, long min, long max);
  /// A boolean; @p fallback when absent. @throws ConfigError if not true or false.
  bool Boolean(const std::string& key, bool fallback);
  /// A string; @p fallback when absent. If @p allowed is non-empty the value must be one of them.
  /// @throws ConfigError if not a scalar or not one of @p allowed.
  std::string String(const std::string& key, const std::string& fallback,
                     const std::vector<std::string>& allowed = {});
  /// A string that must be present. @throws ConfigError if absent or as String().
  std::string RequiredString(const std::string& key, const std::vector<std::string>& allowed = {});
  /// A list of numbers; @p fallback when absent. Sizes outside [min_size, max_size] are refused.
  /// @throws ConfigError if not a list, of a refused size, or an item is not a number in range.
  std::vector<double> NumberList(const std::string& key, const std::vector<double>& fallback,
                                 std::size_t min_size, std::size_t max_size, Range range = {});
  /// Either a single number (broadcast to @p size) or a list of exactly @p size numbers.
  /// @throws ConfigError on a wrong type, another size, or a value out of range.
  std::vector<double> NumberOrList(const std::string& key, double fallback, std::size_t size,
                                   Range range = {});
  /// A nested mapping; an empty mapping when absent. @throws ConfigError if not a mapping.
  MapReader Map(const std::string& key);
  /// A list of mappings that must be present and non-empty. @throws ConfigError if absent,
  ///   empty, not a list, or an item is not a mapping.
  std::vector<MapReader> MapList(const std::string& key);

  /// @throws ConfigError naming the first key that was present but never read.
  void Finish() const;

  /// Throws a ConfigError located at @p key (or at this mapping if @p key is empty).
  /// @throws ConfigError always.
  [[noreturn]] void Fail(const std::string& key, const std::string& message) const;

  /// Name of the file this mapping came from (as given to LoadFile, LoadString or FromNode).
  const std::string& file() const noexcept { return *file_; }
  /// Dotted path of this mapping from the document root ("" at the root).
  const std::string& path() const noexcept { return path_; }

 private:
  MapReader(YAML::Node node, std::shared_ptr<const std::string> file, std::string path);
  YAML::Node Get(const std::string& key);
  std::string KeyPath(const std::string& key) const;
  std::string Location(const YAML::Node& node) const;
  double ToNumber(const YAML::Node& node, const std::string& key, Range range) const;

  YAML::Node node_;
  std::shared_ptr<const std::string> file_;
  std::string path_;
  std::set<std::string> read_;
};

/// Whether @p path names an existing file or folder. Never throws: a path the system refuses
/// (too long, unreadable folder) does not exist (found by fuzz_yaml_configs: std::filesystem's
/// throwing exists() escaped the config readers). No equation of the paper.
bool FileExists(const std::string& path) noexcept;

/// @p path as written in @p config_file: absolute or empty paths unchanged, relative ones taken
/// relative to the folder of @p config_file. No equation of the paper.
std::string RelativeTo(const std::string& config_file, const std::string& path);

/// Loads @p path; if it starts with `base: other.yaml` (relative to it), loads that first, calls
/// @p validate_base on it (so that an error in a base names the base file), then overrides it
/// key by key with this file (mappings merge, lists and scalars replace). Every value keeps the
/// line and column of the file it came from. Relative paths under the dotted keys
/// @p path_keys (e.g. "drive.scenario") are taken relative to the file that sets them.
/// No equation of the paper.
/// @throws ConfigError on unreadable files, a missing base, or a chain deeper than 8.
MapReader LoadWithBase(const std::string& path,
                       const std::function<void(MapReader&)>& validate_base,
                       const std::vector<std::string>& path_keys = {});

}  // namespace hapnet::config
