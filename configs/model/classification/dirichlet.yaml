# GP classifier on a Dirichlet-transformed regression target (Milios et al. 2018).
_target_: tactgp.models.DirichletGPC
_partial_: true
