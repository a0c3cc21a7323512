// host/device — OpenCL platforms and devices, checked calls, kernel sources (embedded or from disk),
// program builds specialised by -D options, and the on-disk program binary cache.
#pragma once
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <CL/cl.h>

#include "clpt/clpt.h"
#include "core/error.h"

namespace clpt {

// "CL_OUT_OF_RESOURCES" etc.; "CL_UNKNOWN_ERROR(<code>)" style text for unknown codes is not
// returned here: unknown codes give "UNKNOWN_CL_ERROR".
const char* cl_error_name(cl_int code);

// Throws clpt::Error when code != CL_SUCCESS:
//   "<call> failed with <NAME> (<code>) while <what>"
// status CLPT_ERROR_OUT_OF_MEMORY for CL_OUT_OF_RESOURCES, CL_OUT_OF_HOST_MEMORY and
// CL_MEM_OBJECT_ALLOCATION_FAILURE, else CLPT_ERROR_DEVICE.
void check_cl(cl_int code, const char* call, const std::string& what);

// One OpenCL context for a device, made on first use and shared by every DeviceQueue of the
// entries that hold it (an entry of enumerate_devices and its copies), released with the last of
// them. NVIDIA's driver backs each cl_context with a CUDA context, with its own memory, and
// time-slices the GPU between contexts; queues of one context run as streams side by side. (While
// each renderer made its own context, a renderer's set-up took about 0.15 s on an H100.)
class SharedContext {
 public:
  SharedContext(cl_platform_id platform, cl_device_id device) : platform_(platform), device_(device) {}
  ~SharedContext();
  SharedContext(const SharedContext&) = delete;
  SharedContext& operator=(const SharedContext&) = delete;
  // The device it is for: an entry copied and given another device (a sub-device) must not use it.
  cl_device_id device() const { return device_; }
  // The context (created on the first call; thread-safe); the caller retains what it keeps.
  cl_context get(const std::string& on);

 private:
  cl_platform_id platform_;
  cl_device_id device_;
  std::mutex mutex_;
  cl_context context_ = nullptr;
};

struct DeviceEntry {
  cl_platform_id platform = nullptr;
  cl_device_id device = nullptr;
  clpt_device_info info{};
  // Set by enumerate_devices. Null, or made for another device (an entry copied and given a
  // sub-device): each DeviceQueue creates a context of its own.
  std::shared_ptr<SharedContext> shared_context;
};

// All devices of all platforms, platform order then device order. No platform is not an error
// (empty list); a failing query of one platform is skipped. Each entry carries a SharedContext.
std::vector<DeviceEntry> enumerate_devices();

// spec: "" / "default" → first GPU, else first CPU, else first device; "gpu" / "cpu" → first of that
// type; a decimal number → that index; else first device whose name or platform name contains spec
// (case-insensitive). Throws Error(CLPT_ERROR_NO_DEVICE) naming spec and listing the devices.
uint32_t select_device(const std::vector<DeviceEntry>& devices, const std::string& spec);

// ---- Kernel sources ----
class KernelSources {
 public:
  // The copies embedded at build time (cmake/embed_files.cmake → kEmbeddedKernels).
  static KernelSources embedded();
  // Files under dir (the repository's kernels/), read on demand. Throws CLPT_ERROR_IO if dir is absent.
  static KernelSources from_directory(const std::string& dir);

  // Returns the file `root` (e.g. "integrator.cl") with every `#include "x"` replaced by the file's
  // text — x looked up relative to the including file's folder, then the kernels root — each file
  // inlined at most once (the headers have include guards; a file first included inside an #if is
  // inlined again at its next include, under a generated guard), with `#line` directives so compiler
  // messages name the original file and line. Throws CLPT_ERROR_IO naming a missing file and the
  // file:line that included it. Only quoted includes are inlined; `#include <x>` is left for the
  // compiler (the shared layout header has host-only ones), which rejects it in a kernel and names
  // the file and line. A quoted include without its closing quote throws CLPT_ERROR_BUILD.
  // kernel_sources.cpp explains the rules (blanked #pragma once, includes inside #if).
  std::string preprocess(const std::string& root) const;

  // Maps a line of preprocess() output back to "file:line" (for build logs of compilers that ignore
  // #line). The map is that of the last preprocess() call; "" for a line it does not have.
  std::string origin_of_line(uint32_t preprocessed_line) const;

 private:
  bool read(const std::string& name, std::string* text) const;
  std::string dir_;  // empty: embedded
  mutable std::vector<std::string> line_origin_;  // index: preprocessed line − 1
};

// The default cache folder: $XDG_CACHE_HOME/clpt, else $HOME/.cache/clpt, else "" (no cache).
std::string default_cache_dir();

struct ProgramBuildInfo {
  double seconds = 0.0;     // wall time to get a built program (compile or cache load)
  bool from_cache = false;
  std::string options;      // the options passed to clBuildProgram
  std::string log;          // the build log (warnings), mapped to file:line; a cache load has
                            // the driver's log of loading the binary, and cache notices are
                            // appended as lines starting "clpt: "
};

// Builds `source` (already preprocessed) for device with `options`. When cache_dir is non-empty,
// first looks for a binary keyed by a hash of source + options + platform name/version + device
// name + driver version; the entry holds its full key and a content hash of the binary, so a
// stale, foreign or corrupt entry is detected and rebuilt (never trusted). After a compile from
// source the binary is written (atomically: temp file + rename). Cache I/O failures are not errors.
// A compile failure throws Error(CLPT_ERROR_BUILD) with the device name and the build log, its
// line references mapped back to the original .cl files via `sources`.
cl_program build_program(cl_context context, const DeviceEntry& device, const std::string& source,
                         const std::string& options, const std::string& cache_dir,
                         const KernelSources& sources, ProgramBuildInfo* info);

// ---- Kernel arguments ----
// Sets all arguments of `kernel` in order, one call: set_kernel_args(k, "render", buf, params, n).
// Each argument's size is sizeof its type (pass cl_mem for buffers, nullptr_t not allowed).
namespace detail {
inline void set_args_from(cl_kernel, const char*, cl_uint) {}
template <typename T, typename... Rest>
void set_args_from(cl_kernel kernel, const char* name, cl_uint index, const T& value,
                   const Rest&... rest) {
  cl_int err = clSetKernelArg(kernel, index, sizeof(T), &value);
  if (err != CL_SUCCESS) {
    check_cl(err, "clSetKernelArg",
             std::string("setting argument ") + std::to_string(index) + " of kernel " + name);
  }
  set_args_from(kernel, name, index + 1, rest...);
}
}  // namespace detail

template <typename... Args>
void set_kernel_args(cl_kernel kernel, const char* name, const Args&... args) {
  cl_uint expected = 0;
  cl_int err = clGetKernelInfo(kernel, CL_KERNEL_NUM_ARGS, sizeof(expected), &expected, nullptr);
  check_cl(err, "clGetKernelInfo", std::string("querying the argument count of kernel ") + name);
  if (expected != sizeof...(Args)) {
    fail(CLPT_ERROR_INTERNAL, std::string("kernel ") + name + " takes " + std::to_string(expected) +
                                  " arguments but " + std::to_string(sizeof...(Args)) + " were given");
  }
  detail::set_args_from(kernel, name, 0, args...);
}

// Sets arguments index, index + 1, … of `kernel`: a part of its list, for arguments that change
// between launches of a kernel whose others stay (the wavefront's queues and counts).
template <typename... Args>
void set_kernel_args_at(cl_kernel kernel, const char* name, cl_uint index, const Args&... args) {
  detail::set_args_from(kernel, name, index, args...);
}

// ---- RAII for the objects a client holds ----
// A context + in-order queue on one device: the entry's shared context where it has one (retained),
// else a context of its own; the queue is always its own.
class DeviceQueue {
 public:
  explicit DeviceQueue(const DeviceEntry& device);  // throws on failure
  ~DeviceQueue();
  DeviceQueue(const DeviceQueue&) = delete;
  DeviceQueue& operator=(const DeviceQueue&) = delete;
  cl_context context() const { return context_; }
  cl_command_queue queue() const { return queue_; }
  const DeviceEntry& device() const { return device_; }

 private:
  DeviceEntry device_;
  cl_context context_ = nullptr;
  cl_command_queue queue_ = nullptr;
};

// Owns one cl_mem; size 0 allocates a 16-byte placeholder (OpenCL has no empty buffers), with
// host_data ignored, and bytes() stays 0. `what` names the contents in errors ("BVH nodes" →
// "… while allocating 512 MiB for BVH nodes on <device>"); a size above the device's largest
// allocation throws CLPT_ERROR_OUT_OF_MEMORY. NVIDIA and PoCL may allocate lazily: then creation
// succeeds and the first write or launch that touches the buffer fails instead, with
// CL_MEM_OBJECT_ALLOCATION_FAILURE (CLPT_ERROR_OUT_OF_MEMORY through check_cl).
class DeviceBuffer {
 public:
  DeviceBuffer() = default;
  DeviceBuffer(cl_context context, cl_mem_flags flags, size_t bytes, const void* host_data,
               const char* what);
  ~DeviceBuffer();
  DeviceBuffer(DeviceBuffer&& other) noexcept;
  DeviceBuffer& operator=(DeviceBuffer&& other) noexcept;
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;
  cl_mem get() const { return mem_; }
  size_t bytes() const { return bytes_; }

 private:
  cl_mem mem_ = nullptr;
  size_t bytes_ = 0;
};

}  // namespace clpt
