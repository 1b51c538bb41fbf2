%YAML:1.0
---
# Regression: an integral focal length beyond int32 must round-trip (written as 8.128496927445149e+18).
color: { width: 640, height: 480, fx: 8128496927445148672.0, fy: 525, cx: 319.5, cy: 239.5 }
depth: { scale: 0.001, registered_to_color: 1 }
imu: { R_camera_imu: [1, 0, 0, 0, 1, 0, 0, 0, 1] }
rig: { camera_height: 1.5 }
