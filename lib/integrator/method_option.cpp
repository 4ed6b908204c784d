#include "integrator/method_option.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <type_traits>

#include "core/error.h"
#include "integrator/methods.h"

namespace vslcuts {

namespace {

const char* typeName(OptionType t) {
  switch (t) {
    case OptionType::Integer:
      return "integer";
    case OptionType::Real:
      return "real";
    case OptionType::Boolean:
      return "boolean";
    case OptionType::Flag:
      return "flag";
    case OptionType::Choice:
      return "choice";
  }
  return "?";
}

// The shortest text that reads back as the same float ("0.05", not "0.050000001").
std::string realText(double v) {
  if (v == std::floor(v) && std::fabs(v) < 1e15) return std::to_string((long long)v);
  for (int digits = 6; digits <= 17; ++digits) {
    std::ostringstream s;
    s.precision(digits);
    s << v;
    if (float(std::strtod(s.str().c_str(), nullptr)) == float(v)) return s.str();
  }
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

std::string rangeText(const MethodOption& o) { return "[" + realText(o.lo) + ", " + realText(o.hi) + "]"; }

}  // namespace

std::string MethodOption::key() const {
  std::string k = name.substr(name.find_first_not_of('-'));
  for (char& c : k)
    if (c == '-') c = '_';
  return k;
}

std::string MethodOption::check(const std::string& text) const {
  switch (type) {
    case OptionType::Integer: {
      // Digits only (CLI11 2.1 would read "-1" into a size_t as 2^64 - 1 without a word).
      size_t start = !text.empty() && (text[0] == '-' || text[0] == '+') ? 1 : 0;
      bool digits = text.size() > start;
      for (size_t k = start; k < text.size(); ++k) digits = digits && std::isdigit(static_cast<unsigned char>(text[k]));
      if (!digits) return "'" + text + "' is not a whole number";
      double v = std::strtod(text.c_str(), nullptr);
      if (!(v >= lo && v <= hi)) return "'" + text + "' is outside " + rangeText(*this);
      return "";
    }
    case OptionType::Real: {
      char* end = nullptr;
      errno = 0;
      double v = std::strtod(text.c_str(), &end);
      if (text.empty() || *end != '\0' || errno == ERANGE) return "'" + text + "' is not a number";
      if (!std::isfinite(v)) return "'" + text + "' must be a finite number";
      if (!(v >= lo && v <= hi)) return "'" + text + "' is outside " + rangeText(*this);
      return "";
    }
    case OptionType::Boolean:
    case OptionType::Flag:
      return text == "true" || text == "false" ? "" : "'" + text + "' is neither true nor false";
    case OptionType::Choice: {
      std::string known;
      for (const std::string& c : choices) {
        if (c == text) return "";
        known += (known.empty() ? "" : ", ") + c;
      }
      return "'" + text + "' is not one of " + known;
    }
  }
  return "";
}

void MethodOption::parse(MethodParams& p, const std::string& text) const {
  std::string why = check(text);
  if (!why.empty()) throw InputError(name, why);
  set(p, text);
}

nlohmann::json MethodOption::value(const MethodParams& p) const {
  if (json) return json(p);
  std::string v = get(p);
  switch (type) {
    case OptionType::Integer:
      return nlohmann::json::parse(v);
    case OptionType::Real:
      return std::strtod(v.c_str(), nullptr);
    case OptionType::Boolean:
    case OptionType::Flag:
      return v == "true";
    case OptionType::Choice:
      return v;
  }
  return v;
}

std::string MethodOption::typeText() const {
  switch (type) {
    case OptionType::Integer:
      return "INT in [" + realText(lo) + " - " + realText(hi) + "]";
    case OptionType::Real:
      return "FLOAT in [" + realText(lo) + " - " + realText(hi) + "]";
    case OptionType::Boolean:
      return "BOOLEAN";
    case OptionType::Flag:
      return "";
    case OptionType::Choice: {
      std::string t;
      for (const std::string& c : choices) t += (t.empty() ? "TEXT:{" : ",") + c;
      return t + "}";
    }
  }
  return "";
}

nlohmann::json MethodOption::describe() const {
  nlohmann::json j = {{"name", name}, {"key", key()}, {"type", typeName(type)}, {"help", help}};
  if (type == OptionType::Integer || type == OptionType::Real) j["range"] = {lo, hi};
  if (type == OptionType::Choice) j["choices"] = choices;
  // The default as a value of its type (10000, 0.02, false, "auto"), for JSON and Python.
  const std::string d = get(MethodParams());
  switch (type) {
    case OptionType::Integer:
      j["default"] = std::stoll(d);
      break;
    case OptionType::Real:  // JSON has no infinity: a non-finite default stays text ("inf")
      if (std::isfinite(std::stod(d)))
        j["default"] = std::stod(d);
      else
        j["default"] = d;
      break;
    case OptionType::Boolean:
    case OptionType::Flag:
      j["default"] = d == "true";
      break;
    case OptionType::Choice:
      j["default"] = d;
      break;
  }
  if (!sweep.empty()) j["study_sweep"] = sweep;
  return j;
}

MethodOption integerOption(std::string name, FieldOf<int> field, double lo, double hi, std::string help) {
  MethodOption o;
  o.name = std::move(name), o.type = OptionType::Integer, o.lo = lo, o.hi = hi, o.help = std::move(help);
  o.get = [field](const MethodParams& p) { return std::to_string(field(const_cast<MethodParams&>(p))); };
  o.set = [field](MethodParams& p, const std::string& v) { field(p) = int(std::stoll(v)); };
  return o;
}

MethodOption countOption(std::string name, FieldOf<size_t> field, double lo, double hi, std::string help) {
  MethodOption o;
  o.name = std::move(name), o.type = OptionType::Integer, o.lo = lo, o.hi = hi, o.help = std::move(help);
  o.get = [field](const MethodParams& p) { return std::to_string(field(const_cast<MethodParams&>(p))); };
  o.set = [field](MethodParams& p, const std::string& v) { field(p) = size_t(std::stoull(v)); };
  return o;
}

MethodOption realOption(std::string name, FieldOf<float> field, double lo, double hi, std::string help) {
  MethodOption o;
  o.name = std::move(name), o.type = OptionType::Real, o.lo = lo, o.hi = hi, o.help = std::move(help);
  o.get = [field](const MethodParams& p) { return realText(field(const_cast<MethodParams&>(p))); };
  o.set = [field](MethodParams& p, const std::string& v) { field(p) = float(std::strtod(v.c_str(), nullptr)); };
  return o;
}

MethodOption booleanOption(std::string name, FieldOf<bool> field, std::string help) {
  MethodOption o;
  o.name = std::move(name), o.type = OptionType::Boolean, o.help = std::move(help);
  o.get = [field](const MethodParams& p) { return field(const_cast<MethodParams&>(p)) ? "true" : "false"; };
  o.set = [field](MethodParams& p, const std::string& v) { field(p) = v == "true"; };
  return o;
}

template <class T>
T RowValue<T>::value(const MethodParams& p) const {
  auto it = p.rowValues.find(name);
  return it == p.rowValues.end() ? def : T(it->second);
}

template <class T>
MethodOption RowValue<T>::option(double lo, double hi, std::string help) const {
  MethodOption o;
  o.name = name, o.help = std::move(help);
  const RowValue<T> self = *this;
  if constexpr (std::is_same_v<T, bool>) {
    o.type = OptionType::Boolean;
    o.get = [self](const MethodParams& p) { return std::string(self.value(p) ? "true" : "false"); };
    o.set = [self](MethodParams& p, const std::string& v) { p.rowValues[self.name] = v == "true"; };
  } else {
    o.type = std::is_same_v<T, int> ? OptionType::Integer : OptionType::Real, o.lo = lo, o.hi = hi;
    o.get = [self](const MethodParams& p) {
      return std::is_same_v<T, int> ? std::to_string(int(self.value(p))) : realText(self.value(p));
    };
    // Stored as the double of the T value, so that value(p) reads back exactly what was set.
    o.set = [self](MethodParams& p, const std::string& v) {
      p.rowValues[self.name] =
          std::is_same_v<T, int> ? double(int(std::stoll(v))) : double(float(std::strtod(v.c_str(), nullptr)));
    };
  }
  return o;
}

template struct RowValue<int>;
template struct RowValue<float>;
template struct RowValue<bool>;

MethodOption flagOption(std::string name, FieldOf<bool> field, std::string help) {
  MethodOption o = booleanOption(std::move(name), field, std::move(help));
  o.type = OptionType::Flag;
  return o;
}

}  // namespace vslcuts
