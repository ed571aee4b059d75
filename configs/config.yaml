# tactgp's primary config. Each selection point is a config group; swap one with a
# one-word override, e.g. `make demo ARGS="acquisition/probe=ivr"`.
defaults:
  - model/regression: incremental  # fixed hyperparameters, rank-one updates: ~2 s per
                                   # exploration (exact, MLE after every probe: ~1 min;
                                   # E1 compares strategies with it: experiment/e1.yaml)
  - model/classification: ova
  - acquisition/probe: max_variance
  - acquisition/learning: entropy
  - acquisition/action: cmum
  - _self_

seed: 0

# The workspace cuboid on the table and its probe grid (docs/method.md section 1), metres.
workspace:
  size: [0.64, 1.0, 0.1]
  step_xy: 0.04
  z_levels: [0.015, 0.030, 0.045, 0.060]

# The workspace's objects: a scene file, or a random layout drawn from the seed.
scene:
  file: null            # path to a scene YAML (tactgp/data/scenes/ has examples)
  n_objects: 5          # for a generated layout
  seed: ${seed}
  min_gap: 0.02         # metres between footprints (E1's default)
  allow_touching: false

robot:
  sensor_noise: 0.02    # N, Gaussian, per axis
  # Which departures from an ideal robot are simulated (tactgp/data/profiles/<name>.yaml,
  # every figure's source or assumption stated there): realistic (the fingertip sensors'
  # creep, nonlinearity, gain errors and cross-talk, and the arm's repeatability; fixed
  # before any experiment was run with it) | ideal (the sensors read the true force plus
  # noise: every result stored before issue 13's re-run). On the demo's tuning seeds
  # 110-129: 91 / 100 objects right with realistic, 92 / 100 with ideal.
  profile: realistic
  seed: ${seed}
  # The touch that re-centres the gripper on an object before each grasping action
  # (tactgp/robot/refine.py) refuses larger corrections: its touches were then not on
  # the object's long faces. 15 degrees: the localisation criterion's yaw tolerance.
  refine_max_yaw_deg: 15.0
  refine_max_shift: 0.015   # m, across the width
  # Before a CoM search, touch the object's two end faces with finger A
  # (tactgp/robot/ends.py): the search then runs over the touched length about the touched
  # centre, so eta no longer carries the localisation's error along the length.
  touch_ends: true
  # When an action fails on a localised object (a fingertip met it on the way down, the
  # refinement found no faces where they were estimated), touch its two long faces from
  # outside with finger A and try once more on the touched width and centre; an object
  # whose touched faces lie inside another's box is dropped as a piece of that one; a press
  # or slide whose finger met a neighbour is moved along the length away from it
  # (tactgp/tasks/chain.py, robot_sampler).
  relocalise: true
  # Before learning and before recognising, touch across the gap of every two clusters
  # one straight box could explain (collinear, facing ends at most 100 mm apart) at both
  # centres and in the gap; if the object runs through it with one width, the two are
  # joined into one object (tactgp/tasks/pieces.py: one bar localised as two boxes).
  # On the demo's tuning seeds 110-129: 95 / 100 objects right with it, 93 without.
  join_pieces: true
  # The simulation's check that the objects stay where the exploration found them (the
  # method's premise): a move beyond these during one action is recorded and counted in
  # the run's summary (tactgp/robot/robot.py, DisturbanceCheck). It reads the simulator's
  # ground truth only to check the simulation; no algorithm reads it.
  disturbance:
    shift: 0.002        # m
    turn_deg: 2.0       # degrees, about any axis

# Active exploration (Algorithm 1, docs/method.md section 1).
explore:
  probe_mode: geometric # dynamic (the reference simulation) | geometric (swept fingertip)
  directions: [X+, Y-, X-, Y+]
  budget_x: 60          # probes after the initial grid, directions X+ and X-
  budget_y: 40          # ... directions Y- and Y+
  initial_grid_x: [3, 2]  # M x N initial grid on the X+/X- start planes
  initial_grid_y: [2, 2]  # ... on the Y-/Y+ start planes
  tau: 0.0              # stop a direction when its total variance < tau (m^2); 0: budget only
  # Budget-free stop from the map's own confidence (tactgp/tasks/explore.py StopRule):
  # none | boundary_entropy: stop a direction once no point left unprobed has an uncertain
  # contact / free outcome, i.e. the largest entropy of a GP classifier of the contacts
  # over them is below stop_threshold (bits; 0: never stop, only record it).
  stop: none
  stop_threshold: 0.02  # bits, in [0, 1]; chosen with z_lengthscale on tuning seeds
                        # (tactgp-e-hard, docs/results/hard/README.md)
  stop_classifier:      # the classifier's fixed kernel (m) and label noise
    lengthscale: 0.05   # along the plane: the reference GP's (a priori)
    z_lengthscale: 1.0  # along Z: the outcome of a line hardly changes with height
    noise: 1.0e-4
  reference:            # the fixed reference GP every strategy is measured with
    lengthscale: 0.05
    outputscale: 0.026
    noise: 9.0e-6

# Localisation (docs/method.md section 1, "Localisation and mapping"; perception/localisation/).
# method tactile: mean-shift fragments, merged while one box explains them (contacts on its
# faces, no probe's free path through it), boxes fitted face by face from each contact's
# probe direction, the dome's radius taken off. paper: mean-shift (bandwidth 0.12) and
# minimum-area boxes. Chosen on E1's stored explorations (python -m
# tactgp.experiments.relocalise): max_variance 25/30 scenarios localised (paper method 6/30).
localisation:
  method: tactile
  bandwidth: null       # mean-shift flat-kernel radius in XY (m); null: the method's own
                        # (tactile 0.08, paper 0.12)
  min_cluster_size: 5
  merge_distance: 0.125 # fragments closer than this (m) may merge
  fit_tolerance: 0.008  # a contact within this of a face is on it (m)
  free_margin: 0.010    # a free path may cross a box this far inside its faces (m)
  min_inlier_fraction: 0.8
  dome_radius: 0.010    # the fingertip dome's radius (m)
  recut: false          # re-cut the clusters where other boxes explain the contacts better:
                        # objects side by side closer than the 20 mm fingertip can enter
                        # (recut_clusters). On in the hard study (configs/experiment/hard.yaml,
                        # docs/results/hard/README.md); off here because E1-E5 and the demo
                        # were measured without it and have not been re-run with it
  split_penalty: 6.0    # the re-cut's price of one more box (fit_tolerance^2 units), chosen
                        # on the hard study's tuning seeds
  recut_distance: 0.2   # the re-cut's clusters closer than this (m) are neighbours, chosen
                        # there too

# Active learning of the localised objects (Algorithm 2, docs/method.md section 3): the demo's
# second stage. The budget counts the one-shot start (K properties x N objects); the
# paper's 45. A CoM sample is one whole binary search of lifts.
learn:
  properties: [stiffness, texture, com]
  budget: 45          # the paper's (E3, E4); on the demo's tuning seeds 110-129: 94 / 100
                      # objects right, against 91 with 30 (docs/experiments.md, the demo)
  retune_every: 1
  texture_descriptor: extended  # paper (15 numbers) | extended (21: + friction, frequency)
  com_gamma: 0.9                # the torque condition of the CoM search

# Recognition in a re-arranged workspace (Algorithms 3 and 4, docs/method.md section 4).
recognise:
  task: discriminate    # discriminate | target_search
  layout_seed: null     # the re-arranged layout of the same objects; null: 1000 + seed
  threshold: 0.9        # discrimination: stop at MAP > threshold ...
  max_actions: 7        # ... or after this many actions (also target search's limit)
  # false: the paper's likelihood p(z|o) ~ p(o|z); true: p(o|z) / p_train(o) (Bayes'
  # correction for unequal training shares). On E3's pool the paper's predicts other poses
  # better for every property and both tasks (tactgp/data/pool_exponents.yaml, nll_paper <
  # nll_corrected): the zero-mean classifier's uninformative output is uniform, not the
  # shares, so dividing by the shares favours the object learned least.
  prior_correction: false
  # The likelihood's calibration (tactgp/tasks/calibration.py): pool (one exponent per
  # property, fitted across poses on E3's pool for this classifier: trained on one pose of
  # each of 5 objects, scored on other poses; tactgp/data/pool_exponents.yaml, recomputed
  # by python -m tactgp.tasks.pool_calibration; with the corrected update not for target
  # search) | tempering (fitted on leave-one-out predictions of the
  # training samples, at most 1: the chain learns every object in one pose, so those
  # cannot show how a property holds in another layout) | temperature (the same fit, up to
  # 20; E4 and E5, whose training pool varies the pose) | none (the classifier's output as
  # it is; the paper's).
  calibration: pool
  target: null          # target search: a learned object's name or class index
  n_unknown: 2          # target search: learned objects replaced by never-learned ones
  target_threshold: 0.9     # tau_1
  non_target_threshold: 0.1 # tau_2

run:
  dir: runs/${run.name}/${now:%Y-%m-%d_%H-%M-%S}
  name: explore
  rerun: true           # write run.rrd

hydra:
  run:
    dir: ${run.dir}
  job:
    chdir: false
