// The methods' options as their registry rows declare them (integrator/method_option.h): each
// row's defaults are valid values of its own declaration and read back unchanged, bad values are
// refused by name, the run JSON holds every option a method uses, and the CLI's `render` options,
// help and parameters come from the same declarations.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>

#include "core/error.h"
#include "integrator/methods.h"
#include "test_util.h"

using namespace vslcuts;

TEST(MethodOptions, DefaultsAreValidAndReadBack) {
  const MethodParams defaults;
  size_t seen = 0;
  for (const MethodInfo& m : methods()) {
    std::set<std::string> keys;
    for (const MethodOption* o : m.options()) {
      SCOPED_TRACE(m.name + " " + o->name);
      ++seen;
      EXPECT_EQ(o->name.rfind("--", 0), 0u);
      EXPECT_TRUE(keys.insert(o->key()).second) << "two options of one method share the key " << o->key();
      EXPECT_EQ(o->key().find('-'), std::string::npos);
      const std::string d = o->get(defaults);
      EXPECT_EQ(o->check(d), "") << "the default '" << d << "' fails its own check";
      MethodParams p;
      p.method = m.name;
      o->parse(p, d);
      EXPECT_EQ(o->get(p), d);
      EXPECT_EQ(toJson(p), toJson([&] {
                  MethodParams q;
                  q.method = m.name;
                  return q;
                }()));
      nlohmann::json desc = o->describe();
      // The described default is the text's value, typed (what methods --json and Python give).
      if ((o->type == OptionType::Integer || o->type == OptionType::Real) && desc["default"].is_number())
        EXPECT_EQ(desc["default"].get<double>(), std::stod(d)) << o->name;
      else if (o->type == OptionType::Choice || o->type == OptionType::Real)
        EXPECT_EQ(desc["default"], d) << o->name;
      else
        EXPECT_EQ(desc["default"], d == "true") << o->name;
      EXPECT_EQ(desc["key"], o->key());
      EXPECT_FALSE(o->help.empty());
    }
    // The run JSON (and the checkpoint identity) holds every option the method uses.
    MethodParams p;
    p.method = m.name;
    nlohmann::json j = toJson(p);
    for (const MethodOption* o : m.options()) EXPECT_TRUE(j.contains(o->key())) << m.name << " " << o->key();
    if (!m.kind) {
      EXPECT_TRUE(m.options().empty()) << "the path tracer has no method options";
    }
  }
  EXPECT_GT(seen, 20u);
}

TEST(MethodOptions, BadValuesAreRefusedByName) {
  auto find = [](const std::string& name) {
    for (const MethodOption* o : methodOptions())
      if (o->name == name) return o;
    ADD_FAILURE() << "no option " << name;
    return methodOptions().front();
  };
  const struct {
    const char* option;
    const char* value;
  } bad[] = {{"--cut-error", "nan"},      {"--cut-error", "inf"},   {"--cut-error", "-0.1"},
             {"--cut-error", "11"},       {"--cut-error", "0.1x"},  {"--max-cut", "1.5"},
             {"--max-cut", "0"},          {"--lights", "-1"},       {"--lights", ""},
             {"--cull-view", "yes"},      {"--clamp-mode", "soft"}, {"--direct", "Cut"},
             {"--diffuse-emission", "1"}, {"--vsl-k", "1025"}};
  for (const auto& b : bad) {
    const MethodOption* o = find(b.option);
    SCOPED_TRACE(std::string(b.option) + " '" + b.value + "'");
    EXPECT_NE(o->check(b.value), "");
    MethodParams p;
    try {
      o->parse(p, b.value);
      ADD_FAILURE() << "accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(b.option), std::string::npos) << e.what();
    }
  }
  // And good ones set what they say, resolved in the run JSON.
  MethodParams p;
  p.method = "vpl-cuts";
  find("--max-cut")->parse(p, "77");
  find("--clamp-mode")->parse(p, "geometry");
  find("--direct")->parse(p, "cut");
  find("--diffuse-emission")->parse(p, "false");
  EXPECT_EQ(p.many.cut.maxCut, 77);
  EXPECT_EQ(p.many.vpl.clampMode, ClampMode::Geometry);
  EXPECT_EQ(p.many.direct, DirectMode::Cut);
  nlohmann::json j = toJson(p);
  EXPECT_EQ(j["max_cut"], 77);
  EXPECT_EQ(j["clamp_mode"], "geometry");
  EXPECT_EQ(j["diffuse_emission"], false);
  EXPECT_FLOAT_EQ(j["clamp_distance"].get<float>(), kClampDistance);  // 0: the one-set default, resolved
}

// The CLI's render options are the rows': each listed in the help with its type and default,
// and values given on the command line reach the run's parameters.
TEST(MethodOptions, TheCliTakesThemFromTheRows) {
  test::RunResult r = test::runCli("render --help");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  const MethodParams defaults;
  for (const MethodOption* o : methodOptions()) {
    std::string shown = o->name + (o->type == OptionType::Flag ? "" : " " + o->typeText() + "=" + o->get(defaults));
    EXPECT_NE(r.output.find(shown), std::string::npos) << "help lacks '" << shown << "'";
  }
  const std::string stats = test::tempPath("method_options.json"), out = test::tempPath("method_options.exr");
  r = test::runCli(
      "render builtin:cornell_glossy --method vsl-cuts --width 8 --height 8 --spp 1 -q --no-png "
      "--lights 64 --vsl-k 7 --max-cut 33 --stochastic --direct-env cut --cull-view false --stats " +
      stats + " -o " + out);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(test::readFile(stats))["params"];
  EXPECT_EQ(j["lights"], 64);
  EXPECT_EQ(j["vsl_k"], 7);
  EXPECT_EQ(j["max_cut"], 33);
  EXPECT_EQ(j["stochastic"], true);
  EXPECT_EQ(j["direct_env"], "cut");
  EXPECT_EQ(j["cull_view"], false);
  r = test::runCli("render builtin:cornell_glossy --method vsl-cuts --max-cut 1.5 -q --no-png -o " + out);
  EXPECT_NE(r.exitCode, 0);
  EXPECT_LT(r.exitCode, 128);
  EXPECT_NE(r.output.find("--max-cut"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("not a whole number"), std::string::npos) << r.output;
}
