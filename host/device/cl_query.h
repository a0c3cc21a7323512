// host/device internals: string queries of OpenCL objects (size query, then value), shared by the
// device enumeration and the program cache key. A failing query gives "" — callers decide whether
// that matters.
#pragma once
#include <CL/cl.h>

#include <string>

namespace clpt {
namespace detail {

template <typename Handle, typename Param, typename Query>
std::string query_string(Query query, Handle handle, Param param) {
  size_t size = 0;
  if (query(handle, param, 0, nullptr, &size) != CL_SUCCESS || size == 0) return {};
  std::string value(size, '\0');
  if (query(handle, param, size, &value[0], nullptr) != CL_SUCCESS) return {};
  value.resize(value.find('\0') == std::string::npos ? size : value.find('\0'));
  return value;
}

inline std::string platform_string(cl_platform_id platform, cl_platform_info param) {
  return query_string(clGetPlatformInfo, platform, param);
}

inline std::string device_string(cl_device_id device, cl_device_info param) {
  return query_string(clGetDeviceInfo, device, param);
}

}  // namespace detail
}  // namespace clpt
