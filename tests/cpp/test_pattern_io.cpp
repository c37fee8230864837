// Pattern file: exact round trips, errors that name the field, and fuzzing (random, mutated and
// truncated text must give a Result, never a crash or an exception).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pcpg/pattern.hpp"
#include "pcpg/pattern_io.hpp"
#include "test_patterns.hpp"

namespace {

namespace fs = std::filesystem;
using pcpg::Pattern;
using pcpg::Result;
using Ptr = std::shared_ptr<const Pattern>;

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_identical(const Pattern& a, const Pattern& b) {
  EXPECT_TRUE(same_bits(a.fundamental(), b.fundamental()));
  ASSERT_EQ(a.channels(), b.channels());
  for (int c = 0; c < a.channels(); ++c) {
    const auto& ca = a.channel(c);
    const auto& cb = b.channel(c);
    EXPECT_EQ(ca.name, cb.name);
    EXPECT_TRUE(same_bits(ca.offset, cb.offset)) << c;
    ASSERT_EQ(ca.components.size(), cb.components.size());
    for (size_t j = 0; j < ca.components.size(); ++j) {
      EXPECT_EQ(ca.components[j].harmonic, cb.components[j].harmonic);
      EXPECT_TRUE(same_bits(ca.components[j].amplitude, cb.components[j].amplitude));
      EXPECT_TRUE(same_bits(ca.components[j].phase, cb.components[j].phase));
    }
  }
}

/// Doubles that stress the shortest round-trip printing: random bit patterns over many decades.
Ptr awkward_pattern(unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0), exponent(-300.0, 300.0);
  auto any_magnitude = [&] { return unit(rng) * std::pow(10.0, exponent(rng)); };
  std::vector<pcpg::Channel> channels;
  for (int c = 0; c < 5; ++c) {
    pcpg::Channel ch;
    ch.name = "ch" + std::to_string(c) + (c == 3 ? " \"quoted\" \\ / \xc3\xa9\xe2\x82\xac\t\n" : "");
    ch.offset = (c % 2 ? -1.0 : 1.0) * any_magnitude();
    for (int j = 0; j < 6; ++j) {
      const double phase = (unit(rng) * 2.0 - 1.0) * 3.14159;
      ch.components.push_back({1 + static_cast<int>(rng() % 40), any_magnitude(), phase});
    }
    channels.push_back(std::move(ch));
  }
  channels[0].components[0].phase = 3.141592653589793;  // the edge of (-pi, pi]
  channels[0].components[1].amplitude = 0.0;
  channels[1].components[0].amplitude = std::numeric_limits<double>::denorm_min();
  channels[1].components[1].amplitude = std::numeric_limits<double>::max();
  channels[2].offset = -0.0;
  return std::make_shared<const Pattern>(0.1 + unit(rng) * 50.0, std::move(channels),
                                         R"({"source": "test", "log": [{"round": 0, "error": 0.25}]})");
}

std::string valid_json() { return pcpg::pattern_to_json(*pcpg_test::random_pattern(2, 3, 7)); }

/// Parses `text`; checks that a failure leaves *out untouched and explains itself.
Result parse(const std::string& text, std::string* message = nullptr) {
  Ptr out;
  std::string m;
  const Result r = pcpg::pattern_from_json(text, &out, &m);
  if (r == Result::Ok) {
    EXPECT_TRUE(out != nullptr);
    std::string problem;
    EXPECT_EQ(Pattern::check(out->fundamental(), out->all_channels(), &problem), Result::Ok) << problem;
  } else {
    EXPECT_TRUE(out == nullptr);
    EXPECT_FALSE(m.empty()) << "no message for " << pcpg::to_string(r);
  }
  if (message) *message = m;
  return r;
}

fs::path temp_dir() {
  const fs::path dir = fs::temp_directory_path() /
                       ("pcpg_io_test_" + std::to_string(std::random_device{}()));
  fs::create_directories(dir);
  return dir;
}

TEST(PatternIO, RoundTripIsExactToTheBit) {
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const Ptr p = awkward_pattern(seed);
    for (int indent : {-1, 0, 2}) {
      Ptr back;
      std::string message;
      ASSERT_EQ(pcpg::pattern_from_json(pcpg::pattern_to_json(*p, indent), &back, &message), Result::Ok) << message;
      expect_identical(*p, *back);
      EXPECT_EQ(pcpg::pattern_to_json(*back, indent), pcpg::pattern_to_json(*p, indent));
    }
  }
}

TEST(PatternIO, SaveAndLoadFile) {
  const fs::path dir = temp_dir();
  const Ptr p = awkward_pattern(99);
  const std::string path = (dir / "pattern.json").string();
  std::string message;
  ASSERT_EQ(pcpg::save_pattern(*p, path, &message), Result::Ok) << message;
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  Ptr back;
  ASSERT_EQ(pcpg::load_pattern(path, &back, &message), Result::Ok) << message;
  expect_identical(*p, *back);
  // The provenance survives as JSON (the text is re-serialised compactly).
  EXPECT_NE(back->provenance().find("\"round\":0"), std::string::npos) << back->provenance();
  // Saving over an existing file replaces it.
  ASSERT_EQ(pcpg::save_pattern(*pcpg_test::random_pattern(1, 1, 3), path, &message), Result::Ok);
  ASSERT_EQ(pcpg::load_pattern(path, &back, &message), Result::Ok);
  EXPECT_EQ(back->channels(), 1);
  fs::remove_all(dir);
}

TEST(PatternIO, FileErrorsNameThePath) {
  const fs::path dir = temp_dir();
  Ptr out;
  std::string message;
  const std::string missing = (dir / "missing.json").string();
  EXPECT_EQ(pcpg::load_pattern(missing, &out, &message), Result::FileError);
  EXPECT_NE(message.find(missing), std::string::npos) << message;
  EXPECT_EQ(pcpg::load_pattern(dir.string(), &out, &message), Result::FileError);
  EXPECT_NE(message.find("directory"), std::string::npos) << message;
  const std::string no_dir = (dir / "no" / "such" / "dir.json").string();
  EXPECT_EQ(pcpg::save_pattern(*pcpg_test::random_pattern(1, 1, 1), no_dir, &message), Result::FileError);
  EXPECT_NE(message.find(no_dir), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(no_dir + ".tmp"));
  const std::string empty = (dir / "empty.json").string();
  std::ofstream(empty).close();
  EXPECT_EQ(pcpg::load_pattern(empty, &out, &message), Result::ParseError);
  EXPECT_NE(message.find(empty), std::string::npos) << message;
  EXPECT_NE(message.find("empty"), std::string::npos) << message;
  // A truncated file names the file and says it is not valid JSON.
  const std::string text = valid_json();
  const std::string cut = (dir / "cut.json").string();
  std::ofstream(cut) << text.substr(0, text.size() / 2);
  EXPECT_EQ(pcpg::load_pattern(cut, &out, &message), Result::ParseError);
  EXPECT_NE(message.find(cut), std::string::npos) << message;
  EXPECT_NE(message.find("not valid JSON"), std::string::npos) << message;
  EXPECT_TRUE(out == nullptr);
  fs::remove_all(dir);
}

TEST(PatternIO, SaveRefusesToReplaceWhatIsNotARegularFile) {
  const fs::path dir = temp_dir();
  const Ptr p = pcpg_test::random_pattern(1, 1, 2);
  std::string message;
  // A symbolic link (to a file the user cares about) stays a link, and its target is untouched.
  const fs::path target = dir / "precious.txt";
  std::ofstream(target) << "keep";
  const fs::path link = dir / "link.json";
  fs::create_symlink(target, link);
  EXPECT_EQ(pcpg::save_pattern(*p, link.string(), &message), Result::FileError);
  EXPECT_NE(message.find("symbolic link"), std::string::npos) << message;
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(link)));
  std::ifstream in(target);
  std::string kept;
  in >> kept;
  EXPECT_EQ(kept, "keep");
  // A directory is refused too, and no temporary file is left beside either.
  const fs::path sub = dir / "folder.json";
  fs::create_directory(sub);
  EXPECT_EQ(pcpg::save_pattern(*p, sub.string(), &message), Result::FileError);
  EXPECT_NE(message.find("directory"), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(link.string() + ".tmp"));
  EXPECT_FALSE(fs::exists(sub.string() + ".tmp"));
  fs::remove_all(dir);
}

TEST(PatternIO, NonUtf8NameIsAnErrorNotACrash) {
  const Pattern p(1.0, {{"bad\xff\xfename", 0.0, {{1, 1.0, 0.0}}}});
  EXPECT_THROW(pcpg::pattern_to_json(p), std::invalid_argument);
  const fs::path dir = temp_dir();
  std::string message;
  const std::string path = (dir / "p.json").string();
  EXPECT_EQ(pcpg::save_pattern(p, path, &message), Result::InvalidArgument);
  EXPECT_NE(message.find("channels[0].name"), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(path));
  fs::remove_all(dir);
}

struct Case {
  const char* what;
  std::string text;
  Result expected;
  const char* field;  // must appear in the message
};

std::string replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(PatternIO, MalformedFilesGiveTheRightResultAndNameTheField) {
  const std::string ok = R"({"format": "pcpg.pattern", "version": 1, "fundamental": 6.0,
    "channels": [{"name": "a", "offset": 0.5, "components": [{"harmonic": 1, "amplitude": 0.3, "phase": 0.1}]},
                 {"name": "b", "offset": 0.0, "components": []}],
    "provenance": {"source": "x"}})";
  ASSERT_EQ(parse(ok), Result::Ok);
  const std::vector<Case> cases = {
      {"array at top", "[1, 2]", Result::ParseError, "top level"},
      {"not json", "hello", Result::ParseError, "not valid JSON"},
      {"missing format", replace(ok, R"("format": "pcpg.pattern", )", ""), Result::ParseError, "format"},
      {"wrong format", replace(ok, "pcpg.pattern", "pcpg.other"), Result::ParseError, "format"},
      {"format not a string", replace(ok, R"("pcpg.pattern")", "3"), Result::ParseError, "format"},
      {"missing version", replace(ok, R"("version": 1, )", ""), Result::ParseError, "version"},
      {"newer version", replace(ok, R"("version": 1)", R"("version": 2)"), Result::VersionError, "version"},
      {"huge version", replace(ok, R"("version": 1)", R"("version": 18446744073709551615)"), Result::VersionError, "version"},
      {"version zero", replace(ok, R"("version": 1)", R"("version": 0)"), Result::ParseError, "version"},
      {"negative version", replace(ok, R"("version": 1)", R"("version": -1)"), Result::ParseError, "version"},
      {"version string", replace(ok, R"("version": 1)", R"("version": "1")"), Result::ParseError, "version"},
      {"version float", replace(ok, R"("version": 1)", R"("version": 1.5)"), Result::ParseError, "version"},
      {"missing fundamental", replace(ok, R"("fundamental": 6.0,)", ""), Result::ParseError, "fundamental"},
      {"fundamental string", replace(ok, "6.0", "\"6\""), Result::ParseError, "fundamental"},
      {"fundamental zero", replace(ok, "6.0", "0"), Result::ParseError, "fundamental"},
      {"fundamental negative", replace(ok, "6.0", "-6.0"), Result::ParseError, "fundamental"},
      {"fundamental overflow", replace(ok, "6.0", "1e999"), Result::ParseError, "fundamental"},
      {"missing channels", replace(ok, R"("channels": [)", R"("chanels": [)"), Result::ParseError, "channels"},
      {"no channels", R"({"format": "pcpg.pattern", "version": 1, "fundamental": 6.0, "channels": []})", Result::ParseError, "channel"},
      {"channels not array", R"({"format": "pcpg.pattern", "version": 1, "fundamental": 6.0, "channels": 3})", Result::ParseError, "channels"},
      {"channel not object", replace(ok, R"({"name": "b", "offset": 0.0, "components": []})", "7"), Result::ParseError, "channels[1]"},
      {"missing name", replace(ok, R"("name": "b", )", ""), Result::ParseError, "channels[1].name"},
      {"name not string", replace(ok, R"("name": "b")", R"("name": 5)"), Result::ParseError, "channels[1].name"},
      {"empty name", replace(ok, R"("name": "b")", R"("name": "")"), Result::ParseError, "channels[1].name"},
      {"duplicate name", replace(ok, R"("name": "b")", R"("name": "a")"), Result::ParseError, "channels[1].name"},
      {"missing offset", replace(ok, R"("offset": 0.5, )", ""), Result::ParseError, "channels[0].offset"},
      {"offset null", replace(ok, R"("offset": 0.5)", R"("offset": null)"), Result::ParseError, "channels[0].offset"},
      {"offset overflow", replace(ok, R"("offset": 0.5)", R"("offset": -1e400)"), Result::ParseError, "offset"},
      {"missing components", replace(ok, R"(, "components": [])", ""), Result::ParseError, "channels[1].components"},
      {"components object", replace(ok, R"("components": [])", R"("components": {})"), Result::ParseError, "channels[1].components"},
      {"component not object", replace(ok, R"("components": [])", R"("components": [1])"), Result::ParseError, "channels[1].components[0]"},
      {"missing harmonic", replace(ok, R"("harmonic": 1, )", ""), Result::ParseError, "channels[0].components[0].harmonic"},
      {"harmonic float", replace(ok, R"("harmonic": 1)", R"("harmonic": 1.5)"), Result::ParseError, "channels[0].components[0].harmonic"},
      {"harmonic zero", replace(ok, R"("harmonic": 1)", R"("harmonic": 0)"), Result::ParseError, "channels[0].components[0].harmonic"},
      {"harmonic huge", replace(ok, R"("harmonic": 1)", R"("harmonic": 99999999999)"), Result::ParseError, "channels[0].components[0].harmonic"},
      {"harmonic bool", replace(ok, R"("harmonic": 1)", R"("harmonic": true)"), Result::ParseError, "channels[0].components[0].harmonic"},
      {"missing amplitude", replace(ok, R"("amplitude": 0.3, )", ""), Result::ParseError, "channels[0].components[0].amplitude"},
      {"negative amplitude", replace(ok, "0.3", "-0.3"), Result::ParseError, "channels[0].components[0].amplitude"},
      {"amplitude string", replace(ok, "0.3", "\"0.3\""), Result::ParseError, "channels[0].components[0].amplitude"},
      {"missing phase", replace(ok, R"(, "phase": 0.1)", ""), Result::ParseError, "channels[0].components[0].phase"},
      {"phase array", replace(ok, R"("phase": 0.1)", R"("phase": [0.1])"), Result::ParseError, "channels[0].components[0].phase"},
      {"provenance not object", replace(ok, R"({"source": "x"})", "[]"), Result::ParseError, "provenance"},
      {"deep provenance", replace(ok, R"({"source": "x"})", "{\"a\":" + std::string(600, '[') + std::string(600, ']') + "}"),
       Result::ParseError, "provenance"},
  };
  for (const Case& c : cases) {
    std::string message;
    EXPECT_EQ(parse(c.text, &message), c.expected) << c.what << ": " << message;
    EXPECT_NE(message.find(c.field), std::string::npos) << c.what << ": '" << message << "' should name " << c.field;
  }
}

TEST(PatternIO, ExtraFieldsAreIgnoredAndOlderFieldsOptional) {
  // Unknown keys (from a later minor revision) are ignored; provenance is optional.
  const std::string text = R"({"format": "pcpg.pattern", "version": 1, "fundamental": 2.5, "extra": [1, {"x": null}],
    "channels": [{"name": "a", "offset": 1, "unit": "rad", "components": [{"harmonic": 2, "amplitude": 1, "phase": 7}]}]})";
  Ptr out;
  std::string message;
  ASSERT_EQ(pcpg::pattern_from_json(text, &out, &message), Result::Ok) << message;
  EXPECT_EQ(out->provenance(), "{}");
  EXPECT_NEAR(out->channel(0).components[0].phase, 7.0 - 2.0 * 3.141592653589793, 1e-15);
}

TEST(PatternIO, TruncatedAtEveryByteIsAParseError) {
  const std::string text = valid_json();
  ASSERT_EQ(parse(text), Result::Ok);
  const size_t end = text.find_last_not_of(" \n") + 1;
  for (size_t n = 0; n < end; ++n) {
    std::string message;
    EXPECT_EQ(parse(text.substr(0, n), &message), Result::ParseError) << "truncated at " << n;
  }
}

TEST(PatternIO, FuzzNeverCrashes) {
  const long iterations = pcpg_test::env_steps("PCPG_FUZZ_ITERATIONS", 20000);
  std::mt19937 rng(12345);
  const std::string base = valid_json();
  const std::vector<std::string> tokens = {"{", "}", "[", "]", ",", ":", "\"", "0", "-1", "1e309", "-1e-320",
                                           "null", "true", "false", "\"x\"", "18446744073709551616", "\\u0000",
                                           "\\ud800", "\xff", "1.5", "[]", "{}", "9999999999", "\"harmonic\"",
                                           "\"channels\"", "\"version\"", "2", "NaN", "Infinity"};
  std::uniform_int_distribution<int> byte(0, 255);
  long ok = 0, failed = 0;
  for (long it = 0; it < iterations; ++it) {
    std::string text = base;
    const int kind = static_cast<int>(rng() % 6);
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits && !text.empty(); ++e) {
      const size_t at = rng() % text.size();
      switch (kind) {
        case 0: text[at] = static_cast<char>(byte(rng)); break;                  // flip a byte
        case 1: text.erase(at, 1 + rng() % 8); break;                            // delete a run
        case 2: text.insert(at, tokens[rng() % tokens.size()]); break;           // insert a token
        case 3: text.resize(at); break;                                          // truncate
        case 4: {                                                                // swap a value
          const size_t colon = text.find(':', at);
          if (colon == std::string::npos) break;
          const size_t stop = text.find_first_of(",}]", colon + 1);
          if (stop == std::string::npos) break;
          text.replace(colon + 1, stop - colon - 1, tokens[rng() % tokens.size()]);
          break;
        }
        default: {                                                               // random bytes
          std::string noise(rng() % 64, '\0');
          for (char& ch : noise) ch = static_cast<char>(byte(rng));
          text = it % 2 ? noise : text.substr(0, at) + noise;
        }
      }
    }
    const Result r = parse(text);
    EXPECT_TRUE(r == Result::Ok || r == Result::ParseError || r == Result::VersionError)
        << pcpg::to_string(r) << " for: " << text;
    (r == Result::Ok ? ok : failed) += 1;
  }
  EXPECT_GT(failed, iterations / 2);
  RecordProperty("accepted", static_cast<int>(ok));
}

TEST(PatternIO, ProvenanceThatIsNotAJsonObjectIsKeptAsText) {
  const auto p = pcpg_test::random_pattern(1, 2, 3);
  for (const std::string& text : {std::string("recorded on the lab PC"), std::string("[1, 2]"),
                                 std::string("{\"a\":") + std::string(600, '[') + std::string(600, ']') + "}"}) {
    const pcpg::Pattern q(p->fundamental(), p->all_channels(), text);
    Ptr back;
    std::string message;
    ASSERT_EQ(pcpg::pattern_from_json(pcpg::pattern_to_json(q), &back, &message), Result::Ok) << message;
    EXPECT_EQ(back->provenance(), nlohmann::json({{"text", text}}).dump());
  }
}

TEST(PatternIO, DeeplyNestedInputIsRejectedWithoutRecursion) {
  const std::string deep = std::string(200000, '[') + std::string(200000, ']');
  EXPECT_EQ(parse(deep), Result::ParseError);
  const std::string ok = valid_json();
  const std::string in_extra = replace(ok, "{", "{\"extra\": " + deep + ", ");
  EXPECT_EQ(parse(in_extra), Result::Ok);  // ignored field: parsed and destroyed without recursion
  std::string message;
  const std::string in_provenance = replace(ok, "\"provenance\": {", "\"provenance\": {\"deep\": " + deep + ", ");
  EXPECT_EQ(parse(in_provenance, &message), Result::ParseError);
  EXPECT_NE(message.find("provenance"), std::string::npos) << message;
}

}  // namespace
