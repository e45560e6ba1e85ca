# The fast CPU recipe: multi-resolution grid encoding + tiny MLPs, occupancy-grid marching with
# early ray termination (docs/nerf.md). Same data, image size and background as nerf_lego.yaml.
seed: 1

training:
  batch_size: 2048
  lr: 0.01
  lr_schedule: exponential
  lr_final_factor: 0.1
  max_steps: 12000     # about 12 minutes on an idle 2-core CPU; --max-minutes caps slower machines
  max_minutes: 15
  checkpoint_interval: 100
  checkpoint_minutes: [1, 2, 5, 10]
  validate_interval: 200
  n_val_views: 2
  log_interval: 20

data:
  image_size: [128, 128]
  dataset_name: lego

renderer:
  chunk_size: 16384
  white_background: False

sampler:
  type: occupancy
  min_depth: 2.0
  max_depth: 6.0
  step_size: 0.02
  early_stop_eps: 0.0001
  chunk_samples: 16
  train_early_stop: True

occupancy:
  resolution: 64
  update_every: 16
  warmup_steps: 64
  threshold: 0.01
  decay: 0.95
  cell_fraction: 0.25

implicit_function:
  type: grid
  aabb: [-0.8, -1.3, -0.5, 0.8, 1.3, 1.2]
  n_levels: 8
  n_features_per_level: 2
  log2_table_size: 16
  base_resolution: 16
  max_resolution: 256
  hidden_width: 64
  geo_features: 15
  sh_degree: 4
  color_layers: 1

render:
  weights: nerf/lego_fast.pt
  n_views: 20
  radius: 4.0
  height: 2.0
  focal: 2.0
