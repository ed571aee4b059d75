# @package _global_
# Exploration where it is hard (issue 15; tactgp-e-hard, tactgp/experiments/e_hard.py): every probe strategy on three
# scene families (E1's layouts, close pairs 5-30 mm apart, touching objects), scored after
# every 20 probes by what exploration is for: objects localised within 30 mm / 15 degrees
# (docs/method.md section 1, item 6), centre and yaw errors, clusters against objects; and
# the budget-free stop rule's probes and localisation. tactgp-e-hard composes
# `+experiment=hard` plus each strategy's overrides and `seed=<scenario seed>` per job.
defaults:
  - override /model/regression: incremental   # fixed hyperparameters (the strategies'
                                              # own model; max_variance_mle uses exact)
  - override /acquisition/probe: max_variance

workspace:                # 640 x 1000 x 100 mm, grid 40/40/15 mm: 16 x 25 x 4 (the paper's)
  size: [0.64, 1.0, 0.1]
  step_xy: 0.04
  z_levels: [0.015, 0.030, 0.045, 0.060]

explore:
  probe_mode: geometric  # the swept fingertip, checked against the dynamic MuJoCo probe
  directions: [X+, Y-, X-, Y+]
  budget_x: 60           # the paper's budgets after the initial grids
  budget_y: 40
  initial_grid_x: [3, 2]
  initial_grid_y: [2, 2]
  tau: 0.0
  # every job records the stop rule's statistic after every probe and never stops
  # (threshold 0); the stop at hard.stop_threshold is a prefix of that run (the rule looks
  # only at the probes so far), localised and scored by the study
  stop: boundary_entropy
  stop_threshold: 0.0

# the localisation with the re-cut (perception/localisation/tactile.py recut_clusters),
# chosen on the tuning seeds 200..211 and 212..241; every job also scores its full
# budget without it
localisation:
  recut: true

run:
  name: hard
  rerun: false

hard:
  families: [e1, close_pairs, touching]
  strategies: [max_variance, max_variance_mle, ivr, random, raster, even_spread,
               boundary_entropy, expected_error, full_grid]
  split: heldout         # heldout (seeds 100..) | tuning (seeds 200..): never both in one
                         # folder; settings are chosen on tuning, reported on heldout
  scenarios: null        # null: 30 (heldout) or 12 (tuning)
  seeds: null            # or an explicit list of scenario seeds
  mle_scenarios: 10      # max_variance_mle only on the first N seeds (its refits cost
                         # ~35 s a job, ~130 ms a probe); null: all
  checkpoint_every: 40   # probes between localisations (a fifth of each direction's budget)
  # the stop's threshold (bits), chosen on the tuning seeds (docs/results/hard/README.md);
  # with split=tuning every threshold of stop_grid is scored instead
  stop_threshold: 0.02
  stop_grid: [0.02, 0.05, 0.1, 0.2, 0.3, 0.5]
  stop_z_grid: [0.05, 0.15, 1.0]   # hard.stage=stop_grid: the stop classifier's Z length
                                   # scales tried offline on the stored tuning jobs
  quick: false           # smoke run: 1 seed per family, budgets 4 / 4
  workers: 2             # joblib processes, one torch thread each
  out_dir: null          # null: runs/hard, runs/hard_tuning or runs/hard_quick
  publish: auto          # auto: docs/results/hard for a complete held-out run; none; a folder
  stage: all             # all | run (no report) | report | stop_grid (tuning: the stop at
                         # every stop_z_grid x stop_grid setting, from the stored jobs)
  # set by the sweep, one job each (tactgp.experiments.runner): its family and strategy
  family: null
  strategy: null
