# Quick profile: the whole chain in minutes (make quick, and the notebooks' own defaults: a
# test checks that every value here equals the default in the notebook's parameters cell).
# Sections: `common` is offered to every notebook that declares the name; the others are
# per notebook (named after its file stem) and every key must be declared there.
common:
  profile: quick
  dataset: quick
01-dataset:
  seed: 0
  n_conditions: 4
  n_poses: 60
  resolution: 128
  spp: 2
  shape: loop
  odometry_noise: 0.0
03-reordering:
  linear_dim: 10
04-fourier:
  linear_dim: 10
06-incremental:
  linear_dim: 10
  n_repeats: 2
07-timing:
  n_train: 2
  frames: 20
