// host/scene — per-vertex tangents from UVs for normal-mapped meshes without TANGENT (the glTF
// spec asks for MikkTSpace). The same ingredients as MikkTSpace, not its code: per triangle the
// directions of increasing u (dP/du) and of the image's up (−dP/dv: glTF's v runs down the image,
// and normal maps are +Y up), each corner weighted by its angle, Gram-Schmidt against the vertex
// normal, the handedness from the bitangent, and vertices split where triangles of opposite
// handedness meet (mirrored UV islands), so neither side's frame is averaged away.
#include <cmath>

#include "scene/gltf_detail.h"

namespace clpt::gltf_detail {
namespace {

// Any unit vector perpendicular to n (Duff et al. 2017), for vertices without UV derivatives.
glm::dvec3 perpendicular(const glm::dvec3& n) {
  const double sign = n.z >= 0.0 ? 1.0 : -1.0;
  const double a = -1.0 / (sign + n.z);
  return {1.0 + sign * n.x * n.x * a, sign * n.x * n.y * a, -sign * n.x};
}

double corner_angle(const glm::dvec3& a, const glm::dvec3& b) {
  const double la = glm::length(a), lb = glm::length(b);
  if (!(la > 0.0 && lb > 0.0)) return 0.0;
  return std::acos(std::fmax(-1.0, std::fmin(1.0, glm::dot(a, b) / (la * lb))));
}

}  // namespace

std::vector<glm::vec4> generate_tangents(const std::vector<glm::vec3>& positions,
                                         const std::vector<glm::vec3>& normals,
                                         const std::vector<glm::vec2>& uvs,
                                         std::vector<glm::uvec3>& triangles,
                                         std::vector<uint32_t>* split_from) {
  const size_t n_tri = triangles.size();
  // ---- Per triangle: unit dP/du, unit image-up, handedness against the face normal ----
  struct Frame {
    glm::dvec3 t{0.0}, up{0.0};
    int handedness = 0;  // +1 / −1; 0: the UVs give no frame (degenerate UV triangle)
  };
  std::vector<Frame> frames(n_tri);
  std::vector<glm::dvec3> face_normal_sum(normals.empty() ? positions.size() : 0, glm::dvec3(0.0));
  for (size_t f = 0; f < n_tri; ++f) {
    const glm::uvec3 tri = triangles[f];
    const glm::dvec3 p0(positions[tri.x]), p1(positions[tri.y]), p2(positions[tri.z]);
    const glm::dvec2 w0(uvs[tri.x]), w1(uvs[tri.y]), w2(uvs[tri.z]);
    const glm::dvec3 e1 = p1 - p0, e2 = p2 - p0;
    const glm::dvec2 d1 = w1 - w0, d2 = w2 - w0;
    const glm::dvec3 face = glm::cross(e1, e2);
    if (!face_normal_sum.empty())
      for (int k = 0; k < 3; ++k) face_normal_sum[tri[k]] += face;
    const double r = d1.x * d2.y - d2.x * d1.y;
    // Degenerate in UV (relative to the UV extent): no frame from this triangle.
    const double uv_scale = std::fmax(glm::dot(d1, d1), glm::dot(d2, d2));
    if (!(std::fabs(r) > 1e-12 * uv_scale) || !std::isfinite(r)) continue;
    const glm::dvec3 dpdu = (e1 * d2.y - e2 * d1.y) / r;
    const glm::dvec3 dpdv = (e2 * d1.x - e1 * d2.x) / r;
    const double lt = glm::length(dpdu), lb = glm::length(dpdv);
    if (!(lt > 0.0 && lb > 0.0) || !std::isfinite(lt + lb)) continue;
    frames[f].t = dpdu / lt;
    frames[f].up = -dpdv / lb;
    frames[f].handedness = glm::dot(glm::cross(face, frames[f].t), frames[f].up) < 0.0 ? -1 : 1;
  }
  auto vertex_normal = [&](uint32_t v) {
    glm::dvec3 n = normals.empty() ? face_normal_sum[v] : glm::dvec3(normals[v]);
    const double len = glm::length(n);
    return len > 0.0 ? n / len : glm::dvec3(0.0, 0.0, 1.0);
  };

  // ---- Split vertices used by both handedness: the minority side gets a copy ----
  const size_t n_vert = positions.size();
  std::vector<uint8_t> seen(n_vert, 0);  // bit 0: a +1 triangle, bit 1: a −1 triangle
  for (size_t f = 0; f < n_tri; ++f)
    if (frames[f].handedness != 0)
      for (int k = 0; k < 3; ++k) seen[triangles[f][k]] |= frames[f].handedness > 0 ? 1 : 2;
  std::vector<uint32_t> copy_of(n_vert, UINT32_MAX);
  split_from->clear();
  for (size_t v = 0; v < n_vert; ++v)
    if (seen[v] == 3) {
      copy_of[v] = uint32_t(n_vert + split_from->size());
      split_from->push_back(uint32_t(v));
    }
  if (!split_from->empty())
    for (size_t f = 0; f < n_tri; ++f)
      if (frames[f].handedness < 0)
        for (int k = 0; k < 3; ++k)
          if (copy_of[triangles[f][k]] != UINT32_MAX) triangles[f][k] = copy_of[triangles[f][k]];
  const size_t total = n_vert + split_from->size();
  auto source = [&](size_t v) { return v < n_vert ? uint32_t(v) : (*split_from)[v - n_vert]; };

  // ---- Accumulate angle-weighted frames per vertex ----
  std::vector<glm::dvec3> t_sum(total, glm::dvec3(0.0)), up_sum(total, glm::dvec3(0.0));
  for (size_t f = 0; f < n_tri; ++f) {
    if (frames[f].handedness == 0) continue;
    const glm::uvec3 tri = triangles[f];
    for (int k = 0; k < 3; ++k) {
      const glm::dvec3 p(positions[source(tri[k])]);
      const glm::dvec3 a = glm::dvec3(positions[source(tri[(k + 1) % 3])]) - p;
      const glm::dvec3 b = glm::dvec3(positions[source(tri[(k + 2) % 3])]) - p;
      const double w = corner_angle(a, b);
      t_sum[tri[k]] += w * frames[f].t;
      up_sum[tri[k]] += w * frames[f].up;
    }
  }

  // ---- Orthonormalise against the normal, sign from the bitangent ----
  std::vector<glm::vec4> out(total);
  for (size_t v = 0; v < total; ++v) {
    const glm::dvec3 n = vertex_normal(source(v));
    glm::dvec3 t = t_sum[v] - n * glm::dot(n, t_sum[v]);
    double len = glm::length(t);
    double w = 1.0;
    if (len > 1e-9 * (glm::length(t_sum[v]) + 1e-30) && std::isfinite(len)) {
      t /= len;
      w = glm::dot(glm::cross(n, t), up_sum[v]) < 0.0 ? -1.0 : 1.0;
    } else {
      // No UV frame at this vertex (or dP/du along the normal): any perpendicular; the image-up
      // direction still picks the sign when there is one.
      t = perpendicular(n);
      w = glm::dot(glm::cross(n, t), up_sum[v]) < 0.0 ? -1.0 : 1.0;
    }
    out[v] = glm::vec4(glm::vec3(t), float(w));
  }
  return out;
}

}  // namespace clpt::gltf_detail
