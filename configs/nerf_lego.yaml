# The course's NeRF recipe (Problem 1, nerf_lego.yaml of the course framework): harmonic
# embedding (6 / 2 frequencies), 6x128 MLP with a skip at layer 3, 128 stratified samples in
# depth [2, 6], 1024 rays a step, Adam 5e-4 decayed by 0.8 every 50 epochs (here in steps).
seed: 1

training:
  batch_size: 1024
  lr: 0.0005
  lr_schedule: step
  lr_scheduler_step_size: 8000
  lr_scheduler_gamma: 0.8
  max_steps: 400000
  max_minutes: 15
  checkpoint_interval: 100
  checkpoint_minutes: [5, 10]
  validate_interval: 500
  n_val_views: 2
  log_interval: 25

data:
  image_size: [128, 128]
  dataset_name: lego

renderer:
  chunk_size: 4096     # rays per chunk (the course uses 32768; 4096 renders 1.4x faster on a CPU)
  white_background: False

sampler:
  type: stratified
  n_pts_per_ray: 128
  min_depth: 2.0
  max_depth: 6.0

implicit_function:
  type: nerf
  n_harmonic_functions_xyz: 6
  n_harmonic_functions_dir: 2
  n_hidden_neurons_xyz: 128
  n_hidden_neurons_dir: 64
  n_layers_xyz: 6
  append_xyz: [3]

render:
  weights: nerf/lego_mlp.pt
  n_views: 20
  radius: 4.0
  height: 2.0
  focal: 2.0
