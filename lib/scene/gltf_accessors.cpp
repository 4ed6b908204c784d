// glTF accessors: component types and sizes, and Loader::readAccessor with its byte-range checks.
#include <cstdint>
#include <cstring>
#include <functional>

#include "scene/gltf_loader_internal.h"

namespace vslcuts::gltf {

namespace {

size_t componentSize(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;
  }
}

int componentCount(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
      return 4;
    case TINYGLTF_TYPE_MAT4:
      return 16;
    default:
      return 0;
  }
}

double readComponent(const unsigned char* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float f;
      std::memcpy(&f, p, 4);
      return f;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return normalized ? *p / 255.0 : *p;
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      double v = int8_t(*p);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case TINYGLTF_COMPONENT_TYPE_INT: {
      int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
  return 0;
}

}  // namespace

std::vector<double> Loader::readAccessor(int index, const std::string& what, int* compsOut) const {
  if (index < 0 || index >= int(m_.accessors.size()))
    fail(what + ": accessor " + std::to_string(index) + " does not exist");
  const tg::Accessor& a = m_.accessors[index];
  std::string name = what + " (accessor " + std::to_string(index) + ")";
  int comps = componentCount(a.type);
  size_t csize = componentSize(a.componentType);
  if (comps == 0 || csize == 0) fail(name + ": unsupported accessor type");
  *compsOut = comps;
  // Bound the allocation below before the exact range checks in readView: every element of a
  // bufferView-backed accessor takes at least one byte of the buffer; one without a bufferView
  // (all zeros, or sparse) gets a fixed limit.
  if (a.bufferView >= 0 && a.bufferView < int(m_.bufferViews.size())) {
    int bi = m_.bufferViews[a.bufferView].buffer;
    if (bi >= 0 && bi < int(m_.buffers.size()) && a.count > m_.buffers[bi].data.size())
      fail(name + ": accessor out of range (count " + std::to_string(a.count) + " but buffer " + std::to_string(bi) +
           " has only " + std::to_string(m_.buffers[bi].data.size()) + " bytes)");
  } else if (a.bufferView < 0 && a.count > (size_t(1) << 26) / size_t(comps)) {
    fail(name + ": count " + std::to_string(a.count) + " is too large for an accessor without a bufferView");
  }
  // The exact range of the accessor in its bufferView, before anything is allocated for it (a
  // MAT4 accessor takes 128 bytes of doubles per element).
  if (a.bufferView >= 0 && a.bufferView < int(m_.bufferViews.size()) && a.count > 0) {
    const tg::BufferView& v = m_.bufferViews[a.bufferView];
    size_t elem = size_t(comps) * csize, stride = v.byteStride ? v.byteStride : elem;
    size_t span = a.count - 1 > SIZE_MAX / std::max<size_t>(stride, 1) ? SIZE_MAX : (a.count - 1) * stride;
    size_t need = span > SIZE_MAX - a.byteOffset - elem ? SIZE_MAX : span + a.byteOffset + elem;
    if (a.byteOffset > SIZE_MAX - elem || need > v.byteLength)
      fail(name + ": accessor out of range (needs " +
           (need == SIZE_MAX ? std::string("more than 2^64") : std::to_string(need)) + " bytes of bufferView " +
           std::to_string(a.bufferView) + ", which has " + std::to_string(v.byteLength) + ")");
  }
  std::vector<double> out(a.count * size_t(comps), 0.0);
  // Saturating arithmetic for the range checks: offsets near 2^64 must not wrap around.
  auto add = [](size_t x, size_t y) { return x > SIZE_MAX - y ? SIZE_MAX : x + y; };
  auto mul = [](size_t x, size_t y) { return y != 0 && x > SIZE_MAX / y ? SIZE_MAX : x * y; };

  auto readView = [&](int viewIndex, size_t byteOffset, size_t count, int ncomp, int ctype, size_t elemStrideDefault,
                      const std::string& label, const std::function<void(size_t, const unsigned char*)>& sink) {
    if (viewIndex < 0 || viewIndex >= int(m_.bufferViews.size()))
      fail(label + ": bufferView " + std::to_string(viewIndex) + " does not exist");
    const tg::BufferView& v = m_.bufferViews[viewIndex];
    if (v.buffer < 0 || v.buffer >= int(m_.buffers.size()))
      fail(label + ": buffer " + std::to_string(v.buffer) + " does not exist");
    const tg::Buffer& b = m_.buffers[v.buffer];
    if (add(v.byteOffset, v.byteLength) > b.data.size())
      fail(label + ": bufferView " + std::to_string(viewIndex) + " runs past the end of buffer " +
           std::to_string(v.buffer) + " (" + std::to_string(add(v.byteOffset, v.byteLength)) + " > " +
           std::to_string(b.data.size()) + " bytes; truncated or missing buffer?)");
    size_t elem = size_t(ncomp) * componentSize(ctype);
    if (v.byteStride && v.byteStride < elem)
      fail(label + ": bufferView " + std::to_string(viewIndex) + " has byteStride " + std::to_string(v.byteStride) +
           ", smaller than its " + std::to_string(elem) + "-byte elements (they would overlap)");
    size_t stride = v.byteStride ? v.byteStride : elemStrideDefault;
    if (count == 0) return;
    size_t need = add(add(byteOffset, mul(stride, count - 1)), elem);
    if (need > v.byteLength)
      fail(label + ": accessor out of range (needs " + std::to_string(need) + " bytes of bufferView " +
           std::to_string(viewIndex) + ", which has " + std::to_string(v.byteLength) + ")");
    const unsigned char* base = b.data.data() + v.byteOffset + byteOffset;
    for (size_t i = 0; i < count; ++i) sink(i, base + i * stride);
  };

  if (a.bufferView >= 0) {
    readView(a.bufferView, a.byteOffset, a.count, comps, a.componentType, size_t(comps) * csize, name,
             [&](size_t i, const unsigned char* p) {
               for (int c = 0; c < comps; ++c)
                 out[i * comps + c] = readComponent(p + c * csize, a.componentType, a.normalized);
             });
  }
  if (a.sparse.isSparse) {
    size_t n = size_t(std::max(a.sparse.count, 0));
    // Checked before anything is allocated: a sparse count cannot exceed the accessor's.
    if (n > a.count)
      fail(name + ": sparse count " + std::to_string(n) + " exceeds the accessor's count " + std::to_string(a.count));
    std::vector<size_t> idx(n);
    int ictype = a.sparse.indices.componentType;
    if (componentSize(ictype) == 0) fail(name + ": bad sparse index type");
    readView(a.sparse.indices.bufferView, size_t(a.sparse.indices.byteOffset), n, 1, ictype, componentSize(ictype),
             name + " sparse indices",
             [&](size_t i, const unsigned char* p) { idx[i] = size_t(readComponent(p, ictype, false)); });
    readView(a.sparse.values.bufferView, size_t(a.sparse.values.byteOffset), n, comps, a.componentType,
             size_t(comps) * csize, name + " sparse values", [&](size_t i, const unsigned char* p) {
               if (idx[i] >= a.count) fail(name + ": sparse index out of range");
               for (int c = 0; c < comps; ++c)
                 out[idx[i] * comps + c] = readComponent(p + c * csize, a.componentType, a.normalized);
             });
  }
  return out;
}

}  // namespace vslcuts::gltf
