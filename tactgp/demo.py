"""The main job, on defaults: ``make demo`` (or ``python -m tactgp.demo [overrides]``).

Until the exploration loop lands, the demo runs the GP + acquisition core on a toy
version of one exploration direction: the X+ start plane of the workspace (25 x 4
candidates, (y, z) in metres) over a depth map made by casting rays against two
axis-aligned boxes. It is a toy, not the robot: the depths are geometry, not touch. The
loop is Algorithm 1's: a 3 x 2 initial grid, then the configured probe acquisition picks
each next probe, the configured regression model is refitted, and the total variance of a
reference GP with fixed hyperparameters (the same for every strategy, method.md section 1)
is printed after every probe, beside the uniform raster's for comparison.

Examples:
    python -m tactgp.demo
    python -m tactgp.demo acquisition/probe=ivr demo.budget=20
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np
import torch

from tactgp.acquisition import select_discrete
from tactgp.config import build, compose_config
from tactgp.errors import ConfigError
from tactgp.models import ExactGPR
from tactgp.robot.workspace import Workspace

#: Toy boxes (x_min, x_max, y_min, y_max, height), metres.
TOY_BOXES = ((0.20, 0.35, 0.15, 0.40, 0.08), (0.40, 0.52, 0.60, 0.85, 0.05))
#: The reference GP's fixed hyperparameters on inputs scaled to [0, 1] per axis.
REFERENCE = {"lengthscale": 0.15, "outputscale": 0.04, "noise": 1e-4}


def toy_depth(candidates: np.ndarray, width: float) -> np.ndarray:
    """Depth along X+ from the plane x = 0 to the first toy box, or ``width``."""
    depth = np.full(len(candidates), width)
    for x0, _x1, y0, y1, h in TOY_BOXES:
        hit = (candidates[:, 0] >= y0) & (candidates[:, 0] <= y1) & (candidates[:, 1] <= h)
        depth[hit] = np.minimum(depth[hit], x0)
    return depth


def initial_grid(candidates: np.ndarray, m: int, n: int) -> list[int]:
    """Indices of the M x N uniform grid, corners included, snapped to the candidates."""
    lo, hi = candidates.min(0), candidates.max(0)
    idx = []
    for a in np.linspace(lo[0], hi[0], m):
        for b in np.linspace(lo[1], hi[1], n):
            idx.append(int(np.argmin(np.hypot(candidates[:, 0] - a, candidates[:, 1] - b))))
    return list(dict.fromkeys(idx))


def total_variance(X: torch.Tensor, y: torch.Tensor, C: torch.Tensor, bounds) -> float:
    """Sum of the reference GP's latent variance over the candidates (m^2)."""
    ref = ExactGPR(X, y, hyperparameters="fixed", input_bounds=bounds, **REFERENCE)
    return float(ref.posterior(C).variance.sum())


def run(overrides: Sequence[str] = ()) -> tuple[object, dict[str, list[float]]]:
    """Run the configured strategy and the uniform raster; total variance per probe."""
    cfg = compose_config(overrides)
    budget = cfg.demo.budget
    if not isinstance(budget, int) or budget < 1:
        raise ConfigError(f"demo.budget must be a positive number of probes, got {budget!r}")
    ws = Workspace()
    C_np = ws.candidates("X+")
    depths = toy_depth(C_np, ws.width("X+"))
    C = torch.as_tensor(C_np, dtype=torch.float64)
    bounds = torch.stack([C.min(0).values, C.max(0).values])
    curves: dict[str, list[float]] = {}
    for name, node in (("configured", cfg.acquisition.probe),
                       ("uniform raster", {"_target_": "tactgp.acquisition.UniformRaster",
                                           "_partial_": True})):
        probed = initial_grid(C_np, 3, 2)
        curve = []
        for _ in range(budget):
            X, y = C[probed], torch.as_tensor(depths[probed], dtype=torch.float64)
            model = build(cfg.model.regression, X, y, input_bounds=bounds)
            acqf = build(node, model, C)
            probed.append(select_discrete(acqf, C, exclude=probed))
            curve.append(total_variance(C[probed], torch.as_tensor(depths[probed]), C, bounds))
        curves[name] = curve
    return cfg, curves


def main(argv: Sequence[str] | None = None) -> None:
    overrides = list(sys.argv[1:] if argv is None else argv)
    try:
        cfg, curves = run(overrides)
    except ConfigError as exc:
        sys.exit(f"tactgp demo: {exc}")
    target = cfg.acquisition.probe._target_.rsplit(".", 1)[-1]
    print("tactgp demo (toy depth map, X+ start plane, 6 initial probes)")
    print(f"probe acquisition: {target}; regression model: "
          f"{cfg.model.regression._target_.rsplit('.', 1)[-1]}")
    print(f"{'probes':>6}  {'total variance, ' + target:>38}  {'uniform raster':>16}")
    for i, (a, b) in enumerate(zip(curves["configured"], curves["uniform raster"])):
        print(f"{i + 7:>6}  {a:>38.6f}  {b:>16.6f}")
    a, b = curves["configured"][-1], curves["uniform raster"][-1]
    print(f"reduction vs uniform raster at the last probe: {100 * (1 - a / b):.1f}%")


if __name__ == "__main__":
    main()
