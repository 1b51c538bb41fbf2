%YAML:1.0
color: { width: 640, height: 480, fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5 }
depth: { scale: 0.0002, registered_to_color: 1, fx: 1e400 }
rig: { camera_height: 1.50 }
