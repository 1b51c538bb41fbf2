#pragma once
// Private: what the TUM reader and the recording reader share — list-file parsing with exact
// stamps, stream association, IMU windows, per-frame image loading with per-frame errors.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "traversable/calibration.hpp"
#include "traversable/depth_registration.hpp"
#include "traversable/frame_set_source.hpp"
#include "traversable/log.hpp"
#include "traversable/tum_source.hpp"
#include "traversable/types.hpp"

namespace trav::io {

/// Largest stamp a list file may carry, s (year 2255 as Unix time): keeps stamp * 1e9 and stamp
/// differences inside int64 nanoseconds.
constexpr std::int64_t kMaxStampSeconds = 9'000'000'000;
/// Parses decimal seconds ("1305031102.175304", at most 9 fractional digits, no sign, no exponent,
/// at most kMaxStampSeconds) exactly into nanoseconds. Going through a double would lose ~100 ns at
/// Unix-epoch magnitudes.
bool parse_stamp(std::string_view text, Timestamp& out);
/// The library's one stamp formatter: "<seconds>.<digits>" with `digits` (1..9) fractional digits,
/// truncated (not rounded), with a leading '-' for t < 0. 9 digits (the recording format) is the
/// inverse of parse_stamp for t >= 0; 6 is the TUM form of live FrameSet::stamp_str. Writes into
/// `buf` (NUL-terminated, without allocating) and returns the length written.
std::size_t format_stamp(Timestamp t, char* buf, std::size_t size, int digits = 9);
std::string format_stamp(Timestamp t, int digits = 9);

/// One line of an image list ("timestamp filename").
struct ImageEntry {
  Timestamp stamp = 0;
  std::string stamp_str;  ///< exactly as in the file
  std::string file;       ///< relative to the sequence folder
  int line = 0;
};

/// How list files are read.
struct ListRules {
  /// Ignore a final line that has no '\n' (a recording cut off while appending it).
  bool ignore_unterminated_last_line = false;
};

/// Reads the whole file; throws InputError "<path>: cannot open (<reason>)".
std::string read_text_file(const std::string& path);

/// "timestamp filename" lines; '#' comments and blank lines skipped; stamps strictly increasing.
/// Throws InputError "<path>:<line>: <reason>".
std::vector<ImageEntry> read_image_list(const std::string& path, const ListRules& rules);
/// "timestamp ax ay az" lines, or also "... gx gy gz" when `allow_gyro`; stamps non-decreasing.
std::vector<ImuSample> read_imu_list(const std::string& path, bool allow_gyro,
                                     const ListRules& rules);
/// groundtruth.txt: "timestamp tx ty tz qx qy qz qw"; stamps strictly increasing.
std::vector<TumPose> read_pose_list(const std::string& path, const ListRules& rules);

/// For every reference stamp, the index of the entry of `other` with the nearest stamp if it is
/// within `max_dt` ns, else -1. `other` must be sorted by stamp.
std::vector<int> associate(const std::vector<ImageEntry>& reference,
                           const std::vector<ImageEntry>& other, Timestamp max_dt);

/// Index of the first entry with stamp >= t (entries.size() if none).
std::size_t first_at_or_after(const std::vector<ImageEntry>& entries, Timestamp t);

/// Median spacing of consecutive reference stamps, 0 for fewer than two.
Timestamp median_period(const std::vector<ImageEntry>& reference);

/// Resolves a calibration override: a preset name or a calib.yaml path.
Calibration load_override(const std::string& calib_override);

/// The frame list of one folder and how to turn an index into a FrameSet.
class Sequence {
 public:
  enum class Reference { Color, IrLeft };

  std::string dir;
  Calibration calib;
  Reference reference = Reference::Color;
  std::vector<ImageEntry> ref;  // reference stream (rgb.txt or ir_left.txt)
  std::vector<ImageEntry> depth, ir_left, ir_right;
  std::vector<int> depth_of, ir_left_of, ir_right_of;  // per reference frame, -1 = none
  std::vector<ImuSample> imu;
  Timestamp first_imu_window = 0;  // ns
  std::set<std::string> gt_files;  // names in gt/ ("<stamp>.png")
  bool has_gt_dir = false;

  /// Lists gt/ once (no per-frame stat calls).
  void scan_ground_truth();
  /// Fills `out` with frame `index` (< ref.size()); FrameError with out.error on a bad file.
  FrameSetSource::Grab read(std::size_t index, FrameSet& out);

 private:
  cv::Mat raw_depth_;  // uint16 buffer reused between frames
  // Depth recorded in its own camera (depth.registered_to_color = 0) is registered to colour here,
  // with the pipeline's z-buffered DepthRegistration; buffers reused between frames.
  std::unique_ptr<DepthRegistration> registration_;
  DepthRegistration::Workspace reg_ws_;
  DepthRegistration::Result reg_out_;
  cv::Mat depth_m_;
  std::string read_image(const std::string& file, int flags, int type, int width, int height,
                         const char* what, cv::Mat& out);
};

/// "TumOptions::field = value: must be ..." problems of the shared options.
void check_options(const char* type, double max_dt, double imu_window,
                   std::vector<std::string>& problems);

}  // namespace trav::io
