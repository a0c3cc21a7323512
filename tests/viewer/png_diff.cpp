// clpt_png_diff A.png B.png [--tolerance T] [--expect-different] [--size WxH]
// Compares two RGBA PNGs channel by channel (8-bit values) for the viewer tests. Prints the largest
// difference and how many pixels differ. Exit 0 when the images agree within T (default 0) — or,
// with --expect-different, when some pixel differs by more than T — and have the same size (and
// the given size); 1 otherwise.
#include <stb_image.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: clpt_png_diff A.png B.png [--tolerance T] [--expect-different] [--size WxH]\n");
    return 2;
  }
  int tolerance = 0, want_w = -1, want_h = -1;
  bool expect_different = false;
  for (int i = 3; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--tolerance" && i + 1 < argc) tolerance = std::atoi(argv[++i]);
    else if (a == "--expect-different") expect_different = true;
    else if (a == "--size" && i + 1 < argc && std::sscanf(argv[++i], "%dx%d", &want_w, &want_h) == 2) continue;
    else {
      std::fprintf(stderr, "clpt_png_diff: bad argument '%s'\n", a.c_str());
      return 2;
    }
  }
  int w[2], h[2], n;
  unsigned char* px[2];
  for (int k = 0; k < 2; ++k) {
    px[k] = stbi_load(argv[1 + k], &w[k], &h[k], &n, 4);
    if (!px[k]) {
      std::printf("cannot read %s: %s\n", argv[1 + k], stbi_failure_reason());
      return 1;
    }
    std::printf("%s: %dx%d\n", argv[1 + k], w[k], h[k]);
  }
  int rc = 0;
  if (w[0] != w[1] || h[0] != h[1]) {
    std::printf("sizes differ\n");
    rc = 1;
  } else if (want_w >= 0 && (w[0] != want_w || h[0] != want_h)) {
    std::printf("expected %dx%d\n", want_w, want_h);
    rc = 1;
  } else {
    int max_diff = 0;
    long differing = 0, over = 0;
    const long pixels = long(w[0]) * h[0];
    for (long p = 0; p < pixels; ++p) {
      int d = 0;
      for (int c = 0; c < 4; ++c) d = std::max(d, std::abs(int(px[0][p * 4 + c]) - int(px[1][p * 4 + c])));
      max_diff = std::max(max_diff, d);
      differing += d > 0;
      over += d > tolerance;
    }
    std::printf("max difference %d/255; %ld of %ld pixels differ, %ld by more than %d\n", max_diff,
                differing, pixels, over, tolerance);
    rc = expect_different ? (over > 0 ? 0 : 1) : (over == 0 ? 0 : 1);
    std::printf("%s\n", rc == 0 ? "ok" : expect_different ? "FAIL: the images are the same" : "FAIL: the images differ");
  }
  stbi_image_free(px[0]);
  stbi_image_free(px[1]);
  return rc;
}
