%YAML:1.0
color: { width: 640, height: 480, fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5 }
depth: { scale: 0.001, registered_to_color: 1 }
stereo: { baseline: 0.07, width: 640, height: 480, fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5,
          kind: passive }
rig: { camera_height: 1.5, environment: outdoor }
