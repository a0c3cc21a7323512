// Program builds and the on-disk binary cache.
//
// An entry is one file, <cache_dir>/<16 hex digits>.bin, named by FNV-1a-64 of the key text:
//
//   clpt program cache v1
//   platform: <CL_PLATFORM_NAME>
//   platform version: <CL_PLATFORM_VERSION>
//   device: <CL_DEVICE_NAME>
//   device version: <CL_DEVICE_VERSION>
//   driver: <CL_DRIVER_VERSION>
//   options: <build options>
//   source: <bytes> bytes, fnv1a64 <16 hex digits>
//
// and holds, integers as 64-bit little endian:
//
//   "CLPTPRG1" | key length | key text | binary length | FNV-1a-64 of the binary | binary
//
// An entry is used only if its stored key equals the key exactly (the file name is only a hash of
// it), its length fields match the file size, its content hash matches, and the driver accepts the
// binary (clCreateProgramWithBinary + clBuildProgram). Anything else deletes it and compiles from
// source. Entries are written to a unique temp file in the same folder and renamed over the entry,
// so parallel processes (ctest -j) see a whole entry or none. Cache I/O failures only add a line to
// ProgramBuildInfo::log.
#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "device/cl_query.h"
#include "device/device.h"

namespace clpt {
namespace {

namespace fs = std::filesystem;

constexpr char kMagic[8] = {'C', 'L', 'P', 'T', 'P', 'R', 'G', '1'};
constexpr size_t kMaxLogLinesInError = 60;
constexpr uint64_t kMaxEntryBytes = uint64_t(1) << 32;  // a larger file is not ours

uint64_t fnv1a64(const void* data, size_t size) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  uint64_t hash = 0xcbf29ce484222325ull;
  for (size_t i = 0; i < size; ++i) {
    hash ^= p[i];
    hash *= 0x100000001b3ull;
  }
  return hash;
}

uint64_t fnv1a64(const std::string& s) { return fnv1a64(s.data(), s.size()); }

std::string hex64(uint64_t value) {
  static const char kDigits[] = "0123456789abcdef";
  std::string text(16, '0');
  for (int i = 15; i >= 0; --i, value >>= 4) text[static_cast<size_t>(i)] = kDigits[value & 15];
  return text;
}

void put_u64(std::string* out, uint64_t value) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<char>((value >> (8 * i)) & 0xff));
}

bool get_u64(const std::string& in, size_t* pos, uint64_t* value) {
  if (in.size() < 8 || *pos > in.size() - 8) return false;
  *value = 0;
  for (int i = 0; i < 8; ++i) {
    *value |= uint64_t(static_cast<unsigned char>(in[*pos + static_cast<size_t>(i)])) << (8 * i);
  }
  *pos += 8;
  return true;
}

std::string cache_key(const DeviceEntry& device, const std::string& options,
                      const std::string& source) {
  std::string key = "clpt program cache v1\n";
  key += "platform: " + detail::platform_string(device.platform, CL_PLATFORM_NAME) + "\n";
  key +=
      "platform version: " + detail::platform_string(device.platform, CL_PLATFORM_VERSION) + "\n";
  key += "device: " + detail::device_string(device.device, CL_DEVICE_NAME) + "\n";
  key += "device version: " + detail::device_string(device.device, CL_DEVICE_VERSION) + "\n";
  key += "driver: " + detail::device_string(device.device, CL_DRIVER_VERSION) + "\n";
  key += "options: " + options + "\n";
  key += "source: " + std::to_string(source.size()) + " bytes, fnv1a64 " + hex64(fnv1a64(source)) +
         "\n";
  return key;
}

// ---- Entry files ----

enum class LoadResult { kMissing, kInvalid, kOk };

LoadResult read_entry(const fs::path& path, const std::string& key, std::string* binary,
                      std::string* reason) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return LoadResult::kMissing;
  const uintmax_t file_size = fs::file_size(path, ec);
  if (ec) return LoadResult::kMissing;
  if (file_size > kMaxEntryBytes) {
    *reason = "file too large";
    return LoadResult::kInvalid;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return LoadResult::kMissing;  // removed meanwhile, or unreadable: leave it alone
  std::string data(static_cast<size_t>(file_size), '\0');
  in.read(&data[0], static_cast<std::streamsize>(data.size()));
  if (static_cast<size_t>(in.gcount()) != data.size()) {
    *reason = "short read";
    return LoadResult::kInvalid;
  }

  size_t pos = sizeof(kMagic);
  uint64_t key_size = 0, binary_size = 0, binary_hash = 0;
  if (data.size() < sizeof(kMagic) || std::memcmp(data.data(), kMagic, sizeof(kMagic)) != 0) {
    *reason = "not a clpt cache entry";
    return LoadResult::kInvalid;
  }
  if (!get_u64(data, &pos, &key_size) || key_size > data.size() - pos) {
    *reason = "truncated key";
    return LoadResult::kInvalid;
  }
  if (data.compare(pos, static_cast<size_t>(key_size), key) != 0 || key_size != key.size()) {
    *reason = "its key differs (another source, options or driver with the same file name)";
    return LoadResult::kInvalid;
  }
  pos += static_cast<size_t>(key_size);
  if (!get_u64(data, &pos, &binary_size) || !get_u64(data, &pos, &binary_hash) ||
      binary_size != data.size() - pos || binary_size == 0) {
    *reason = "truncated binary";
    return LoadResult::kInvalid;
  }
  if (fnv1a64(data.data() + pos, static_cast<size_t>(binary_size)) != binary_hash) {
    *reason = "content hash mismatch";
    return LoadResult::kInvalid;
  }
  binary->assign(data, pos, static_cast<size_t>(binary_size));
  return LoadResult::kOk;
}

// Writes the entry to a unique temp file beside it, then renames it into place. Returns "" or why
// not.
std::string write_entry(const fs::path& path, const std::string& key, const std::string& binary) {
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  if (ec) return "cannot create " + path.parent_path().string() + ": " + ec.message();

  std::string data(kMagic, sizeof(kMagic));
  put_u64(&data, key.size());
  data += key;
  put_u64(&data, binary.size());
  put_u64(&data, fnv1a64(binary));
  data += binary;

  static std::atomic<uint64_t> counter{0};
  std::random_device random;
  const uint64_t unique = (uint64_t(random()) << 32) ^ random() ^
                          uint64_t(std::chrono::steady_clock::now().time_since_epoch().count()) ^
                          (counter.fetch_add(1) << 48);
  fs::path temp = path;
  temp += ".tmp-" + hex64(unique);
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out) return "cannot create " + temp.string();
    out.write(data.data(), static_cast<std::streamsize>(data.size()));
    out.close();
    if (!out) {
      fs::remove(temp, ec);
      return "cannot write " + temp.string();
    }
  }
  fs::rename(temp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temp, ignored);
    return "cannot rename " + temp.string() + " to " + path.string() + ": " + ec.message();
  }
  return {};
}

// ---- Programs ----

std::string build_log(cl_program program, cl_device_id device) {
  std::string log;
  size_t size = 0;
  if (clGetProgramBuildInfo(program, device, CL_PROGRAM_BUILD_LOG, 0, nullptr, &size) ==
          CL_SUCCESS &&
      size > 0) {
    log.resize(size);
    if (clGetProgramBuildInfo(program, device, CL_PROGRAM_BUILD_LOG, size, &log[0], nullptr) !=
        CL_SUCCESS) {
      log.clear();
    }
  }
  while (!log.empty() &&
         (log.back() == '\0' || std::isspace(static_cast<unsigned char>(log.back())))) {
    log.pop_back();
  }
  return log;
}

// The binary of `device` in a built program ("" if the driver gives none).
std::string program_binary(cl_program program, cl_device_id device) {
  cl_uint count = 0;
  if (clGetProgramInfo(program, CL_PROGRAM_NUM_DEVICES, sizeof(count), &count, nullptr) !=
          CL_SUCCESS ||
      count == 0) {
    return {};
  }
  std::vector<cl_device_id> devices(count);
  std::vector<size_t> sizes(count);
  if (clGetProgramInfo(program, CL_PROGRAM_DEVICES, count * sizeof(cl_device_id), devices.data(),
                       nullptr) != CL_SUCCESS ||
      clGetProgramInfo(program, CL_PROGRAM_BINARY_SIZES, count * sizeof(size_t), sizes.data(),
                       nullptr) != CL_SUCCESS) {
    return {};
  }
  for (cl_uint i = 0; i < count; ++i) {
    if (devices[i] != device || sizes[i] == 0) continue;
    std::string binary(sizes[i], '\0');
    std::vector<unsigned char*> pointers(count, nullptr);  // null: skip that device's binary
    pointers[i] = reinterpret_cast<unsigned char*>(&binary[0]);
    if (clGetProgramInfo(program, CL_PROGRAM_BINARIES, count * sizeof(unsigned char*),
                         pointers.data(), nullptr) != CL_SUCCESS) {
      return {};
    }
    return binary;
  }
  return {};
}

// A program from a cached binary, built; nullptr (and why) if the driver refuses it.
cl_program program_from_binary(cl_context context, cl_device_id device, const std::string& binary,
                               const std::string& options, std::string* log, std::string* reason) {
  const unsigned char* bytes = reinterpret_cast<const unsigned char*>(binary.data());
  const size_t size = binary.size();
  cl_int binary_status = CL_SUCCESS;
  cl_int err = CL_SUCCESS;
  cl_program program =
      clCreateProgramWithBinary(context, 1, &device, &size, &bytes, &binary_status, &err);
  if (err != CL_SUCCESS || binary_status != CL_SUCCESS) {
    if (program) clReleaseProgram(program);
    *reason = std::string("clCreateProgramWithBinary: ") +
              cl_error_name(err != CL_SUCCESS ? err : binary_status);
    return nullptr;
  }
  err = clBuildProgram(program, 1, &device, options.c_str(), nullptr, nullptr);
  if (err != CL_SUCCESS) {
    clReleaseProgram(program);
    *reason = std::string("clBuildProgram of the binary: ") + cl_error_name(err);
    return nullptr;
  }
  *log = build_log(program, device);
  return program;
}

// The end of a "<name>" token starting at `begin` (one past '>'), or npos. Names of the compiler's
// own text, not ours, do not count.
size_t angle_name_end(const std::string& log, size_t begin) {
  const size_t close = log.find_first_of(">\n", begin + 1);
  if (close == std::string::npos || log[close] != '>' || close - begin > 40)
    return std::string::npos;
  const std::string name = log.substr(begin, close + 1 - begin);
  if (name == "<built-in>" || name == "<command line>" || name == "<scratch space>") {
    return std::string::npos;
  }
  return close + 1;
}

// For "tempfile_" at `at`: the start of its path (back to a space, quote or parenthesis) and the
// end of "tempfile_<id>.cl", or false.
bool temp_file_span(const std::string& log, size_t at, size_t floor, size_t* begin, size_t* end) {
  static const char kStops[] = " \t\n:'\"`()";
  size_t b = at;
  while (b > floor && std::strchr(kStops, log[b - 1]) == nullptr) --b;
  size_t e = at + 9;
  while (e < log.size() && (std::isalnum(static_cast<unsigned char>(log[e])) || log[e] == '_')) ++e;
  if (e == at + 9 || log.compare(e, 3, ".cl") != 0) return false;
  *begin = b;
  *end = e + 3;
  return true;
}

// Replaces positions in the unnamed source ("<source>:12:5", "<kernel>:12:5" on NVIDIA, PoCL's
// ".../tempfile_Ab12Cd.cl:12:5") by the original "file:line". Compilers that honour #line already
// print original names, which this leaves alone, as it does clang's <built-in> and <command line>.
// (A hand scanner, not std::regex: GCC 12's <regex> trips -Wmaybe-uninitialized in ASan builds.)
std::string map_log(const std::string& log, const KernelSources& sources) {
  std::string out;
  size_t copied = 0;
  for (size_t i = 0; i < log.size(); ++i) {
    size_t begin = i, end = std::string::npos;
    if (log[i] == '<') {
      end = angle_name_end(log, i);
    } else if (log.compare(i, 9, "tempfile_") == 0 &&
               !temp_file_span(log, i, copied, &begin, &end)) {
      end = std::string::npos;
    }
    if (end == std::string::npos || end >= log.size() || log[end] != ':') continue;
    size_t digits = end + 1;
    uint64_t line = 0;
    while (digits < log.size() && std::isdigit(static_cast<unsigned char>(log[digits])) &&
           line < 1000000000) {
      line = line * 10 + static_cast<uint64_t>(log[digits++] - '0');
    }
    if (digits == end + 1) continue;
    const std::string origin = sources.origin_of_line(static_cast<uint32_t>(line));
    if (origin.empty()) continue;
    out.append(log, copied, begin - copied);
    out += origin;
    copied = digits;
    i = digits - 1;
  }
  out.append(log, copied, std::string::npos);
  return out;
}

std::string first_lines(const std::string& text, size_t max_lines) {
  size_t pos = 0;
  for (size_t n = 0; n < max_lines; ++n) {
    pos = text.find('\n', pos);
    if (pos == std::string::npos) return text;
    ++pos;
  }
  const size_t rest =
      static_cast<size_t>(std::count(text.begin() + static_cast<long>(pos), text.end(), '\n')) + 1;
  return text.substr(0, pos) + "… (" + std::to_string(rest) + " more lines of build log)";
}

bool is_build_failure(cl_int err) {
  return err == CL_BUILD_PROGRAM_FAILURE || err == CL_INVALID_BUILD_OPTIONS ||
         err == CL_COMPILE_PROGRAM_FAILURE || err == CL_LINK_PROGRAM_FAILURE;
}

}  // namespace

// ---- Cache folder ----

std::string default_cache_dir() {
  // The XDG base directory specification: relative values are invalid and ignored.
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  if (xdg != nullptr && xdg[0] == '/') return std::string(xdg) + "/clpt";
  const char* home = std::getenv("HOME");
  if (home != nullptr && home[0] != '\0') return std::string(home) + "/.cache/clpt";
  return {};
}

// ---- Build ----

cl_program build_program(cl_context context, const DeviceEntry& device, const std::string& source,
                         const std::string& base_options, const std::string& cache_dir,
                         const KernelSources& sources, ProgramBuildInfo* info) {
  const auto start = std::chrono::steady_clock::now();
  ProgramBuildInfo local;
  ProgramBuildInfo& result = info ? *info : local;
  result = ProgramBuildInfo();
  // CLPT_KERNEL_OPTIONS: more build options for every program (e.g. NVIDIA's -cl-nv-verbose or
  // -cl-nv-maxrregcount=N); they are part of the cache key like the others.
  std::string options = base_options;
  if (const char* extra = std::getenv("CLPT_KERNEL_OPTIONS"); extra && *extra) options += std::string(" ") + extra;
  // CLPT_KERNEL_LOG=1: the build log of every program compiled from source goes to stderr (with
  // -cl-nv-verbose, NVIDIA's register and spill counts per kernel). CLPT_KERNEL_LOG=time: one
  // line per program instead, saying whether it came from the cache and how long it took (where
  // a test or a run spends its time building).
  const char* log_env = std::getenv("CLPT_KERNEL_LOG");
  const bool print_log = log_env && std::strcmp(log_env, "1") == 0;
  const bool print_time = log_env && std::strcmp(log_env, "time") == 0;
  result.options = options;
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  std::string notes;  // cache notices, appended to the log

  // ---- Cached binary ----
  std::string key;
  fs::path entry;
  if (!cache_dir.empty()) {
    key = cache_key(device, options, source);
    entry = fs::path(cache_dir) / (hex64(fnv1a64(key)) + ".bin");
    std::string binary, reason, log;
    const LoadResult loaded = read_entry(entry, key, &binary, &reason);
    if (loaded == LoadResult::kOk) {
      cl_program program =
          program_from_binary(context, device.device, binary, options, &log, &reason);
      if (program != nullptr) {
        result.from_cache = true;
        result.log = map_log(log, sources);
        result.seconds = elapsed();
        if (print_time)
          std::fprintf(stderr, "clpt: kernel program from the cache in %.3f s (%s)\n", result.seconds,
                       entry.filename().string().c_str());
        return program;
      }
    }
    if (loaded != LoadResult::kMissing) {  // invalid, or the driver refused the binary
      std::error_code ec;
      fs::remove(entry, ec);
      notes +=
          "clpt: rebuilt the invalid kernel cache entry " + entry.string() + " (" + reason + ")\n";
    }
  }

  // ---- Compile from source ----
  const std::string on = std::string(device.info.name) + " (" + device.info.platform + ")";
  const char* text = source.c_str();
  const size_t length = source.size();
  cl_int err = CL_SUCCESS;
  cl_program program = clCreateProgramWithSource(context, 1, &text, &length, &err);
  check_cl(err, "clCreateProgramWithSource", "creating the kernel program for " + on);
  err = clBuildProgram(program, 1, &device.device, options.c_str(), nullptr, nullptr);
  const std::string log = map_log(build_log(program, device.device), sources);
  if (err != CL_SUCCESS) {
    clReleaseProgram(program);
    if (is_build_failure(err)) {
      fail(CLPT_ERROR_BUILD,
           "kernel build failed on " + on + " with options '" + options + "':\n" +
               (log.empty() ? std::string("(no build log; clBuildProgram returned ") +
                                  cl_error_name(err) + ")"
                            : first_lines(log, kMaxLogLinesInError)));
    }
    check_cl(err, "clBuildProgram", "building the kernels for " + on);
  }

  // ---- Store ----
  if (!cache_dir.empty()) {
    const std::string binary = program_binary(program, device.device);
    const std::string why =
        binary.empty() ? "the driver returned no program binary" : write_entry(entry, key, binary);
    if (!why.empty()) notes += "clpt: kernel cache entry not written: " + why + "\n";
  }
  result.log = log;
  if (print_log)
    std::fprintf(stderr, "clpt: build log on %s, options '%s':\n%s\n", on.c_str(), options.c_str(),
                 log.empty() ? "(empty)" : log.c_str());
  if (!notes.empty()) {
    if (!result.log.empty()) result.log += "\n";
    result.log += notes.substr(0, notes.size() - 1);
  }
  result.seconds = elapsed();
  if (print_time)
    std::fprintf(stderr, "clpt: kernel program compiled in %.3f s (%s)\n", result.seconds,
                 entry.empty() ? "no cache" : entry.filename().string().c_str());
  return program;
}

}  // namespace clpt
