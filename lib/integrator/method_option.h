// A method option, declared once by the registry row that uses it (methods.cpp): a light kind's,
// a gatherer's or every many-light method's. The CLI's `render` options, their help and the "has
// no effect" warnings, the run JSON, the checkpoint identity and `vslcuts info --methods` (what
// scripts and the Python module read) are generated from these declarations.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace vslcuts {

struct MethodParams;

enum class OptionType {
  Integer,  // a whole number in [lo, hi]
  Real,     // a finite number in [lo, hi]
  Boolean,  // true or false
  Flag,     // present or not (the CLI takes no value; the value is true or false)
  Choice,   // one of `choices`
};

struct MethodOption {
  std::string name;  // the CLI spelling, "--clamp-distance"
  OptionType type = OptionType::Real;
  double lo = 0, hi = 0;             // Integer and Real
  std::vector<std::string> choices;  // Choice
  std::string help;
  // The value as the CLI spells it, and the setter of a value parse() has checked.
  std::function<std::string(const MethodParams&)> get;
  std::function<void(MethodParams&, const std::string&)> set;
  // The run JSON's value, resolved (what an "auto" became); unset: get() as a JSON value.
  std::function<nlohmann::json(const MethodParams&)> json;
  // The study's default sweep of this option (`vslcuts study`: a run per value, crossed with the
  // method's other sweeps); empty: not swept. `tag` names a value in the run's name ("_e0.02";
  // a true flag adds "_" + tag) and, when several are swept, in its curve.
  std::vector<std::string> sweep;
  std::string tag;

  // "clamp_distance": the run JSON's key and the Python keyword.
  std::string key() const;
  // What is wrong with `text` for this option ("" if nothing): type, range, finiteness, choice.
  std::string check(const std::string& text) const;
  // Checks and sets; throws InputError naming the option.
  void parse(MethodParams& p, const std::string& text) const;
  nlohmann::json value(const MethodParams& p) const;
  // "INT in [1 - 1024]", "FLOAT in [0 - 10]", "TEXT:{a,b}", "BOOLEAN", "" for a flag (the help's).
  std::string typeText() const;
  // name, key, type, range or choices, default (of MethodParams{}), help, the study's sweep.
  nlohmann::json describe() const;
  // The option with a study sweep: `values` (the default) and the run-name tag.
  MethodOption swept(std::vector<std::string> values, std::string runTag) const {
    MethodOption o = *this;
    o.sweep = std::move(values);
    o.tag = std::move(runTag);
    return o;
  }
};

// Builders for options stored in a field of MethodParams, reached by `field` (a captureless
// lambda returning a reference into the parameters).
template <class T>
using FieldOf = T& (*)(MethodParams&);

MethodOption integerOption(std::string name, FieldOf<int> field, double lo, double hi, std::string help);
MethodOption countOption(std::string name, FieldOf<size_t> field, double lo, double hi, std::string help);
MethodOption realOption(std::string name, FieldOf<float> field, double lo, double hi, std::string help);
MethodOption booleanOption(std::string name, FieldOf<bool> field, std::string help);
MethodOption flagOption(std::string name, FieldOf<bool> field, std::string help);
// An option kept out of MethodParams' fields, in MethodParams::rowValues, so that a row in a
// file of its own (a gatherer: methods.h, Adding a gatherer) declares its options there and
// nowhere else. One constant per option holds its name and default; the gatherer reads it with
// value(p), the row lists option(...). T is int, float or bool.
template <class T>
struct RowValue {
  const char* name;  // the CLI spelling, "--tree-samples"
  T def;
  T value(const MethodParams& p) const;
  // The option: a range for int and float (ignored for bool).
  MethodOption option(double lo, double hi, std::string help) const;
};

// An enumeration: `choices[k]` is the value k of the field's enum.
template <class E>
MethodOption choiceOption(std::string name, FieldOf<E> field, std::vector<std::string> choices, std::string help) {
  MethodOption o;
  o.name = std::move(name);
  o.type = OptionType::Choice;
  o.choices = std::move(choices);
  o.help = std::move(help);
  std::vector<std::string> c = o.choices;
  o.get = [field, c](const MethodParams& p) { return c[size_t(field(const_cast<MethodParams&>(p)))]; };
  o.set = [field, c](MethodParams& p, const std::string& v) {
    for (size_t k = 0; k < c.size(); ++k)
      if (c[k] == v) field(p) = E(k);
  };
  return o;
}

}  // namespace vslcuts
