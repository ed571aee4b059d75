# Baseline: object and property each uniform at every step.
_target_: tactgp.acquisition.RandomPair
_partial_: true
seed: ${seed}
