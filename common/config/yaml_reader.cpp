#include "hapnet/config/yaml_reader.hpp"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

namespace hapnet::config {
namespace {

std::string Scalar(const YAML::Node& node) {
  if (node.IsScalar()) return node.Scalar();
  if (node.IsSequence()) return "a list";
  if (node.IsMap()) return "a mapping";
  return "null";
}

std::string DescribeRange(Range r) {
  std::ostringstream s;
  if (std::isinf(r.max)) {
    s << (r.exclusive_min ? "> " : ">= ") << r.min;
  } else if (std::isinf(r.min)) {
    s << "<= " << r.max;
  } else {
    s << "in " << (r.exclusive_min ? "(" : "[") << r.min << ", " << r.max << "]";
  }
  return s.str();
}

// Every key of every mapping must be a plain scalar: the readers look keys up by name, and a
// complex key ("? {a: 1}: v" or "[1, 2]: v") would otherwise escape them as a yaml-cpp
// conversion error. Iterative and bounded: aliases can make a small file a huge (or, with an
// anchor inside its own node, cyclic) graph.
void CheckKeys(const YAML::Node& root, const std::string& name) {
  constexpr std::size_t kMaxNodes = 100000;
  std::vector<YAML::Node> todo{root};
  std::size_t seen = 0;
  while (!todo.empty()) {
    const YAML::Node n = todo.back();
    todo.pop_back();
    if (++seen > kMaxNodes) {
      throw ConfigError(name + ": more than " + std::to_string(kMaxNodes) +
                        " YAML nodes (aliases that expand without end?): not a config file");
    }
    if (n.IsMap()) {
      for (const auto& kv : n) {
        if (!kv.first.IsScalar()) {
          const YAML::Mark m = kv.first.Mark();
          throw ConfigError(name + ":" + std::to_string(m.line + 1) + ":" +
                            std::to_string(m.column + 1) + ": a key must be a plain name, got " +
                            Scalar(kv.first));
        }
        todo.push_back(kv.second);
      }
    } else if (n.IsSequence()) {
      for (const auto& item : n) todo.push_back(item);
    }
  }
}

}  // namespace

MapReader::MapReader(YAML::Node node, std::shared_ptr<const std::string> file, std::string path)
    : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {}

MapReader MapReader::LoadString(const std::string& text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(name + ":" + std::to_string(e.mark.line + 1) + ":" +
                      std::to_string(e.mark.column + 1) + ": not valid YAML: " + e.msg);
  }
  CheckKeys(root, name);
  return FromNode(root, name);
}

MapReader MapReader::FromNode(YAML::Node node, const std::string& name) {
  if (!node.IsMap()) {
    throw ConfigError(name + ": expected a YAML mapping (key: value lines) at the top level");
  }
  return MapReader(node, std::make_shared<const std::string>(name), "");
}

MapReader MapReader::LoadFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open file for reading");
  std::stringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw ConfigError(path + ": read error");
  return LoadString(buffer.str(), path);
}

bool MapReader::Has(const std::string& key) const { return node_.IsMap() && node_[key]; }

std::string MapReader::KeyPath(const std::string& key) const {
  if (path_.empty()) return key;
  if (key.empty()) return path_;
  return path_ + "." + key;
}

std::string MapReader::Location(const YAML::Node& node) const {
  const YAML::Mark mark = node.Mark();
  if (mark.line < 0) return *file_;
  return *file_ + ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1);
}

void MapReader::Fail(const std::string& key, const std::string& message) const {
  YAML::Node at = node_;
  if (!key.empty() && node_.IsMap() && node_[key]) at = node_[key];
  throw ConfigError(Location(at) + ": key '" + KeyPath(key) + "': " + message);
}

YAML::Node MapReader::Get(const std::string& key) {
  read_.insert(key);
  if (!node_.IsMap()) return YAML::Node();
  return node_[key];
}

double MapReader::ToNumber(const YAML::Node& node, const std::string& key, Range range) const {
  if (!node.IsScalar()) Fail(key, "expected a number, got " + Scalar(node));
  const std::string& text = node.Scalar();
  double value = 0.0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end) {
    throw ConfigError(Location(node) + ": key '" + KeyPath(key) + "': expected a number, got '" +
                      text + "'");
  }
  if (!std::isfinite(value)) {
    throw ConfigError(Location(node) + ": key '" + KeyPath(key) +
                      "': expected a finite number, got '" + text + "'");
  }
  const bool below = range.exclusive_min ? value <= range.min : value < range.min;
  if (below || value > range.max) {
    throw ConfigError(Location(node) + ": key '" + KeyPath(key) + "': value " + text +
                      " is out of range, must be " + DescribeRange(range));
  }
  return value;
}

double MapReader::Number(const std::string& key, double fallback, Range range) {
  YAML::Node n = Get(key);
  if (!n) return fallback;
  return ToNumber(n, key, range);
}

double MapReader::RequiredNumber(const std::string& key, Range range) {
  if (!Has(key)) Fail("", "missing required key '" + key + "'");
  return Number(key, 0.0, range);
}

long MapReader::Integer(const std::string& key, long fallback, long min, long max) {
  YAML::Node n = Get(key);
  if (!n) return fallback;
  const std::string text = n.IsScalar() ? n.Scalar() : Scalar(n);
  long value = 0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (!n.IsScalar() || text.empty() || ec != std::errc() || ptr != end) {
    Fail(key, "expected an integer, got '" + text + "'");
  }
  if (value < min || value > max) {
    Fail(key, "value " + text + " is out of range, must be in [" + std::to_string(min) + ", " +
                  std::to_string(max) + "]");
  }
  return value;
}

bool MapReader::Boolean(const std::string& key, bool fallback) {
  YAML::Node n = Get(key);
  if (!n) return fallback;
  if (n.IsScalar()) {
    const std::string& t = n.Scalar();
    if (t == "true" || t == "yes" || t == "on") return true;
    if (t == "false" || t == "no" || t == "off") return false;
  }
  Fail(key, "expected true or false, got '" + Scalar(n) + "'");
}

std::string MapReader::String(const std::string& key, const std::string& fallback,
                              const std::vector<std::string>& allowed) {
  YAML::Node n = Get(key);
  if (!n) return fallback;
  if (!n.IsScalar()) Fail(key, "expected a string, got " + Scalar(n));
  const std::string value = n.Scalar();
  if (!allowed.empty()) {
    for (const auto& a : allowed) {
      if (a == value) return value;
    }
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
    Fail(key, "value '" + value + "' is not one of: " + list);
  }
  return value;
}

std::string MapReader::RequiredString(const std::string& key,
                                      const std::vector<std::string>& allowed) {
  if (!Has(key)) Fail("", "missing required key '" + key + "'");
  return String(key, "", allowed);
}

std::vector<double> MapReader::NumberList(const std::string& key,
                                          const std::vector<double>& fallback, std::size_t min_size,
                                          std::size_t max_size, Range range) {
  YAML::Node n = Get(key);
  if (!n) return fallback;
  if (!n.IsSequence()) Fail(key, "expected a list of numbers, got '" + Scalar(n) + "'");
  if (n.size() < min_size || n.size() > max_size) {
    Fail(key, "expected " + std::to_string(min_size) +
                  (min_size == max_size ? "" : " to " + std::to_string(max_size)) +
                  " numbers, got " + std::to_string(n.size()));
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    out.push_back(ToNumber(n[i], key + "[" + std::to_string(i) + "]", range));
  }
  return out;
}

std::vector<double> MapReader::NumberOrList(const std::string& key, double fallback,
                                            std::size_t size, Range range) {
  if (Has(key) && node_[key].IsScalar()) {
    return std::vector<double>(size, Number(key, fallback, range));
  }
  if (!Has(key)) {
    read_.insert(key);
    return std::vector<double>(size, fallback);
  }
  return NumberList(key, {}, size, size, range);
}

MapReader MapReader::Map(const std::string& key) {
  YAML::Node n = Get(key);
  if (!n) return MapReader(YAML::Node(YAML::NodeType::Map), file_, KeyPath(key));
  if (!n.IsMap()) Fail(key, "expected a mapping (nested key: value lines), got " + Scalar(n));
  return MapReader(n, file_, KeyPath(key));
}

std::vector<MapReader> MapReader::MapList(const std::string& key) {
  YAML::Node n = Get(key);
  if (!n) Fail("", "missing required key '" + key + "'");
  if (!n.IsSequence() || n.size() == 0) Fail(key, "expected a non-empty list of mappings");
  std::vector<MapReader> out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsMap()) {
      throw ConfigError(Location(n[i]) + ": key '" + KeyPath(key) + "[" + std::to_string(i) +
                        "]': expected a mapping, got " + Scalar(n[i]));
    }
    out.push_back(MapReader(n[i], file_, KeyPath(key) + "[" + std::to_string(i) + "]"));
  }
  return out;
}

void MapReader::Finish() const {
  if (!node_.IsMap()) return;
  for (const auto& kv : node_) {
    const std::string key = kv.first.as<std::string>();
    if (read_.count(key) == 0) {
      std::string known;
      for (const auto& k : read_) known += (known.empty() ? "" : ", ") + k;
      throw ConfigError(Location(kv.first) + ": unknown key '" + KeyPath(key) +
                        "' (known keys here: " + known + ")");
    }
  }
}

bool FileExists(const std::string& path) noexcept {
  std::error_code ec;
  return std::filesystem::exists(path, ec) && !ec;
}

std::string RelativeTo(const std::string& config_file, const std::string& path) {
  if (path.empty() || std::filesystem::path(path).is_absolute()) return path;
  return (std::filesystem::path(config_file).parent_path() / path).lexically_normal().string();
}

namespace {

// Nodes are shared, not cloned, so that every value keeps its file position.
YAML::Node Merge(const YAML::Node& base, const YAML::Node& overlay) {
  if (!base.IsMap() || !overlay.IsMap()) return overlay;
  YAML::Node out(YAML::NodeType::Map);
  for (const auto& kv : base) {
    const std::string key = kv.first.as<std::string>();
    out[key] = overlay[key] ? Merge(kv.second, overlay[key]) : kv.second;
  }
  for (const auto& kv : overlay) {
    const std::string key = kv.first.as<std::string>();
    if (!base[key]) out[key] = kv.second;
  }
  return out;
}

// Makes the relative paths under @p keys absolute, relative to @p file's folder.
void AnchorPaths(YAML::Node node, const std::string& file, const std::vector<std::string>& keys) {
  for (const std::string& dotted : keys) {
    YAML::Node cur;
    cur.reset(node);
    std::size_t start = 0;
    while (true) {
      const std::size_t dot = dotted.find('.', start);
      const std::string part = dotted.substr(start, dot == std::string::npos ? dot : dot - start);
      if (!cur.IsMap() || !cur[part]) break;
      if (dot == std::string::npos) {
        YAML::Node leaf = cur[part];
        if (leaf.IsScalar()) leaf = RelativeTo(file, leaf.Scalar());
        break;
      }
      cur.reset(cur[part]);  // rebind; plain assignment would overwrite the parent's content
      start = dot + 1;
    }
  }
}

YAML::Node Resolve(const std::string& path, const std::function<void(MapReader&)>& validate,
                   const std::vector<std::string>& keys, int depth) {
  MapReader probe = MapReader::LoadFile(path);
  if (!probe.Has("base")) return probe.node();
  if (depth > 8) probe.Fail("base", "base files nest more than 8 deep (a cycle?)");
  const std::string base_name = probe.String("base", "");
  // Absolute, so that the base's anchored paths stay right whatever the working directory and
  // however the top file was named (its own relative paths are anchored to it later).
  const std::filesystem::path joined =
      std::filesystem::path(path).parent_path() / std::filesystem::path(base_name);
  std::error_code ec;
  std::filesystem::path base_path = std::filesystem::absolute(joined, ec);
  if (ec) base_path = joined;
  base_path = base_path.lexically_normal();
  if (!FileExists(base_path.string())) {
    probe.Fail("base", "base file '" + base_path.string() + "' does not exist");
  }
  YAML::Node base = Resolve(base_path.string(), validate, keys, depth + 1);
  MapReader base_reader = MapReader::FromNode(base, base_path.string());
  validate(base_reader);
  AnchorPaths(base, base_path.string(), keys);
  YAML::Node merged = Merge(base, probe.node());
  merged.remove("base");
  return merged;
}

}  // namespace

MapReader LoadWithBase(const std::string& path,
                       const std::function<void(MapReader&)>& validate_base,
                       const std::vector<std::string>& path_keys) {
  return MapReader::FromNode(Resolve(path, validate_base, path_keys, 0), path);
}

}  // namespace hapnet::config
