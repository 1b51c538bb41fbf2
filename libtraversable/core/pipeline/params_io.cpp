#include <cmath>
#include <cstdint>
#include <fstream>
#include <set>
#include <sstream>
#include <vector>

#include <opencv2/core/persistence.hpp>

#include "io/yaml_guard.hpp"
#include "traversable/errors.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/vdisparity_ground.hpp"

namespace trav {
namespace {

// One configurable field: its YAML name and where it lives. The table below is the single list of
// what params.yaml may contain; loading and saving both walk it, so they cannot drift apart.
struct Field {
  enum class Type { Float, Double, Int, Bool, U64, Enum };
  const char* name;
  Type type;
  void* ptr;
  // Enum only: text -> value (false for unknown text), value -> text, and the accepted texts.
  bool (*parse)(const std::string&, void*) = nullptr;
  const char* (*print)(const void*) = nullptr;
  const char* choices = nullptr;
};

// An enum setting keeps its text form in params.yaml (to_string / from_string of its type).
template <typename E>
Field enum_field(const char* name, E* ptr, const char* choices) {
  Field f{name, Field::Type::Enum, ptr};
  f.parse = [](const std::string& text, void* p) { return from_string(text, *static_cast<E*>(p)); };
  f.print = [](const void* p) { return to_string(*static_cast<const E*>(p)); };
  f.choices = choices;
  return f;
}
struct Section {
  const char* name;
  std::vector<Field> fields;
};

using T = Field::Type;

// One function per section (in file order); sections() lists them all.
Section attitude_section(Pipeline::Params& p) {
  auto& a = p.attitude;
  return {"attitude",
          {{"max_imu_age_s", T::Double, &a.max_imu_age_s},
           {"accel_norm_tolerance", T::Float, &a.accel_norm_tolerance},
           {"use_gyro", T::Bool, &a.use_gyro},
           {"complementary_tau_s", T::Float, &a.complementary_tau_s},
           {"max_gyro_only_s", T::Double, &a.max_gyro_only_s},
           {"future_tolerance_s", T::Double, &a.future_tolerance_s},
           {"gyro_bias_tau_s", T::Float, &a.gyro_bias_tau_s}}};
}

Section transform_section(Pipeline::Params& p) {
  auto& w = p.transform;
  return {"transform",
          {{"min_depth_m", T::Float, &w.min_depth_m},
           {"max_depth_m", T::Float, &w.max_depth_m},
           {"num_threads", T::Int, &w.num_threads}}};
}

Section ransac_section(Pipeline::Params& p) {
  auto& r = p.ransac;
  return {"ransac",
          {{"inlier_threshold_m", T::Float, &r.inlier_threshold_m},
           {"max_inclination_deg", T::Float, &r.max_inclination_deg},
           {"candidate_band_m", T::Float, &r.candidate_band_m},
           {"iterations", T::Int, &r.iterations},
           {"subsample_step", T::Int, &r.subsample_step},
           {"min_candidates", T::Int, &r.min_candidates},
           {"min_inlier_fraction", T::Float, &r.min_inlier_fraction},
           {"min_inliers", T::Int, &r.min_inliers},
           {"seed", T::U64, &r.seed},
           {"use_previous_plane", T::Bool, &r.use_previous_plane},
           {"sample_inclination_margin_deg", T::Float, &r.sample_inclination_margin_deg},
           {"refit_iterations", T::Int, &r.refit_iterations},
           {"num_threads", T::Int, &r.num_threads}}};
}

Section grow_section(Pipeline::Params& p) {
  auto& g = p.grow;
  return {"grow",
          {{"hue_loose_deg", T::Float, &g.hue_loose_deg},
           {"hue_strict_deg", T::Float, &g.hue_strict_deg},
           {"saturation_gate", T::Float, &g.saturation_gate},
           {"value_min", T::Float, &g.value_min},
           {"grey_loose", T::Float, &g.grey_loose},
           {"grey_strict", T::Float, &g.grey_strict},
           {"canny_low", T::Double, &g.canny_low},
           {"canny_high", T::Double, &g.canny_high},
           {"ground_height_tol_m", T::Float, &g.ground_height_tol_m},
           {"max_height_step_m", T::Float, &g.max_height_step_m},
           {"max_depth_step_ratio", T::Float, &g.max_depth_step_ratio},
           {"max_range_m", T::Float, &g.max_range_m},
           {"blur_ksize", T::Int, &g.blur_ksize},
           {"num_threads", T::Int, &g.num_threads},
           {"seed_model_min_fraction", T::Float, &g.seed_model_min_fraction},
           {"no_depth_min_range_m", T::Float, &g.no_depth_min_range_m},
           {"shadow_run_px", T::Int, &g.shadow_run_px},
           {"soft_edge_value", T::Float, &g.soft_edge_value},
           {"soft_edge_span_px", T::Int, &g.soft_edge_span_px},
           {"colour_only_barrier_margin", T::Bool, &g.colour_only_barrier_margin},
           {"head_clearance_m", T::Float, &g.head_clearance_m},
           {"overhang_min_height_m", T::Float, &g.overhang_min_height_m},
           {"overhang_min_points", T::Int, &g.overhang_min_points}}};
}

Section walls_section(Pipeline::Params& p) {
  return {"walls",
          {{"max_planes", T::Int, &p.walls.max_planes},
           {"min_height_m", T::Float, &p.walls.min_height_m},
           {"max_height_m", T::Float, &p.walls.max_height_m},
           {"min_vertical_extent_m", T::Float, &p.walls.min_vertical_extent_m},
           {"min_cell_points", T::Int, &p.walls.min_cell_points},
           {"sample_step", T::Int, &p.walls.sample_step},
           {"line_tolerance_m", T::Float, &p.walls.line_tolerance_m},
           {"min_length_m", T::Float, &p.walls.min_length_m},
           {"max_gap_m", T::Float, &p.walls.max_gap_m},
           {"max_thickness_m", T::Float, &p.walls.max_thickness_m},
           {"max_beside_fraction", T::Float, &p.walls.max_beside_fraction},
           {"ransac_iterations", T::Int, &p.walls.ransac_iterations},
           {"end_margin_m", T::Float, &p.walls.end_margin_m},
           {"probe_distance_m", T::Float, &p.walls.probe_distance_m},
           {"max_range_m", T::Float, &p.walls.max_range_m},
           {"range_margin", T::Float, &p.walls.range_margin},
           {"min_recession", T::Float, &p.walls.min_recession},
           {"max_seen_through", T::Float, &p.walls.max_seen_through}}};
}

Section sonify_section(Pipeline::Params& p) {
  auto& s = p.sonify;
  return {"sonify",
          {{"sectors", T::Int, &s.sectors},
           {"max_length_m", T::Float, &s.max_length_m},
           {"max_width_m", T::Float, &s.max_width_m},
           {"range_bin_m", T::Float, &s.range_bin_m},
           {"max_gap_m", T::Float, &s.max_gap_m},
           {"gain_min", T::Float, &s.gain_min},
           {"gain_gamma", T::Float, &s.gain_gamma},
           {"pitch_min_hz", T::Float, &s.pitch_min_hz},
           {"pitch_octaves", T::Float, &s.pitch_octaves},
           {"min_observed_fraction", T::Float, &s.min_observed_fraction},
           {"smoothing_alpha", T::Float, &s.smoothing_alpha},
           {"hysteresis_m", T::Float, &s.hysteresis_m},
           {"unknown_after_frames", T::Int, &s.unknown_after_frames},
           {"max_range_m", T::Float, &s.max_range_m},
           {"angle_bin_deg", T::Float, &s.angle_bin_deg},
           {"sample_step", T::Int, &s.sample_step},
           {"min_bin_fraction", T::Float, &s.min_bin_fraction},
           {"width_hysteresis_m", T::Float, &s.width_hysteresis_m},
           {"max_unknown_scan_fraction", T::Float, &s.max_unknown_scan_fraction},
           {"scan_caps_length", T::Bool, &s.scan_caps_length}}};
}

Section obstacles_section(Pipeline::Params& p) {
  auto& o = p.obstacles;
  return {"obstacles",
          {{"bin_deg", T::Float, &o.bin_deg},
           {"range_bin_m", T::Float, &o.range_bin_m},
           {"max_range_m", T::Float, &o.max_range_m},
           {"sample_step", T::Int, &o.sample_step},
           {"body_min_height_m", T::Float, &o.body_min_height_m},
           {"body_above_camera_m", T::Float, &o.body_above_camera_m},
           {"head_below_camera_m", T::Float, &o.head_below_camera_m},
           {"head_free_below_m", T::Float, &o.head_free_below_m},
           {"head_min_depth_m", T::Float, &o.head_min_depth_m},
           {"dropoff_depth_m", T::Float, &o.dropoff_depth_m},
           {"ground_tol_m", T::Float, &o.ground_tol_m},
           {"noise_sigmas", T::Float, &o.noise_sigmas},
           {"depth_noise_a_m", T::Float, &o.depth_noise_a_m},
           {"depth_noise_b_per_m", T::Float, &o.depth_noise_b_per_m},
           {"min_points", T::Int, &o.min_points},
           {"min_points_at_1m", T::Float, &o.min_points_at_1m},
           {"min_body_fraction", T::Float, &o.min_body_fraction},
           {"merge_gap_m", T::Float, &o.merge_gap_m},
           {"min_coverage", T::Float, &o.min_coverage},
           {"max_unobserved_m", T::Float, &o.max_unobserved_m},
           {"min_expected", T::Int, &o.min_expected},
           {"ground_end_gap_m", T::Float, &o.ground_end_gap_m},
           {"ground_end_max_coverage", T::Float, &o.ground_end_max_coverage},
           {"near_quantile", T::Float, &o.near_quantile},
           {"range_margin", T::Float, &o.range_margin},
           {"dropoff_merge_m", T::Float, &o.dropoff_merge_m},
           {"track_gate_deg", T::Float, &o.track_gate_deg},
           {"track_gate_m", T::Float, &o.track_gate_m},
           {"memory_frames", T::Int, &o.memory_frames},
           {"memory_seen_far_m", T::Float, &o.memory_seen_far_m},
           {"memory_margin_m", T::Float, &o.memory_margin_m},
           {"write_barrier", T::Bool, &o.write_barrier},
           {"edge_min_points", T::Int, &o.edge_min_points},
           {"edge_spill_samples", T::Float, &o.edge_spill_samples},
           {"edge_doubt_samples", T::Float, &o.edge_doubt_samples},
           {"blind_memory_frames", T::Int, &o.blind_memory_frames},
           {"blind_memory_min_seen", T::Int, &o.blind_memory_min_seen},
           {"walk_frames_per_m", T::Float, &o.walk_frames_per_m},
           {"moved_memory_frames", T::Int, &o.moved_memory_frames},
           {"moved_drift_m", T::Float, &o.moved_drift_m},
           {"fused_sensor_block_px", T::Int, &o.fused_sensor_block_px},
           {"fused_min_sensor_fraction", T::Float, &o.fused_min_sensor_fraction},
           {"fused_weak_support_factor", T::Float, &o.fused_weak_support_factor},
           {"head_unseen_max_fraction", T::Float, &o.head_unseen_max_fraction},
           {"cut_margin_m", T::Float, &o.cut_margin_m},
           {"cut_face_min_m", T::Float, &o.cut_face_min_m},
           {"cut_face_lean_m", T::Float, &o.cut_face_lean_m},
           {"cut_face_max_margin_m", T::Float, &o.cut_face_max_margin_m},
           {"cut_recede_frames", T::Int, &o.cut_recede_frames},
           {"recede_clearance_m", T::Float, &o.recede_clearance_m},
           {"dropoff_beyond_body", T::Bool, &o.dropoff_beyond_body},
           {"barrier_max_bottom_m", T::Float, &o.barrier_max_bottom_m},
           {"barrier_support_factor", T::Float, &o.barrier_support_factor},
           {"use_planes", T::Bool, &o.use_planes},
           {"plane_max_rms_m", T::Float, &o.plane_max_rms_m}}};
}

Section odometry_section(Pipeline::Params& p) {
  DepthOdometry::Params& d = p.odometry;
  return {"odometry",
          {{"enabled", T::Bool, &d.enabled},
           {"sample_step", T::Int, &d.sample_step},
           {"iterations", T::Int, &d.iterations},
           {"max_range_m", T::Float, &d.max_range_m},
           {"huber_m", T::Float, &d.huber_m},
           {"pair_gate_m", T::Float, &d.pair_gate_m},
           {"max_step_m", T::Float, &d.max_step_m},
           {"min_pairs", T::Int, &d.min_pairs},
           {"max_horizontal_sigma_m", T::Float, &d.max_horizontal_sigma_m},
           {"max_rms_m", T::Float, &d.max_rms_m}}};
}

Section doors_section(Pipeline::Params& p) {
  return {"doors",
          {{"enabled", T::Bool, &p.detect_doors},
           {"plane_sample_step", T::Int, &p.planes.sample_step},
           {"plane_grow_angle_deg", T::Float, &p.planes.grow_angle_deg},
           {"plane_min_samples", T::Int, &p.planes.min_samples},
           {"plane_merge_dist_m", T::Float, &p.planes.merge_dist_m},
           {"min_width_m", T::Float, &p.doors.min_width_m},
           {"max_width_m", T::Float, &p.doors.max_width_m},
           {"min_height_m", T::Float, &p.doors.min_height_m},
           {"max_height_m", T::Float, &p.doors.max_height_m},
           {"max_sill_m", T::Float, &p.doors.max_sill_m},
           {"min_open_depth_m", T::Float, &p.doors.min_open_depth_m},
           {"edge_threshold", T::Int, &p.doors.edge_threshold},
           {"closed_max_range_m", T::Float, &p.doors.closed_max_range_m},
           {"min_color_luma", T::Float, &p.doors.min_color_luma},
           {"max_color_noise", T::Float, &p.doors.max_color_noise},
           {"confirm_frames", T::Int, &p.doors.confirm_frames},
           {"hold_frames", T::Int, &p.doors.hold_frames}}};
}

Section announce_section(Pipeline::Params& p) {
  auto& a = p.announce;
  return {"announce",
          {enum_field("mode", &a.mode, "off, on_request, path or both"),
           {"path_distance_m", T::Float, &a.path_distance_m},
           {"path_sector_deg", T::Float, &a.path_sector_deg},
           {"repeat_s", T::Float, &a.repeat_s},
           {"min_interval_s", T::Float, &a.min_interval_s}}};
}

Section pipeline_section(Pipeline::Params& p) {
  return {"pipeline",
          {{"min_valid_depth_fraction", T::Float, &p.min_valid_depth_fraction},
           {"previous_plane_frames", T::Int, &p.previous_plane_frames},
           {"num_threads", T::Int, &p.num_threads},
           {"stereo_disparity_sigma_px", T::Float, &p.stereo_disparity_sigma_px},
           {"stereo_noise_window_px", T::Int, &p.stereo_noise_window_px},
           {"stereo_noise_gain", T::Float, &p.stereo_noise_gain},
           {"stereo_offplane_cell_px", T::Int, &p.stereo_offplane_cell_px},
           {"stereo_offplane_height_m", T::Float, &p.stereo_offplane_height_m},
           {"stereo_offplane_sigmas", T::Float, &p.stereo_offplane_sigmas},
           {"stereo_offplane_support_px", T::Int, &p.stereo_offplane_support_px},
           {"stereo_offplane_depth_factor", T::Float, &p.stereo_offplane_depth_factor},
           {"stereo_shadow_clear_sigmas", T::Float, &p.stereo_shadow_clear_sigmas},
           {"stereo_shadow_clear_max_m", T::Float, &p.stereo_shadow_clear_max_m},
           {"stereo_far_head_clearance", T::Bool, &p.stereo_far_head_clearance},
           {"head_memory_frames", T::Int, &p.head_memory_frames},
           {"head_memory_min_seen", T::Int, &p.head_memory_min_seen},
           enum_field("matcher", &p.matcher, "elas or sgbm")}};
}

Section enhance_section(Pipeline::Params& p) {
  return {"enhance",
          {{"densify", T::Bool, &p.enhancer.densify},
           {"min_depth_m", T::Float, &p.enhancer.min_depth_m},
           {"max_depth_m", T::Float, &p.enhancer.max_depth_m},
           {"sensor_max_range_m", T::Float, &p.enhancer.sensor_max_range_m},
           {"min_density", T::Float, &p.enhancer.min_density},
           {"max_clipped_fraction", T::Float, &p.enhancer.max_clipped_fraction},
           {"num_threads", T::Int, &p.enhancer.num_threads}}};
}

Section stereo_section(Pipeline::Params& p) {
  return {"stereo",
          {{"min_disparity", T::Int, &p.stereo.min_disparity},
           {"num_disparities", T::Int, &p.stereo.num_disparities},
           {"num_threads", T::Int, &p.stereo.num_threads},
           enum_field("preset", &p.stereo.preset, "active_ir or passive"),
           enum_field("sgbm_mode", &p.stereo.sgbm_mode, "3way, sgbm or hh"),
           {"block_size", T::Int, &p.stereo.block_size}}};
}

Section ground_section(Pipeline::Params& p) {
  auto& v = p.vdisparity;
  return {"ground",
          {enum_field("method", &p.ground_method, "ransac, vdisparity or cross-check"),
           {"check_max_angle_deg", T::Float, &p.ground_check_max_angle_deg},
           {"check_max_height_m", T::Float, &p.ground_check_max_height_m},
           {"max_disparity", T::Int, &v.max_disparity},
           enum_field("roll_compensation", &v.roll_compensation, "exact or rotate"),
           enum_field("fit", &v.fit, "ransac or hough"),
           enum_field("no_roll", &v.no_roll, "estimate, widen or refuse"),
           {"max_uncompensated_roll_deg", T::Float, &v.max_uncompensated_roll_deg},
           {"max_roll_deg", T::Float, &v.max_roll_deg},
           {"min_row_support", T::Int, &v.min_row_support},
           {"min_row_fraction", T::Float, &v.min_row_fraction},
           {"inlier_tol_px", T::Float, &v.inlier_tol_px},
           {"inlier_height_tol_m", T::Float, &v.inlier_height_tol_m},
           {"mask_tol_px", T::Float, &v.mask_tol_px},
           {"mask_height_tol_m", T::Float, &v.mask_height_tol_m},
           {"max_pitch_error_deg", T::Float, &v.max_pitch_error_deg},
           {"ransac_iterations", T::Int, &v.ransac_iterations},
           {"seed", T::U64, &v.seed},
           {"min_inlier_rows", T::Int, &v.min_inlier_rows},
           {"min_pitch_deg", T::Float, &v.min_pitch_deg},
           {"max_pitch_deg", T::Float, &v.max_pitch_deg},
           {"min_height_m", T::Float, &v.min_height_m},
           {"max_height_m", T::Float, &v.max_height_m},
           {"piecewise", T::Bool, &v.piecewise},
           {"min_slope_change_deg", T::Float, &v.min_slope_change_deg},
           {"max_slope_change_deg", T::Float, &v.max_slope_change_deg},
           {"num_threads", T::Int, &v.num_threads}}};
}

std::vector<Section> sections(Pipeline::Params& p) {
  return {attitude_section(p), transform_section(p), ransac_section(p),   ground_section(p),
          grow_section(p),     walls_section(p),     sonify_section(p),   obstacles_section(p),
          odometry_section(p), doors_section(p),     announce_section(p), pipeline_section(p),
          enhance_section(p),  stereo_section(p)};
}

const char* type_name(T t) {
  switch (t) {
    case T::Float:
    case T::Double:
      return "a number";
    case T::Int:
      return "an integer";
    case T::Bool:
      return "0/1 or true/false";
    case T::U64:
      return "a non-negative integer";
    case T::Enum:
      return "a name";
  }
  return "?";
}

// Reads one field; returns an empty string on success, else the problem.
std::string read_field(const cv::FileNode& node, const Field& f) {
  switch (f.type) {
    case T::Float:
    case T::Double: {
      if (!node.isReal() && !node.isInt()) return std::string("must be ") + type_name(f.type);
      const double v = node.real();
      if (!std::isfinite(v)) return "must be finite";
      if (f.type == T::Float)
        *static_cast<float*>(f.ptr) = static_cast<float>(v);
      else
        *static_cast<double*>(f.ptr) = v;
      return {};
    }
    case T::Int: {
      if (!node.isInt()) return std::string("must be ") + type_name(f.type);
      *static_cast<int*>(f.ptr) = static_cast<int>(node);
      return {};
    }
    case T::U64: {
      if (!node.isInt() || static_cast<int>(node) < 0)
        return std::string("must be ") + type_name(f.type);
      *static_cast<std::uint64_t*>(f.ptr) = static_cast<std::uint64_t>(static_cast<int>(node));
      return {};
    }
    case T::Enum: {
      if (!node.isString() || !f.parse(static_cast<std::string>(node), f.ptr))
        return std::string("must be ") + f.choices;
      return {};
    }
    case T::Bool: {
      if (node.isInt()) {
        const int v = static_cast<int>(node);
        if (v != 0 && v != 1) return "must be 0 or 1";
        *static_cast<bool*>(f.ptr) = v == 1;
        return {};
      }
      if (node.isString()) {
        const std::string v = static_cast<std::string>(node);
        if (v == "true" || v == "false") {
          *static_cast<bool*>(f.ptr) = v == "true";
          return {};
        }
      }
      return std::string("must be ") + type_name(f.type);
    }
  }
  return "unsupported type";
}

std::string describe_node(const cv::FileNode& n) {
  if (n.isString()) return "\"" + static_cast<std::string>(n) + "\"";
  if (n.isInt()) return std::to_string(static_cast<int>(n));
  if (n.isReal()) {
    std::ostringstream os;
    os << n.real();
    return os.str();
  }
  if (n.isMap()) return "a map";
  if (n.isSeq()) return "a list";
  return "an empty value";
}

}  // namespace

Pipeline::Params load_pipeline_params(const std::string& path) {
  // The same guard as calib.yaml (io/yaml_guard.hpp says what it refuses and why): a regular file
  // of bounded size, read once, checked, then parsed from memory.
  const std::string text = io::read_yaml_file(path, "parameter file");
  const std::string guard = io::yaml_guard_problem(text);
  if (!guard.empty()) throw ConfigError(path + ": malformed YAML: " + guard);
  cv::FileStorage fs;
  try {
    // From memory OpenCV needs the directive to choose YAML; a file without it is accepted, as for
    // calib.yaml.
    const bool has_directive = text.compare(0, 5, "%YAML") == 0;
    fs.open(has_directive ? text : "%YAML:1.0\n" + text,
            cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    throw ConfigError(path + ": malformed YAML (" + e.err + ")");
  } catch (const std::exception& e) {
    throw ConfigError(path + ": malformed YAML: the parser failed (" + std::string(e.what()) + ")");
  }
  if (!fs.isOpened())
    throw ConfigError(path + ": not a readable OpenCV YAML file (does it start with %YAML:1.0?)");

  std::vector<std::string> problems;
  Pipeline::Params params;
  const cv::FileNode root = fs.root();
  // Found by tests/fuzz/params_fuzz.cpp: an empty file (or one of comments only) has no map at
  // the root, and FileNode::keys() then threw cv::Exception, ending trav-run as an internal error.
  if (!root.isMap()) {
    throw ConfigError(
        path + ": malformed YAML: expected a map of sections (preset, mode, ransac, ...), got " +
        (root.empty() || root.isNone() ? std::string("an empty document") : describe_node(root)));
  }
  const cv::FileNode preset = root["preset"];
  if (!preset.empty()) {
    const std::string name = preset.isString() ? static_cast<std::string>(preset) : std::string();
    if (name == "indoor")
      params = Pipeline::Params::indoor();
    else if (name == "outdoor")
      params = Pipeline::Params::outdoor();
    else
      problems.push_back("preset = " + describe_node(preset) + ": must be indoor or outdoor");
  }

  const cv::FileNode mode = root["mode"];
  if (!mode.empty()) {
    if (!mode.isString()) {
      problems.push_back("mode = " + describe_node(mode) +
                         ": must be structure, structure+densify, stereo or dual");
    } else {
      try {
        params.set_mode(static_cast<std::string>(mode));
      } catch (const ConfigError& e) {
        problems.push_back(e.what());
      }
    }
  }
  std::vector<Section> table = sections(params);
  std::set<std::string> known_sections{"preset", "mode"};
  for (const Section& s : table) known_sections.insert(s.name);
  for (const std::string& key : root.keys()) {
    if (known_sections.count(key) == 0) problems.push_back("unknown section '" + key + "'");
  }
  for (const Section& s : table) {
    const cv::FileNode node = root[s.name];
    if (node.empty()) continue;
    if (!node.isMap()) {
      problems.push_back(std::string(s.name) + " must be a map of parameters, got " +
                         describe_node(node));
      continue;
    }
    std::set<std::string> known;
    for (const Field& f : s.fields) known.insert(f.name);
    for (const std::string& key : node.keys()) {
      if (known.count(key) == 0)
        problems.push_back(std::string("unknown key ") + s.name + "." + key);
    }
    for (const Field& f : s.fields) {
      const cv::FileNode v = node[f.name];
      if (v.empty()) continue;
      const std::string why = read_field(v, f);
      if (!why.empty())
        problems.push_back(std::string(s.name) + "." + f.name + " = " + describe_node(v) + ": " +
                           why);
    }
  }
  // Then the ranges and cross-field rules of every section, with the same "section.key" labels: the
  // file gets all its problems in one error (a field that failed to parse above kept its default).
  const std::vector<std::string> rules = params.validate();
  problems.insert(problems.end(), rules.begin(), rules.end());
  throw_if_problems(path, problems);
  return params;
}

void save_pipeline_params(const Pipeline::Params& params, const std::string& path) {
  Pipeline::Params copy = params;
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    throw InputError(path + ": cannot write parameter file (" + e.err + ")");
  }
  if (!fs.isOpened()) throw InputError(path + ": cannot write parameter file");
  const char* mode = !copy.use_enhancer                                  ? "structure"
                     : copy.enhancer.mode == DepthEnhancer::Mode::Sensor ? "structure+densify"
                     : copy.enhancer.mode == DepthEnhancer::Mode::Stereo ? "stereo"
                                                                         : "dual";
  fs << "mode" << mode;
  for (const Section& s : sections(copy)) {
    fs << s.name << "{";
    for (const Field& f : s.fields) {
      fs << f.name;
      switch (f.type) {
        case T::Float:
          fs << static_cast<double>(*static_cast<float*>(f.ptr));
          break;
        case T::Double:
          fs << *static_cast<double*>(f.ptr);
          break;
        case T::Int:
          fs << *static_cast<int*>(f.ptr);
          break;
        case T::Bool:
          fs << (*static_cast<bool*>(f.ptr) ? 1 : 0);
          break;
        case T::U64:
          fs << static_cast<int>(*static_cast<std::uint64_t*>(f.ptr) & 0x7fffffffULL);
          break;
        case T::Enum:
          fs << f.print(f.ptr);
          break;
      }
    }
    fs << "}";
  }
}

}  // namespace trav
