# Quick profile: the whole chain in minutes (make quick, and the notebooks' own defaults: a
# test checks that every value here equals the default in the notebook's parameters cell).
# Sections: `dataset` is the world every notebook uses (its name is the folder under data/; the
# other keys are DatasetSpec fields), `datasets` more worlds by name (notebook 08); the others are
# per notebook (named after its file stem) and every key must be declared there.
# Why the quick model is smaller (10 rows x 15 = 150 Fourier dims, linear SFA to 10): with fewer
# training samples than input dimensions SFA is degenerate (any order looks equally slow); the
# quick dataset has 100 images per condition, so the paper's 450 dims would be degenerate up to n=4.
dataset:               # `profile` is the file's name; the runner passes it and this name to every notebook
  name: quick
  seed: 0
  n_conditions: 4
  n_poses: 100
  resolution: 128
  spp: 2
  shape: loop
  odometry_noise: 0.0
datasets:              # notebook 08: the same generator, other seeds
  quick-seed1: {seed: 1, n_conditions: 3, n_poses: 80, resolution: 96, spp: 2}
  quick-seed2: {seed: 2, n_conditions: 3, n_poses: 80, resolution: 96, spp: 2}
  # notebook 09: a year of 6 visits, each driving its own path (0.3 m lateral deviation) with drifting wheel odometry
  quick-year: {seed: 0, conditions: year, n_conditions: 6, n_poses: 60, resolution: 96, spp: 2, route_noise: 0.3, odometry_noise: 1.0}
analysis:              # how comparisons are worded: "equivalent" within +-0.10 m (params/paper.yaml says why)
  equivalence_margin_m: 0.10
model:                 # the Fourier model of every notebook that has it: 10 rows x 15 = 150 inputs -> 10 -> 8 (fewer inputs than training images)
  linear_dim: 10
  n_rows: 10
07-timing:
  n_train: 2
  frames: 20
08-dataset-seeds:      # smaller worlds (3 x 80 views), a smaller model: 5 rows x 15 = 75 inputs -> 8
  linear_dim: 8
  n_rows: 5
09-year:               # the quick year's 60 views per visit: 4 rows x 15 = 60 inputs -> 8
  linear_dim: 8
  n_rows: 4
