what: likelihood exponents of one pose's training against other poses (tactgp/tasks/pool_calibration.py)
pool: docs/results/e3/pool/features.npz
pool_sha256: 4e8d79642134b47b1afe7df8c975b2dd30f2932eef0873d1181c473306fc02ce
computed: '2026-12-24'
protocol:
  draws: 200
  n_objects: 5
  n_train:
  - 2
  - 4
  n_test: 3
  seed: 0
  n_unknown: 2
classifier:
  _target_: tactgp.models.OneVsAllGPC
  _partial_: true
  prior_mean: zero
  class_spacing: true
  fine_lengthscale: 0.0005
  fine_outputscales:
  - 0.0
  - 1.0
  - 8.0
exponents:
  discriminate:
    stiffness:
      beta_corrected: 8.6688
      beta_paper: 8.8881
      nll_corrected: 0.0574
      nll_paper: 0.0204
      accuracy: 0.9973
      mean_top: 0.4839
      n: 3000
    texture_paper:
      beta_corrected: 2.0824
      beta_paper: 5.2296
      nll_corrected: 1.3507
      nll_paper: 1.126
      accuracy: 0.5853
      mean_top: 0.269
      n: 3000
    texture_extended:
      beta_corrected: 2.5078
      beta_paper: 7.6255
      nll_corrected: 1.2608
      nll_paper: 0.9329
      accuracy: 0.6563
      mean_top: 0.2726
      n: 3000
    eta_gamma:
      beta_corrected: 1.4634
      beta_paper: 1.7776
      nll_corrected: 1.301
      nll_paper: 1.2407
      accuracy: 0.5433
      mean_top: 0.3599
      n: 3000
  target_search:
    stiffness:
      beta_corrected: 0.112
      beta_paper: 2.7302
      nll_corrected: 0.691
      nll_paper: 0.2275
      accuracy: 0.9469
      mean_top: 0.7496
      n: 4200
    texture_paper:
      beta_corrected: 0.05
      beta_paper: 3.8862
      nll_corrected: 0.7095
      nll_paper: 0.4604
      accuracy: 0.8605
      mean_top: 0.5998
      n: 4200
    texture_extended:
      beta_corrected: 0.05
      beta_paper: 5.3437
      nll_corrected: 0.7091
      nll_paper: 0.4138
      accuracy: 0.8867
      mean_top: 0.5995
      n: 4200
    eta_gamma:
      beta_corrected: 0.05
      beta_paper: 1.3771
      nll_corrected: 0.7043
      nll_paper: 0.5194
      accuracy: 0.8188
      mean_top: 0.6718
      n: 4200
