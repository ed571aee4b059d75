"""The algorithms of Kaboli et al. (Autonomous Robots 2018) as loops over a robot, models
and acquisition functions: exploration (Algorithm 1), object learning (Algorithm 2),
discrimination (Algorithm 3) and target search (Algorithm 4)."""
