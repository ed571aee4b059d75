# Exact GP with fixed hyperparameters and rank-one Cholesky updates per observation:
# the fast path for robot loops. The exploration loop passes no input_bounds, so the
# length scale is in metres of the start plane; variances in m^2. These defaults are the
# reference GP's (tactgp.tasks.explore.ReferenceGP): a length scale a little above the
# 40 mm grid step, the signal variance of depths spread over the 0.64 m width, and
# (3 mm)^2 contact noise.
_target_: tactgp.models.IncrementalGPR
_partial_: true
lengthscale: 0.05
outputscale: 0.026
noise: 9.0e-6
