// host/film — tinyexr helpers shared by image_io.cpp (images) and partial.cpp (partial renders).
#pragma once

#include <tinyexr.h>

#include <string>

namespace clpt {

// tinyexr's message (freed here), or "tinyexr error CODE" without one; trailing whitespace removed.
std::string take_exr_error(const char* err, int code);

// Frees the header on every path. (An EXRImage is freed only after a successful load: when
// LoadEXRImageFromMemory fails it has already freed the image without clearing its pointers.)
struct ExrHeaderOwner {
  EXRHeader header;
  ExrHeaderOwner() { InitEXRHeader(&header); }
  ~ExrHeaderOwner() { FreeEXRHeader(&header); }
  ExrHeaderOwner(const ExrHeaderOwner&) = delete;
  ExrHeaderOwner& operator=(const ExrHeaderOwner&) = delete;
};

// Encodes `exr` with `header` and writes the file (write_file: a failed write leaves no file);
// errors are CLPT_ERROR_IO naming `path`.
void save_exr_file(const std::string& path, const EXRImage& exr, const EXRHeader& header);

}  // namespace clpt
