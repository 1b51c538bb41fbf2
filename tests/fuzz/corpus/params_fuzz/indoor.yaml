%YAML:1.0
preset: indoor
mode: dual
grow: { blur_ksize: 5, canny_low: 40.0 }
