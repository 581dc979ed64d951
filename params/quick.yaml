# Quick profile: the whole chain in minutes (make quick, and the notebooks' own defaults: a
# test checks that every value here equals the default in the notebook's parameters cell).
# Sections: `common` is offered to every notebook that declares the name; the others are
# per notebook (named after its file stem) and every key must be declared there.
common:
  profile: quick
  dataset: quick
01-dataset:
  seed: 0
  n_conditions: 3
  n_poses: 40
  resolution: 150
  spp: 2
  shape: loop
  odometry_noise: 0.0
