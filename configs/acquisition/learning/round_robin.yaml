# Baseline ("uniform"): rounds over the objects, each with sliding, pressing, lifting.
_target_: tactgp.acquisition.RoundRobinPair
_partial_: true
