// host/device: OpenCL error names, device enumeration and selection, the kernel include inliner,
// program builds with the on-disk binary cache (cold, cached, corrupt, foreign entries, parallel
// writers), build-log mapping to the original files, and kernel launches through set_kernel_args.
//
// Device tests run on CLPT_TEST_DEVICE (default "cpu", PoCL) and skip when the machine has no
// OpenCL platform at all. Each test that measures the cache uses its own temp cache folder; the one
// that times a cold build also puts a random nonce into its kernel so PoCL's own cache cannot
// answer.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <memory>
#include <random>
#include <sstream>
#include <thread>

#include "device/device.h"

namespace fs = std::filesystem;

namespace {

constexpr const char* kOptions = "-cl-std=CL1.2 -Werror";

// ---- Helpers ----

uint64_t random64() {
  std::random_device rd;
  return (uint64_t(rd()) << 32) ^ rd();
}

// A fresh folder under the system temp dir, removed with everything in it.
class TempDir {
 public:
  TempDir() {
    std::ostringstream name;
    name << "clpt-test-device-" << std::hex << random64();
    path_ = fs::temp_directory_path() / name.str();
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }
  std::string str() const { return path_.string(); }
  void write(const std::string& rel, const std::string& text) const {
    const fs::path p = path_ / rel;
    fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << text;
  }

 private:
  fs::path path_;
};

std::vector<fs::path> files_in(const fs::path& dir, const std::string& ending) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() >= ending.size() &&
        name.compare(name.size() - ending.size(), ending.size(), ending) == 0) {
      files.push_back(e.path());
    }
  }
  return files;
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

size_t count_of(const std::string& text, const std::string& needle) {
  size_t n = 0;
  for (size_t pos = text.find(needle); pos != std::string::npos; pos = text.find(needle, pos + 1))
    ++n;
  return n;
}

// 1-based number of the first output line equal to `line`, 0 if none.
uint32_t line_number_of(const std::string& text, const std::string& line) {
  const auto lines = split_lines(text);
  for (size_t i = 0; i < lines.size(); ++i) {
    if (lines[i] == line) return static_cast<uint32_t>(i + 1);
  }
  return 0;
}

template <typename F>
clpt::Error catch_error(F&& f) {
  try {
    f();
  } catch (const clpt::Error& e) {
    return e;
  }
  ADD_FAILURE() << "no clpt::Error was thrown";
  return clpt::Error(CLPT_OK, "");
}

clpt::DeviceEntry fake_device(const char* name, const char* platform, clpt_device_type type) {
  clpt::DeviceEntry e;
  std::snprintf(e.info.name, sizeof(e.info.name), "%s", name);
  std::snprintf(e.info.platform, sizeof(e.info.platform), "%s", platform);
  e.info.type = type;
  return e;
}

// The suite's device: nullptr when the machine has no OpenCL device at all (tests skip). A spec
// that matches nothing on a machine with devices is a misconfigured run and fails.
const clpt::DeviceEntry* test_device() {
  static const std::vector<clpt::DeviceEntry> devices = clpt::enumerate_devices();
  static const clpt::DeviceEntry* chosen = []() -> const clpt::DeviceEntry* {
    if (devices.empty()) return nullptr;
    const char* spec = std::getenv("CLPT_TEST_DEVICE");
    return &devices[clpt::select_device(devices, spec && *spec ? spec : "cpu")];
  }();
  return chosen;
}

#define REQUIRE_DEVICE()                           \
  const clpt::DeviceEntry* device = test_device(); \
  if (device == nullptr) GTEST_SKIP() << "no OpenCL platform on this machine"

// The tiny test program: main.cl includes inc.h; fill() writes value + i + EXTRA.
void write_tiny_kernel(const TempDir& dir, const std::string& prefix = "") {
  dir.write("inc.h",
            "#ifndef INC_H\n"
            "#define INC_H\n"
            "int plus_extra(int x) { return x + EXTRA; }\n"
            "#endif\n");
  dir.write("main.cl", prefix +
                           "#ifndef EXTRA\n"
                           "#define EXTRA 0\n"
                           "#endif\n"
                           "#include \"inc.h\"\n"
                           "kernel void fill(global int* out, int value, uint n) {\n"
                           "  uint i = get_global_id(0);\n"
                           "  if (i < n) out[i] = plus_extra(value + (int)i);\n"
                           "}\n"
                           "kernel void add(global const int* in, global int* out, uint n) {\n"
                           "  uint i = get_global_id(0);\n"
                           "  if (i < n) out[i] = in[i] + 1;\n"
                           "}\n");
}

class ProgramHandle {
 public:
  explicit ProgramHandle(cl_program p) : p_(p) {}
  ~ProgramHandle() {
    if (p_) clReleaseProgram(p_);
  }
  ProgramHandle(const ProgramHandle&) = delete;
  ProgramHandle& operator=(const ProgramHandle&) = delete;
  cl_program get() const { return p_; }

 private:
  cl_program p_;
};

// Runs fill(out, value, n) and returns out.
std::vector<cl_int> run_fill(const clpt::DeviceQueue& q, cl_program program, cl_int value,
                             cl_uint n) {
  cl_int err = CL_SUCCESS;
  cl_kernel kernel = clCreateKernel(program, "fill", &err);
  EXPECT_EQ(err, CL_SUCCESS) << clpt::cl_error_name(err);
  if (err != CL_SUCCESS) return {};
  clpt::DeviceBuffer out(q.context(), CL_MEM_WRITE_ONLY, n * sizeof(cl_int), nullptr,
                         "fill output");
  clpt::set_kernel_args(kernel, "fill", out.get(), value, n);
  const size_t global = n;
  std::vector<cl_int> result(n, -1);
  err =
      clEnqueueNDRangeKernel(q.queue(), kernel, 1, nullptr, &global, nullptr, 0, nullptr, nullptr);
  EXPECT_EQ(err, CL_SUCCESS) << clpt::cl_error_name(err);
  err = clEnqueueReadBuffer(q.queue(), out.get(), CL_TRUE, 0, n * sizeof(cl_int), result.data(), 0,
                            nullptr, nullptr);
  EXPECT_EQ(err, CL_SUCCESS) << clpt::cl_error_name(err);
  clReleaseKernel(kernel);
  return result;
}

std::vector<cl_int> expected_fill(cl_int value, cl_uint n, cl_int extra) {
  std::vector<cl_int> v(n);
  for (cl_uint i = 0; i < n; ++i) v[i] = value + static_cast<cl_int>(i) + extra;
  return v;
}

}  // namespace

// ---- Error names and check_cl ----

TEST(ClErrorName, NamesKnownCodes) {
  EXPECT_STREQ(clpt::cl_error_name(CL_SUCCESS), "CL_SUCCESS");
  EXPECT_STREQ(clpt::cl_error_name(-1), "CL_DEVICE_NOT_FOUND");
  EXPECT_STREQ(clpt::cl_error_name(-5), "CL_OUT_OF_RESOURCES");
  EXPECT_STREQ(clpt::cl_error_name(-11), "CL_BUILD_PROGRAM_FAILURE");
  EXPECT_STREQ(clpt::cl_error_name(-19), "CL_KERNEL_ARG_INFO_NOT_AVAILABLE");
  EXPECT_STREQ(clpt::cl_error_name(-30), "CL_INVALID_VALUE");
  EXPECT_STREQ(clpt::cl_error_name(-43), "CL_INVALID_BUILD_OPTIONS");
  EXPECT_STREQ(clpt::cl_error_name(-52), "CL_INVALID_KERNEL_ARGS");
  EXPECT_STREQ(clpt::cl_error_name(-68), "CL_INVALID_DEVICE_PARTITION_COUNT");
  EXPECT_STREQ(clpt::cl_error_name(-1001), "CL_PLATFORM_NOT_FOUND_KHR");
  EXPECT_STREQ(clpt::cl_error_name(-1000), "CL_INVALID_GL_SHAREGROUP_REFERENCE_KHR");
  EXPECT_STREQ(clpt::cl_error_name(-20), "UNKNOWN_CL_ERROR");  // a gap in the 1.2 codes
  EXPECT_STREQ(clpt::cl_error_name(12345), "UNKNOWN_CL_ERROR");
}

TEST(ClErrorName, EveryOpenCL12CodeHasAUniqueName) {
  std::vector<std::string> names;
  for (cl_int code = 0; code >= -68; --code) {
    if (code <= -20 && code >= -29) continue;  // unassigned in OpenCL 1.2
    const std::string name = clpt::cl_error_name(code);
    EXPECT_EQ(name.rfind("CL_", 0), 0u) << "code " << code << " → " << name;
    names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  EXPECT_EQ(std::adjacent_find(names.begin(), names.end()), names.end()) << "duplicate name";
}

TEST(CheckCl, SuccessDoesNothingFailureNamesCallCodeAndTask) {
  EXPECT_NO_THROW(clpt::check_cl(CL_SUCCESS, "clFinish", "waiting"));
  clpt::Error e =
      catch_error([] { clpt::check_cl(CL_INVALID_VALUE, "clFinish", "waiting for launch 3"); });
  EXPECT_EQ(e.status(), CLPT_ERROR_DEVICE);
  EXPECT_STREQ(e.what(), "clFinish failed with CL_INVALID_VALUE (-30) while waiting for launch 3");
  for (cl_int oom :
       {CL_OUT_OF_RESOURCES, CL_OUT_OF_HOST_MEMORY, CL_MEM_OBJECT_ALLOCATION_FAILURE}) {
    EXPECT_EQ(
        catch_error([&] { clpt::check_cl(oom, "clEnqueueWriteBuffer", "uploading"); }).status(),
        CLPT_ERROR_OUT_OF_MEMORY)
        << oom;
  }
  EXPECT_EQ(
      catch_error([] { clpt::check_cl(CL_BUILD_PROGRAM_FAILURE, "clBuildProgram", "x"); }).status(),
      CLPT_ERROR_DEVICE);
}

// ---- Device selection (fabricated lists: no OpenCL needed) ----

TEST(SelectDevice, ByKindIndexAndName) {
  const std::vector<clpt::DeviceEntry> devices = {
      fake_device("pthread-skylake", "Portable Computing Language", CLPT_DEVICE_CPU),
      fake_device("NVIDIA H100 80GB HBM3", "NVIDIA CUDA", CLPT_DEVICE_GPU),
      fake_device("Some Accelerator", "Vendor X", CLPT_DEVICE_OTHER),
  };
  EXPECT_EQ(clpt::select_device(devices, ""), 1u);
  EXPECT_EQ(clpt::select_device(devices, "default"), 1u);
  EXPECT_EQ(clpt::select_device(devices, "gpu"), 1u);
  EXPECT_EQ(clpt::select_device(devices, "GPU"), 1u);
  EXPECT_EQ(clpt::select_device(devices, "cpu"), 0u);
  EXPECT_EQ(clpt::select_device(devices, "0"), 0u);
  EXPECT_EQ(clpt::select_device(devices, "2"), 2u);
  EXPECT_EQ(clpt::select_device(devices, "h100"), 1u);
  EXPECT_EQ(clpt::select_device(devices, "portable"), 0u);  // platform name
  EXPECT_EQ(clpt::select_device(devices, "accel"), 2u);
}

TEST(SelectDevice, NoMatchListsEveryDevice) {
  const std::vector<clpt::DeviceEntry> devices = {
      fake_device("pthread-skylake", "Portable Computing Language", CLPT_DEVICE_CPU),
      fake_device("NVIDIA H100", "NVIDIA CUDA", CLPT_DEVICE_GPU),
  };
  for (const char* spec : {"nonsense", "3", "99999999999999999999"}) {
    clpt::Error e = catch_error([&] { clpt::select_device(devices, spec); });
    EXPECT_EQ(e.status(), CLPT_ERROR_NO_DEVICE);
    const std::string msg = e.what();
    EXPECT_NE(msg.find(spec), std::string::npos) << msg;
    EXPECT_NE(msg.find("0: pthread-skylake (Portable Computing Language, cpu)"), std::string::npos)
        << msg;
    EXPECT_NE(msg.find("1: NVIDIA H100 (NVIDIA CUDA, gpu)"), std::string::npos) << msg;
  }
}

TEST(SelectDevice, DefaultFallsBackToCpuThenAnything) {
  const std::vector<clpt::DeviceEntry> cpu_only = {fake_device("other", "P", CLPT_DEVICE_OTHER),
                                                   fake_device("cpu0", "P", CLPT_DEVICE_CPU)};
  EXPECT_EQ(clpt::select_device(cpu_only, ""), 1u);
  EXPECT_EQ(catch_error([&] { clpt::select_device(cpu_only, "gpu"); }).status(),
            CLPT_ERROR_NO_DEVICE);
  const std::vector<clpt::DeviceEntry> other_only = {fake_device("other", "P", CLPT_DEVICE_OTHER)};
  EXPECT_EQ(clpt::select_device(other_only, "default"), 0u);
  clpt::Error e = catch_error([] { clpt::select_device({}, ""); });
  EXPECT_EQ(e.status(), CLPT_ERROR_NO_DEVICE);
  EXPECT_NE(std::string(e.what()).find("no OpenCL platform or device"), std::string::npos)
      << e.what();
}

// ---- Enumeration on this machine ----

TEST(EnumerateDevices, FindsDevicesWithSaneInfo) {
  const std::vector<clpt::DeviceEntry> devices = clpt::enumerate_devices();
  if (devices.empty()) GTEST_SKIP() << "no OpenCL platform on this machine";
  uint32_t last_platform = 0;
  for (const clpt::DeviceEntry& d : devices) {
    EXPECT_NE(d.platform, nullptr);
    EXPECT_NE(d.device, nullptr);
    EXPECT_LT(strnlen(d.info.name, sizeof(d.info.name)), sizeof(d.info.name));
    EXPECT_LT(strnlen(d.info.platform_version, sizeof(d.info.platform_version)),
              sizeof(d.info.platform_version));
    EXPECT_GT(std::strlen(d.info.name), 0u);
    EXPECT_GT(std::strlen(d.info.platform), 0u);
    EXPECT_NE(std::string(d.info.opencl_c_version).find("OpenCL C"), std::string::npos);
    EXPECT_TRUE(d.info.type == CLPT_DEVICE_CPU || d.info.type == CLPT_DEVICE_GPU ||
                d.info.type == CLPT_DEVICE_OTHER);
    EXPECT_GE(d.info.compute_units, 1u);
    EXPECT_GT(d.info.global_memory_bytes, 0u);
    EXPECT_LE(d.info.max_allocation_bytes, d.info.global_memory_bytes);
    EXPECT_GE(d.info.platform_index, last_platform);  // platform order
    last_platform = d.info.platform_index;
    for (const clpt::DeviceEntry& o : devices) {
      if (o.platform == d.platform) {
        EXPECT_EQ(o.info.platform_index, d.info.platform_index);
      }
    }
  }
}

TEST(EnumerateDevices, SelectOnThisMachine) {
  const std::vector<clpt::DeviceEntry> devices = clpt::enumerate_devices();
  if (devices.empty()) GTEST_SKIP() << "no OpenCL platform on this machine";
  EXPECT_EQ(clpt::select_device(devices, "0"), 0u);
  // A case-changed piece of the first device's name finds it.
  std::string piece = std::string(devices[0].info.name).substr(0, 6);
  for (char& c : piece) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  EXPECT_EQ(clpt::select_device(devices, piece), 0u);
  const bool has_cpu = std::any_of(devices.begin(), devices.end(), [](const clpt::DeviceEntry& d) {
    return d.info.type == CLPT_DEVICE_CPU;
  });
  if (has_cpu) {
    EXPECT_EQ(devices[clpt::select_device(devices, "cpu")].info.type, CLPT_DEVICE_CPU);
  }
  clpt::Error e = catch_error([&] { clpt::select_device(devices, "no-such-device-xyz"); });
  EXPECT_EQ(e.status(), CLPT_ERROR_NO_DEVICE);
  const std::string first =
      std::string("0: ") + devices[0].info.name + " (" + devices[0].info.platform;
  EXPECT_NE(std::string(e.what()).find(first), std::string::npos) << e.what();
  std::cout << "[ devices  ] " << e.what() << "\n";
}

// ---- Kernel sources and the include inliner ----

TEST(KernelSources, NestedIncludesInlinedOnceWithLineDirectives) {
  TempDir dir;
  dir.write("main.cl",
            "// main\n"
            "#include \"a.h\"\n"
            "#include \"sub/b.h\"\n"
            "  #  include \"a.h\"\n"
            "kernel void k(global int* o) { o[0] = A + B + C; }\n");
  dir.write("a.h", "#ifndef A_H\n#define A_H\n#define A 1\n#endif\n");
  dir.write("sub/b.h", "#pragma once\n#include \"c.h\"\n#include \"a.h\"\n#define B 2\n");
  dir.write("sub/c.h", "#define C 3\n");
  dir.write("c.h", "#define C 999\n");  // the including file's folder comes first

  clpt::KernelSources sources = clpt::KernelSources::from_directory(dir.str());
  const std::string out = sources.preprocess("main.cl");
  EXPECT_EQ(count_of(out, "#define A 1"), 1u) << out;
  EXPECT_EQ(count_of(out, "#define C 3"), 1u) << out;
  EXPECT_EQ(count_of(out, "#define C 999"), 0u) << out;
  EXPECT_EQ(count_of(out, "#pragma once"), 0u) << out;
  EXPECT_EQ(out.rfind("#line 1 \"main.cl\"\n", 0), 0u) << out;
  EXPECT_NE(out.find("#line 1 \"a.h\"\n"), std::string::npos) << out;
  EXPECT_NE(out.find("#line 1 \"sub/b.h\"\n"), std::string::npos) << out;
  EXPECT_NE(out.find("#line 1 \"sub/c.h\"\n"), std::string::npos) << out;
  EXPECT_NE(out.find("#line 3 \"main.cl\"\n"), std::string::npos) << out;
  EXPECT_NE(out.find("#line 4 \"main.cl\"\n"), std::string::npos) << out;
  EXPECT_NE(out.find("#line 3 \"sub/b.h\"\n"), std::string::npos) << out;

  EXPECT_EQ(sources.origin_of_line(line_number_of(out, "#define C 3")), "sub/c.h:1");
  EXPECT_EQ(sources.origin_of_line(line_number_of(out, "#define B 2")), "sub/b.h:4");
  EXPECT_EQ(sources.origin_of_line(line_number_of(out, "#define A 1")), "a.h:3");
  EXPECT_EQ(sources.origin_of_line(
                line_number_of(out, "kernel void k(global int* o) { o[0] = A + B + C; }")),
            "main.cl:5");
  EXPECT_EQ(sources.origin_of_line(0), "");
  EXPECT_EQ(sources.origin_of_line(100000), "");

  // Every non-directive line: the position a compiler honouring #line reports equals the map.
  std::string file;
  uint32_t line = 0;
  const auto lines = split_lines(out);
  EXPECT_NE(sources.origin_of_line(static_cast<uint32_t>(lines.size())), "");
  EXPECT_EQ(sources.origin_of_line(static_cast<uint32_t>(lines.size() + 1)), "");
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string& l = lines[i];
    if (l.rfind("#line ", 0) == 0) {
      std::istringstream in(l.substr(6));
      in >> line;
      in >> std::quoted(file);
      continue;
    }
    if (l.empty() || l[0] != '#') {
      EXPECT_EQ(sources.origin_of_line(static_cast<uint32_t>(i + 1)),
                file + ":" + std::to_string(line))
          << "output line " << i + 1 << ": " << l;
    }
    ++line;
  }
}

TEST(KernelSources, MissingIncludeNamesFileAndLine) {
  TempDir dir;
  dir.write("main.cl", "// x\n#include \"nope.h\"\n");
  dir.write("nested.cl", "#include \"sub/d.h\"\n");
  dir.write("sub/d.h", "\n\n#include \"gone.h\"\n");
  clpt::KernelSources sources = clpt::KernelSources::from_directory(dir.str());
  clpt::Error e = catch_error([&] { sources.preprocess("main.cl"); });
  EXPECT_EQ(e.status(), CLPT_ERROR_IO);
  EXPECT_NE(std::string(e.what()).find("\"nope.h\""), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("main.cl:2"), std::string::npos) << e.what();
  e = catch_error([&] { sources.preprocess("nested.cl"); });
  EXPECT_EQ(e.status(), CLPT_ERROR_IO);
  EXPECT_NE(std::string(e.what()).find("sub/d.h:3"), std::string::npos) << e.what();
  e = catch_error([&] { sources.preprocess("absent.cl"); });
  EXPECT_EQ(e.status(), CLPT_ERROR_IO);
  EXPECT_NE(std::string(e.what()).find("absent.cl"), std::string::npos) << e.what();
}

TEST(KernelSources, MissingDirectoryIsAnIoError) {
  TempDir dir;
  EXPECT_EQ(
      catch_error([&] { clpt::KernelSources::from_directory(dir.str() + "/absent"); }).status(),
      CLPT_ERROR_IO);
}

TEST(KernelSources, CommentsAngleIncludesCyclesAndBadQuotes) {
  TempDir dir;
  dir.write("main.cl",
            "/* a comment\n"
            "#include \"missing1.h\"\n"
            "*/\n"
            "// #include \"missing2.h\"\n"
            "const char* s = \"/*\";\n"
            "#include \"x.h\"\n"
            "#include <stdio.h>\n");
  dir.write("x.h", "#include \"y.h\"\nint x;\n");
  dir.write("y.h", "#include \"x.h\"\nint y;\n");  // a cycle: each inlined once
  dir.write("bad.cl", "#include \"unterminated.h\n");
  clpt::KernelSources sources = clpt::KernelSources::from_directory(dir.str());
  std::string out;
  ASSERT_NO_THROW(out = sources.preprocess("main.cl"));
  EXPECT_EQ(count_of(out, "int x;"), 1u) << out;
  EXPECT_EQ(count_of(out, "int y;"), 1u) << out;
  EXPECT_NE(out.find("\n#include <stdio.h>\n"), std::string::npos) << out;  // left for the compiler
  EXPECT_EQ(sources.origin_of_line(line_number_of(out, "#include <stdio.h>")), "main.cl:7");
  clpt::Error e = catch_error([&] { sources.preprocess("bad.cl"); });
  EXPECT_EQ(e.status(), CLPT_ERROR_BUILD);
  EXPECT_NE(std::string(e.what()).find("bad.cl:1"), std::string::npos) << e.what();
}

TEST(KernelSources, ConditionalIncludeIsInlinedAgainWhereItIsCertain) {
  TempDir dir;
  dir.write("cond.cl",
            "#ifdef USE_X\n"
            "#include \"x.h\"\n"
            "#endif\n"
            "#include \"x.h\"\n"
            "#include \"x.h\"\n"
            "kernel void k(global int* o) { o[0] = x_value(); }\n");
  dir.write("x.h", "int x_value(void) { return 7; }\n");  // no guard of its own
  clpt::KernelSources sources = clpt::KernelSources::from_directory(dir.str());
  const std::string out = sources.preprocess("cond.cl");
  // Once under the #ifdef, once unconditionally; the third include adds nothing.
  EXPECT_EQ(count_of(out, "int x_value(void)"), 2u) << out;
  EXPECT_EQ(count_of(out, "#ifndef CLPT_INLINED_"), 2u) << out;
}

TEST(KernelSources, EmbeddedMatchesTheRepositoryFiles) {
  clpt::KernelSources embedded = clpt::KernelSources::embedded();
  const std::string out = embedded.preprocess("shared/layout.h");
  EXPECT_NE(out.find("CLPT_SHARED_LAYOUT_H"), std::string::npos);
#ifdef CLPT_SOURCE_DIR
  clpt::KernelSources disk =
      clpt::KernelSources::from_directory(std::string(CLPT_SOURCE_DIR) + "/kernels");
  EXPECT_EQ(disk.preprocess("shared/layout.h"), out);
#endif
  clpt::Error e = catch_error([&] { embedded.preprocess("no_such_kernel.cl"); });
  EXPECT_EQ(e.status(), CLPT_ERROR_IO);
  EXPECT_NE(std::string(e.what()).find("embedded"), std::string::npos) << e.what();
}

// ---- Cache folder ----

TEST(DefaultCacheDir, FollowsXdgThenHome) {
  const char* old_xdg = std::getenv("XDG_CACHE_HOME");
  const char* old_home = std::getenv("HOME");
  const std::string saved_xdg = old_xdg ? old_xdg : "", saved_home = old_home ? old_home : "";
  setenv("XDG_CACHE_HOME", "/tmp/xdg-cache", 1);
  setenv("HOME", "/home/someone", 1);
  EXPECT_EQ(clpt::default_cache_dir(), "/tmp/xdg-cache/clpt");
  setenv("XDG_CACHE_HOME", "relative/dir", 1);  // invalid per the XDG specification
  EXPECT_EQ(clpt::default_cache_dir(), "/home/someone/.cache/clpt");
  unsetenv("XDG_CACHE_HOME");
  EXPECT_EQ(clpt::default_cache_dir(), "/home/someone/.cache/clpt");
  unsetenv("HOME");
  EXPECT_EQ(clpt::default_cache_dir(), "");
  if (old_xdg) setenv("XDG_CACHE_HOME", saved_xdg.c_str(), 1);
  if (old_home) setenv("HOME", saved_home.c_str(), 1);
}

// ---- Program builds and the cache ----

TEST(BuildProgram, ColdThenCachedIsFasterAndWorks) {
  REQUIRE_DEVICE();
  TempDir kernels, cache;
  std::ostringstream nonce;
  nonce << "#define CLPT_TEST_NONCE 0x" << std::hex << random64()
        << "\n";  // PoCL's cache is cold too
  write_tiny_kernel(kernels, nonce.str());
  clpt::KernelSources sources = clpt::KernelSources::from_directory(kernels.str());
  const std::string source = sources.preprocess("main.cl");
  clpt::DeviceQueue q(*device);
  const std::string cache_dir = (cache.path() / "nested" / "clpt").string();  // created recursively

  clpt::ProgramBuildInfo cold, cached;
  {
    ProgramHandle p(
        clpt::build_program(q.context(), *device, source, kOptions, cache_dir, sources, &cold));
    EXPECT_FALSE(cold.from_cache);
    EXPECT_EQ(cold.options, kOptions);
    EXPECT_EQ(run_fill(q, p.get(), 10, 64), expected_fill(10, 64, 0));
  }
  ASSERT_EQ(files_in(cache_dir, ".bin").size(), 1u);
  EXPECT_TRUE(files_in(cache_dir, "").size() == 1u) << "temp files left behind";
  {
    ProgramHandle p(
        clpt::build_program(q.context(), *device, source, kOptions, cache_dir, sources, &cached));
    EXPECT_TRUE(cached.from_cache) << cached.log;
    EXPECT_EQ(run_fill(q, p.get(), -3, 100), expected_fill(-3, 100, 0));
  }
  EXPECT_LT(cached.seconds, cold.seconds);
  std::cout << "[ timing   ] tiny kernel on " << device->info.name << ": cold build "
            << cold.seconds * 1e3 << " ms, cached " << cached.seconds * 1e3 << " ms\n";
  RecordProperty("cold_ms", std::to_string(cold.seconds * 1e3));
  RecordProperty("cached_ms", std::to_string(cached.seconds * 1e3));
}

TEST(BuildProgram, CorruptEntriesAreRebuiltNeverTrusted) {
  REQUIRE_DEVICE();
  TempDir kernels, cache;
  write_tiny_kernel(kernels);
  clpt::KernelSources sources = clpt::KernelSources::from_directory(kernels.str());
  const std::string source = sources.preprocess("main.cl");
  clpt::DeviceQueue q(*device);
  auto build = [&](const char* stage) {
    clpt::ProgramBuildInfo info;
    ProgramHandle p(
        clpt::build_program(q.context(), *device, source, kOptions, cache.str(), sources, &info));
    EXPECT_EQ(run_fill(q, p.get(), 5, 16), expected_fill(5, 16, 0)) << stage;
    return info;
  };
  EXPECT_FALSE(build("cold").from_cache);
  const std::vector<fs::path> entries = files_in(cache.path(), ".bin");
  ASSERT_EQ(entries.size(), 1u);
  const fs::path entry = entries[0];
  const uintmax_t size = fs::file_size(entry);
  ASSERT_GT(size, 64u);

  auto corrupt = [&](const std::function<void(std::string*)>& edit) {
    std::string data;
    {
      std::ifstream in(entry, std::ios::binary);
      data.assign(std::istreambuf_iterator<char>(in), {});
    }
    edit(&data);
    std::ofstream(entry, std::ios::binary | std::ios::trunc) << data;
  };
  // Flip bytes inside the binary (the last byte and one in the middle of the file's second half).
  corrupt([](std::string* d) {
    d->back() = static_cast<char>(d->back() ^ 0xff);
    (*d)[d->size() * 3 / 4] = static_cast<char>((*d)[d->size() * 3 / 4] ^ 0x5a);
  });
  clpt::ProgramBuildInfo info = build("flipped");
  EXPECT_FALSE(info.from_cache);
  EXPECT_NE(info.log.find("content hash mismatch"), std::string::npos) << info.log;
  EXPECT_TRUE(build("rewritten after flip").from_cache);

  corrupt([](std::string* d) { d->resize(d->size() / 2); });
  EXPECT_FALSE(build("truncated").from_cache);
  EXPECT_TRUE(build("rewritten after truncation").from_cache);

  corrupt([](std::string* d) { d->resize(5); });  // inside the magic
  EXPECT_FALSE(build("truncated magic").from_cache);
  corrupt([](std::string* d) { d->append("trailing"); });
  EXPECT_FALSE(build("trailing bytes").from_cache);
  corrupt([](std::string* d) { d->clear(); });
  EXPECT_FALSE(build("empty").from_cache);
  EXPECT_TRUE(build("final").from_cache);
  EXPECT_EQ(files_in(cache.path(), "").size(), 1u) << "temp files left behind";
}

TEST(BuildProgram, OptionsAreInTheKeyAndForeignEntriesAreDetected) {
  REQUIRE_DEVICE();
  TempDir kernels, cache;
  write_tiny_kernel(kernels);
  clpt::KernelSources sources = clpt::KernelSources::from_directory(kernels.str());
  const std::string source = sources.preprocess("main.cl");
  clpt::DeviceQueue q(*device);
  const std::string options_a = std::string(kOptions) + " -DEXTRA=100";
  const std::string options_b = std::string(kOptions) + " -DEXTRA=200";
  auto build = [&](const std::string& options, cl_int extra) {
    clpt::ProgramBuildInfo info;
    ProgramHandle p(
        clpt::build_program(q.context(), *device, source, options, cache.str(), sources, &info));
    EXPECT_EQ(run_fill(q, p.get(), 1, 8), expected_fill(1, 8, extra)) << options;
    return info;
  };
  EXPECT_FALSE(build(options_a, 100).from_cache);
  const fs::path entry_a = files_in(cache.path(), ".bin").at(0);
  EXPECT_FALSE(build(options_b, 200).from_cache);
  std::vector<fs::path> entries = files_in(cache.path(), ".bin");
  ASSERT_EQ(entries.size(), 2u);
  const fs::path entry_b = entries[0] == entry_a ? entries[1] : entries[0];
  EXPECT_TRUE(build(options_a, 100).from_cache);
  EXPECT_TRUE(build(options_b, 200).from_cache);

  // A's entry under B's file name (a file-name hash collision): its key differs, so it is not used.
  fs::copy_file(entry_a, entry_b, fs::copy_options::overwrite_existing);
  clpt::ProgramBuildInfo info = build(options_b, 200);
  EXPECT_FALSE(info.from_cache);
  EXPECT_NE(info.log.find("key differs"), std::string::npos) << info.log;
  EXPECT_TRUE(build(options_b, 200).from_cache);
  EXPECT_TRUE(build(options_a, 100).from_cache);
}

TEST(BuildProgram, NoCacheDirAndUnusableCacheDirAreNotErrors) {
  REQUIRE_DEVICE();
  TempDir kernels;
  write_tiny_kernel(kernels);
  clpt::KernelSources sources = clpt::KernelSources::from_directory(kernels.str());
  const std::string source = sources.preprocess("main.cl");
  clpt::DeviceQueue q(*device);
  for (int i = 0; i < 2; ++i) {
    clpt::ProgramBuildInfo info;
    ProgramHandle p(
        clpt::build_program(q.context(), *device, source, kOptions, "", sources, &info));
    EXPECT_FALSE(info.from_cache);
  }
  // The cache "folder" is a regular file: nothing can be read or written there.
  kernels.write("not_a_folder", "x");
  const std::string bad = (kernels.path() / "not_a_folder").string();
  clpt::ProgramBuildInfo info;
  ProgramHandle p(clpt::build_program(q.context(), *device, source, kOptions, bad, sources, &info));
  EXPECT_FALSE(info.from_cache);
  EXPECT_NE(info.log.find("cache entry not written"), std::string::npos) << info.log;
  EXPECT_EQ(run_fill(q, p.get(), 2, 4), expected_fill(2, 4, 0));
  // A null info is allowed.
  ProgramHandle p2(
      clpt::build_program(q.context(), *device, source, kOptions, "", sources, nullptr));
  EXPECT_NE(p2.get(), nullptr);
}

TEST(BuildProgram, ParallelWritersLeaveOneWholeEntry) {
  REQUIRE_DEVICE();
  TempDir kernels, cache;
  write_tiny_kernel(kernels);
  clpt::KernelSources sources = clpt::KernelSources::from_directory(kernels.str());
  const std::string source = sources.preprocess("main.cl");
  clpt::DeviceQueue q(*device);
  std::vector<std::thread> threads;
  std::vector<std::string> errors(3);
  for (size_t t = 0; t < errors.size(); ++t) {
    threads.emplace_back([&, t] {
      try {
        clReleaseProgram(clpt::build_program(q.context(), *device, source, kOptions, cache.str(),
                                             sources, nullptr));
      } catch (const std::exception& e) {
        errors[t] = e.what();
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (const std::string& e : errors) EXPECT_EQ(e, "");
  EXPECT_EQ(files_in(cache.path(), "").size(), 1u) << "exactly one entry, no temp files";
  clpt::ProgramBuildInfo info;
  ProgramHandle p(
      clpt::build_program(q.context(), *device, source, kOptions, cache.str(), sources, &info));
  EXPECT_TRUE(info.from_cache);
  EXPECT_EQ(run_fill(q, p.get(), 0, 3), expected_fill(0, 3, 0));
}

TEST(BuildProgram, ConditionalIncludesCompileEitherWay) {
  REQUIRE_DEVICE();
  TempDir dir;
  dir.write("cond.cl",
            "#ifdef USE_X\n#include \"x.h\"\n#endif\n#include \"x.h\"\n"
            "kernel void k(global int* o) { o[0] = x_value(); }\n");
  dir.write("x.h", "int x_value(void) { return 7; }\n");
  clpt::KernelSources sources = clpt::KernelSources::from_directory(dir.str());
  const std::string source = sources.preprocess("cond.cl");
  clpt::DeviceQueue q(*device);
  for (const std::string& extra : {std::string(), std::string(" -DUSE_X")}) {
    ProgramHandle p(
        clpt::build_program(q.context(), *device, source, kOptions + extra, "", sources, nullptr));
    EXPECT_NE(p.get(), nullptr);
  }
}

// ---- Build failures name the original file and line ----

TEST(BuildProgram, SyntaxErrorNamesTheIncludedFileAndLine) {
  REQUIRE_DEVICE();
  TempDir dir;
  dir.write("main.cl", "#include \"inc.h\"\nkernel void k(global int* o) { o[0] = f(); }\n");
  dir.write("inc.h", "// inc.h\nint f(void) {\n  this is not C;\n  return 1;\n}\n");
  clpt::KernelSources sources = clpt::KernelSources::from_directory(dir.str());
  const std::string source = sources.preprocess("main.cl");
  clpt::DeviceQueue q(*device);
  clpt::Error e = catch_error(
      [&] { clpt::build_program(q.context(), *device, source, kOptions, "", sources, nullptr); });
  EXPECT_EQ(e.status(), CLPT_ERROR_BUILD);
  const std::string msg = e.what();
  EXPECT_NE(msg.find("inc.h:3"), std::string::npos) << msg;
  EXPECT_NE(msg.find(std::string("kernel build failed on ") + device->info.name + " (" +
                     device->info.platform + ") with options '" + kOptions + "':\n"),
            std::string::npos)
      << msg;
  std::cout << "[ log      ] " << msg << "\n";

  // The same source without its #line directives (blank lines keep the numbering), as a compiler
  // that ignored them would see it: the log's positions in the unnamed source are mapped instead.
  std::string stripped;
  for (const std::string& line : split_lines(source))
    stripped += (line.rfind("#line", 0) == 0 ? "" : line) + "\n";
  e = catch_error(
      [&] { clpt::build_program(q.context(), *device, stripped, kOptions, "", sources, nullptr); });
  EXPECT_EQ(e.status(), CLPT_ERROR_BUILD);
  EXPECT_NE(std::string(e.what()).find("inc.h:3"), std::string::npos) << e.what();
  std::cout << "[ log      ] (no #line) " << e.what() << "\n";
  // Without the line map (a fresh KernelSources) the unnamed positions stay: the above was mapped.
  e = catch_error([&] {
    clpt::build_program(q.context(), *device, stripped, kOptions, "",
                        clpt::KernelSources::embedded(), nullptr);
  });
  EXPECT_EQ(std::string(e.what()).find("inc.h:3"), std::string::npos) << e.what();
  std::cout << "[ log      ] (no #line, no map) " << e.what() << "\n";
}

TEST(BuildProgram, WarningsFailUnderWerrorAndAreLoggedOtherwise) {
  REQUIRE_DEVICE();
  TempDir dir;
  // "expression result unused" is on by default in clang; -Wunused-variable is not, and PoCL 3
  // rejects -Wall as an invalid build option.
  dir.write("warn.cl",
            "kernel void k(global int* o) {\n"
            "  o[0] = 1;\n"
            "  o[0];\n"
            "}\n");
  clpt::KernelSources sources = clpt::KernelSources::from_directory(dir.str());
  const std::string source = sources.preprocess("warn.cl");
  clpt::DeviceQueue q(*device);

  // Without -Werror first: NVIDIA's driver (580.159) keeps -Werror for every later build of the
  // process once one build used it, whatever the options (ctest runs each test in its own process).
  clpt::ProgramBuildInfo info;
  try {
    ProgramHandle p(
        clpt::build_program(q.context(), *device, source, "-cl-std=CL1.2", "", sources, &info));
    EXPECT_NE(p.get(), nullptr);
    EXPECT_NE(info.log.find("warn.cl:3"), std::string::npos) << "build log: " << info.log;
  } catch (const clpt::Error& error) {
    if (std::string(device->info.platform).find("NVIDIA") == std::string::npos) throw;
    GTEST_SKIP() << "an earlier build in this process used -Werror, which NVIDIA's compiler keeps: "
                 << error.what();
  }

  clpt::Error e = catch_error(
      [&] { clpt::build_program(q.context(), *device, source, kOptions, "", sources, nullptr); });
  EXPECT_EQ(e.status(), CLPT_ERROR_BUILD) << e.what();
  EXPECT_NE(std::string(e.what()).find("warn.cl:3"), std::string::npos) << e.what();
}

TEST(BuildProgram, InvalidOptionsAreABuildError) {
  REQUIRE_DEVICE();
  clpt::KernelSources sources = clpt::KernelSources::embedded();
  clpt::DeviceQueue q(*device);
  clpt::Error e = catch_error([&] {
    clpt::build_program(q.context(), *device, "kernel void k(global int* o) { o[0] = 1; }\n",
                        "-cl-no-such-option-xyz", "", sources, nullptr);
  });
  EXPECT_EQ(e.status(), CLPT_ERROR_BUILD) << e.what();
  EXPECT_NE(std::string(e.what()).find("-cl-no-such-option-xyz"), std::string::npos) << e.what();
}

// ---- Kernel launches, arguments and buffers ----

TEST(Kernel, RunsThroughSetKernelArgsAndDeviceBuffers) {
  REQUIRE_DEVICE();
  TempDir dir;
  write_tiny_kernel(dir);
  clpt::KernelSources sources = clpt::KernelSources::from_directory(dir.str());
  clpt::DeviceQueue q(*device);
  ProgramHandle p(clpt::build_program(q.context(), *device, sources.preprocess("main.cl"), kOptions,
                                      "", sources, nullptr));
  EXPECT_EQ(run_fill(q, p.get(), 42, 1000), expected_fill(42, 1000, 0));

  // An input uploaded with the buffer (CL_MEM_COPY_HOST_PTR).
  const cl_uint n = 257;
  std::vector<cl_int> input(n);
  for (cl_uint i = 0; i < n; ++i) input[i] = static_cast<cl_int>(i * i);
  clpt::DeviceBuffer in(q.context(), CL_MEM_READ_ONLY, n * sizeof(cl_int), input.data(),
                        "test input");
  clpt::DeviceBuffer out(q.context(), CL_MEM_WRITE_ONLY, n * sizeof(cl_int), nullptr,
                         "test output");
  EXPECT_EQ(in.bytes(), n * sizeof(cl_int));
  cl_int err = CL_SUCCESS;
  cl_kernel kernel = clCreateKernel(p.get(), "add", &err);
  ASSERT_EQ(err, CL_SUCCESS);
  clpt::set_kernel_args(kernel, "add", in.get(), out.get(), n);
  const size_t global = n;
  ASSERT_EQ(
      clEnqueueNDRangeKernel(q.queue(), kernel, 1, nullptr, &global, nullptr, 0, nullptr, nullptr),
      CL_SUCCESS);
  std::vector<cl_int> result(n);
  ASSERT_EQ(clEnqueueReadBuffer(q.queue(), out.get(), CL_TRUE, 0, n * sizeof(cl_int), result.data(),
                                0, nullptr, nullptr),
            CL_SUCCESS);
  for (cl_uint i = 0; i < n; ++i) ASSERT_EQ(result[i], input[i] + 1) << i;

  // Wrong argument count: an internal error naming the kernel, before any argument is set.
  clpt::Error e = catch_error([&] { clpt::set_kernel_args(kernel, "add", in.get(), out.get()); });
  EXPECT_EQ(e.status(), CLPT_ERROR_INTERNAL);
  EXPECT_NE(std::string(e.what()).find("kernel add takes 3 arguments but 2 were given"),
            std::string::npos)
      << e.what();
  // Wrong argument type (8 bytes for a uint): the driver's CL_INVALID_ARG_SIZE, naming the
  // argument.
  e = catch_error([&] { clpt::set_kernel_args(kernel, "add", in.get(), out.get(), uint64_t(n)); });
  EXPECT_EQ(e.status(), CLPT_ERROR_DEVICE);
  EXPECT_NE(std::string(e.what()).find("setting argument 2 of kernel add"), std::string::npos)
      << e.what();
  clReleaseKernel(kernel);
}

TEST(DeviceBuffer, EmptyPlaceholderMoveAndTooLarge) {
  REQUIRE_DEVICE();
  clpt::DeviceQueue q(*device);
  const int dummy = 1;
  clpt::DeviceBuffer empty(q.context(), CL_MEM_READ_ONLY, 0, &dummy, "empty list");
  ASSERT_NE(empty.get(), nullptr);
  EXPECT_EQ(empty.bytes(), 0u);
  size_t allocated = 0;
  ASSERT_EQ(clGetMemObjectInfo(empty.get(), CL_MEM_SIZE, sizeof(allocated), &allocated, nullptr),
            CL_SUCCESS);
  EXPECT_EQ(allocated, 16u);

  clpt::DeviceBuffer moved(std::move(empty));
  EXPECT_EQ(empty.get(), nullptr);
  EXPECT_NE(moved.get(), nullptr);
  clpt::DeviceBuffer assigned;
  assigned = std::move(moved);
  EXPECT_EQ(moved.get(), nullptr);
  EXPECT_NE(assigned.get(), nullptr);

  // Over CL_DEVICE_MAX_MEM_ALLOC_SIZE: PoCL refuses it (CL_INVALID_BUFFER_SIZE), NVIDIA's driver
  // (580.159) accepts it, so only PoCL must fail here.
  const uint64_t too_large = device->info.max_allocation_bytes + 1;
  if (too_large > SIZE_MAX) GTEST_SKIP() << "max allocation does not fit size_t";
  try {
    clpt::DeviceBuffer huge(q.context(), CL_MEM_READ_WRITE, static_cast<size_t>(too_large), nullptr,
                            "BVH nodes");
    EXPECT_EQ(std::string(device->info.platform).find("Portable Computing Language"),
              std::string::npos)
        << "PoCL accepted a buffer over its maximum allocation";
    std::cout << "[ buffer   ] " << device->info.platform << " accepts " << too_large
              << " bytes, over its CL_DEVICE_MAX_MEM_ALLOC_SIZE\n";
  } catch (const clpt::Error& e) {
    EXPECT_EQ(e.status(), CLPT_ERROR_OUT_OF_MEMORY) << e.what();
    const std::string msg = e.what();
    EXPECT_NE(msg.find("clCreateBuffer failed with CL_INVALID_BUFFER_SIZE"), std::string::npos)
        << msg;
    EXPECT_NE(msg.find(std::string("for BVH nodes on ") + device->info.name), std::string::npos)
        << msg;
    std::cout << "[ buffer   ] " << msg << "\n";
  }
}

TEST(DeviceQueue, HoldsContextAndProfilingQueue) {
  REQUIRE_DEVICE();
  clpt::DeviceQueue q(*device);
  ASSERT_NE(q.context(), nullptr);
  ASSERT_NE(q.queue(), nullptr);
  EXPECT_EQ(q.device().device, device->device);
  cl_command_queue_properties props = 0;
  ASSERT_EQ(clGetCommandQueueInfo(q.queue(), CL_QUEUE_PROPERTIES, sizeof(props), &props, nullptr),
            CL_SUCCESS);
  EXPECT_TRUE(props & CL_QUEUE_PROFILING_ENABLE);
  EXPECT_FALSE(props & CL_QUEUE_OUT_OF_ORDER_EXEC_MODE_ENABLE);
}

// An enumerated device's queues share one context (NVIDIA makes a CUDA context per cl_context,
// about 0.2 s each), each with a queue of its own; the context outlives the entry while a queue
// holds it. An entry without a shared context, or one copied and given another device, gets its own.
TEST(DeviceQueue, QueuesOfAnEntryShareItsContext) {
  REQUIRE_DEVICE();
  ASSERT_NE(device->shared_context, nullptr);
  std::unique_ptr<clpt::DeviceQueue> a;
  {
    clpt::DeviceEntry copy = *device;
    a = std::make_unique<clpt::DeviceQueue>(copy);
  }
  clpt::DeviceQueue b(*device);
  EXPECT_EQ(a->context(), b.context());
  EXPECT_NE(a->queue(), b.queue());
  cl_uint refs = 0;
  ASSERT_EQ(clGetContextInfo(b.context(), CL_CONTEXT_REFERENCE_COUNT, sizeof(refs), &refs, nullptr), CL_SUCCESS);
  EXPECT_GE(refs, 3u);  // the shared holder's and the two queues'

  clpt::DeviceEntry own = *device;
  own.shared_context.reset();
  clpt::DeviceQueue c(own);
  EXPECT_NE(c.context(), b.context());
  clpt::DeviceEntry other = *device;
  other.shared_context = std::make_shared<clpt::SharedContext>(device->platform, nullptr);  // for another device
  clpt::DeviceQueue d(other);
  EXPECT_NE(d.context(), b.context());
  EXPECT_NE(d.context(), nullptr);

  // A kernel built and run in the shared context through the second queue while the first holds it.
  const char* src = "kernel void seven(global int* out) { out[get_global_id(0)] = 7; }";
  cl_int err = CL_SUCCESS;
  cl_program p = clCreateProgramWithSource(b.context(), 1, &src, nullptr, &err);
  ASSERT_EQ(err, CL_SUCCESS);
  ASSERT_EQ(clBuildProgram(p, 1, &device->device, "", nullptr, nullptr), CL_SUCCESS);
  cl_kernel k = clCreateKernel(p, "seven", &err);
  ASSERT_EQ(err, CL_SUCCESS);
  clpt::DeviceBuffer out(a->context(), CL_MEM_READ_WRITE, 4 * sizeof(int), nullptr, "out");
  const cl_mem m = out.get();
  ASSERT_EQ(clSetKernelArg(k, 0, sizeof(m), &m), CL_SUCCESS);
  const size_t n = 4;
  ASSERT_EQ(clEnqueueNDRangeKernel(b.queue(), k, 1, nullptr, &n, nullptr, 0, nullptr, nullptr), CL_SUCCESS);
  int host[4] = {0, 0, 0, 0};
  ASSERT_EQ(clEnqueueReadBuffer(b.queue(), m, CL_TRUE, 0, sizeof(host), host, 0, nullptr, nullptr), CL_SUCCESS);
  for (int v : host) EXPECT_EQ(v, 7);
  clReleaseKernel(k);
  clReleaseProgram(p);
}
