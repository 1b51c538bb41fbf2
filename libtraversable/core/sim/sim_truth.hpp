#pragma once
// Ground-truth virtual scan of the simulator (docs/simulator.md, "Ground-truth scan"): per bearing
// bin the nearest body surface, overhang and drop-off edge, computed from the noise-free analytic
// geometry of the scene (not from any rendered image).
//
// Frame of a scan (DESIGN.md, "Contracts for what comes after the ground"): origin at the point on
// the ground below the camera, y = the horizontal projection of the optical axis, x = right,
// heights above the level-0 ground under the camera (g), h = camera height above it.
//  - body: exact. Every primitive is cut to the slab g + 0.15 <= z <= g + h + 0.3 (a box or a
//    rectangle becomes a convex polygon in the horizontal plane, a cylinder or a sphere a disc),
//    the polygon is clipped to the bin's wedge and its distance from the origin taken; a disc's
//    nearest point in a wedge is its near point when the disc's centre bearing is inside the wedge,
//    else the nearest intersection with one of the two boundary rays. Nothing is sampled, so no
//    object is thin enough to fall between samples.
//  - head: the overhang region of every primitive whose bottom is at least 0.5 m above g (its
//    footprint minus every point within 0.15 m of something below it that rises above g + 0.5),
//    sampled once per scene at 5 mm on its boundary and on a 1 cm grid inside; per frame the
//    nearest sample whose primitive reaches into g + h - 0.5 <= z <= g + h + 0.3, per bin.
//  - dropoff: the edges of the level-0 ground whose outside, 2 cm beyond, is lower than g - 0.10
//    (or has no surface), and that no wall or obstacle rising from the ground closes (within 2 cm);
//    found once per scene by probing every edge at 5 mm, kept as exact segments, clipped to each
//    bin's wedge per frame like the body polygons.
// Distances beyond d2 are VirtualScan::kNone; unknown is 0 everywhere (the truth knows every bin).
#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "sim/sim_scene.hpp"
#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/hazards.hpp"
#include "traversable/simulator.hpp"

namespace trav::sim {

// Margins of the definitions (DESIGN.md), metres.
constexpr double kBodyBottom = 0.15;  // body: surfaces from this above the ground ...
constexpr double kAboveHead = 0.3;    // ... to this above the camera (head: same top)
constexpr double kHeadBelow = 0.5;    // head: from this below the camera
constexpr double kCaneClear = 0.5;    // head: free space below it down to this above the ground
constexpr double kHeadDepth = 0.15;   // head: at least this far from what stands below it
constexpr double kDropMin = 0.10;     // dropoff: the ground falls away by more than this
constexpr double kEdgeProbe = 0.02;   // dropoff: probe this far outside an edge
constexpr double kHeadStep = 0.005;   // head: boundary sample spacing
constexpr double kHeadGrid = 0.01;    // head: interior grid spacing
constexpr double kEdgeStep = 0.005;   // dropoff: edge probe spacing

class TRAV_EXPORT TruthScanner {
 public:
  // Bins over the nominal horizontal FOV of `intrinsics` (trav::nominal_bearings): bin 0 starts at
  // its left edge, ceil(HFOV / bin_deg) bins (the last one may reach past the right edge).
  TruthScanner(const Scene& scene, const CameraIntrinsics& intrinsics, double bin_deg, double d2_m);

  // Fills `out` for the camera at `pose`. No allocation after the first call (the head samples and
  // drop-off edges are rebuilt only when the ground height under the camera changes).
  void compute(const SimPose& pose, VirtualScan& out);

  // Height of the level-0 ground under (x, y), the highest one there; 0 where there is none.
  double ground_height(double x, double y) const;

  int bins() const { return n_; }
  float from_deg() const { return from_deg_; }

  // Counts of the precomputed hazard geometry (for tests and docs).
  std::size_t head_samples() const { return head_.size(); }
  std::size_t dropoff_segments() const { return drops_.size(); }

 private:
  struct HeadSample {
    Eigen::Vector2d xy;
    float zlo, zhi;  // the primitive's vertical extent there
  };
  struct HeadGroup {  // the samples of one overhanging primitive
    std::size_t begin = 0, end = 0;
    Eigen::Vector2d lo, hi;  // horizontal bounding box
  };
  struct Segment {
    Eigen::Vector2d a, b;
  };

  void build_hazards(double g);

  const Scene& scene_;
  int n_ = 0;
  float from_deg_ = 0.f;
  float bin_deg_ = 0.f;
  double d2_ = 10.0;
  std::vector<double> edge_sin_,
      edge_cos_;  // bearing of bin edge k = from + k * bin, k in [0, n]
  double cached_g_ = 0.0;
  bool built_ = false;
  std::vector<HeadSample> head_;
  std::vector<HeadGroup> groups_;
  std::vector<Segment> drops_;
};

}  // namespace trav::sim
