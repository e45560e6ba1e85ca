# One recipe for real captures: a COLMAP, nerfstudio, instant-ngp or LLFF folder, no --set needed.
# The image size keeps the photographs' aspect ratio (data.longest_side), the frame and scene
# model are fitted from the capture (data.normalization; scene.model: NDC for forward-facing
# LLFF captures, a contracted unbounded space around the normalised foreground for other real
# captures, the box for Blender renders), a colour map per photograph absorbs exposure and
# white balance changes, and training stops at max_minutes. docs/nerf.md, "Captures".
seed: 1

training:
  batch_size: 2048        # rays of the first step; then the sample budget sets them
  samples_per_step: 131072  # rays adapt so that a step evaluates about 2^17 samples
  appearance: auto        # a colour map per photograph (exposure, white balance); off for Blender
  lr: 0.01
  lr_schedule: exponential
  lr_final_factor: 0.1
  max_steps: 30000
  max_minutes: 30
  checkpoint_interval: 500
  checkpoint_minutes: [1, 2, 5, 10, 20, 30]
  validate_interval: 1000
  n_val_views: 1
  log_interval: 20

data:
  longest_side: 504
  normalization: auto
  holdout_every: 8

scene:
  model: auto

renderer:
  chunk_size: 16384
  white_background: False

sampler:
  type: occupancy
  min_depth: 0.05
  max_depth: 20.0
  aabb: [-1.5, -1.5, -1.5, 1.5, 1.5, 1.5]
  step_size: 0.01
  cone_angle: 0.004  # unbounded model: steps grow as t / 250 beyond the foreground
  early_stop_eps: 0.0001
  chunk_samples: 32
  train_early_stop: True

occupancy:
  resolution: 128
  update_every: 16
  warmup_steps: 32
  threshold: 0.01
  decay: 0.95
  cell_fraction: 0.25

implicit_function:
  type: grid
  aabb: [-1.5, -1.5, -1.5, 1.5, 1.5, 1.5]
  n_levels: 10
  n_features_per_level: 2
  log2_table_size: 18
  base_resolution: 16
  max_resolution: 1024
  hidden_width: 64
  geo_features: 15
  sh_degree: 4
  color_layers: 1
