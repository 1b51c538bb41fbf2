// The built-in scenes of the simulator (docs/simulator.md describes each one).
#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "sim/sim_builder.hpp"
#include "sim/sim_scene.hpp"

namespace trav::sim {
namespace {

// Grain of outdoor pavements (concrete and asphalt aggregate, rubber granules, plaza tiles): three
// octaves of 4, 2 and 1 cm at this relative luminance amplitude each. Calibrated on real road
// images: the band-pass texture (Gaussian sigma 1 px minus a 9x9 box of it, RMS over the ground)
// of the real pavements in ../shared/data is 5.0-5.7 DN (KITTI odometry 00, 6-22 m), 5.7-6.7 DN
// (libelas urban1/urban4), 10.4 DN (PCL car pair); the simulator's sidewalk had 1.7-2.4 DN, about
// the level of its own sensor noise, and 4.8-6.2 DN with this grain (footprint 3.5-9 mm per px).
// Without it passive stereo on the outdoor scenes failed (docs/simulator.md, "Materials").
constexpr float kPavementGrain = 0.3f;

void office(Scene& s) {
  s.outdoor = false;
  s.camera_height = 1.55;
  s.pitch_deg = 22.0;
  s.pitch_var_deg = 5.0;
  s.yaw_deg = 3.0;
  s.start = {0.0, 0.0};
  s.walk_length = 3.5;
  s.ambient = 0.30f;
  s.light_color = {1.0f, 0.96f, 0.88f};
  s.exposure = 1.05f;
  Builder b(s);
  const int carpet = b.mat(M(0.42f, 0.45f, 0.53f)
                               .noise(0.05f, 0.6f, 0.06f, 0.08f, 0.10f, 0.006f)
                               .chroma(0.03f, 0.3f)
                               .ir(0.45f));
  const int wall = b.mat(M(0.86f, 0.85f, 0.80f).noise(0.02f, 1.0f, 0.02f, 0.05f).ir(0.7f));
  const int ceiling = b.mat(M(0.93f, 0.93f, 0.92f).noise(0.01f, 0.6f).ir(0.7f));
  const int wood = b.mat(M(0.58f, 0.40f, 0.24f).noise(0.08f, 0.25f, 0.05f, 0.03f).ir(0.45f));
  const int metal = b.mat(M(0.22f, 0.22f, 0.24f).noise(0.02f, 0.2f).ir(0.2f).spec(0.5f));
  const int cardboard = b.mat(M(0.64f, 0.49f, 0.31f).noise(0.04f, 0.3f, 0.04f, 0.02f).ir(0.6f));
  const int black = b.mat(M(0.08f, 0.08f, 0.09f).noise(0.05f, 0.1f).ir(0.06f));
  const int cabinet = b.mat(M(0.60f, 0.62f, 0.63f).noise(0.02f, 0.4f).ir(0.5f).spec(0.2f));
  const int door = b.mat(M(0.52f, 0.34f, 0.20f).noise(0.06f, 0.3f, 0.03f, 0.02f).ir(0.4f));
  const int books =
      b.mat(M(0.45f, 0.25f, 0.22f).noise(0.25f, 0.05f, 0.1f, 0.3f).chroma(0.3f, 0.04f).ir(0.4f));

  b.ground(-3.5, 3.5, -1.5, 10.0, 0.0, carpet, 0);
  b.room(-3.5, 3.5, -1.5, 10.0, 0.0, 2.7, wall, ceiling);
  b.rect({3.49, 7.0, 0.0}, {0, 1.0, 0}, {0, 0, 2.1}, door);
  b.light(0.0, 1.0, 2.65, 1.3f);
  b.light(0.0, 5.0, 2.65, 1.3f);
  b.light(0.5, 8.5, 2.65, 1.3f);
  b.table(1.3, 2.9, 3.0, 4.4, 0.74, wood, metal);
  b.box({2.85, 3.0, 0.25}, {2.9, 4.4, 0.70}, wood);  // modesty panel
  b.table(-2.9, -1.4, 5.5, 7.0, 0.74, wood, metal);
  b.box({-1.0, 4.6, 0.0}, {-0.5, 5.1, 0.45}, cardboard);
  b.box({0.35, 5.6, 0.0}, {0.85, 6.1, 0.42}, carpet);   // ottoman covered in the floor's carpet
  b.cylinder(1.0, 3.7, 0.25, 0.0, 0.46, black);         // chair seat
  b.box({0.72, 3.85, 0.46}, {1.28, 3.95, 1.0}, black);  // chair back
  b.box({-3.5, 1.5, 0.0}, {-3.0, 3.0, 1.9}, cabinet);
  b.box({-1.5, 9.6, 0.0}, {0.5, 10.0, 1.8}, books);
}

void corridor(Scene& s) {
  s.outdoor = false;
  s.camera_height = 1.45;
  s.pitch_deg = 16.0;
  s.pitch_var_deg = 4.0;
  s.yaw_deg = -1.5;
  s.start = {-0.1, 0.0};
  s.walk_length = 4.0;
  s.ambient = 0.32f;
  s.light_color = {0.95f, 0.98f, 1.0f};
  s.exposure = 1.1f;
  Builder b(s);
  const int vinyl = b.mat(M(0.56f, 0.56f, 0.55f)
                              .noise(0.03f, 1.5f, 0.04f, 0.1f, 0.06f, 0.01f)
                              .tiles(0.6f, 0.6f, 0.004f, 0.46f, 0.46f, 0.45f, 0.02f)
                              .ir(0.5f)
                              .spec(0.1f));
  const int wall = b.mat(M(0.80f, 0.80f, 0.76f).noise(0.02f, 0.8f, 0.02f, 0.04f).ir(0.7f));
  const int ceiling =
      b.mat(M(0.90f, 0.90f, 0.90f).tiles(0.6f, 0.6f, 0.01f, 0.7f, 0.7f, 0.7f, 0.01f).ir(0.7f));
  const int skirting = b.mat(M(0.25f, 0.22f, 0.20f).noise(0.03f, 0.2f).ir(0.2f));
  const int door = b.mat(M(0.50f, 0.36f, 0.22f).noise(0.06f, 0.3f, 0.03f, 0.02f).ir(0.4f));
  const int metal = b.mat(M(0.62f, 0.62f, 0.64f).noise(0.02f, 0.1f).ir(0.5f).spec(0.6f));
  const int bin =
      b.mat(M(0.55f, 0.55f, 0.54f).noise(0.02f, 0.2f).ir(0.5f));  // same grey as the floor
  const double len = 32.0, w = 1.1;
  b.ground(-w, w, -2.0, len, 0.0, vinyl, 0);
  b.room(-w, w, -2.0, len, 0.0, 2.6, wall, ceiling);
  b.box({-w, -2.0, 0.0}, {-w + 0.015, len, 0.08}, skirting, Kind::Wall);
  b.box({w - 0.015, -2.0, 0.0}, {w, len, 0.08}, skirting, Kind::Wall);
  for (int i = 0; i < 6; ++i) {
    const double y = 3.0 + 5.0 * i;
    const double x = (i % 2 == 0) ? w - 0.02 : -w + 0.02;
    b.rect({x, y, 0.0}, {0, 0.9, 0}, {0, 0, 2.05}, door);
  }
  for (int i = 0; i < 6; ++i) b.light(0.0, 1.0 + 6.0 * i, 2.55, 1.1f);
  b.cylinder(0.55, 9.0, 0.06, 0.0, 2.6, metal);
  b.cylinder(-0.8, 6.5, 0.2, 0.0, 0.6, bin);
}

void school_road(Scene& s) {
  s.outdoor = true;
  s.camera_height = 1.62;
  s.pitch_deg = 16.0;
  s.pitch_var_deg = 4.0;
  s.yaw_deg = 2.0;
  s.start = {0.0, 0.0};
  s.walk_length = 5.0;
  s.ambient = 0.40f;
  s.ambient_color = {0.92f, 0.96f, 1.06f};
  s.light_color = {1.0f, 0.97f, 0.92f};
  s.sun = 0.75f;
  s.sun_dir = Eigen::Vector3d(0.45, 0.35, 0.82).normalized();
  s.exposure = 1.0f;
  s.ir_ambient = 1.5f;
  Builder b(s);
  const int concrete = b.mat(M(0.62f, 0.61f, 0.58f)
                                 .noise(0.04f, 1.0f, 0.05f, 0.12f, 0.08f, 0.008f)
                                 .tiles(0.5f, 0.5f, 0.008f, 0.45f, 0.44f, 0.42f, 0.04f)
                                 .grain(kPavementGrain, 0.04f, 3)
                                 .ir(0.5f));
  const int granite = b.mat(M(0.56f, 0.56f, 0.57f).noise(0.03f, 0.5f, 0.10f, 0.02f).ir(0.5f));
  const int asphalt = b.mat(M(0.36f, 0.36f, 0.37f)
                                .noise(0.06f, 2.0f, 0.05f, 0.3f, 0.15f, 0.01f)
                                .grain(kPavementGrain, 0.04f, 3)
                                .ir(0.25f));
  const int paint = b.mat(M(0.90f, 0.90f, 0.87f).noise(0.04f, 0.5f, 0.06f, 0.01f).ir(0.8f));
  const int grass = b.mat(M(0.30f, 0.48f, 0.18f)
                              .noise(0.12f, 0.5f, 0.15f, 0.05f, 0.25f, 0.008f)
                              .chroma(0.08f, 0.4f)
                              .ir(0.6f));
  const int brick = b.mat(M(0.66f, 0.40f, 0.30f)
                              .noise(0.04f, 1.0f, 0.05f, 0.02f)
                              .tiles(0.25f, 0.08f, 0.01f, 0.70f, 0.68f, 0.64f, 0.08f)
                              .ir(0.5f));
  const int bark = b.mat(M(0.30f, 0.22f, 0.15f).noise(0.15f, 0.1f, 0.1f, 0.02f).ir(0.4f));
  const int leaves =
      b.mat(M(0.20f, 0.38f, 0.15f).noise(0.2f, 0.3f, 0.2f, 0.05f).chroma(0.1f, 0.2f).ir(0.6f));
  const int steel = b.mat(M(0.45f, 0.47f, 0.50f).noise(0.03f, 0.2f).ir(0.4f).spec(0.5f));
  const int bin = b.mat(M(0.15f, 0.40f, 0.20f).noise(0.03f, 0.2f).ir(0.3f));
  const int far_house = b.mat(M(0.85f, 0.82f, 0.74f)
                                  .noise(0.05f, 2.0f)
                                  .tiles(1.5f, 1.2f, 0.3f, 0.3f, 0.35f, 0.45f, 0.0f)
                                  .ir(0.5f));
  const double y0 = -5.0, y1 = 90.0;
  b.ground(-1.3, 1.5, y0, y1, 0.0, concrete, 0);                // sidewalk
  b.ground_box({1.5, y0, -0.14}, {1.65, y1, 0.0}, granite, 0);  // curb (its top is walkable)
  b.ground(1.65, 9.0, y0, y1, -0.14, asphalt, 2);               // road, a step below
  for (double y = 2.0; y < y1; y += 6.0) b.ground(5.26, 5.38, y, y + 3.0, -0.138, paint, 2);
  b.ground_box({9.0, y0, -0.14}, {9.15, y1, 0.0}, granite, 3);  // far curb
  b.ground(9.15, 13.0, y0, y1, 0.0, concrete, 3);               // far sidewalk (not reachable)
  b.ground(-6.0, -1.3, y0, y1, 0.0, grass, 0);                  // verge, same level as the sidewalk
  b.wall(-6.0, y0, -6.0, y1, 0.0, 3.5, brick);                  // school building
  b.wall(13.0, y0, 13.0, y1, 0.0, 6.0, far_house);
  for (double y = 6.0; y < 80.0; y += 9.0) {
    b.cylinder(-2.2, y, 0.15, 0.0, 2.6, bark);
    b.sphere(-2.2, y, 3.4, 1.3, leaves, false);
  }
  for (double y = 7.0; y < 85.0; y += 15.0) b.cylinder(1.3, y, 0.07, 0.0, 4.5, steel);
  b.cylinder(0.6, 10.0, 0.1, 0.0, 0.9, concrete);  // bollard of the sidewalk's own concrete
  b.cylinder(-1.0, 14.0, 0.25, 0.0, 0.9, bin);
}

void playground(Scene& s) {
  s.outdoor = true;
  s.camera_height = 1.40;
  s.pitch_deg = 17.0;
  s.pitch_var_deg = 5.0;
  s.yaw_deg = -2.0;
  s.start = {0.0, 0.0};
  s.walk_length = 5.0;
  s.ambient = 0.42f;
  s.ambient_color = {0.92f, 0.96f, 1.06f};
  s.light_color = {1.0f, 0.97f, 0.92f};
  s.sun = 0.7f;
  s.sun_dir = Eigen::Vector3d(-0.5, 0.3, 0.81).normalized();
  s.exposure = 0.95f;
  s.ir_ambient = 1.5f;
  Builder b(s);
  const int rubber = b.mat(M(0.70f, 0.30f, 0.22f)
                               .noise(0.04f, 1.0f, 0.05f, 0.1f, 0.15f, 0.005f)
                               .grain(kPavementGrain, 0.04f, 3)
                               .chroma(0.03f, 0.5f)
                               .ir(0.4f));
  const int line = b.mat(M(0.92f, 0.92f, 0.90f).noise(0.03f, 0.3f, 0.05f, 0.005f).ir(0.8f));
  const int grass = b.mat(M(0.32f, 0.50f, 0.19f)
                              .noise(0.12f, 0.5f, 0.15f, 0.05f, 0.25f, 0.008f)
                              .chroma(0.08f, 0.4f)
                              .ir(0.6f));
  const int wood = b.mat(M(0.55f, 0.40f, 0.25f).noise(0.08f, 0.2f, 0.04f, 0.02f).ir(0.45f));
  const int green_metal = b.mat(M(0.15f, 0.32f, 0.22f).noise(0.02f, 0.2f).ir(0.3f).spec(0.3f));
  const int blue = b.mat(M(0.20f, 0.35f, 0.70f).noise(0.02f, 0.3f).ir(0.4f).spec(0.3f));
  const int yellow = b.mat(M(0.85f, 0.70f, 0.15f).noise(0.02f, 0.3f).ir(0.6f));
  const int ball =
      b.mat(M(0.70f, 0.30f, 0.22f).noise(0.02f, 0.1f).ir(0.4f));  // same colour as the track
  const int bark = b.mat(M(0.30f, 0.22f, 0.15f).noise(0.15f, 0.1f, 0.1f, 0.02f).ir(0.4f));
  const int leaves =
      b.mat(M(0.18f, 0.36f, 0.14f).noise(0.2f, 0.3f, 0.2f, 0.05f).chroma(0.1f, 0.2f).ir(0.6f));
  const int fence = b.mat(M(0.40f, 0.42f, 0.40f).noise(0.05f, 0.5f).ir(0.4f));
  b.ground(-4.0, 4.0, -3.0, 25.0, 0.0, rubber, 0);
  for (double x : {-1.22, 1.22}) b.ground(x - 0.025, x + 0.025, -3.0, 25.0, 0.002, line, 0);
  b.ground(-20.0, -4.0, -3.0, 40.0, 0.0, grass, 0);
  b.ground(4.0, 20.0, -3.0, 40.0, 0.0, grass, 0);
  b.ground(-4.0, 4.0, 25.0, 40.0, 0.0, grass, 0);
  b.wall(-20.0, 40.0, 20.0, 40.0, 0.0, 1.8, fence);
  // Bench on the left.
  b.box({-3.4, 6.0, 0.42}, {-2.9, 7.8, 0.47}, wood);
  b.box({-3.45, 6.0, 0.47}, {-3.38, 7.8, 0.9}, wood);
  b.box({-3.35, 6.1, 0.0}, {-2.95, 6.16, 0.42}, green_metal);
  b.box({-3.35, 7.64, 0.0}, {-2.95, 7.7, 0.42}, green_metal);
  // Climbing frame on the right.
  for (double x : {2.3, 3.5})
    for (double y : {8.5, 9.7}) b.cylinder(x, y, 0.05, 0.0, 2.2, yellow);
  b.box({2.25, 8.45, 2.15}, {3.55, 9.75, 2.25}, blue);
  b.box({2.3, 8.5, 1.0}, {3.5, 9.7, 1.08}, wood);
  b.box({-2.5, 13.0, 0.0}, {-1.6, 15.5, 1.2}, blue);  // slide block
  b.sphere(1.0, 8.0, 0.25, 0.25, ball, true);
  for (double y = 3.0; y < 38.0; y += 7.0) {
    b.cylinder(-6.5, y, 0.18, 0.0, 2.5, bark);
    b.sphere(-6.5, y, 3.5, 1.5, leaves, false);
    b.cylinder(7.0, y + 3.0, 0.18, 0.0, 2.5, bark);
    b.sphere(7.0, y + 3.0, 3.5, 1.5, leaves, false);
  }
}

void dropoff(Scene& s) {
  s.outdoor = false;
  s.camera_height = 1.50;
  s.pitch_deg = 28.0;
  s.pitch_var_deg = 4.0;
  s.yaw_deg = 0.0;
  s.start = {0.2, -1.5};
  s.walk_length = 3.5;
  s.ambient = 0.33f;
  s.light_color = {1.0f, 0.97f, 0.92f};
  s.exposure = 1.05f;
  Builder b(s);
  const int tiles = b.mat(M(0.58f, 0.57f, 0.55f)
                              .noise(0.03f, 1.0f, 0.04f, 0.1f, 0.07f, 0.008f)
                              .tiles(0.4f, 0.4f, 0.005f, 0.45f, 0.44f, 0.42f, 0.03f)
                              .ir(0.5f));
  const int wall = b.mat(M(0.82f, 0.80f, 0.75f).noise(0.02f, 0.8f, 0.02f, 0.04f).ir(0.7f));
  const int ceiling = b.mat(M(0.90f, 0.90f, 0.90f).noise(0.01f, 0.5f).ir(0.7f));
  const int box = b.mat(M(0.30f, 0.45f, 0.60f).noise(0.03f, 0.3f).ir(0.5f));
  const double edge = 5.0, riser = 0.17, tread = 0.28;
  const int steps = 8;
  const double low = -riser * steps, low_y = edge + tread * steps;
  b.ground(-3.0, 3.0, -3.0, edge, 0.0, tiles, 0);
  for (int k = 1; k <= steps; ++k) {
    // Step k down: tread top at -k * riser (same tiles as the floor: only geometry tells them
    // apart).
    b.ground_box({-3.0, edge + tread * (k - 1), low - 0.05}, {3.0, edge + tread * k, -riser * k},
                 tiles, -k);
  }
  b.ground(-3.0, 3.0, low_y, 14.0, low, tiles, -steps - 1);
  b.room(-3.0, 3.0, -3.0, 14.0, low, 3.2, wall, ceiling);
  // A single step up to a platform on the left.
  b.ground_box({-3.0, 1.0, 0.0}, {-1.2, 3.5, 0.16}, tiles, 1);
  b.box({1.2, 2.5, 0.0}, {1.8, 3.0, 0.5}, box);
  b.light(0.0, 0.0, 3.1, 1.4f);
  b.light(0.0, 5.0, 3.1, 1.4f);
  b.light(0.0, 10.0, 3.1, 1.6f);
}

void steps_scene(Scene& s) {
  s.outdoor = false;
  s.camera_height = 1.60;
  s.pitch_deg = 25.0;
  s.pitch_var_deg = 4.0;
  s.yaw_deg = 1.0;
  s.start = {0.0, 0.0};
  s.walk_length = 3.0;
  s.ambient = 0.33f;
  s.exposure = 1.05f;
  Builder b(s);
  const int stone =
      b.mat(M(0.62f, 0.60f, 0.56f).noise(0.04f, 1.0f, 0.05f, 0.1f, 0.08f, 0.008f).ir(0.5f));
  const int wall = b.mat(M(0.80f, 0.78f, 0.74f).noise(0.02f, 0.8f).ir(0.7f));
  const int ceiling = b.mat(M(0.90f, 0.90f, 0.90f).ir(0.7f));
  const double start = 5.0, riser = 0.16, tread = 0.30;
  const int n = 5;
  b.ground(-2.0, 2.0, -2.0, start, 0.0, stone, 0);
  for (int k = 1; k <= n; ++k) {
    b.ground_box({-2.0, start + tread * (k - 1), 0.0}, {2.0, start + tread * k, riser * k}, stone,
                 k);
  }
  b.ground_box({-2.0, start + tread * n, 0.0}, {2.0, 14.0, riser * n}, stone, n + 1);
  b.room(-2.0, 2.0, -2.0, 14.0, 0.0, 3.5, wall, ceiling);
  b.light(0.0, 1.0, 3.4, 1.3f);
  b.light(0.0, 6.0, 3.4, 1.3f);
  b.light(0.0, 11.0, 3.4, 1.3f);
}

void open_field(Scene& s) {
  s.outdoor = true;
  s.camera_height = 1.55;
  s.pitch_deg = 15.0;
  s.pitch_var_deg = 3.0;
  s.yaw_deg = 0.0;
  s.start = {0.0, 0.0};
  s.walk_length = 10.0;
  s.ambient = 0.40f;
  s.ambient_color = {0.92f, 0.96f, 1.06f};
  s.sun = 0.75f;
  s.sun_dir = Eigen::Vector3d(0.2, -0.5, 0.84).normalized();
  s.ir_ambient = 1.5f;
  Builder b(s);
  const int plaza = b.mat(M(0.66f, 0.64f, 0.60f)
                              .noise(0.04f, 2.0f, 0.05f, 0.15f, 0.08f, 0.01f)
                              .tiles(1.0f, 1.0f, 0.01f, 0.5f, 0.49f, 0.46f, 0.03f)
                              .grain(kPavementGrain, 0.04f, 3)
                              .ir(0.5f));
  const int planter = b.mat(M(0.50f, 0.50f, 0.52f).noise(0.03f, 0.3f).ir(0.5f));
  const int steel = b.mat(M(0.45f, 0.47f, 0.50f).noise(0.03f, 0.2f).ir(0.4f).spec(0.5f));
  b.ground(-40.0, 40.0, -10.0, 80.0, 0.0, plaza, 0);
  b.box({-3.0, 14.0, 0.0}, {-1.5, 15.5, 0.6}, planter);
  b.box({2.5, 22.0, 0.0}, {4.0, 23.5, 0.6}, planter);
  b.cylinder(1.2, 11.0, 0.08, 0.0, 3.5, steel);
  b.cylinder(-6.0, 30.0, 0.08, 0.0, 3.5, steel);
}

// A furnished room full of the hazards a cane misses (issue 10): a sign hanging across the path at
// head height, wall-mounted shelves and an upper cabinet with its door open, and floor clutter.
void hazard_room(Scene& s) {
  s.outdoor = false;
  s.camera_height = 1.60;
  s.pitch_deg = 18.0;
  s.pitch_var_deg = 3.0;
  s.yaw_deg = 1.0;
  s.start = {0.0, 0.0};
  s.walk_length = 3.2;  // the walk starts over before the wearer reaches the sign
  s.ambient = 0.32f;
  s.light_color = {1.0f, 0.96f, 0.90f};
  s.exposure = 1.05f;
  Builder b(s);
  const int floor = b.mat(M(0.55f, 0.44f, 0.32f)
                              .noise(0.05f, 0.8f, 0.06f, 0.1f, 0.08f, 0.01f)
                              .tiles(1.2f, 0.15f, 0.003f, 0.35f, 0.27f, 0.18f, 0.06f)
                              .ir(0.45f));  // parquet
  const int wall = b.mat(M(0.84f, 0.83f, 0.78f).noise(0.02f, 1.0f, 0.02f, 0.05f).ir(0.7f));
  const int ceiling = b.mat(M(0.93f, 0.93f, 0.92f).noise(0.01f, 0.6f).ir(0.7f));
  const int wood = b.mat(M(0.60f, 0.43f, 0.27f).noise(0.08f, 0.25f, 0.05f, 0.03f).ir(0.45f));
  const int white = b.mat(M(0.88f, 0.88f, 0.86f).noise(0.02f, 0.3f).ir(0.6f));
  const int metal = b.mat(M(0.25f, 0.25f, 0.27f).noise(0.02f, 0.2f).ir(0.25f).spec(0.4f));
  const int sign = b.mat(M(0.15f, 0.45f, 0.25f).noise(0.02f, 0.2f).ir(0.5f));
  const int cardboard = b.mat(M(0.64f, 0.49f, 0.31f).noise(0.04f, 0.3f, 0.04f, 0.02f).ir(0.6f));
  const int fabric =
      b.mat(M(0.20f, 0.22f, 0.40f).noise(0.06f, 0.1f, 0.05f, 0.02f).chroma(0.05f, 0.1f).ir(0.35f));
  const int poster =
      b.mat(M(0.80f, 0.30f, 0.20f).noise(0.3f, 0.15f, 0.2f, 0.04f).chroma(0.3f, 0.1f).ir(0.5f));
  const int books =
      b.mat(M(0.45f, 0.25f, 0.22f).noise(0.25f, 0.05f, 0.1f, 0.3f).chroma(0.3f, 0.04f).ir(0.4f));
  const double w = 1.8;
  b.ground(-w, w, -1.5, 8.0, 0.0, floor, 0);
  b.room(-w, w, -1.5, 8.0, 0.0, 2.6, wall, ceiling);
  b.light(0.0, 1.0, 2.55, 1.2f);
  b.light(0.0, 4.5, 2.55, 1.2f);
  b.light(0.0, 7.5, 2.55, 1.0f);
  // Sign hanging across the path on two rods: its bottom edge 0.2 m below the camera.
  b.box({-0.5, 3.60, 1.40}, {0.3, 3.63, 1.70}, sign);
  for (double x : {-0.45, 0.25}) b.cylinder(x, 3.615, 0.005, 1.70, 2.6, metal);
  // Table and a chair (legs, seat, back) beside the path.
  b.table(0.5, 1.5, 2.0, 2.9, 0.74, wood, metal);
  for (double x : {0.48, 0.82})
    for (double y : {1.22, 1.58}) b.cylinder(x, y, 0.015, 0.0, 0.45, metal);
  b.box({0.45, 1.2, 0.45}, {0.85, 1.6, 0.48}, fabric);
  b.box({0.82, 1.2, 0.48}, {0.85, 1.6, 0.90}, fabric);
  // Floor clutter: a carton and a bag left near the path, a low pile of books (below the 0.15 m of
  // a body obstacle: a trip, not a collision).
  b.box({-0.55, 1.80, 0.0}, {-0.25, 2.05, 0.22}, cardboard);
  b.box({-0.95, 2.60, 0.0}, {-0.60, 2.76, 0.32}, fabric);
  b.box({-0.86, 2.66, 0.32}, {-0.69, 2.70, 0.42}, fabric);  // the bag's handle
  b.box({0.10, 2.55, 0.0}, {0.35, 2.75, 0.10}, books);
  // Wall-mounted shelves on the right (two boards, 0.35 m deep, end panels), nothing below them.
  // Like every obstacle lower than 2 m, the hazards make the floor under them non-traversable.
  for (double z : {1.25, 1.65}) b.box({w - 0.35, 4.0, z}, {w, 5.2, z + 0.025}, wood);
  for (double y : {4.0, 5.18}) b.box({w - 0.35, y, 1.25}, {w, y + 0.02, 1.675}, wood);
  b.box({w - 0.30, 4.1, 1.275}, {w - 0.05, 4.9, 1.50}, books);
  // Upper cabinet on the left wall with its door swung open into the room.
  b.box({-w, 4.6, 1.35}, {-w + 0.35, 5.4, 2.05}, white);
  b.box({-w + 0.35, 5.38, 1.35}, {-w + 0.75, 5.40, 2.05}, white);
  // A poster on the left wall and a door frame on the right: flat on the wall, not overhangs.
  b.box({-w, 2.5, 1.2}, {-w + 0.005, 3.3, 1.8}, poster, Kind::Wall);
  b.rect({w - 0.01, 6.2, 0.0}, {0, 0.9, 0}, {0, 0, 2.05}, wood);
  b.box({w - 0.04, 6.12, 0.0}, {w, 6.2, 2.12}, white, Kind::Wall);
  b.box({w - 0.04, 7.1, 0.0}, {w, 7.18, 2.12}, white, Kind::Wall);
  b.box({w - 0.04, 6.12, 2.05}, {w, 7.18, 2.12}, white, Kind::Wall);
}

// Two signs hanging at head height beside the path (issue 10 §3, the hazard sound's bearing heard
// in a WAV): one on the left, passed first, then one on the right, each 0.7 m off the walking line,
// so that only one is within the 3 m warning distance at a time and each is heard from its side.
// Nothing else stands in the room within 3 m of the path.
void hazard_signs(Scene& s) {
  s.outdoor = false;
  s.camera_height = 1.60;
  s.pitch_deg = 15.0;
  s.pitch_var_deg = 2.0;
  s.yaw_deg = 0.0;
  s.start = {0.0, 0.0};
  s.walk_length = 5.5;
  s.ambient = 0.32f;
  s.light_color = {1.0f, 0.96f, 0.90f};
  s.exposure = 1.05f;
  Builder b(s);
  const int floor = b.mat(M(0.55f, 0.44f, 0.32f)
                              .noise(0.05f, 0.8f, 0.06f, 0.1f, 0.08f, 0.01f)
                              .tiles(1.2f, 0.15f, 0.003f, 0.35f, 0.27f, 0.18f, 0.06f)
                              .ir(0.45f));  // parquet
  const int wall = b.mat(M(0.84f, 0.83f, 0.78f).noise(0.02f, 1.0f, 0.02f, 0.05f).ir(0.7f));
  const int ceiling = b.mat(M(0.93f, 0.93f, 0.92f).noise(0.01f, 0.6f).ir(0.7f));
  const int metal = b.mat(M(0.25f, 0.25f, 0.27f).noise(0.02f, 0.2f).ir(0.25f).spec(0.4f));
  const int green = b.mat(M(0.15f, 0.45f, 0.25f).noise(0.02f, 0.2f).ir(0.5f));
  const int blue = b.mat(M(0.18f, 0.28f, 0.55f).noise(0.02f, 0.2f).ir(0.5f));
  const double w = 2.2;
  b.ground(-w, w, -1.5, 11.0, 0.0, floor, 0);
  b.room(-w, w, -1.5, 11.0, 0.0, 2.6, wall, ceiling);
  for (double y : {1.0, 4.0, 7.0, 10.0}) b.light(0.0, y, 2.55, 1.2f);
  // Each sign 0.6 m wide, its bottom 0.2 m below the camera, on two rods from the ceiling.
  const struct {
    double x, y;
    int mat;
  } signs[] = {{-0.7, 3.5, green}, {0.7, 6.5, blue}};
  for (const auto& g : signs) {
    b.box({g.x - 0.3, g.y, 1.40}, {g.x + 0.3, g.y + 0.03, 1.70}, g.mat);
    for (double dx : {-0.25, 0.25}) b.cylinder(g.x + dx, g.y + 0.015, 0.005, 1.70, 2.6, metal);
  }
}

// A shopping street (issue 10): a lamp post, a sign post and bollards on the pavement, a shop
// awning and a low branch at head height, a kerb down along the road and across the path at the
// crossing ahead, a car parked at the kerb.
void hazard_street(Scene& s) {
  s.outdoor = true;
  s.camera_height = 1.60;
  s.pitch_deg = 15.0;
  s.pitch_var_deg = 3.0;
  s.yaw_deg = 2.0;
  s.start = {0.0, 0.0};
  s.walk_length = 3.2;  // the walk starts over before the wearer reaches the branch
  s.ambient = 0.40f;
  s.ambient_color = {0.92f, 0.96f, 1.06f};
  s.light_color = {1.0f, 0.97f, 0.92f};
  s.sun = 0.75f;
  s.sun_dir = Eigen::Vector3d(0.4, 0.3, 0.85).normalized();
  s.ir_ambient = 1.5f;
  Builder b(s);
  const int paving = b.mat(M(0.64f, 0.62f, 0.58f)
                               .noise(0.04f, 1.0f, 0.05f, 0.12f, 0.08f, 0.008f)
                               .tiles(0.4f, 0.4f, 0.006f, 0.46f, 0.45f, 0.42f, 0.05f)
                               .grain(kPavementGrain, 0.04f, 3)
                               .ir(0.5f));
  const int granite = b.mat(M(0.52f, 0.52f, 0.54f).noise(0.03f, 0.5f, 0.10f, 0.02f).ir(0.5f));
  const int asphalt = b.mat(M(0.34f, 0.34f, 0.35f)
                                .noise(0.06f, 2.0f, 0.05f, 0.3f, 0.15f, 0.01f)
                                .grain(kPavementGrain, 0.04f, 3)
                                .ir(0.25f));
  const int paint = b.mat(M(0.90f, 0.90f, 0.87f).noise(0.04f, 0.5f, 0.06f, 0.01f).ir(0.8f));
  const int shop = b.mat(M(0.78f, 0.70f, 0.58f)
                             .noise(0.04f, 1.0f, 0.04f, 0.05f)
                             .tiles(0.3f, 0.1f, 0.008f, 0.6f, 0.58f, 0.55f, 0.05f)
                             .ir(0.5f));
  const int glass = b.mat(M(0.20f, 0.24f, 0.28f).noise(0.02f, 0.5f).ir(0.15f).spec(0.6f));
  const int canvas = b.mat(M(0.70f, 0.15f, 0.12f)
                               .noise(0.05f, 0.2f)
                               .tiles(0.25f, 10.0f, 0.125f, 0.9f, 0.88f, 0.85f, 0.0f)
                               .ir(0.5f));
  const int steel = b.mat(M(0.40f, 0.42f, 0.45f).noise(0.03f, 0.2f).ir(0.4f).spec(0.5f));
  const int bollard = b.mat(M(0.18f, 0.18f, 0.20f).noise(0.03f, 0.2f).ir(0.3f));
  const int sign = b.mat(M(0.15f, 0.30f, 0.70f).noise(0.02f, 0.3f).ir(0.5f));
  const int bark = b.mat(M(0.30f, 0.22f, 0.15f).noise(0.15f, 0.1f, 0.1f, 0.02f).ir(0.4f));
  const int leaves =
      b.mat(M(0.20f, 0.38f, 0.15f).noise(0.2f, 0.3f, 0.2f, 0.05f).chroma(0.1f, 0.2f).ir(0.6f));
  const int car = b.mat(M(0.55f, 0.08f, 0.08f).noise(0.02f, 0.5f).ir(0.5f).spec(0.4f));
  const int tyre = b.mat(M(0.06f, 0.06f, 0.06f).noise(0.03f, 0.1f).ir(0.05f));
  const int far_house = b.mat(M(0.85f, 0.82f, 0.74f)
                                  .noise(0.05f, 2.0f)
                                  .tiles(1.5f, 1.2f, 0.3f, 0.3f, 0.35f, 0.45f, 0.0f)
                                  .ir(0.5f));
  const double kerb = -0.14, edge_x = 1.5, edge_y = 5.5;
  // Pavement (level 0) with granite kerb stones along the road and at the crossing ahead.
  b.ground(-2.5, edge_x - 0.15, -5.0, edge_y - 0.15, 0.0, paving, 0);
  b.ground_box({edge_x - 0.15, -5.0, kerb}, {edge_x, edge_y, 0.0}, granite, 0);
  b.ground_box({-2.5, edge_y - 0.15, kerb}, {edge_x - 0.15, edge_y, 0.0}, granite, 0);
  // The road a kerb below: along the right and across the path at the crossing.
  b.ground(edge_x, 9.0, -5.0, 40.0, kerb, asphalt, 2);
  b.ground(-12.0, edge_x, edge_y, 14.0, kerb, asphalt, 2);
  for (double x = -2.0; x < 1.4; x += 1.0)
    b.ground(x, x + 0.5, edge_y + 0.5, edge_y + 4.5, kerb + 0.002, paint, 2);
  b.ground_box({-12.0, 14.0, kerb}, {9.0, 14.15, 0.0}, granite, 3);
  b.ground(-12.0, 9.0, 14.15, 40.0, 0.0, paving, 3);  // the far pavement
  // Shop fronts on the left, closing the pavement; the building's corner at the crossing.
  b.wall(-2.5, -5.0, -2.5, edge_y, 0.0, 4.0, shop);
  b.rect({-2.49, -0.5, 0.3}, {0, 3.5, 0}, {0, 0, 1.9}, glass);
  b.wall(-12.0, edge_y, -2.5, edge_y, 0.0, 4.0, shop);
  b.wall(-12.0, 40.0, 9.0, 40.0, 0.0, 8.0, far_house);
  b.wall(9.0, -5.0, 9.0, 40.0, 0.0, 6.0, far_house);
  // A cafe awning over the shop window: canvas at 2.25 m with a valance hanging to 1.7 m, 1.6 m
  // out.
  b.box({-2.5, 2.6, 2.22}, {-0.9, 4.9, 2.26}, canvas);
  b.box({-0.92, 2.6, 1.70}, {-0.90, 4.9, 2.22}, canvas);
  // A tree at the kerb with a low branch reaching across the pavement at head height.
  b.cylinder(1.15, 3.4, 0.14, 0.0, 2.6, bark);
  b.sphere(1.15, 3.4, 3.6, 1.2, leaves, false);
  b.box({-0.45, 3.36, 1.63}, {1.02, 3.44, 1.71}, bark);
  // Lamp post near the kerb, a sign post (its plate above head height), bollards at the crossing.
  b.cylinder(1.2, 0.8, 0.07, 0.0, 4.5, steel);
  b.cylinder(-0.6, 2.2, 0.035, 0.0, 2.6, steel);
  b.box({-0.9, 2.18, 2.05}, {-0.3, 2.22, 2.55}, sign);
  for (double x : {-1.9, -0.85, 0.45}) b.cylinder(x, edge_y - 0.35, 0.09, 0.0, 0.95, bollard);
  // A car parked at the kerb (body, cabin, wheels), its nose past the crossing line.
  const double cz = kerb;
  b.box({1.85, 1.0, cz + 0.28}, {3.6, 5.4, cz + 0.95}, car);
  b.box({1.95, 2.0, cz + 0.95}, {3.5, 4.3, cz + 1.45}, glass);
  for (double y : {1.6, 4.6})
    for (double x : {1.85, 3.35}) b.box({x, y - 0.32, cz}, {x + 0.25, y + 0.32, cz + 0.28}, tyre);
}

// A hall with drops: an open floor hatch beside the path, the edge of a stage on the right, and a
// flight of stairs down across the way ahead, with a bin and a chair about.
void hazard_stairs(Scene& s) {
  s.outdoor = false;
  s.camera_height = 1.55;
  s.pitch_deg = 24.0;
  s.pitch_var_deg = 3.0;
  s.yaw_deg = -1.0;
  s.start = {0.0, 0.0};
  s.walk_length = 3.4;  // the walk starts over 0.8 m before the stairs
  s.ambient = 0.33f;
  s.light_color = {1.0f, 0.97f, 0.92f};
  s.exposure = 1.05f;
  Builder b(s);
  const int floor = b.mat(M(0.50f, 0.52f, 0.50f)
                              .noise(0.03f, 1.0f, 0.04f, 0.1f, 0.07f, 0.008f)
                              .tiles(0.5f, 0.5f, 0.004f, 0.40f, 0.41f, 0.40f, 0.03f)
                              .ir(0.5f));
  const int stage = b.mat(M(0.35f, 0.24f, 0.16f)
                              .noise(0.06f, 0.5f, 0.05f, 0.05f)
                              .tiles(2.0f, 0.12f, 0.003f, 0.2f, 0.14f, 0.1f, 0.05f)
                              .ir(0.4f));
  const int pit = b.mat(M(0.30f, 0.30f, 0.30f).noise(0.05f, 0.3f).ir(0.4f));
  const int wall = b.mat(M(0.82f, 0.80f, 0.75f).noise(0.02f, 0.8f, 0.02f, 0.04f).ir(0.7f));
  const int ceiling = b.mat(M(0.90f, 0.90f, 0.90f).noise(0.01f, 0.5f).ir(0.7f));
  const int nosing = b.mat(M(0.85f, 0.75f, 0.15f).noise(0.02f, 0.2f).ir(0.6f));
  const int bin = b.mat(M(0.25f, 0.40f, 0.30f).noise(0.03f, 0.2f).ir(0.4f));
  const int metal = b.mat(M(0.25f, 0.25f, 0.27f).noise(0.02f, 0.2f).ir(0.25f).spec(0.4f));
  const int seat = b.mat(M(0.55f, 0.20f, 0.15f).noise(0.04f, 0.1f).ir(0.4f));
  const double x0 = -2.5, x1 = 1.2, y0 = -2.0, edge = 4.2;
  // Hall floor (level 0) around an open hatch of 0.6 x 0.6 m at x in [-0.95, -0.35], y in
  // [2.0, 2.6].
  const double hx0 = -0.95, hx1 = -0.35, hy0 = 2.0, hy1 = 2.6, depth = 0.9;
  b.ground(x0, x1, y0, hy0, 0.0, floor, 0);
  b.ground(x0, x1, hy1, edge - 0.05, 0.0, floor, 0);
  b.ground(x0, hx0, hy0, hy1, 0.0, floor, 0);
  b.ground(hx1, x1, hy0, hy1, 0.0, floor, 0);
  b.ground(hx0, hx1, hy0, hy1, -depth, pit, 1);
  for (double x : {hx0, hx1}) b.wall(x, hy0, x, hy1, -depth, 0.0, pit);
  for (double y : {hy0, hy1}) b.wall(hx0, y, hx1, y, -depth, 0.0, pit);
  // The hall floor ends on the right at the edge of a sunken stage area 0.45 m lower.
  b.ground(x1, 4.0, y0, 12.0, -0.45, stage, 2);
  b.wall(x1, y0, x1, edge, -0.45, 0.0, floor);
  b.wall(x1, edge, x1, 12.0, -0.17 * 8, -0.45, wall);  // the stairwell's side below the stage
  // Stairs down across the whole hall (8 risers of 0.17 m, 0.28 m treads, yellow nosings).
  const double riser = 0.17, tread = 0.28;
  const int steps = 8;
  const double low = -riser * steps;
  for (int k = 1; k <= steps; ++k) {
    b.ground_box({x0, edge + tread * (k - 1), low - 0.05}, {x1, edge + tread * k, -riser * k},
                 floor, 10 + k);
    b.ground(x0, x1, edge + tread * k - 0.05, edge + tread * k, -riser * k + 0.001, nosing, 10 + k);
  }
  b.ground(x0, x1, edge - 0.05, edge, 0.001, nosing,
           0);  // the top edge's nosing, on the hall floor
  b.ground(x0, x1, edge + tread * steps, 12.0, low, floor, 30);
  b.room(x0, 4.0, y0, 12.0, low, 3.4, wall, ceiling);
  // Clutter: a waste bin and a chair on the hall floor.
  b.cylinder(0.75, 1.2, 0.2, 0.0, 0.65, bin);
  for (double x : {-1.9, -1.5})
    for (double y : {3.0, 3.4}) b.cylinder(x, y, 0.015, 0.0, 0.45, metal);
  b.box({-1.95, 2.95, 0.45}, {-1.45, 3.45, 0.48}, seat);
  b.box({-1.95, 3.42, 0.48}, {-1.45, 3.45, 0.9}, seat);
  b.light(0.0, 0.0, 3.3, 1.4f);
  b.light(0.0, 4.0, 3.3, 1.4f);
  b.light(0.0, 8.0, 3.3, 1.6f);
}

// Issue 11's sunlit street: a pavement between a raised grass verge (0.12 m above it, not
// walkable: a step up onto soft ground) on the left and a kerb down to a road with parked cars on
// the right. The verge runs beside the whole walk, so the wearer always sees it from 2 m to beyond
// 10 m ahead: the case where passive stereo's height noise at range meets the grower's height test.
void verge_street(Scene& s) {
  s.outdoor = true;
  s.camera_height = 1.60;
  s.pitch_deg = 15.0;
  s.pitch_var_deg = 3.0;
  s.yaw_deg = -1.5;
  s.start = {0.0, 0.0};
  s.walk_length = 6.0;
  s.ambient = 0.40f;
  s.ambient_color = {0.92f, 0.96f, 1.06f};
  s.light_color = {1.0f, 0.97f, 0.90f};
  s.sun = 0.80f;
  s.sun_dir = Eigen::Vector3d(-0.35, 0.40, 0.85).normalized();
  s.ir_ambient = 1.5f;
  Builder b(s);
  const int paving = b.mat(M(0.63f, 0.62f, 0.59f)
                               .noise(0.04f, 1.0f, 0.05f, 0.12f, 0.08f, 0.008f)
                               .tiles(0.6f, 0.3f, 0.006f, 0.47f, 0.46f, 0.43f, 0.05f)
                               .grain(kPavementGrain, 0.04f, 3)
                               .ir(0.5f));
  const int granite = b.mat(M(0.55f, 0.55f, 0.56f).noise(0.03f, 0.5f, 0.10f, 0.02f).ir(0.5f));
  const int asphalt = b.mat(M(0.35f, 0.35f, 0.36f)
                                .noise(0.06f, 2.0f, 0.05f, 0.3f, 0.15f, 0.01f)
                                .grain(kPavementGrain, 0.04f, 3)
                                .ir(0.25f));
  const int paint = b.mat(M(0.90f, 0.90f, 0.87f).noise(0.04f, 0.5f, 0.06f, 0.01f).ir(0.8f));
  const int grass = b.mat(M(0.34f, 0.50f, 0.20f)
                              .noise(0.12f, 0.5f, 0.15f, 0.05f, 0.25f, 0.008f)
                              .chroma(0.08f, 0.4f)
                              .ir(0.6f));
  const int hedge =
      b.mat(M(0.16f, 0.30f, 0.12f).noise(0.2f, 0.3f, 0.2f, 0.05f).chroma(0.1f, 0.2f).ir(0.6f));
  const int bark = b.mat(M(0.30f, 0.22f, 0.15f).noise(0.15f, 0.1f, 0.1f, 0.02f).ir(0.4f));
  const int leaves =
      b.mat(M(0.20f, 0.38f, 0.15f).noise(0.2f, 0.3f, 0.2f, 0.05f).chroma(0.1f, 0.2f).ir(0.6f));
  const int steel = b.mat(M(0.45f, 0.47f, 0.50f).noise(0.03f, 0.2f).ir(0.4f).spec(0.5f));
  const int car_blue = b.mat(M(0.15f, 0.25f, 0.55f).noise(0.02f, 0.5f).ir(0.5f).spec(0.4f));
  const int car_white = b.mat(M(0.85f, 0.85f, 0.83f).noise(0.02f, 0.5f).ir(0.6f).spec(0.4f));
  const int glass = b.mat(M(0.20f, 0.24f, 0.28f).noise(0.02f, 0.5f).ir(0.15f).spec(0.6f));
  const int tyre = b.mat(M(0.06f, 0.06f, 0.06f).noise(0.03f, 0.1f).ir(0.05f));
  const int house = b.mat(M(0.80f, 0.74f, 0.64f)
                              .noise(0.05f, 2.0f)
                              .tiles(1.5f, 1.2f, 0.3f, 0.3f, 0.35f, 0.45f, 0.0f)
                              .ir(0.5f));
  const double y0 = -5.0, y1 = 90.0, verge = 0.12, kerb = -0.12;
  b.ground(-1.2, 1.3, y0, y1, 0.0, paving, 0);                   // pavement
  b.ground_box({-3.7, y0, -0.05}, {-1.2, y1, verge}, grass, 1);  // raised verge, not walkable
  b.ground_box({1.3, y0, kerb}, {1.45, y1, 0.0}, granite, 0);    // kerb (its top is walkable)
  b.ground(1.45, 8.5, y0, y1, kerb, asphalt, 2);                 // road, a kerb below
  for (double y = 1.0; y < y1; y += 6.0) b.ground(4.9, 5.02, y, y + 3.0, kerb + 0.002, paint, 2);
  b.wall(-3.7, y0, -3.7, y1, verge, 1.1, hedge);  // garden hedges behind it
  b.wall(-6.0, y0, -6.0, y1, 0.0, 7.0, house);
  b.wall(12.0, y0, 12.0, y1, 0.0, 7.0, house);
  for (double y = 9.0; y < 80.0; y += 12.0) {  // trees on the verge
    b.cylinder(-2.6, y, 0.15, verge, 2.7, bark);
    b.sphere(-2.6, y, 3.6, 1.3, leaves, false);
  }
  for (double y = 4.0; y < 85.0; y += 16.0) b.cylinder(1.15, y, 0.07, 0.0, 4.5, steel);
  // Cars parked at the kerb (body, cabin, wheels).
  int k = 0;
  for (double y = 6.0; y < 60.0; y += 6.5, ++k) {
    const int body = k % 2 == 0 ? car_blue : car_white;
    b.box({1.75, y, kerb + 0.28}, {3.5, y + 4.3, kerb + 0.95}, body);
    b.box({1.85, y + 1.0, kerb + 0.95}, {3.4, y + 3.2, kerb + 1.45}, glass);
    for (double wy : {y + 0.6, y + 3.6})
      for (double x : {1.75, 3.25})
        b.box({x, wy - 0.32, kerb}, {x + 0.25, wy + 0.32, kerb + 0.28}, tyre);
  }
}

}  // namespace

std::vector<std::string> scene_names() {
  return {"office",        "corridor",      "school_road",  "playground",
          "dropoff",       "steps",         "open_field",   "hazard_room",
          "hazard_street", "hazard_stairs", "verge_street", "hazard_signs"};
}

bool build_scene(const std::string& name, Scene& scene) {
  scene = Scene{};
  scene.name = name;
  if (name == "office")
    office(scene);
  else if (name == "corridor")
    corridor(scene);
  else if (name == "school_road")
    school_road(scene);
  else if (name == "playground")
    playground(scene);
  else if (name == "dropoff")
    dropoff(scene);
  else if (name == "steps")
    steps_scene(scene);
  else if (name == "open_field")
    open_field(scene);
  else if (name == "hazard_room")
    hazard_room(scene);
  else if (name == "hazard_street")
    hazard_street(scene);
  else if (name == "hazard_stairs")
    hazard_stairs(scene);
  else if (name == "verge_street")
    verge_street(scene);
  else if (name == "hazard_signs")
    hazard_signs(scene);
  else
    return false;
  return true;
}

}  // namespace trav::sim
