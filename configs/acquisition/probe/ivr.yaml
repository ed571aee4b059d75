# Exact reduction of the total variance sum_p v(p) over the start plane (closed form).
_target_: tactgp.acquisition.IntegratedVarianceReduction
_partial_: true
