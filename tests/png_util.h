// Image files for tests, made in memory: 8-bit PNG and JPEG through stb_image_write (libstb has the
// implementation), 16-bit PNG by a small writer of our own (stb writes 8-bit only: uncompressed
// "stored" deflate blocks, which every PNG decoder reads), and data: URIs for embedding them.
#pragma once
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include <stb/stb_image_write.h>

namespace clpt_test {

inline std::string base64(const std::vector<uint8_t>& d) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string s;
  for (size_t i = 0; i < d.size(); i += 3) {
    const uint32_t v = uint32_t(d[i]) << 16 | (i + 1 < d.size() ? uint32_t(d[i + 1]) << 8 : 0u) |
                       (i + 2 < d.size() ? uint32_t(d[i + 2]) : 0u);
    s += t[(v >> 18) & 63];
    s += t[(v >> 12) & 63];
    s += i + 1 < d.size() ? t[(v >> 6) & 63] : '=';
    s += i + 2 < d.size() ? t[v & 63] : '=';
  }
  return s;
}

inline std::string data_uri(const std::string& mime, const std::vector<uint8_t>& bytes) {
  return "data:" + mime + ";base64," + base64(bytes);
}

namespace detail {
inline void append_bytes(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<uint8_t>*>(context);
  const uint8_t* p = static_cast<const uint8_t*>(data);
  out->insert(out->end(), p, p + size);
}
}  // namespace detail

// 8-bit PNG of `comps` channels (1 grey, 2 grey+alpha, 3 RGB, 4 RGBA), rows top first.
inline std::vector<uint8_t> encode_png8(int w, int h, int comps, const std::vector<uint8_t>& px) {
  std::vector<uint8_t> out;
  stbi_write_png_to_func(detail::append_bytes, &out, w, h, comps, px.data(), w * comps);
  return out;
}

inline std::vector<uint8_t> encode_jpg(int w, int h, int comps, const std::vector<uint8_t>& px,
                                       int quality = 95) {
  std::vector<uint8_t> out;
  stbi_write_jpg_to_func(detail::append_bytes, &out, w, h, comps, px.data(), quality);
  return out;
}

// 16-bit PNG (values as given, big-endian in the file as PNG requires).
inline std::vector<uint8_t> encode_png16(int w, int h, int comps, const std::vector<uint16_t>& px) {
  auto crc32 = [](const uint8_t* p, size_t n, uint32_t crc) {
    crc = ~crc;
    for (size_t i = 0; i < n; ++i) {
      crc ^= p[i];
      for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
  };
  std::vector<uint8_t> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  auto be32 = [](std::vector<uint8_t>& v, uint32_t x) {
    for (int s = 24; s >= 0; s -= 8) v.push_back(uint8_t(x >> s));
  };
  auto chunk = [&](const char* type, const std::vector<uint8_t>& data) {
    be32(out, uint32_t(data.size()));
    std::vector<uint8_t> td(type, type + 4);
    td.insert(td.end(), data.begin(), data.end());
    out.insert(out.end(), td.begin(), td.end());
    be32(out, crc32(td.data(), td.size(), 0));
  };
  static const uint8_t kColorType[5] = {0, 0, 4, 2, 6};
  std::vector<uint8_t> ihdr;
  be32(ihdr, uint32_t(w));
  be32(ihdr, uint32_t(h));
  ihdr.insert(ihdr.end(), {16, kColorType[comps], 0, 0, 0});
  chunk("IHDR", ihdr);
  // Raw scanlines: filter type 0, then the samples.
  std::vector<uint8_t> raw;
  for (int y = 0; y < h; ++y) {
    raw.push_back(0);
    for (int i = 0; i < w * comps; ++i) {
      const uint16_t v = px[size_t(y) * size_t(w * comps) + size_t(i)];
      raw.push_back(uint8_t(v >> 8));
      raw.push_back(uint8_t(v));
    }
  }
  // zlib: header, stored blocks, Adler-32.
  std::vector<uint8_t> z = {0x78, 0x01};
  for (size_t off = 0; off < raw.size() || off == 0; off += 65535) {
    const size_t n = std::min<size_t>(65535, raw.size() - off);
    z.push_back(off + n >= raw.size() ? 1 : 0);
    z.push_back(uint8_t(n));
    z.push_back(uint8_t(n >> 8));
    z.push_back(uint8_t(~n));
    z.push_back(uint8_t(~n >> 8));
    z.insert(z.end(), raw.begin() + long(off), raw.begin() + long(off + n));
    if (raw.empty()) break;
  }
  uint32_t a = 1, b = 0;
  for (uint8_t c : raw) a = (a + c) % 65521, b = (b + a) % 65521;
  be32(z, b << 16 | a);
  chunk("IDAT", z);
  chunk("IEND", {});
  return out;
}

}  // namespace clpt_test
