#pragma once
// Scene authoring helpers of the simulator: materials in sRGB with a fluent interface, and a
// builder that appends primitives with their derived fields (normals, bounding boxes, footprints).
// Used by the built-in scenes (sim_scenes.cpp) and by tests that build hand-checkable scenes.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Core>

#include "sim/sim_scene.hpp"

namespace trav::sim {

inline float srgb_to_linear(float c) { return std::pow(std::clamp(c, 0.f, 1.f), 2.2f); }
inline Eigen::Vector3f lin(float r, float g, float b) {
  return {srgb_to_linear(r), srgb_to_linear(g), srgb_to_linear(b)};
}

// Fluent material authoring: M(sRGB).noise(...).tiles(...).ir(...).
struct M {
  Material m;
  M(float r, float g, float b) { m.albedo = lin(r, g, b); }
  M& noise(float a0, float s0, float a1 = 0.f, float s1 = 1.f, float a2 = 0.f, float s2 = 1.f) {
    m.amp[0] = a0;
    m.scale[0] = s0;
    m.amp[1] = a1;
    m.scale[1] = s1;
    m.amp[2] = a2;
    m.scale[2] = s2;
    return *this;
  }
  M& grain(float a, float coarsest, int octaves) {
    m.grain_amp = a;
    m.grain_scale = coarsest;
    m.grain_octaves = octaves;
    return *this;
  }
  M& chroma(float a, float s) {
    m.chroma_amp = a;
    m.chroma_scale = s;
    return *this;
  }
  M& tiles(float u, float v, float grout_w, float gr, float gg, float gb, float jitter) {
    m.tile_u = u;
    m.tile_v = v;
    m.grout_w = grout_w;
    m.grout = lin(gr, gg, gb);
    m.tile_jitter = jitter;
    return *this;
  }
  M& ir(float a) {
    m.ir_albedo = a;
    return *this;
  }
  M& spec(float s) {
    m.specular = s;
    return *this;
  }
};

class Builder {
 public:
  explicit Builder(Scene& s) : s_(s) {}

  int mat(const M& m) {
    s_.materials.push_back(m.m);
    s_.materials.back().seed = 0x1234567u + 7919u * static_cast<std::uint32_t>(s_.materials.size());
    return static_cast<int>(s_.materials.size()) - 1;
  }
  // Horizontal walkable rectangle at height z.
  void ground(double x0, double x1, double y0, double y1, double z, int m, int level) {
    rect({x0, y0, z}, {x1 - x0, 0, 0}, {0, y1 - y0, 0}, m, Kind::Ground, level);
  }
  void rect(const Eigen::Vector3d& p0, const Eigen::Vector3d& eu, const Eigen::Vector3d& ev, int m,
            Kind kind = Kind::Wall, int level = 0) {
    Primitive p;
    p.shape = Shape::Rect;
    p.kind = kind;
    p.material = m;
    p.level = level;
    p.p0 = p0;
    p.eu = eu;
    p.ev = ev;
    add(p);
  }
  // Vertical wall from (x0, y0) to (x1, y1), z in [z0, z1].
  void wall(double x0, double y0, double x1, double y1, double z0, double z1, int m) {
    rect({x0, y0, z0}, {x1 - x0, y1 - y0, 0}, {0, 0, z1 - z0}, m, Kind::Wall);
  }
  void box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int m, Kind kind = Kind::Obstacle,
           bool footprint = true) {
    Primitive p;
    p.shape = Shape::Box;
    p.kind = kind;
    p.material = m;
    p.lo = lo;
    p.hi = hi;
    add(p, footprint && kind == Kind::Obstacle);
  }
  // A box whose top face is walkable ground of `level` (steps, curbs, platforms).
  void ground_box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int m, int level) {
    Primitive p;
    p.shape = Shape::Box;
    p.kind = Kind::Wall;
    p.material = m;
    p.lo = lo;
    p.hi = hi;
    p.top_is_ground = true;
    p.level = level;
    add(p);
  }
  void cylinder(double x, double y, double r, double z0, double z1, int m) {
    Primitive p;
    p.shape = Shape::Cylinder;
    p.kind = Kind::Obstacle;
    p.material = m;
    p.lo = {x, y, z0};
    p.hi = {x, y, z1};
    p.r = r;
    add(p, true);
  }
  void sphere(double x, double y, double z, double r, int m, bool footprint) {
    Primitive p;
    p.shape = Shape::Sphere;
    p.kind = Kind::Obstacle;
    p.material = m;
    p.lo = {x, y, z};
    p.r = r;
    add(p, footprint);
  }
  // A table: top slab on four legs (the ground under the top is not traversable).
  void table(double x0, double x1, double y0, double y1, double top_z, int top_m, int leg_m) {
    box({x0, y0, top_z - 0.04}, {x1, y1, top_z}, top_m);
    const double r = 0.025, e = 0.05;
    cylinder(x0 + e, y0 + e, r, 0.0, top_z - 0.04, leg_m);
    cylinder(x1 - e, y0 + e, r, 0.0, top_z - 0.04, leg_m);
    cylinder(x0 + e, y1 - e, r, 0.0, top_z - 0.04, leg_m);
    cylinder(x1 - e, y1 - e, r, 0.0, top_z - 0.04, leg_m);
  }
  // Closed room: four walls and a ceiling (indoor scenes).
  void room(double x0, double x1, double y0, double y1, double z0, double z1, int wall_m,
            int ceiling_m) {
    wall(x0, y0, x0, y1, z0, z1, wall_m);
    wall(x1, y0, x1, y1, z0, z1, wall_m);
    wall(x0, y0, x1, y0, z0, z1, wall_m);
    wall(x0, y1, x1, y1, z0, z1, wall_m);
    rect({x0, y0, z1}, {x1 - x0, 0, 0}, {0, y1 - y0, 0}, ceiling_m, Kind::Wall);
  }
  void light(double x, double y, double z, float intensity) {
    s_.lights.push_back({{x, y, z}, intensity});
  }

 private:
  void add(Primitive p, bool footprint = false) {
    if (p.shape == Shape::Rect) {
      p.ulen = p.eu.norm();
      p.vlen = p.ev.norm();
      p.uh = p.eu / p.ulen;
      p.vh = p.ev / p.vlen;
      p.n = p.eu.cross(p.ev).normalized();
      p.c = p.n.dot(p.p0);
      const Eigen::Vector3d a = p.p0, b = p.p0 + p.eu, c = p.p0 + p.ev, d = p.p0 + p.eu + p.ev;
      p.box_lo = a.cwiseMin(b).cwiseMin(c).cwiseMin(d);
      p.box_hi = a.cwiseMax(b).cwiseMax(c).cwiseMax(d);
    } else if (p.shape == Shape::Box) {
      p.box_lo = p.lo;
      p.box_hi = p.hi;
    } else if (p.shape == Shape::Cylinder) {
      p.box_lo = {p.lo.x() - p.r, p.lo.y() - p.r, p.lo.z()};
      p.box_hi = {p.lo.x() + p.r, p.lo.y() + p.r, p.hi.z()};
    } else {
      p.box_lo = p.lo - Eigen::Vector3d::Constant(p.r);
      p.box_hi = p.lo + Eigen::Vector3d::Constant(p.r);
    }
    s_.prims.push_back(p);
    if (footprint) s_.footprints.push_back(static_cast<int>(s_.prims.size()) - 1);
  }

  Scene& s_;
};

}  // namespace trav::sim
