#include "scene/gltf_schema.h"

#include <nlohmann/json.hpp>
#include <vector>

#include "core/error.h"

namespace vslcuts {

namespace {

enum class T : uint8_t { Integer, Number, String, Boolean, Array, Object };

const char* typeName(T t) {
  switch (t) {
    case T::Integer:
      return "an integer";
    case T::Number:
      return "a number";
    case T::String:
      return "a string";
    case T::Boolean:
      return "true or false";
    case T::Array:
      return "an array";
    default:
      return "an object";
  }
}

struct Rule {
  std::vector<std::string> path;  // "*": any array index or object key
  T type;
};

// A pattern per line: '/'-separated, "*" for any index or key; the fields vslcuts reads (a
// wrong type there would be dropped silently by the parser and the default used instead).
std::vector<Rule> makeRules() {
  const std::pair<const char*, T> table[] = {
      {"asset", T::Object},
      {"asset/version", T::String},
      {"scene", T::Integer},
      {"scenes", T::Array},
      {"scenes/*/nodes", T::Array},
      {"scenes/*/nodes/*", T::Integer},
      {"nodes", T::Array},
      {"nodes/*/children", T::Array},
      {"nodes/*/children/*", T::Integer},
      {"nodes/*/mesh", T::Integer},
      {"nodes/*/camera", T::Integer},
      {"nodes/*/skin", T::Integer},
      {"nodes/*/translation", T::Array},
      {"nodes/*/translation/*", T::Number},
      {"nodes/*/rotation", T::Array},
      {"nodes/*/rotation/*", T::Number},
      {"nodes/*/scale", T::Array},
      {"nodes/*/scale/*", T::Number},
      {"nodes/*/matrix", T::Array},
      {"nodes/*/matrix/*", T::Number},
      {"nodes/*/extensions/KHR_lights_punctual/light", T::Integer},
      {"meshes", T::Array},
      {"meshes/*/primitives", T::Array},
      {"meshes/*/primitives/*/attributes", T::Object},
      {"meshes/*/primitives/*/attributes/*", T::Integer},
      {"meshes/*/primitives/*/indices", T::Integer},
      {"meshes/*/primitives/*/material", T::Integer},
      {"meshes/*/primitives/*/mode", T::Integer},
      {"accessors", T::Array},
      {"accessors/*/bufferView", T::Integer},
      {"accessors/*/byteOffset", T::Integer},
      {"accessors/*/componentType", T::Integer},
      {"accessors/*/count", T::Integer},
      {"accessors/*/normalized", T::Boolean},
      {"accessors/*/type", T::String},
      {"accessors/*/min", T::Array},
      {"accessors/*/min/*", T::Number},
      {"accessors/*/max", T::Array},
      {"accessors/*/max/*", T::Number},
      {"accessors/*/sparse/count", T::Integer},
      {"accessors/*/sparse/indices/bufferView", T::Integer},
      {"accessors/*/sparse/indices/byteOffset", T::Integer},
      {"accessors/*/sparse/indices/componentType", T::Integer},
      {"accessors/*/sparse/values/bufferView", T::Integer},
      {"accessors/*/sparse/values/byteOffset", T::Integer},
      {"bufferViews", T::Array},
      {"bufferViews/*/buffer", T::Integer},
      {"bufferViews/*/byteOffset", T::Integer},
      {"bufferViews/*/byteLength", T::Integer},
      {"bufferViews/*/byteStride", T::Integer},
      {"buffers", T::Array},
      {"buffers/*/byteLength", T::Integer},
      {"buffers/*/uri", T::String},
      {"materials", T::Array},
      {"materials/*/pbrMetallicRoughness", T::Object},
      {"materials/*/pbrMetallicRoughness/baseColorFactor", T::Array},
      {"materials/*/pbrMetallicRoughness/baseColorFactor/*", T::Number},
      {"materials/*/pbrMetallicRoughness/metallicFactor", T::Number},
      {"materials/*/pbrMetallicRoughness/roughnessFactor", T::Number},
      {"materials/*/pbrMetallicRoughness/baseColorTexture/index", T::Integer},
      {"materials/*/pbrMetallicRoughness/baseColorTexture/texCoord", T::Integer},
      {"materials/*/pbrMetallicRoughness/metallicRoughnessTexture/index", T::Integer},
      {"materials/*/pbrMetallicRoughness/metallicRoughnessTexture/texCoord", T::Integer},
      {"materials/*/normalTexture/index", T::Integer},
      {"materials/*/normalTexture/texCoord", T::Integer},
      {"materials/*/occlusionTexture/index", T::Integer},
      {"materials/*/occlusionTexture/texCoord", T::Integer},
      {"materials/*/emissiveTexture/index", T::Integer},
      {"materials/*/emissiveTexture/texCoord", T::Integer},
      {"materials/*/normalTexture/scale", T::Number},
      {"materials/*/emissiveFactor", T::Array},
      {"materials/*/emissiveFactor/*", T::Number},
      {"materials/*/alphaMode", T::String},
      {"materials/*/alphaCutoff", T::Number},
      {"materials/*/doubleSided", T::Boolean},
      {"materials/*/extensions/KHR_materials_emissive_strength/emissiveStrength", T::Number},
      {"materials/*/extensions/KHR_materials_ior/ior", T::Number},
      {"materials/*/extensions/KHR_materials_specular/specularFactor", T::Number},
      {"materials/*/extensions/KHR_materials_specular/specularColorFactor", T::Array},
      {"materials/*/extensions/KHR_materials_specular/specularColorFactor/*", T::Number},
      {"materials/*/extensions/KHR_materials_anisotropy/anisotropyStrength", T::Number},
      {"materials/*/extensions/KHR_materials_anisotropy/anisotropyRotation", T::Number},
      {"materials/*/extensions/KHR_materials_transmission/transmissionFactor", T::Number},
      {"materials/*/extensions/KHR_materials_transmission/transmissionTexture/index", T::Integer},
      {"materials/*/extensions/KHR_materials_transmission/transmissionTexture/texCoord", T::Integer},
      {"materials/*/extensions/KHR_materials_volume/thicknessFactor", T::Number},
      {"materials/*/extensions/KHR_materials_volume/attenuationDistance", T::Number},
      {"materials/*/extensions/KHR_materials_volume/attenuationColor", T::Array},
      {"materials/*/extensions/KHR_materials_volume/attenuationColor/*", T::Number},
      {"textures", T::Array},
      {"textures/*/source", T::Integer},
      {"textures/*/sampler", T::Integer},
      {"images", T::Array},
      {"images/*/uri", T::String},
      {"images/*/mimeType", T::String},
      {"images/*/bufferView", T::Integer},
      {"samplers", T::Array},
      {"samplers/*/magFilter", T::Integer},
      {"samplers/*/minFilter", T::Integer},
      {"samplers/*/wrapS", T::Integer},
      {"samplers/*/wrapT", T::Integer},
      {"cameras", T::Array},
      {"cameras/*/type", T::String},
      {"cameras/*/perspective/yfov", T::Number},
      {"cameras/*/perspective/aspectRatio", T::Number},
      {"cameras/*/perspective/znear", T::Number},
      {"cameras/*/perspective/zfar", T::Number},
      {"extensions/KHR_lights_punctual/lights", T::Array},
      {"extensions/KHR_lights_punctual/lights/*/type", T::String},
      {"extensions/KHR_lights_punctual/lights/*/color", T::Array},
      {"extensions/KHR_lights_punctual/lights/*/color/*", T::Number},
      {"extensions/KHR_lights_punctual/lights/*/intensity", T::Number},
      {"extensions/KHR_lights_punctual/lights/*/range", T::Number},
      {"extensions/KHR_lights_punctual/lights/*/spot/innerConeAngle", T::Number},
      {"extensions/KHR_lights_punctual/lights/*/spot/outerConeAngle", T::Number},
      {"extensionsUsed", T::Array},
      {"extensionsUsed/*", T::String},
      {"extensionsRequired", T::Array},
      {"extensionsRequired/*", T::String},
  };
  std::vector<Rule> rules;
  for (const auto& [pattern, type] : table) {
    Rule r;
    r.type = type;
    std::string p = pattern;
    size_t start = 0;
    for (;;) {
      size_t slash = p.find('/', start);
      r.path.push_back(p.substr(start, slash - start));
      if (slash == std::string::npos) break;
      start = slash + 1;
    }
    rules.push_back(std::move(r));
  }
  return rules;
}

// SAX pass: the path of every value (object keys, "*" for array elements, with the actual index
// kept for the message) is matched against the rules.
struct TypeProbe : nlohmann::json_sax<nlohmann::json> {
  struct Frame {
    bool array;
    size_t index = 0;
    std::string key;
  };
  const std::vector<Rule>& rules;
  std::vector<Frame> stack;
  std::string error;
  explicit TypeProbe(const std::vector<Rule>& r) : rules(r) {}

  std::string where() const {
    std::string s;
    for (const Frame& f : stack) {
      if (f.array)
        s += "[" + std::to_string(f.index) + "]";
      else
        s += (s.empty() ? "" : ".") + f.key;
    }
    return s;
  }
  // Checks a value of kind `got` at the current path.
  bool check(T got) {
    if (stack.empty()) return true;
    for (const Rule& r : rules) {
      if (r.path.size() != stack.size()) continue;
      bool match = true;
      for (size_t i = 0; i < stack.size() && match; ++i) {
        const std::string& tok = r.path[i];
        match = tok == "*" || (!stack[i].array && tok == stack[i].key);
        if (stack[i].array && tok != "*") match = false;
      }
      if (!match) continue;
      // Integers as the spec (and tinygltf) wants them: 4.0 is a number, not an integer.
      bool ok = got == r.type || (r.type == T::Number && got == T::Integer);
      if (!ok) {
        error = where() + " must be " + typeName(r.type) + ", not " + typeName(got == T::Integer ? T::Number : got);
        return false;
      }
      return true;
    }
    return true;
  }
  // After a complete value: the next array element.
  bool done() {
    if (!stack.empty() && stack.back().array) ++stack.back().index;
    return true;
  }
  bool scalar(T got) { return check(got) && done(); }

  bool null() override { return done(); }  // null: "not given", handled by the parser
  bool boolean(bool) override { return scalar(T::Boolean); }
  bool number_integer(number_integer_t) override { return scalar(T::Integer); }
  bool number_unsigned(number_unsigned_t) override { return scalar(T::Integer); }
  bool number_float(number_float_t, const string_t&) override { return scalar(T::Number); }
  bool string(string_t&) override { return scalar(T::String); }
  bool binary(binary_t&) override { return done(); }
  bool start_object(std::size_t) override {
    if (!check(T::Object)) return false;
    stack.push_back({false, 0, ""});
    return true;
  }
  bool key(string_t& k) override { return stack.back().key = k, true; }
  bool end_object() override { return stack.pop_back(), done(); }
  bool start_array(std::size_t) override {
    if (!check(T::Array)) return false;
    stack.push_back({true, 0, ""});
    return true;
  }
  bool end_array() override { return stack.pop_back(), done(); }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override { return false; }
};

}  // namespace

void checkGltfJsonTypes(const char* begin, const char* end, const std::string& name) {
  static const std::vector<Rule> rules = makeRules();
  TypeProbe probe(rules);
  nlohmann::json::sax_parse(begin, end, &probe, nlohmann::json::input_format_t::json, false);
  if (!probe.error.empty()) throw InputError(name, probe.error);
}

}  // namespace vslcuts
