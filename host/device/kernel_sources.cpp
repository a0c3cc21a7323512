// Kernel sources: the embedded copies or a kernels/ folder, and the include inliner that turns a
// root .cl file into the one source string clCreateProgramWithSource takes.
// Headers generated at build time ("generated/…", e.g. the BRDF's albedo tables) exist only as
// embedded copies; a kernels/ folder without them gets them from there too, so CLPT_KERNEL_DIR
// works on the plain source tree.
//
// Why inline at all: OpenCL compilers have no file system view of the embedded copies, and -I paths
// behave differently between NVIDIA and PoCL. Inlining gives both the same text, and the text is
// what the program cache hashes.
//
// What the inliner understands (line based, no macro expansion):
//  - `#include "x"` whose first token on the line is the directive, outside block comments;
//  - `#include <x>` and `#include MACRO` are left for the compiler: the shared layout header
//  includes
//    <cstddef> in its host-only branch, which the OpenCL compiler skips. Used in a kernel, they
//    fail in the compiler, which names the file and line through the #line directives;
//  - conditionals only to tell whether an include is certainly active: each inlined file is wrapped
//    in a generated guard (so the compiler drops a second copy), and a file already inlined outside
//    any #if is not inlined again. A file first included inside an #if is inlined again where it is
//    included next, because that #if may be false (`#if CLPT_HAS_TEXTURES` / `#include "x.h"`).
//    A header's own include guard (#ifndef X / #define X as its first two directives) does not
//    count as a conditional;
//  - `#pragma once` lines are blanked: the guard does their work, and clang warns "#pragma once in
//    main file" for them in the single inlined source (an error under -Werror).
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <unordered_map>

#include "core/embedded.h"
#include "device/device.h"

namespace clpt {

// Kernel headers generated at build time (host/CMakeLists.txt: the multiple-scattering tables,
// "generated/ms_tables.h"). They are not in the source tree, so a KernelSources reading from a
// directory serves them from these embedded copies when the directory has no such file.
extern const EmbeddedFile kGeneratedKernels[];
extern const size_t kGeneratedKernels_count;

namespace {

bool read_embedded(const EmbeddedFile* files, size_t count, const std::string& name,
                   std::string* text) {
  for (size_t i = 0; i < count; ++i) {
    if (name == files[i].name) {
      text->assign(files[i].data, files[i].size);
      return true;
    }
  }
  return false;
}

// "a/./b/../c.h" → "a/c.h"; ".." above the root is kept.
std::string normalize(const std::string& path) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(path);
  while (std::getline(in, part, '/')) {
    if (part.empty() || part == ".") continue;
    if (part == ".." && !parts.empty() && parts.back() != "..") {
      parts.pop_back();
    } else {
      parts.push_back(part);
    }
  }
  std::string out;
  for (const std::string& p : parts) out += (out.empty() ? "" : "/") + p;
  return out;
}

std::string folder_of(const std::string& name) {
  const size_t slash = name.rfind('/');
  return slash == std::string::npos ? std::string() : name.substr(0, slash + 1);
}

std::string line_file(const std::string& name) {
  std::string q = "\"";
  for (char c : name) {
    if (c == '"' || c == '\\') q += '\\';
    q += c;
  }
  return q + "\"";
}

size_t skip_space(const std::string& s, size_t i) {
  while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
  return i;
}

// A preprocessor directive line: `word` is "include", "ifndef", … and `rest` what follows it.
struct Directive {
  std::string word;
  std::string rest;
};

bool parse_directive(const std::string& line, Directive* d) {
  size_t i = skip_space(line, 0);
  if (i >= line.size() || line[i] != '#') return false;
  i = skip_space(line, i + 1);
  size_t end = i;
  while (end < line.size() &&
         (std::isalnum(static_cast<unsigned char>(line[end])) || line[end] == '_')) {
    ++end;
  }
  d->word = line.substr(i, end - i);
  d->rest = line.substr(skip_space(line, end));
  return true;
}

std::string first_identifier(const std::string& s) {
  size_t end = 0;
  while (end < s.size() && (std::isalnum(static_cast<unsigned char>(s[end])) || s[end] == '_'))
    ++end;
  return s.substr(0, end);
}

// Advances the block-comment state over one line: skips string and character literals and stops at
// a // comment, so "/*" inside a string does not open a comment.
bool in_comment_after(const std::string& line, bool in_comment) {
  for (size_t i = 0; i < line.size(); ++i) {
    if (in_comment) {
      if (line[i] == '*' && i + 1 < line.size() && line[i + 1] == '/') {
        in_comment = false;
        ++i;
      }
    } else if (line[i] == '"' || line[i] == '\'') {
      const char quote = line[i];
      for (++i; i < line.size() && line[i] != quote; ++i) {
        if (line[i] == '\\') ++i;
      }
    } else if (line[i] == '/' && i + 1 < line.size() && line[i + 1] == '/') {
      break;
    } else if (line[i] == '/' && i + 1 < line.size() && line[i + 1] == '*') {
      in_comment = true;
      ++i;
    }
  }
  return in_comment;
}

}  // namespace

KernelSources KernelSources::embedded() { return KernelSources(); }

KernelSources KernelSources::from_directory(const std::string& dir) {
  std::error_code ec;
  if (dir.empty() || !std::filesystem::is_directory(dir, ec)) {
    fail(CLPT_ERROR_IO, "kernel source directory \"" + dir + "\" does not exist");
  }
  KernelSources sources;
  sources.dir_ = dir;
  return sources;
}

bool KernelSources::read(const std::string& name, std::string* text) const {
  if (dir_.empty()) {
    return read_embedded(kEmbeddedKernels, kEmbeddedKernels_count, name, text) ||
           read_embedded(kGeneratedKernels, kGeneratedKernels_count, name, text);
  }
  const std::string path = dir_ + "/" + name;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return read_embedded(kGeneratedKernels, kGeneratedKernels_count, name, text);
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream content;
  content << in.rdbuf();
  if (in.bad()) return false;
  *text = content.str();
  return true;
}

std::string KernelSources::origin_of_line(uint32_t preprocessed_line) const {
  if (preprocessed_line == 0 || preprocessed_line > line_origin_.size()) return {};
  return line_origin_[preprocessed_line - 1];
}

std::string KernelSources::preprocess(const std::string& root) const {
  // A local class has the member function's access, so it may call read().
  struct Inliner {
    const KernelSources& sources;
    std::vector<std::string>& origins;
    std::string out;
    std::unordered_map<std::string, size_t> guard_ids;  // file → number of its generated guard
    std::set<std::string> inlined_unconditionally;      // certainly active already: skip
    std::vector<std::string> open_files;                // the include chain, against cycles

    void emit(const std::string& line, const std::string& file, size_t line_number) {
      out += line;
      out += '\n';
      origins.push_back(file + ":" + std::to_string(line_number));
    }

    // Inlines `name` (whose text is `text`); `outer_depth` counts the conditionals (other than
    // include guards) around its #include in the files that include it.
    void inline_file(const std::string& name, const std::string& text, size_t outer_depth) {
      open_files.push_back(name);
      std::vector<bool> conditionals;  // open #if's of this file; true: its include guard
      std::string guard_candidate;     // the macro of a first-directive #ifndef
      size_t directive_count = 0;
      bool in_comment = false;

      size_t line_number = 0;
      size_t begin = 0;
      while (begin < text.size()) {
        size_t end = text.find('\n', begin);
        if (end == std::string::npos) end = text.size();
        std::string line = text.substr(begin, end - begin);
        begin = end + 1;
        ++line_number;
        if (!line.empty() && line.back() == '\r') line.pop_back();

        const bool starts_in_comment = in_comment;
        in_comment = in_comment_after(line, in_comment);
        Directive d;
        if (starts_in_comment || !parse_directive(line, &d)) {
          emit(line, name, line_number);
          continue;
        }
        const size_t index = directive_count++;

        if (d.word == "include" && !d.rest.empty() && d.rest[0] == '"') {
          const size_t close = d.rest.find('"', 1);
          if (close == std::string::npos) {
            fail(CLPT_ERROR_BUILD, name + ":" + std::to_string(line_number) +
                                       ": #include \"…\" without its closing quote");
          }
          const size_t depth = outer_depth + static_cast<size_t>(std::count(
                                                 conditionals.begin(), conditionals.end(), false));
          include(name, line_number, d.rest.substr(1, close - 1), depth);
          continue;
        }
        if (d.word == "pragma" && first_identifier(d.rest) == "once") {
          emit("", name, line_number);
          continue;
        }
        if (d.word == "if" || d.word == "ifdef" || d.word == "ifndef") {
          conditionals.push_back(false);
          if (d.word == "ifndef" && index == 0) guard_candidate = first_identifier(d.rest);
        } else if (d.word == "define" && index == 1 && !guard_candidate.empty() &&
                   conditionals.size() == 1 && first_identifier(d.rest) == guard_candidate) {
          conditionals.back() = true;
        } else if (d.word == "endif" && !conditionals.empty()) {
          conditionals.pop_back();
        }
        emit(line, name, line_number);
      }
      open_files.pop_back();
    }

    void include(const std::string& parent, size_t line_number, const std::string& target,
                 size_t depth) {
      const std::string where = parent + ":" + std::to_string(line_number);
      std::string name = normalize(folder_of(parent) + target);
      std::string text;
      if (!sources.read(name, &text)) {
        name = normalize(target);
        if (!sources.read(name, &text)) {
          fail(CLPT_ERROR_IO,
               "kernel source \"" + target + "\" not found (included from " + where + ")");
        }
      }
      const bool cycle = std::find(open_files.begin(), open_files.end(), name) != open_files.end();
      if (cycle || inlined_unconditionally.count(name) > 0) {
        emit("", parent, line_number);  // keeps the line numbering; nothing new to add
        return;
      }
      if (depth == 0) inlined_unconditionally.insert(name);
      const size_t id = guard_ids.emplace(name, guard_ids.size()).first->second;
      const std::string guard = "CLPT_INLINED_" + std::to_string(id);
      emit("#ifndef " + guard, parent, line_number);
      emit("#define " + guard, parent, line_number);
      emit("#line 1 " + line_file(name), parent, line_number);
      inline_file(name, text, depth);
      emit("#endif", parent, line_number);
      emit("#line " + std::to_string(line_number + 1) + " " + line_file(parent), parent,
           line_number);
    }
  };

  std::vector<std::string> origins;
  const std::string root_name = normalize(root);
  std::string text;
  if (!read(root_name, &text)) {
    fail(CLPT_ERROR_IO,
         "kernel source \"" + root + "\" not found in " +
             (dir_.empty() ? std::string("the embedded kernels") : "\"" + dir_ + "\""));
  }
  Inliner inliner{*this, origins, {}, {}, {}, {}};
  inliner.inlined_unconditionally.insert(root_name);
  inliner.emit("#line 1 " + line_file(root_name), root_name, 1);
  inliner.inline_file(root_name, text, 0);
  line_origin_ = std::move(origins);
  return std::move(inliner.out);
}

}  // namespace clpt
