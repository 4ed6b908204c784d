// glTF 2.0 (.gltf / .glb) to Scene, through tinygltf. See the README's "glTF support" for the table of
// what is read, what is warned about and what is an error.
#pragma once

#include <memory>
#include <string>

#include "core/log.h"
#include "scene/scene.h"

namespace vslcuts {

// Throws InputError naming the file and the problem.
std::unique_ptr<Scene> loadGltf(const std::string& path, Log& log, const LoadOptions& options = {});
// `name` is used in messages; `baseDir` resolves external buffers and images.
std::unique_ptr<Scene> loadGltfFromString(const std::string& json, const std::string& name, const std::string& baseDir,
                                          Log& log, const LoadOptions& options = {});

}  // namespace vslcuts
