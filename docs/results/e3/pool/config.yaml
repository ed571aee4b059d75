model:
  regression:
    _target_: tactgp.models.IncrementalGPR
    _partial_: true
    lengthscale: 0.05
    outputscale: 0.026
    noise: 9.0e-06
  classification:
    _target_: tactgp.models.OneVsAllGPC
    _partial_: true
    prior_mean: zero
    class_spacing: true
acquisition:
  probe:
    _target_: tactgp.acquisition.MaxPosteriorVariance
    _partial_: true
  learning:
    _target_: tactgp.acquisition.PairEntropy
    _partial_: true
    epsilon: 0.1
    seed: 1
  action:
    _target_: tactgp.acquisition.CMUM
    _partial_: true
seed: 1
workspace:
  size:
  - 0.64
  - 1.0
  - 0.1
  step_xy: 0.04
  z_levels:
  - 0.015
  - 0.03
  - 0.045
  - 0.06
scene:
  file: null
  n_objects: 5
  seed: 1
  min_gap: 0.02
  allow_touching: false
robot:
  sensor_noise: 0.02
  profile: realistic
  seed: 1
  refine_max_yaw_deg: 15.0
  refine_max_shift: 0.015
  touch_ends: true
  relocalise: true
  disturbance:
    shift: 0.002
    turn_deg: 2.0
explore:
  probe_mode: geometric
  directions:
  - X+
  - Y-
  - X-
  - Y+
  budget_x: 60
  budget_y: 40
  initial_grid_x:
  - 3
  - 2
  initial_grid_y:
  - 2
  - 2
  tau: 0.0
  stop: none
  stop_threshold: 0.02
  stop_classifier:
    lengthscale: 0.05
    z_lengthscale: 1.0
    noise: 0.0001
  reference:
    lengthscale: 0.05
    outputscale: 0.026
    noise: 9.0e-06
localisation:
  method: tactile
  bandwidth: null
  min_cluster_size: 5
  merge_distance: 0.125
  fit_tolerance: 0.008
  free_margin: 0.01
  min_inlier_fraction: 0.8
  dome_radius: 0.01
learn:
  properties:
  - stiffness
  - texture
  - com
  budget: 45
  retune_every: 1
  texture_descriptor: extended
  com_gamma: 0.9
recognise:
  task: discriminate
  layout_seed: 1000
  threshold: 0.9
  max_actions: 7
  prior_correction: true
  calibration: tempering
  target: null
  n_unknown: 2
  target_threshold: 0.9
  non_target_threshold: 0.1
run:
  dir: runs/explore/2026-12-23_19-43-37
  name: explore
  rerun: true
e2:
  out_dir: runs/e3_pool
  results_dir: docs/results/e3/pool
  publish: auto
  objects: null
  actions:
  - press
  - slide
  - lift
  repetitions: 30
  workers: 2
  stage: all
  job: null
  placement:
    mode: workspace
    centre:
    - 0.32
    - 0.5
    yaw: 1.5707963267948966
    position_range: 0.02
    yaw_range: 0.17453292519943295
  localisation_error:
    source: measured
    table: null
    along_std: 0.002
    along_max: 0.004
    across_std: 0.0025
    across_max: 0.005
    yaw_std: 0.04363323129985824
    yaw_max: 0.08726646259971647
  touch_ends: true
  relocalise: true
  com:
    rule: force_difference
    gamma: 1.0
    report_gamma: 0.9
    tol: 0.0005
    max_lifts: 20
    reuse_grip: true
  report:
    folds: 5
    top_pairs: 10
    lengthscale_factors:
    - 0.02
    - 0.05
    - 0.1
    - 0.2
    - 0.35
    - 0.7
    - 1.4
    - 2.8
  rules:
    objects:
    - foam_block
    - rubber_mat
    - wood_block_ribbed
    - glass_ribbed
    - foam_brick_weighted
    - sponge_bar
    - plastic_case
    - rubber_grip_bar
    - metal_bar
    - wood_bar_weighted
    seeds: 2
