// Platforms and devices (enumerate, select), the context + queue of one device, and device buffers.
#include "device/device.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <utility>

#include "device/cl_query.h"

namespace clpt {
namespace {

// cl_khr_icd's code (cl_ext.h): what the ICD loader answers when no vendor is registered.
constexpr cl_int kPlatformNotFoundKhr = -1001;

// Copies value into a fixed char array of clpt_device_info, truncating, always NUL-terminated.
template <size_t N>
void copy_field(char (&field)[N], const std::string& value) {
  const size_t n = std::min(value.size(), N - 1);
  std::memcpy(field, value.data(), n);
  field[n] = '\0';
}

template <typename T>
T device_value(cl_device_id device, cl_device_info param) {
  T value{};
  if (clGetDeviceInfo(device, param, sizeof(value), &value, nullptr) != CL_SUCCESS) return T{};
  return value;
}

clpt_device_type map_type(cl_device_type type) {
  if (type & CL_DEVICE_TYPE_GPU) return CLPT_DEVICE_GPU;
  if (type & CL_DEVICE_TYPE_CPU) return CLPT_DEVICE_CPU;
  return CLPT_DEVICE_OTHER;
}

const char* type_word(clpt_device_type type) {
  switch (type) {
    case CLPT_DEVICE_GPU:
      return "gpu";
    case CLPT_DEVICE_CPU:
      return "cpu";
    default:
      return "other";
  }
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// "0: NVIDIA H100 (NVIDIA CUDA, gpu); 1: pthread-… (Portable Computing Language, cpu)"
std::string device_listing(const std::vector<DeviceEntry>& devices) {
  if (devices.empty()) return "no OpenCL platform or device was found";
  std::string list = "available: ";
  for (size_t i = 0; i < devices.size(); ++i) {
    const clpt_device_info& d = devices[i].info;
    if (i > 0) list += "; ";
    list += std::to_string(i) + ": " + d.name + " (" + d.platform + ", " + type_word(d.type) + ")";
  }
  return list;
}

// "512 MiB", "1.5 GiB", "48 B": sizes in messages.
std::string format_bytes(size_t bytes) {
  static const char* const kUnits[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  double value = static_cast<double>(bytes);
  int unit = 0;
  while (value >= 1024.0 && unit < 4) {
    value /= 1024.0;
    ++unit;
  }
  char text[32];
  if (unit == 0 || value == static_cast<double>(static_cast<uint64_t>(value))) {
    std::snprintf(text, sizeof(text), "%.0f %s", value, kUnits[unit]);
  } else {
    std::snprintf(text, sizeof(text), "%.1f %s", value, kUnits[unit]);
  }
  return text;
}

cl_device_id first_device_of(cl_context context) {
  cl_device_id device = nullptr;
  if (clGetContextInfo(context, CL_CONTEXT_DEVICES, sizeof(device), &device, nullptr) !=
      CL_SUCCESS) {
    return nullptr;  // more than one device (buffer too small) or a bad context: no name then
  }
  return device;
}

}  // namespace

// ---- Enumeration ----

std::vector<DeviceEntry> enumerate_devices() {
  std::vector<DeviceEntry> result;
  cl_uint platform_count = 0;
  cl_int err = clGetPlatformIDs(0, nullptr, &platform_count);
  if (err == kPlatformNotFoundKhr || (err == CL_SUCCESS && platform_count == 0)) return result;
  check_cl(err, "clGetPlatformIDs", "counting OpenCL platforms");
  std::vector<cl_platform_id> platforms(platform_count);
  err = clGetPlatformIDs(platform_count, platforms.data(), &platform_count);
  if (err == kPlatformNotFoundKhr) return result;
  check_cl(err, "clGetPlatformIDs", "listing OpenCL platforms");
  platforms.resize(platform_count);

  for (cl_uint p = 0; p < platforms.size(); ++p) {
    cl_uint device_count = 0;
    err = clGetDeviceIDs(platforms[p], CL_DEVICE_TYPE_ALL, 0, nullptr, &device_count);
    if (err != CL_SUCCESS || device_count == 0)
      continue;  // CL_DEVICE_NOT_FOUND or a broken platform
    std::vector<cl_device_id> devices(device_count);
    err = clGetDeviceIDs(platforms[p], CL_DEVICE_TYPE_ALL, device_count, devices.data(),
                         &device_count);
    if (err != CL_SUCCESS) continue;
    devices.resize(std::min<size_t>(device_count, devices.size()));

    const std::string platform_name = detail::platform_string(platforms[p], CL_PLATFORM_NAME);
    const std::string platform_version = detail::platform_string(platforms[p], CL_PLATFORM_VERSION);
    for (cl_device_id device : devices) {
      DeviceEntry entry;
      entry.platform = platforms[p];
      entry.device = device;
      clpt_device_info& info = entry.info;
      copy_field(info.name, detail::device_string(device, CL_DEVICE_NAME));
      copy_field(info.vendor, detail::device_string(device, CL_DEVICE_VENDOR));
      copy_field(info.platform, platform_name);
      copy_field(info.platform_version, platform_version);
      copy_field(info.driver_version, detail::device_string(device, CL_DRIVER_VERSION));
      copy_field(info.opencl_c_version, detail::device_string(device, CL_DEVICE_OPENCL_C_VERSION));
      info.type = map_type(device_value<cl_device_type>(device, CL_DEVICE_TYPE));
      info.compute_units = device_value<cl_uint>(device, CL_DEVICE_MAX_COMPUTE_UNITS);
      info.global_memory_bytes = device_value<cl_ulong>(device, CL_DEVICE_GLOBAL_MEM_SIZE);
      info.max_allocation_bytes = device_value<cl_ulong>(device, CL_DEVICE_MAX_MEM_ALLOC_SIZE);
      info.platform_index = p;
      entry.shared_context = std::make_shared<SharedContext>(platforms[p], device);
      result.push_back(entry);
    }
  }
  return result;
}

// ---- Selection ----

uint32_t select_device(const std::vector<DeviceEntry>& devices, const std::string& spec) {
  const std::string key = lower(spec);
  auto first_of = [&](clpt_device_type type) -> int64_t {
    for (size_t i = 0; i < devices.size(); ++i) {
      if (devices[i].info.type == type) return static_cast<int64_t>(i);
    }
    return -1;
  };

  int64_t found = -1;
  if (key.empty() || key == "default") {
    found = first_of(CLPT_DEVICE_GPU);
    if (found < 0) found = first_of(CLPT_DEVICE_CPU);
    if (found < 0 && !devices.empty()) found = 0;
  } else if (key == "gpu") {
    found = first_of(CLPT_DEVICE_GPU);
  } else if (key == "cpu") {
    found = first_of(CLPT_DEVICE_CPU);
  } else if (std::all_of(key.begin(), key.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    // An index; more digits than any device count is simply out of range.
    if (key.size() <= 9 && std::stoull(key) < devices.size()) {
      found = static_cast<int64_t>(std::stoull(key));
    }
  } else {
    for (size_t i = 0; i < devices.size() && found < 0; ++i) {
      if (lower(devices[i].info.name).find(key) != std::string::npos ||
          lower(devices[i].info.platform).find(key) != std::string::npos) {
        found = static_cast<int64_t>(i);
      }
    }
  }
  if (found < 0) {
    fail(CLPT_ERROR_NO_DEVICE,
         "no OpenCL device matches \"" + spec + "\"; " + device_listing(devices));
  }
  return static_cast<uint32_t>(found);
}

// ---- DeviceQueue ----

namespace {
cl_context create_context(cl_platform_id platform, cl_device_id device, const std::string& on) {
  const cl_context_properties properties[] = {
      CL_CONTEXT_PLATFORM, reinterpret_cast<cl_context_properties>(platform), 0};
  cl_int err = CL_SUCCESS;
  cl_context context = clCreateContext(properties, 1, &device, nullptr, nullptr, &err);
  check_cl(err, "clCreateContext", "creating an OpenCL context" + on);
  return context;
}
}  // namespace

SharedContext::~SharedContext() {
  if (context_) clReleaseContext(context_);
}

cl_context SharedContext::get(const std::string& on) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!context_) context_ = create_context(platform_, device_, on);
  return context_;
}

DeviceQueue::DeviceQueue(const DeviceEntry& device) : device_(device) {
  const std::string on = std::string(" on ") + device.info.name;
  cl_int err = CL_SUCCESS;
  if (device.shared_context && device.shared_context->device() == device.device) {
    cl_context shared = device.shared_context->get(on);
    check_cl(clRetainContext(shared), "clRetainContext", "sharing the OpenCL context" + on);
    context_ = shared;
  } else {
    context_ = create_context(device.platform, device.device, on);
  }
  // The OpenCL 1.2 entry point (NVIDIA's driver is 3.0, PoCL's 1.2–3.0; both keep it). In order;
  // profiling on, so launch times come from events rather than host clocks.
  queue_ = clCreateCommandQueue(context_, device.device, CL_QUEUE_PROFILING_ENABLE, &err);
  if (err != CL_SUCCESS) {
    clReleaseContext(context_);
    context_ = nullptr;
    check_cl(err, "clCreateCommandQueue", "creating a command queue" + on);
  }
}

DeviceQueue::~DeviceQueue() {
  if (queue_) clReleaseCommandQueue(queue_);
  if (context_) clReleaseContext(context_);
}

// ---- DeviceBuffer ----

DeviceBuffer::DeviceBuffer(cl_context context, cl_mem_flags flags, size_t bytes,
                           const void* host_data, const char* what)
    : bytes_(bytes) {
  const size_t allocated = bytes == 0 ? 16 : bytes;
  // An empty buffer has nothing to copy: the placeholder stays uninitialised.
  if (host_data != nullptr && bytes > 0) flags |= CL_MEM_COPY_HOST_PTR;
  cl_int err = CL_SUCCESS;
  mem_ = clCreateBuffer(context, flags, allocated,
                        bytes > 0 ? const_cast<void*>(host_data) : nullptr, &err);
  if (err == CL_SUCCESS) return;
  mem_ = nullptr;

  cl_device_id device = first_device_of(context);
  const std::string on = device ? " on " + detail::device_string(device, CL_DEVICE_NAME) : "";
  const std::string contents = std::string(" for ") + (what ? what : "a buffer");
  const std::string doing = "allocating " + format_bytes(allocated) + contents + on;
  if (err == CL_INVALID_BUFFER_SIZE && device != nullptr) {
    // Larger than CL_DEVICE_MAX_MEM_ALLOC_SIZE: the scene is too big for this device, not a bug.
    cl_ulong max_alloc = 0;
    clGetDeviceInfo(device, CL_DEVICE_MAX_MEM_ALLOC_SIZE, sizeof(max_alloc), &max_alloc, nullptr);
    if (max_alloc > 0 && allocated > max_alloc) {
      fail(CLPT_ERROR_OUT_OF_MEMORY,
           "clCreateBuffer failed with CL_INVALID_BUFFER_SIZE (-61) while allocating " +
               format_bytes(allocated) + " (" + std::to_string(allocated) + " bytes)" + contents +
               on + ": the device's largest allocation is " +
               format_bytes(static_cast<size_t>(max_alloc)) + " (" + std::to_string(max_alloc) +
               " bytes)");
    }
  }
  check_cl(err, "clCreateBuffer", doing);
}

DeviceBuffer::~DeviceBuffer() {
  if (mem_) clReleaseMemObject(mem_);
}

DeviceBuffer::DeviceBuffer(DeviceBuffer&& other) noexcept
    : mem_(std::exchange(other.mem_, nullptr)), bytes_(std::exchange(other.bytes_, 0)) {}

DeviceBuffer& DeviceBuffer::operator=(DeviceBuffer&& other) noexcept {
  if (this != &other) {
    if (mem_) clReleaseMemObject(mem_);
    mem_ = std::exchange(other.mem_, nullptr);
    bytes_ = std::exchange(other.bytes_, 0);
  }
  return *this;
}

}  // namespace clpt
