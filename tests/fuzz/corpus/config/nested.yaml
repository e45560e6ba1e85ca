sampler:
  n_pts_per_ray: 64
training:
  lr: 0.001
data:
  background: [0, 0, 0]
