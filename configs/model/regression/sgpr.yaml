# Sparse GP regression with an inducing-point kernel (Titsias' SGPR).
_target_: tactgp.models.SGPR
_partial_: true
num_inducing: 32
