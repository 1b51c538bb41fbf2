%YAML:1.0
preset: outdoor
mode: stereo
ransac:
  iterations: 40
  seed: 7
  use_previous_plane: true
stereo:
  preset: passive
  min_disparity: 0
  num_disparities: 64
pipeline:
  stereo_disparity_sigma_px: 0.25
  matcher: elas
sonify: { sectors: 5, max_length_m: 5.0 }
