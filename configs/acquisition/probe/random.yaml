# Baseline: the next probe uniformly among the points not yet probed.
_target_: tactgp.acquisition.RandomProbe
_partial_: true
seed: ${seed}
