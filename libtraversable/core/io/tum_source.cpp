#include "traversable/tum_source.hpp"

#include <cmath>
#include <filesystem>
#include <sstream>

#include "io/sequence.hpp"
#include "traversable/errors.hpp"

namespace trav {

namespace fs = std::filesystem;

std::vector<std::string> TumOptions::validate() const {
  std::vector<std::string> problems;
  io::check_options("TumOptions", max_association_dt_s, imu_window_s, problems);
  return problems;
}

struct TumSource::Impl {
  io::Sequence seq;
  std::vector<TumPose> groundtruth;
  std::size_t next = 0;
  std::size_t with_depth = 0;
};

TumSource::TumSource(const std::string& dir, const std::string& calib_override, TumOptions options,
                     LogSink* log)
    : impl_(std::make_unique<Impl>()) {
  throw_if_problems("TumSource", options.validate());
  std::error_code ec;
  if (!fs::exists(dir, ec)) throw InputError("TUM folder " + dir + " does not exist");
  if (!fs::is_directory(dir, ec)) throw InputError("TUM folder " + dir + " is not a folder");

  io::Sequence& s = impl_->seq;
  s.dir = dir;
  const std::string own_calib = (fs::path(dir) / "calib.yaml").string();
  if (!calib_override.empty()) {
    s.calib = io::load_override(calib_override);
  } else if (fs::exists(own_calib, ec)) {
    s.calib = load_calibration(own_calib);
  } else {
    throw ConfigError("TUM folder " + dir +
                      " has no calib.yaml; pass --calib tum-fr1|tum-fr2|tum-fr3 or a calib.yaml");
  }
  // Depth with depth.registered_to_color = 0 is in its own camera (depth.intrinsics) and is
  // registered to colour frame by frame (io::Sequence::read).

  // TUM lists as distributed end with '\n'; a last line without one is still a line.
  const io::ListRules rules;
  s.reference = io::Sequence::Reference::Color;
  s.ref = io::read_image_list((fs::path(dir) / "rgb.txt").string(), rules);
  s.depth = io::read_image_list((fs::path(dir) / "depth.txt").string(), rules);
  s.depth_of = io::associate(s.ref, s.depth, from_seconds(options.max_association_dt_s));
  for (int d : s.depth_of) impl_->with_depth += d >= 0 ? 1 : 0;

  const std::string accel = (fs::path(dir) / "accelerometer.txt").string();
  if (fs::exists(accel, ec)) {
    s.imu = io::read_imu_list(accel, /*allow_gyro=*/false, rules);
  } else {
    log_to(log, LogLevel::Info, "tum",
           dir + " has no accelerometer.txt: frames carry no IMU samples");
  }
  s.first_imu_window = from_seconds(options.imu_window_s);

  const std::string gt = (fs::path(dir) / "groundtruth.txt").string();
  if (fs::exists(gt, ec)) impl_->groundtruth = io::read_pose_list(gt, rules);
  if (options.read_ground_truth) s.scan_ground_truth();

  if (impl_->with_depth < s.ref.size()) {
    std::ostringstream os;
    os << dir << ": " << s.ref.size() - impl_->with_depth << " of " << s.ref.size()
       << " colour frames have no depth frame within " << options.max_association_dt_s << " s";
    log_to(log, LogLevel::Warn, "tum", os.str());
  }
}

TumSource::~TumSource() = default;

const Calibration& TumSource::calibration() const { return impl_->seq.calib; }
std::string TumSource::describe() const { return "tum:" + impl_->seq.dir; }
std::optional<std::size_t> TumSource::size() const { return impl_->seq.ref.size(); }
bool TumSource::has_ground_truth() const { return !impl_->seq.gt_files.empty(); }
const std::vector<TumPose>& TumSource::groundtruth() const { return impl_->groundtruth; }
std::size_t TumSource::associated_depth_count() const { return impl_->with_depth; }

bool TumSource::seek_stamp(Timestamp stamp) {
  const std::size_t i = io::first_at_or_after(impl_->seq.ref, stamp);
  return i < impl_->seq.ref.size() && seek(i);
}

bool TumSource::seek(std::size_t index) {
  if (index >= impl_->seq.ref.size()) return false;
  impl_->next = index;
  restart_stamp_check();
  return true;
}

FrameSetSource::Grab TumSource::do_grab(FrameSet& out) {
  if (impl_->next >= impl_->seq.ref.size()) return Grab::End;
  return impl_->seq.read(impl_->next++, out);
}

}  // namespace trav
