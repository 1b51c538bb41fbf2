%YAML:1.0
color: { : 1 }
