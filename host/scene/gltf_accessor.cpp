// host/scene — one generic glTF accessor reader: byteStride, component type, normalized integers
// (KHR_mesh_quantization) and sparse substitution. Every byte range is validated before it is read,
// because tinygltf 2.7 checks none of accessor ↔ buffer view ↔ buffer: a forged count or offset
// would otherwise read past the end of a buffer.
#include <algorithm>
#include <cstring>
#include <limits>
#include <type_traits>

#include "scene/gltf_detail.h"

namespace clpt::gltf_detail {
namespace {

static_assert(sizeof(glm::vec3) == 3 * sizeof(float), "read_vec3 decodes into glm::vec3 as floats");

// glTF's byteStride limit (spec §3.6.2.1: 4..252). Enforcing it also keeps stride × count far from
// overflowing size_t, since count ≤ kMaxAccessorCount.
constexpr size_t kMaxByteStride = 252;

size_t component_size(int component_type) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;
  }
}

// The ComponentMask bit of a (componentType, normalized) pair; 0 for pairs no attribute accepts.
uint32_t component_bit(int component_type, bool normalized) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return normalized ? 0u : uint32_t(kFloat);
    case TINYGLTF_COMPONENT_TYPE_BYTE: return normalized ? kInt8Norm : kInt8;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? kUint8Norm : kUint8;
    case TINYGLTF_COMPONENT_TYPE_SHORT: return normalized ? kInt16Norm : kInt16;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return normalized ? kUint16Norm : kUint16;
    default: return 0;
  }
}

// ---- Decoding: one tight loop per (source type, normalization), chosen once per accessor ----

template <typename Src, bool kNormalized>
inline float to_float(Src v) {
  if constexpr (std::is_same_v<Src, float> || !kNormalized) {
    return static_cast<float>(v);
  } else if constexpr (std::is_signed_v<Src>) {
    // glTF: signed normalized c maps to max(c / (2^(n-1) - 1), -1).
    const float f = static_cast<float>(v) / static_cast<float>(std::numeric_limits<Src>::max());
    return f < -1.0f ? -1.0f : f;
  } else {
    return static_cast<float>(v) / static_cast<float>(std::numeric_limits<Src>::max());
  }
}

template <typename Src, typename Dst, bool kNormalized>
void decode_run(const uint8_t* src, size_t stride, size_t count, int comps, Dst* dst) {
  for (size_t i = 0; i < count; ++i) {
    const uint8_t* element = src + i * stride;
    for (int c = 0; c < comps; ++c) {
      Src v;
      // memcpy: glTF only promises alignment to the component size, and interleaved or sparse data
      // may not even have that; compilers turn this into a plain load.
      std::memcpy(&v, element + size_t(c) * sizeof(Src), sizeof(Src));
      if constexpr (std::is_same_v<Dst, float>) {
        dst[i * size_t(comps) + size_t(c)] = to_float<Src, kNormalized>(v);
      } else {
        dst[i * size_t(comps) + size_t(c)] = static_cast<Dst>(v);
      }
    }
  }
}

// Dst float: any component type (the caller has checked it against the attribute's mask).
// Dst uint32_t: unsigned byte/short/int only (indices, sparse indices).
template <typename Dst>
void decode(int component_type, bool normalized, const uint8_t* src, size_t stride, size_t count,
            int comps, Dst* dst) {
  if constexpr (std::is_same_v<Dst, float>) {
    switch (component_type) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT:
        return decode_run<float, float, false>(src, stride, count, comps, dst);
      case TINYGLTF_COMPONENT_TYPE_BYTE:
        return normalized ? decode_run<int8_t, float, true>(src, stride, count, comps, dst)
                          : decode_run<int8_t, float, false>(src, stride, count, comps, dst);
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return normalized ? decode_run<uint8_t, float, true>(src, stride, count, comps, dst)
                          : decode_run<uint8_t, float, false>(src, stride, count, comps, dst);
      case TINYGLTF_COMPONENT_TYPE_SHORT:
        return normalized ? decode_run<int16_t, float, true>(src, stride, count, comps, dst)
                          : decode_run<int16_t, float, false>(src, stride, count, comps, dst);
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
        return normalized ? decode_run<uint16_t, float, true>(src, stride, count, comps, dst)
                          : decode_run<uint16_t, float, false>(src, stride, count, comps, dst);
      default: return;  // rejected before decoding
    }
  } else {
    (void)normalized;
    switch (component_type) {
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return decode_run<uint8_t, Dst, false>(src, stride, count, comps, dst);
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
        return decode_run<uint16_t, Dst, false>(src, stride, count, comps, dst);
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
        return decode_run<uint32_t, Dst, false>(src, stride, count, comps, dst);
      default: return;  // rejected before decoding
    }
  }
}

// ---- Validation of byte ranges ----

// First byte and stride of `count` elements of `element_size` bytes at `byte_offset` in buffer view
// `view_index`, after checking that the view lies in its buffer and the elements in the view.
// `use_view_stride` is false for sparse data, which the spec defines as tightly packed.
struct Span {
  const uint8_t* data;
  size_t stride;
};

Span view_span(const Context& ctx, int view_index, size_t byte_offset, size_t count,
               size_t element_size, bool use_view_stride, const std::string& what,
               const char* field) {
  const auto& views = ctx.model.bufferViews;
  if (view_index < 0 || size_t(view_index) >= views.size())
    fail_at(ctx, CLPT_ERROR_PARSE, what,
            std::string(field) + " references bufferViews[" + std::to_string(view_index) +
                "], which does not exist");
  const tinygltf::BufferView& view = views[size_t(view_index)];
  const std::string view_what = what + ", bufferViews[" + std::to_string(view_index) + "]";
  if (view.buffer < 0 || size_t(view.buffer) >= ctx.model.buffers.size())
    fail_at(ctx, CLPT_ERROR_PARSE, view_what,
            "buffer references buffers[" + std::to_string(view.buffer) + "], which does not exist");
  const size_t buffer_size = ctx.model.buffers[size_t(view.buffer)].data.size();
  if (view.byteOffset > buffer_size || view.byteLength > buffer_size - view.byteOffset)
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, view_what,
            "byteOffset " + std::to_string(view.byteOffset) + " + byteLength " +
                std::to_string(view.byteLength) + " exceeds buffers[" +
                std::to_string(view.buffer) + "] (" + std::to_string(buffer_size) + " bytes)");

  size_t stride = element_size;
  if (use_view_stride && view.byteStride != 0) {
    if (view.byteStride < element_size || view.byteStride > kMaxByteStride)
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, view_what,
              "byteStride " + std::to_string(view.byteStride) + " is outside [" +
                  std::to_string(element_size) + " (element size), " +
                  std::to_string(kMaxByteStride) + "]");
    stride = view.byteStride;
  }
  if (count > 0) {
    const size_t needed = stride * (count - 1) + element_size;  // no overflow: see kMaxByteStride
    if (byte_offset > view.byteLength || needed > view.byteLength - byte_offset)
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
              std::string(field) + ": byteOffset " + std::to_string(byte_offset) + " + " +
                  std::to_string(count) + " elements x stride " + std::to_string(stride) +
                  " runs past the end of bufferViews[" + std::to_string(view_index) + "] (" +
                  std::to_string(view.byteLength) + " bytes)");
  }
  const uint8_t* base = ctx.model.buffers[size_t(view.buffer)].data.data();
  return {base + view.byteOffset + byte_offset, stride};
}

const tinygltf::Accessor& get_accessor(const Context& ctx, int accessor, const std::string& what) {
  if (accessor < 0 || size_t(accessor) >= ctx.model.accessors.size())
    fail_at(ctx, CLPT_ERROR_PARSE, what,
            "does not exist (the file has " + std::to_string(ctx.model.accessors.size()) +
                " accessors)");
  const tinygltf::Accessor& a = ctx.model.accessors[size_t(accessor)];
  if (a.count > kMaxAccessorCount)
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
            "count " + std::to_string(a.count) + " exceeds clpt's limit of 2^31 elements");
  return a;
}

// Reads accessor `a` (already checked: type, component type) into a vector of count × comps values,
// then applies its sparse substitution. The byte range is validated before the output is
// allocated, so a forged count fails instead of allocating gigabytes.
template <typename Dst>
std::vector<Dst> read_accessor(const Context& ctx, const tinygltf::Accessor& a, int comps,
                               const std::string& what) {
  const size_t element_size = component_size(a.componentType) * size_t(comps);
  Span span{nullptr, 0};
  if (a.bufferView >= 0)
    span = view_span(ctx, a.bufferView, a.byteOffset, a.count, element_size, true, what, "data");
  std::vector<Dst> out(a.count * size_t(comps));
  Dst* dst = out.data();
  if (span.data) {
    decode<Dst>(a.componentType, a.normalized, span.data, span.stride, a.count, comps, dst);
  } else {
    // No buffer view: all zeros (spec §3.6.2.3), then usually sparse values on top.
    std::fill(dst, dst + a.count * size_t(comps), Dst(0));
  }
  if (!a.sparse.isSparse) return out;

  const auto& sp = a.sparse;
  if (sp.count < 1 || size_t(sp.count) > a.count)
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
            "sparse.count " + std::to_string(sp.count) + " is outside [1, count " +
                std::to_string(a.count) + "]");
  const size_t n = size_t(sp.count);
  const size_t index_size = component_size(sp.indices.componentType);
  if (sp.indices.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
      sp.indices.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
      sp.indices.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
            "sparse.indices component type " + std::to_string(sp.indices.componentType) +
                " is not an unsigned integer type");
  if (sp.indices.byteOffset < 0 || sp.values.byteOffset < 0)
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what, "negative sparse byteOffset");
  const Span idx = view_span(ctx, sp.indices.bufferView, size_t(sp.indices.byteOffset), n,
                             index_size, false, what, "sparse.indices");
  const Span val = view_span(ctx, sp.values.bufferView, size_t(sp.values.byteOffset), n,
                             element_size, false, what, "sparse.values");
  std::vector<uint32_t> indices(n);
  decode<uint32_t>(sp.indices.componentType, false, idx.data, idx.stride, n, 1, indices.data());
  std::vector<Dst> values(n * size_t(comps));
  decode<Dst>(a.componentType, a.normalized, val.data, val.stride, n, comps, values.data());
  for (size_t i = 0; i < n; ++i) {
    if (indices[i] >= a.count)
      fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
              "sparse index " + std::to_string(indices[i]) + " (entry " + std::to_string(i) +
                  ") is out of range (count " + std::to_string(a.count) + ")");
    std::copy_n(values.data() + i * size_t(comps), comps, dst + size_t(indices[i]) * size_t(comps));
  }
  return out;
}

std::string type_name(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return "SCALAR";
    case TINYGLTF_TYPE_VEC2: return "VEC2";
    case TINYGLTF_TYPE_VEC3: return "VEC3";
    case TINYGLTF_TYPE_VEC4: return "VEC4";
    case TINYGLTF_TYPE_MAT2: return "MAT2";
    case TINYGLTF_TYPE_MAT3: return "MAT3";
    case TINYGLTF_TYPE_MAT4: return "MAT4";
    default: return "type " + std::to_string(type);
  }
}

}  // namespace

size_t accessor_count(const Context& ctx, int accessor, const std::string& what) {
  return get_accessor(ctx, accessor, what).count;
}

std::vector<glm::vec3> read_vec3(const Context& ctx, int accessor, const char* semantic,
                                 uint32_t allowed, const std::string& what) {
  const tinygltf::Accessor& a = get_accessor(ctx, accessor, what);
  if (a.type != TINYGLTF_TYPE_VEC3)
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
            type_name(a.type) + " is not a valid type for " + semantic + " (VEC3 expected)");
  if ((component_bit(a.componentType, a.normalized) & allowed) == 0)
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
            "component type " + std::to_string(a.componentType) +
                (a.normalized ? " (normalized)" : "") + " not supported for " + semantic);
  const std::vector<float> flat = read_accessor<float>(ctx, a, 3, what);
  std::vector<glm::vec3> out(a.count);
  if (!flat.empty()) std::memcpy(out.data(), flat.data(), flat.size() * sizeof(float));
  return out;
}

std::vector<float> read_floats(const Context& ctx, int accessor, const char* semantic,
                               uint32_t allowed_types, uint32_t allowed, const std::string& what,
                               int* components) {
  const tinygltf::Accessor& a = get_accessor(ctx, accessor, what);
  int comps = 0;
  switch (a.type) {
    case TINYGLTF_TYPE_SCALAR: comps = 1; break;
    case TINYGLTF_TYPE_VEC2: comps = 2; break;
    case TINYGLTF_TYPE_VEC3: comps = 3; break;
    case TINYGLTF_TYPE_VEC4: comps = 4; break;
    default: comps = 0;
  }
  if (comps == 0 || (allowed_types & (1u << comps)) == 0) {
    std::string expected;
    for (int c = 1; c <= 4; ++c)
      if (allowed_types & (1u << c))
        expected += (expected.empty() ? "" : " or ") +
                    (c == 1 ? std::string("SCALAR") : "VEC" + std::to_string(c));
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
            type_name(a.type) + " is not a valid type for " + semantic + " (" + expected +
                " expected)");
  }
  if ((component_bit(a.componentType, a.normalized) & allowed) == 0)
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
            "component type " + std::to_string(a.componentType) +
                (a.normalized ? " (normalized)" : "") + " not supported for " + semantic);
  *components = comps;
  return read_accessor<float>(ctx, a, comps, what);
}

std::vector<uint32_t> read_indices(const Context& ctx, int accessor, const std::string& what) {
  const tinygltf::Accessor& a = get_accessor(ctx, accessor, what);
  if (a.type != TINYGLTF_TYPE_SCALAR)
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
            type_name(a.type) + " is not a valid type for indices (SCALAR expected)");
  if (a.normalized ||
      (a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
       a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
       a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
    fail_at(ctx, CLPT_ERROR_INVALID_SCENE, what,
            "component type " + std::to_string(a.componentType) +
                (a.normalized ? " (normalized)" : "") + " not supported for indices");
  return read_accessor<uint32_t>(ctx, a, 1, what);
}

}  // namespace clpt::gltf_detail
