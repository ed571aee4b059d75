what: likelihood exponents of one pose's training against other poses (tactgp/tasks/pool_calibration.py)
pool: docs/results/e3/pool/features.npz
pool_sha256: 4e8d79642134b47b1afe7df8c975b2dd30f2932eef0873d1181c473306fc02ce
computed: '2026-12-24'
protocol:
  draws: 200
  n_objects: 5
  n_train: 3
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
      beta_corrected: 9.5021
      beta_paper: 9.5021
      accuracy: 0.998
      mean_top: 0.489
      n: 3000
    texture_paper:
      beta_corrected: 4.8198
      beta_paper: 4.8198
      accuracy: 0.585
      mean_top: 0.2693
      n: 3000
    texture_extended:
      beta_corrected: 8.2982
      beta_paper: 8.2982
      accuracy: 0.666
      mean_top: 0.2709
      n: 3000
    eta_gamma:
      beta_corrected: 1.7285
      beta_paper: 1.7285
      accuracy: 0.5347
      mean_top: 0.3529
      n: 3000
  target_search:
    stiffness:
      beta_corrected: 0.1897
      beta_paper: 2.6904
      accuracy: 0.9517
      mean_top: 0.7533
      n: 4200
    texture_paper:
      beta_corrected: 0.05
      beta_paper: 3.7207
      accuracy: 0.8648
      mean_top: 0.595
      n: 4200
    texture_extended:
      beta_corrected: 0.05
      beta_paper: 5.1828
      accuracy: 0.8888
      mean_top: 0.5902
      n: 4200
    eta_gamma:
      beta_corrected: 0.05
      beta_paper: 1.3266
      accuracy: 0.8281
      mean_top: 0.668
      n: 4200
