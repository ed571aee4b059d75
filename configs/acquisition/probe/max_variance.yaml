# The paper's rule: probe where the posterior variance v(p) is largest.
_target_: tactgp.acquisition.MaxPosteriorVariance
_partial_: true
