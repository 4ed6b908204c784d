// The JSON types of the glTF fields vslcuts reads. tinygltf drops a field of the wrong type
// silently and uses its default (a string `count` becomes 0, a string factor becomes 1), so a
// damaged file would render as something else: checked first, with an error naming the field.
#pragma once

#include <string>

namespace vslcuts {

// Throws InputError(name, "<field path> must be <type>, not <type>") for the first field of a
// known glTF property with the wrong JSON type; unknown fields and extras are not checked.
void checkGltfJsonTypes(const char* begin, const char* end, const std::string& name);

}  // namespace vslcuts
