# Paper profile (make reproduce): the sizes the paper states (Sec. IV-A, III-C) where it states
# them, our documented defaults where it is silent (docs/paper-notes.md).
dataset:               # the world every notebook uses: data/paper/
  name: paper
  seed: 0
  n_conditions: 10     # paper: 10 recordings with random lighting
  n_poses: 279         # paper: 279 images per recording
  resolution: 300      # paper: 300 x 300 omnidirectional images
  spp: 4               # our choice, so that make reproduce fits in an hour (time per view and heading-vs-place fidelity at 4 and 6 spp: make bench)
  shape: loop
  odometry_noise: 0.0  # simulation: exact odometry
# Notebook 08 (ours): the spread over rendered worlds, at a size that fits make reproduce: three
# more worlds (the main dataset is seed 0) with the paper's ten conditions on the same route, 100
# instead of 279 poses, 128 px and 2 spp (a few minutes per world instead of ~40).
datasets:
  paper-seed1: {seed: 1, n_conditions: 10, n_poses: 100, resolution: 128, spp: 2}
  paper-seed2: {seed: 2, n_conditions: 10, n_poses: 100, resolution: 128, spp: 2}
  paper-seed3: {seed: 3, n_conditions: 10, n_poses: 100, resolution: 128, spp: 2}
  # Notebook 09 (ours): a year of visits (the stand-in for the paper's outdoor recordings), 24 dates, each
  # driving its own path along the loop (lateral deviation sd 0.3 m, ~100 views) with drifting wheel odometry
  # (level 1: sfaloc.world.trajectory.WHEEL_ERRORS); 128 px and 2 spp so that the year renders in minutes.
  paper-year: {seed: 0, conditions: year, n_conditions: 24, n_poses: 100, resolution: 128, spp: 2, route_noise: 0.3,
               odometry_noise: 1.0}
# How comparisons are worded (sfaloc.localization.analysis), declared before any run: two methods are
# "equivalent" when the 95 % interval of their paired difference lies inside +-0.10 m, about half the spacing
# of the paper's 279 poses on the loop (~0.18 m), a difference a robot on the route would not notice.
analysis:
  equivalence_margin_m: 0.10
# The paper's Fourier model, for every notebook that has these parameters: 30 rows x 15 magnitudes
# = 450 inputs (our reading of the paper's 450), linear SFA 450 -> 20, quadratic SFA 20 -> 8.
model:
  linear_dim: 20       # paper: linear SFA 450 -> 20
  n_rows: 30           # our reading of the paper's 450 inputs: 30 rows x 15 magnitudes
  output_dim: 8        # paper: the 8 slowest outputs are regressed to x and y
04-fourier:
  place: 20
05-hierarchical:
  n_train: 3          # ours: 3 conditions keep the 4x rotated training set ~3350 images
  n_rotations: 4
06-incremental:
  # the condition orders: one per condition (the notebook's default), so that at n = 9 every condition is
  # the test condition once (leave-one-condition-out)
  hier_repeats: 5      # ours: the hierarchical network on the first 5 orders, 5 distinct test conditions (time)
  hier_ns: [1, 5, 9]   # ours: ...at three n (time: the network dominates this notebook)
07-timing:
  n_train: 3
  frames: 50
08-dataset-seeds:      # not the model above: the quick profile's (150 Fourier inputs), which 100 images per condition support
  linear_dim: 10
  n_rows: 10
09-year:
  year_dataset: paper-year
  n_starts: 4          # ours: the date order begun in each quarter of the year (4 splits per n)
  hier_ns: [1, 7, 12, 17, 23] # ours: the network at five points of the year (those of table-09-error-summary)
10-readout:
  hier_repeats: 5      # as notebook 06's hier_repeats (the orders are notebook 06's: its cache entries are shared)
11-harder-tests:
  every: 6             # ours: 47 of the 279 poses per test set (13 sets, ~560 views rendered, a few minutes)
