color:
  width: 640
  height: 480
  fx: 517.3
  fy: 516.5
  cx: 318.6
  cy: 255.3
  k1: 0.2624
  k2: -0.9531
  p1: -0.0054
  p2: 0.0026
  k3: 1.1633
depth:
  scale: 0.001
  registered_to_color: false
  width: 640
  height: 480
  fx: 575.0
  fy: 575.0
  cx: 319.5
  cy: 239.5
  T_color_depth: [1, 0, 0, -0.025, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
  range_m: [0.4, 4.0]
stereo:
  baseline: 0.07
  width: 640
  height: 480
  fx: 575.0
  fy: 575.0
  cx: 319.5
  cy: 239.5
  T_color_left: [1, 0, 0, -0.025, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
  left: { width: 640, height: 480, fx: 575, fy: 575, cx: 319.5, cy: 239.5 }
  right: { width: 640, height: 480, fx: 575, fy: 575, cx: 319.5, cy: 239.5 }
  R_right_left: [1, 0, 0, 0, 1, 0, 0, 0, 1]
  t_right_left: [-0.07, 0, 0]
imu: { R_camera_imu: [-1, 0, 0, 0, -1, 0, 0, 0, 1] }
rig: { camera_height: 1.2 }
