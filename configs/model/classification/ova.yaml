# One-vs-all GP classifier: N binary GPs (batched), probabilities normalised over classes
# (method.md section 3).
_target_: tactgp.models.OneVsAllGPC
_partial_: true
