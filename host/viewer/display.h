// host/viewer — the OpenGL side: the film image as a texture, drawn fitted to the window with zoom
// and pan over a checkerboard (where the image is transparent), and read back for screenshots.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "viewer/gl.h"

namespace clpt_view {

// Where the image lies in the framebuffer: pixel (x, y) of the image (y down) is drawn at
// origin + scale · (x, y) in framebuffer pixels (y down from the top-left corner).
struct Placement {
  double origin_x = 0, origin_y = 0;
  double scale = 1;
};

// Zoom and pan on top of "fit to the window". zoom 1 and pan 0 = the image fitted and centred.
struct ViewTransform {
  double zoom = 1.0;
  double pan_x = 0.0, pan_y = 0.0;  // framebuffer pixels

  Placement place(int fb_w, int fb_h, uint32_t img_w, uint32_t img_h) const;
  // Zooms by `factor` keeping the image point under framebuffer position (x, y) in place.
  void zoom_at(double x, double y, double factor, int fb_w, int fb_h, uint32_t img_w, uint32_t img_h);
};

class Display {
 public:
  Display() = default;
  ~Display() { release(); }
  // Deletes the GL objects; call while the context is current (before the window goes).
  void release();
  Display(const Display&) = delete;
  Display& operator=(const Display&) = delete;

  // Compiles the shaders and creates the texture; false with *error on failure. Needs a current
  // OpenGL 3.3 core context.
  bool init(std::string* error);
  // Uploads an RGBA8 image (row 0 at the top).
  void upload(const uint8_t* rgba, uint32_t width, uint32_t height);
  // Clears the framebuffer and draws the image; `checker` shows a checkerboard behind it.
  void draw(int fb_w, int fb_h, const Placement& p, bool checker);
  // Reads the framebuffer (after draw, before any overlay) over the image's rectangle, clipped to
  // the framebuffer: RGBA8, row 0 at the top. False if nothing of the image is visible.
  bool read_image_region(int fb_w, int fb_h, const Placement& p, std::vector<uint8_t>* rgba,
                         uint32_t* width, uint32_t* height) const;

  // The whole framebuffer (the panel included, after it is drawn): RGBA8, row 0 at the top.
  static void read_framebuffer(int fb_w, int fb_h, std::vector<uint8_t>* rgba);

  uint32_t width() const { return width_; }
  uint32_t height() const { return height_; }

 private:
  GLuint program_ = 0, vao_ = 0, texture_ = 0;
  GLint u_origin_ = -1, u_scale_ = -1, u_size_ = -1, u_fb_height_ = -1, u_checker_ = -1;
  uint32_t width_ = 0, height_ = 0;
  bool mipmaps_stale_ = true;
};

// Writes RGBA8 pixels (row 0 at the top) as a PNG; false with *error on failure.
bool write_png(const std::string& path, const uint8_t* rgba, uint32_t width, uint32_t height,
               std::string* error);

}  // namespace clpt_view
