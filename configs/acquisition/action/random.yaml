# Baseline: a property chosen uniformly at random.
_target_: tactgp.acquisition.RandomAction
_partial_: true
seed: ${seed}
