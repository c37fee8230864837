#include "pcpg/pattern_io.hpp"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

namespace pcpg {
namespace {

using nlohmann::json;

struct FieldError {
  Result result;
  std::string text;
};

const json& field(const json& object, const char* key, const std::string& where) {
  auto it = object.find(key);
  if (it == object.end()) throw FieldError{Result::ParseError, where + key + ": missing"};
  return *it;
}

double number(const json& object, const char* key, const std::string& where) {
  const json& v = field(object, key, where);
  if (!v.is_number()) throw FieldError{Result::ParseError, where + key + ": expected a number"};
  return v.get<double>();
}

// Serialising and copying a json value recurse once per nesting level, so a hostile file could
// exhaust the stack through a deeply nested provenance. Its depth is measured without recursion
// and bounded; nothing a learning log needs comes near the limit.
constexpr std::size_t kMaxProvenanceDepth = 512;

std::size_t nesting_depth(const json& value, std::size_t limit) {
  std::vector<std::pair<const json*, std::size_t>> stack{{&value, 1}};
  std::size_t deepest = 0;
  while (!stack.empty()) {
    const auto [node, depth] = stack.back();
    stack.pop_back();
    deepest = std::max(deepest, depth);
    if (deepest > limit) return deepest;
    if (node->is_structured())
      for (const json& child : *node) stack.emplace_back(&child, depth + 1);
  }
  return deepest;
}

/// The key of the field whose value starts at `pos` in JSON text ("" when none is found).
std::string key_before(const std::string& text, size_t pos) {
  const size_t colon = text.rfind(':', pos);
  if (colon == std::string::npos) return "";
  const size_t close = text.find_last_not_of(" \t\r\n", colon == 0 ? 0 : colon - 1);
  if (close == std::string::npos || text[close] != '"' || close == 0) return "";
  const size_t open = text.rfind('"', close - 1);
  return open == std::string::npos ? "" : text.substr(open + 1, close - open - 1);
}

}  // namespace

std::string pattern_to_json(const Pattern& pattern, int indent) {
  // Names are the only free text of the model; JSON needs UTF-8 (a name from C++ may not be).
  for (int c = 0; c < pattern.channels(); ++c) {
    try {
      (void)json(pattern.channel(c).name).dump();
    } catch (const json::exception&) {
      throw std::invalid_argument("channels[" + std::to_string(c) + "].name is not valid UTF-8");
    }
  }
  json doc;
  doc["format"] = kPatternFormat;
  doc["version"] = Pattern::kFormatVersion;
  doc["fundamental"] = pattern.fundamental();
  json channels = json::array();
  for (const Channel& ch : pattern.all_channels()) {
    json components = json::array();
    for (const Component& k : ch.components)
      components.push_back({{"harmonic", k.harmonic}, {"amplitude", k.amplitude}, {"phase", k.phase}});
    channels.push_back({{"name", ch.name}, {"offset", ch.offset}, {"components", components}});
  }
  doc["channels"] = channels;
  // Provenance is free-form. Text that is not a JSON object of bounded depth is kept, as the
  // string {"text": ...}, so that reading the file back neither fails nor loses it.
  json provenance = json::parse(pattern.provenance(), nullptr, false);
  if (provenance.is_discarded() || !provenance.is_object() ||
      nesting_depth(provenance, kMaxProvenanceDepth) > kMaxProvenanceDepth)
    provenance = json{{"text", pattern.provenance()}};
  doc["provenance"] = std::move(provenance);
  return doc.dump(indent);
}

Result pattern_from_json(const std::string& text, std::shared_ptr<const Pattern>* out, std::string* message) {
  auto fail = [&](Result r, const std::string& m) {
    if (message) *message = m;
    return r;
  };
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    return fail(Result::ParseError, "empty: no JSON text");
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    return fail(Result::ParseError, "not valid JSON at byte " + std::to_string(e.byte) +
                                        " of " + std::to_string(text.size()) + " (truncated or corrupted)");
  } catch (const json::out_of_range& e) {  // a number beyond the range of a double
    std::string what = e.what(), token;
    const size_t open = what.find('\''), close = what.rfind('\'');
    if (open != std::string::npos && close > open) token = what.substr(open + 1, close - open - 1);
    const size_t at = token.empty() ? std::string::npos : text.find(token);
    const std::string key = at == std::string::npos ? "" : key_before(text, at);
    return fail(Result::ParseError, (key.empty() ? std::string("a number") : key) + ": " +
                                        (token.empty() ? "number" : token) + " is out of the range of a double");
  } catch (const std::exception& e) {  // e.g. out of memory
    return fail(Result::ParseError, std::string("not valid JSON: ") + e.what());
  }
  if (!doc.is_object()) return fail(Result::ParseError, "the top level must be a JSON object");
  try {
    const json& format = field(doc, "format", "");
    if (!format.is_string() || format.get<std::string>() != kPatternFormat)
      return fail(Result::ParseError, std::string("format: expected \"") + kPatternFormat + "\"");
    const json& version = field(doc, "version", "");
    if (!version.is_number_integer()) return fail(Result::ParseError, "version: expected an integer");
    const long long v = version.is_number_unsigned() && version.get<std::uint64_t>() > 1000000
                            ? 1000000  // absurdly large: certainly newer than this reader
                            : version.get<long long>();
    if (v > Pattern::kFormatVersion)
      return fail(Result::VersionError,
                  "version: the file has format version " + std::to_string(v) +
                      ", this pcpg reads up to version " + std::to_string(Pattern::kFormatVersion) +
                      " (upgrade pcpg to read it)");
    if (v < 1) return fail(Result::ParseError, "version: must be >= 1");
    const double fundamental = number(doc, "fundamental", "");
    const json& channels = field(doc, "channels", "");
    if (!channels.is_array()) return fail(Result::ParseError, "channels: expected an array");
    std::vector<Channel> parsed;
    for (size_t c = 0; c < channels.size(); ++c) {
      const std::string where = "channels[" + std::to_string(c) + "].";
      const json& ch = channels[c];
      if (!ch.is_object()) return fail(Result::ParseError, "channels[" + std::to_string(c) + "]: expected an object");
      Channel out_ch;
      const json& name = field(ch, "name", where);
      if (!name.is_string()) return fail(Result::ParseError, where + "name: expected a string");
      out_ch.name = name.get<std::string>();
      out_ch.offset = number(ch, "offset", where);
      const json& components = field(ch, "components", where);
      if (!components.is_array()) return fail(Result::ParseError, where + "components: expected an array");
      for (size_t j = 0; j < components.size(); ++j) {
        const std::string at = where + "components[" + std::to_string(j) + "].";
        const json& k = components[j];
        if (!k.is_object()) return fail(Result::ParseError, at.substr(0, at.size() - 1) + ": expected an object");
        const json& harmonic = field(k, "harmonic", at);
        if (!harmonic.is_number_integer()) return fail(Result::ParseError, at + "harmonic: expected an integer");
        const long long kk = harmonic.get<long long>();
        if (kk < 1 || kk > Pattern::kMaxHarmonic)
          return fail(Result::ParseError,
                      at + "harmonic: must be between 1 and " + std::to_string(Pattern::kMaxHarmonic));
        out_ch.components.push_back({static_cast<int>(kk), number(k, "amplitude", at), number(k, "phase", at)});
      }
      parsed.push_back(std::move(out_ch));
    }
    std::string provenance = "{}";
    auto it = doc.find("provenance");
    if (it != doc.end()) {
      if (!it->is_object()) return fail(Result::ParseError, "provenance: expected an object");
      if (nesting_depth(*it, kMaxProvenanceDepth) > kMaxProvenanceDepth)
        return fail(Result::ParseError,
                    "provenance: nested deeper than " + std::to_string(kMaxProvenanceDepth) + " levels");
      provenance = it->dump();
    }
    std::string problem;
    if (!ok(Pattern::check(fundamental, parsed, &problem))) return fail(Result::ParseError, problem);
    if (out == nullptr) return fail(Result::InvalidArgument, "no output pointer given");
    *out = std::make_shared<const Pattern>(fundamental, std::move(parsed), std::move(provenance));
    return Result::Ok;
  } catch (const FieldError& e) {
    return fail(e.result, e.text);
  } catch (const std::exception& e) {
    return fail(Result::ParseError, e.what());
  }
}

Result save_pattern(const Pattern& pattern, const std::string& path, std::string* message) {
  std::string text;
  try {
    text = pattern_to_json(pattern);
  } catch (const std::exception& e) {
    if (message) *message = path + ": " + e.what();
    return Result::InvalidArgument;
  }
  // A symbolic link, a device, a FIFO or a directory at `path` is refused, never replaced by
  // the rename (the Python side's rule, pcpg._files).
  {
    std::error_code ec;
    const std::filesystem::file_status st = std::filesystem::symlink_status(path, ec);
    if (!ec && std::filesystem::exists(st) && !std::filesystem::is_regular_file(st)) {
      const char* kind = std::filesystem::is_symlink(st) ? "a symbolic link"
                         : std::filesystem::is_directory(st) ? "a directory"
                         : "not a regular file (a device, FIFO or socket)";
      if (message) *message = path + ": is " + std::string(kind) + "; refusing to replace it";
      return Result::FileError;
    }
  }
  const std::string tmp = path + ".tmp";
  {
    std::ofstream file(tmp, std::ios::binary | std::ios::trunc);
    if (!file) {
      if (message) *message = path + ": cannot open for writing";
      return Result::FileError;
    }
    file << text << '\n';
    file.flush();
    if (!file) {
      file.close();
      std::remove(tmp.c_str());
      if (message) *message = path + ": write failed";
      return Result::FileError;
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    if (message) *message = path + ": cannot replace the file";
    return Result::FileError;
  }
  return Result::Ok;
}

Result load_pattern(const std::string& path, std::shared_ptr<const Pattern>* out, std::string* message) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) {
    if (message) *message = path + ": is a directory, not a pattern file";
    return Result::FileError;
  }
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    if (message) *message = path + ": cannot open (missing file or no permission)";
    return Result::FileError;
  }
  std::ostringstream text;
  if (file.peek() != std::ifstream::traits_type::eof()) text << file.rdbuf();
  if (file.bad()) {
    if (message) *message = path + ": read error";
    return Result::FileError;
  }
  std::string problem;
  const Result r = pattern_from_json(text.str(), out, &problem);
  if (!ok(r) && message) *message = path + ": " + problem;
  return r;
}

}  // namespace pcpg
