# tactgp's primary config. Each selection point is a config group; swap one with a
# one-word override, e.g. `make demo ARGS="acquisition/probe=ivr"`.
defaults:
  - model/regression: exact
  - model/classification: ova
  - acquisition/probe: max_variance
  - acquisition/learning: entropy
  - acquisition/action: cmum
  - _self_

seed: 0

# The toy demo (python -m tactgp.demo): probes after the 3 x 2 initial grid.
demo:
  budget: 24
