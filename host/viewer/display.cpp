// host/viewer — the image on screen (display.h).
#include "viewer/display.h"

#include <stb_image_write.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

namespace clpt_view {
namespace {

// One triangle that covers the screen; positions come from gl_VertexID, so no vertex buffer.
const char* const kVertexShader = R"(#version 330 core
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
)";

// Maps each framebuffer pixel to the image by the placement. At scale 1 with an integer origin
// every pixel centre lands on a texel centre, so with nearest filtering the screen shows the
// film's RGBA8 values exactly (what the scripted screenshot test relies on). Transparent pixels are
// composited over a checkerboard in display (sRGB) space, as image editors do.
const char* const kFragmentShader = R"(#version 330 core
uniform sampler2D u_image;
uniform vec2 u_origin;     // framebuffer pixels, y down
uniform float u_scale;     // framebuffer pixels per image pixel
uniform vec2 u_size;       // image size in pixels
uniform float u_fb_height;
uniform int u_checker;
out vec4 o_color;
void main() {
  vec2 p = vec2(gl_FragCoord.x, u_fb_height - gl_FragCoord.y);
  vec2 q = (p - u_origin) / u_scale;
  if (q.x < 0.0 || q.y < 0.0 || q.x >= u_size.x || q.y >= u_size.y) {
    o_color = vec4(0.11, 0.11, 0.12, 1.0);
    return;
  }
  vec4 c = texture(u_image, q / u_size);
  ivec2 cell = ivec2(floor(p / 8.0));
  vec3 bg = u_checker != 0 ? vec3(((cell.x + cell.y) & 1) == 0 ? 0.40 : 0.60) : vec3(0.0);
  o_color = vec4(mix(bg, c.rgb, c.a), 1.0);
}
)";

GLuint compile(GLenum type, const char* source, std::string* error) {
  GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048] = {0};
    glGetShaderInfoLog(s, sizeof log - 1, nullptr, log);
    *error = std::string(type == GL_VERTEX_SHADER ? "vertex" : "fragment") + " shader: " + log;
    glDeleteShader(s);
    return 0;
  }
  return s;
}

struct Rect {
  int x0, y0, x1, y1;  // framebuffer pixels, y down, [x0, x1) × [y0, y1)
};

Rect visible_rect(int fb_w, int fb_h, const Placement& p, uint32_t w, uint32_t h) {
  Rect r;
  r.x0 = std::max(0, static_cast<int>(std::lround(p.origin_x)));
  r.y0 = std::max(0, static_cast<int>(std::lround(p.origin_y)));
  r.x1 = std::min(fb_w, static_cast<int>(std::lround(p.origin_x + p.scale * w)));
  r.y1 = std::min(fb_h, static_cast<int>(std::lround(p.origin_y + p.scale * h)));
  return r;
}

}  // namespace

Placement ViewTransform::place(int fb_w, int fb_h, uint32_t img_w, uint32_t img_h) const {
  Placement p;
  if (img_w == 0 || img_h == 0 || fb_w <= 0 || fb_h <= 0) return p;
  const double fit = std::min(double(fb_w) / img_w, double(fb_h) / img_h);
  p.scale = fit * zoom;
  // Integer origins keep image pixels on framebuffer pixels.
  p.origin_x = std::round((fb_w - img_w * p.scale) * 0.5 + pan_x);
  p.origin_y = std::round((fb_h - img_h * p.scale) * 0.5 + pan_y);
  return p;
}

void ViewTransform::zoom_at(double x, double y, double factor, int fb_w, int fb_h, uint32_t img_w,
                            uint32_t img_h) {
  if (img_w == 0 || img_h == 0 || fb_w <= 0 || fb_h <= 0) return;
  const double fit = std::min(double(fb_w) / img_w, double(fb_h) / img_h);
  const double s = fit * zoom;
  const double ox = (fb_w - img_w * s) * 0.5 + pan_x, oy = (fb_h - img_h * s) * 0.5 + pan_y;
  const double u = (x - ox) / s, v = (y - oy) / s;  // the image point under the cursor
  zoom = std::clamp(zoom * factor, 1.0 / 32.0, 64.0);
  const double s2 = fit * zoom;
  pan_x = x - u * s2 - (fb_w - img_w * s2) * 0.5;
  pan_y = y - v * s2 - (fb_h - img_h * s2) * 0.5;
}

void Display::release() {
  if (texture_) glDeleteTextures(1, &texture_);
  if (vao_) glDeleteVertexArrays(1, &vao_);
  if (program_) glDeleteProgram(program_);
  texture_ = vao_ = program_ = 0;
  width_ = height_ = 0;
}

bool Display::init(std::string* error) {
  GLuint vs = compile(GL_VERTEX_SHADER, kVertexShader, error);
  if (!vs) return false;
  GLuint fs = compile(GL_FRAGMENT_SHADER, kFragmentShader, error);
  if (!fs) {
    glDeleteShader(vs);
    return false;
  }
  program_ = glCreateProgram();
  glAttachShader(program_, vs);
  glAttachShader(program_, fs);
  glLinkProgram(program_);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(program_, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048] = {0};
    glGetProgramInfoLog(program_, sizeof log - 1, nullptr, log);
    *error = std::string("shader link: ") + log;
    return false;
  }
  u_origin_ = glGetUniformLocation(program_, "u_origin");
  u_scale_ = glGetUniformLocation(program_, "u_scale");
  u_size_ = glGetUniformLocation(program_, "u_size");
  u_fb_height_ = glGetUniformLocation(program_, "u_fb_height");
  u_checker_ = glGetUniformLocation(program_, "u_checker");
  glGenVertexArrays(1, &vao_);  // core profile: drawing needs a bound VAO, even an empty one
  glGenTextures(1, &texture_);
  glBindTexture(GL_TEXTURE_2D, texture_);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  if (glGetError() != GL_NO_ERROR) {
    *error = "OpenGL error while creating the display";
    return false;
  }
  return true;
}

void Display::upload(const uint8_t* rgba, uint32_t width, uint32_t height) {
  glBindTexture(GL_TEXTURE_2D, texture_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  if (width != width_ || height != height_) {
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, GLsizei(width), GLsizei(height), 0, GL_RGBA,
                 GL_UNSIGNED_BYTE, rgba);
    width_ = width;
    height_ = height;
  } else {
    glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, GLsizei(width), GLsizei(height), GL_RGBA,
                    GL_UNSIGNED_BYTE, rgba);
  }
  mipmaps_stale_ = true;
}

void Display::draw(int fb_w, int fb_h, const Placement& p, bool checker) {
  glViewport(0, 0, fb_w, fb_h);
  glDisable(GL_BLEND);
  glDisable(GL_SCISSOR_TEST);
  glClearColor(0.11f, 0.11f, 0.12f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  if (width_ == 0 || height_ == 0) return;
  glUseProgram(program_);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, texture_);
  // Magnified: nearest (pixels stay pixels; exact at 1:1). Minified: trilinear over mipmaps.
  const bool minified = p.scale < 1.0;
  if (minified && mipmaps_stale_) {
    glGenerateMipmap(GL_TEXTURE_2D);
    mipmaps_stale_ = false;
  }
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, minified ? GL_LINEAR_MIPMAP_LINEAR : GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, minified ? 1000 : 0);
  glUniform1i(glGetUniformLocation(program_, "u_image"), 0);
  glUniform2f(u_origin_, float(p.origin_x), float(p.origin_y));
  glUniform1f(u_scale_, float(p.scale));
  glUniform2f(u_size_, float(width_), float(height_));
  glUniform1f(u_fb_height_, float(fb_h));
  glUniform1i(u_checker_, checker ? 1 : 0);
  glBindVertexArray(vao_);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glBindVertexArray(0);
  glUseProgram(0);
}

namespace {

// glReadPixels of the back buffer's rectangle (x, y from the top-left), rows flipped to top first.
void read_rect(int x, int y_top, int w, int h, int fb_h, std::vector<uint8_t>* rgba) {
  std::vector<uint8_t> bottom_up(size_t(w) * h * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_BACK);
  glReadPixels(x, fb_h - (y_top + h), w, h, GL_RGBA, GL_UNSIGNED_BYTE, bottom_up.data());
  rgba->resize(bottom_up.size());
  const size_t row = size_t(w) * 4;
  for (int r = 0; r < h; ++r)
    std::memcpy(rgba->data() + size_t(r) * row, bottom_up.data() + size_t(h - 1 - r) * row, row);
}

}  // namespace

bool Display::read_image_region(int fb_w, int fb_h, const Placement& p, std::vector<uint8_t>* rgba,
                                uint32_t* width, uint32_t* height) const {
  const Rect r = visible_rect(fb_w, fb_h, p, width_, height_);
  if (r.x1 <= r.x0 || r.y1 <= r.y0) return false;
  read_rect(r.x0, r.y0, r.x1 - r.x0, r.y1 - r.y0, fb_h, rgba);
  *width = uint32_t(r.x1 - r.x0);
  *height = uint32_t(r.y1 - r.y0);
  return true;
}

void Display::read_framebuffer(int fb_w, int fb_h, std::vector<uint8_t>* rgba) {
  read_rect(0, 0, fb_w, fb_h, fb_h, rgba);
}

bool write_png(const std::string& path, const uint8_t* rgba, uint32_t width, uint32_t height,
               std::string* error) {
  errno = 0;
  if (stbi_write_png(path.c_str(), int(width), int(height), 4, rgba, int(width) * 4) == 0) {
    *error = "cannot write '" + path + "'" + (errno ? std::string(": ") + std::strerror(errno) : "");
    return false;
  }
  return true;
}

}  // namespace clpt_view
