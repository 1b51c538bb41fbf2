#pragma once
// Scene description of the simulator: materials, primitives, lights, and how the virtual wearer
// moves through it. Scene frame: z up, ground of the start position at z = 0, metres.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace trav::sim {

// Albedo texture of one surface. Colours are authored in sRGB [0, 1] and converted to linear
// reflectance when the scene is built. Luminance noise octaves and per-channel (chroma) noise are
// value noise in surface coordinates (metres); octaves finer than a pixel's footprint fade out, as
// a real lens averages them.
struct Material {
  Eigen::Vector3f albedo{0.5f, 0.5f, 0.5f};  // linear RGB reflectance
  float amp[3] = {0.f, 0.f, 0.f};            // relative luminance noise per octave
  float scale[3] = {1.f, 1.f, 1.f};          // m, wavelength of each octave
  // Grain: `grain_octaves` luminance octaves of equal amplitude `grain_amp`, wavelengths
  // grain_scale, grain_scale / 2, ... (aggregate in concrete and asphalt, rubber granules): the
  // centimetre-scale texture real pavements show at 2-10 m (docs/simulator.md, "Materials").
  float grain_amp = 0.f;
  float grain_scale = 0.04f;  // m, coarsest grain wavelength
  int grain_octaves = 0;
  float chroma_amp = 0.f;                   // relative per-channel noise
  float chroma_scale = 0.5f;                // m
  float tile_u = 0.f, tile_v = 0.f;         // m, tile period (0 = no tiles)
  float grout_w = 0.f;                      // m, width of the joints
  Eigen::Vector3f grout{0.3f, 0.3f, 0.3f};  // linear RGB of the joints
  float tile_jitter = 0.f;                  // relative brightness variation between tiles
  float ir_albedo = 0.5f;                   // reflectance in the projector's near-infrared
  float specular = 0.f;                     // [0, 1]: extra depth dropout (shiny surfaces)
  std::uint32_t seed = 0;                   // texture seed (per material)
};

enum class Shape : std::uint8_t { Rect, Box, Cylinder, Sphere };
enum class Kind : std::uint8_t { Ground, Obstacle, Wall };

// One primitive. Rect: corner p0, edges eu, ev (the normal is eu x ev, both sides are visible).
// Box: axis-aligned [lo, hi]. Cylinder: vertical, axis through (lo.x, lo.y), radius r, z in
// [lo.z, hi.z]. Sphere: centre lo, radius r.
struct Primitive {
  Shape shape = Shape::Rect;
  Kind kind = Kind::Obstacle;
  int material = 0;
  // Walkable level of a Ground rect, or of a Box's top face when top_is_ground. The user walks on
  // level 0; every level-0 surface of a scene is connected to the start position by design.
  int level = 0;
  bool top_is_ground = false;
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
  double r = 0.0;
  // Rect: unit normal, plane offset, unit edges and lengths (precomputed by finalize()).
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero(), eu = Eigen::Vector3d::Zero(),
                  ev = Eigen::Vector3d::Zero();
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ(), uh = Eigen::Vector3d::UnitX(),
                  vh = Eigen::Vector3d::UnitY();
  double c = 0.0, ulen = 0.0, vlen = 0.0;
  Eigen::Vector3d box_lo = Eigen::Vector3d::Zero(),
                  box_hi = Eigen::Vector3d::Zero();  // bounding box
};

struct PointLight {
  Eigen::Vector3d pos = Eigen::Vector3d::Zero();
  float intensity = 1.f;  // irradiance factor at 1 m, before the (1 + (d / falloff)^2) law
};

// A door or a door-like thing in a wall, for the ground truth of the door scenes
// (SimSource::door_truth): the floor point at the middle of its opening on the wall's face, the
// unit direction along the wall, and its clear width and height.
struct SceneDoor {
  std::string kind;  // "open", "ajar", "closed"; look-alikes: "wardrobe", "niche", "cabinet"
  bool is_door = true;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d u = Eigen::Vector3d::UnitX();
  double width = 0.9, height = 2.05;
};

struct Scene {
  std::string name;
  bool outdoor = false;
  // Motion of the wearer.
  double camera_height = 1.5;  // m, true height of the camera above level 0 when not bobbing
  double pitch_deg = 20.0;     // downward pitch of the optical axis
  double pitch_var_deg = 4.0;  // amplitude of the slow pitch change while walking (~7 s period)
  double yaw_deg = 0.0;        // heading; 0 = walking along +y
  Eigen::Vector2d start{0.0, 0.0};  // m, x/y of the start position
  double walk_length = 4.0;         // m walked before the walk starts over at `start`
  // Lighting and camera response.
  float ambient = 0.35f;
  Eigen::Vector3f ambient_color{1.f, 1.f, 1.f};
  Eigen::Vector3f light_color{1.f, 1.f, 1.f};
  std::vector<PointLight> lights;             // indoor
  float light_falloff = 2.5f;                 // m
  Eigen::Vector3d sun_dir{0.3, -0.4, 0.866};  // unit vector towards the sun (outdoor)
  float sun = 0.f;                            // sun irradiance factor
  float exposure = 1.f;
  Eigen::Vector3f sky_horizon{0.75f, 0.80f, 0.90f}, sky_zenith{0.25f, 0.45f, 0.85f};  // linear RGB
  float ir_ambient = 0.15f;  // ambient near-infrared (sunlight outdoors is much stronger)
  std::vector<Material> materials;
  std::vector<Primitive> prims;
  // Indices of obstacles whose footprint makes the ground under them non-traversable.
  std::vector<int> footprints;
  // Doors and door-like things (ground truth only: their geometry is in prims).
  std::vector<SceneDoor> doors;
};

std::vector<std::string> scene_names();
// Builds a named scene; returns false for an unknown name.
bool build_scene(const std::string& name, Scene& scene);

}  // namespace trav::sim
