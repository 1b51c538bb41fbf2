// Every frame of a simulator source, each with its own image buffers (the source reuses the
// buffers of the FrameSet it fills), and optionally the true pose of each.
#pragma once

#include <vector>

#include "traversable/simulator.hpp"

namespace trav::test {

inline std::vector<FrameSet> own_frames(SimSource& src, std::vector<SimPose>* poses = nullptr) {
  std::vector<FrameSet> frames;
  FrameSet f;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    FrameSet copy = f;
    for (cv::Mat* m :
         {&copy.color, &copy.depth, &copy.ir_left, &copy.ir_right, &copy.gt_mask, &copy.gt_depth})
      *m = m->clone();
    frames.push_back(std::move(copy));
    if (poses != nullptr) poses->push_back(src.pose_at(f.stamp));
  }
  return frames;
}

}  // namespace trav::test
