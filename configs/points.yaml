# Single image to point cloud (course Problem 2): the default recipe of vc3d-points.
# The four-way experiment at this recipe fits in 30 minutes on a 2-core CPU (docs/learning.md).
split:
  train_cubes: 80      # cubes for training (all 16 views of each)
  eval_cubes: 20       # held-out cubes for evaluation, never in training
  seed: 0              # shuffles the cube list before the split
model:
  image_size: 64       # the 256x256 PNGs are area-resized to this before the encoder
  channels: 16         # first conv block width (doubles per block, 4 blocks)
  feature_dim: 256     # image feature size
  num_points: 1024     # predicted points
  decoder: fc          # fc | folding (sphere-template folding)
train:
  epochs: 32
  eval_every: 4        # epochs between evaluations (first and last always)
  batch_size: 32
  learning_rate: 0.001 # Adam
  lr_decay: 0.3        # x0.3 after 60% and again after 85% of the epochs
  seed: 0
  fscore_threshold: 0.05
output:
  checkpoint_every: 10
  grid_views: 6
baseline:
  steps: 300           # Adam steps fitting the mean shape to the training clouds
