# Expected entropy reduction of the belief.
_target_: tactgp.acquisition.ExpectedEntropyReduction
_partial_: true
