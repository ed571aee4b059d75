# ATOL: the object/property pair of largest mean entropy, with exploration rate epsilon.
_target_: tactgp.acquisition.PairEntropy
_partial_: true
epsilon: 0.1
seed: ${seed}
