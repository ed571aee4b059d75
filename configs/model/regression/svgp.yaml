# Stochastic variational GP regression.
_target_: tactgp.models.SVGP
_partial_: true
num_inducing: 32
