# One-vs-all GP classifier: N binary GPs (batched), probabilities normalised over classes
# (docs/method.md section 3).
_target_: tactgp.models.OneVsAllGPC
_partial_: true
# Latent prior mean: zero, or class_share (far from the data the outputs fall back to the
# training shares, as the recognition loops' p_train correction assumes; less accurate:
# tactgp/models/classification.py).
prior_mean: zero
# Lengthscale grid x sqrt(d) C^(-1/d) (C classes): resolves 1-D features (stiffness, CoM);
# false: x sqrt(d) only (the grid before December 2026).
class_spacing: true
# Two-scale kernel: a fine RBF (lengthscale in standardised units) added to the broad one,
# its signal variance chosen by the marginal likelihood from fine_outputscales (0: none).
# It follows the CoM feature's exactly repeated values (docs/method.md section 3,
# "Choice (the two-scale kernel)"); [0.0] is the single RBF of the runs before it.
fine_lengthscale: 0.0005
fine_outputscales: [0.0, 1.0, 8.0]
