# Exact GP with fixed hyperparameters and rank-one Cholesky updates per observation:
# the fast path for robot loops. Values in the original units (m, m^2).
_target_: tactgp.models.IncrementalGPR
_partial_: true
lengthscale: 0.1
outputscale: 0.04
noise: 1.0e-4
