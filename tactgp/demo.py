"""The main job, on defaults: ``make demo`` (or ``python -m tactgp.demo [overrides]``).

A random 5-object scene (``scene.seed``, default 0) is explored by touch with the
simulated UR10 (Algorithm 1: for each direction X+, Y-, X-, Y+ a GP over the start plane
picks every next probe by the configured acquisition function, maximum posterior variance
by default), the tactile point cloud is clustered by mean-shift and each cluster boxed,
and a table of found vs true objects with their errors is printed with the path of the
run's folder and its Rerun recording (``run.rrd``). Overrides are Hydra's, e.g.::

    python -m tactgp.demo acquisition/probe=ivr scene.seed=4
    python -m tactgp.demo explore.probe_mode=dynamic

Later stages of the method (learning the objects, recognising them) extend this demo as
they land.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from pathlib import Path

from tactgp.cli import run_exploration, summary_table
from tactgp.config import compose_config
from tactgp.errors import TactgpError


def main(argv: Sequence[str] | None = None) -> None:
    overrides = list(sys.argv[1:] if argv is None else argv)
    start = time.perf_counter()
    try:
        cfg = compose_config(["run.name=demo", *overrides])
        run_dir = Path(str(cfg.run.dir))
        print(f"tactgp demo: exploring a {cfg.scene.n_objects}-object scene by touch "
              f"({cfg.explore.probe_mode} probes, acquisition "
              f"{cfg.acquisition.probe._target_.rsplit('.', 1)[-1]})", flush=True)
        scene, result, report, rrd = run_exploration(cfg, run_dir)
    except TactgpError as exc:
        sys.exit(f"tactgp demo: {exc}")
    print(summary_table(scene, report))
    print(f"{result.n_probes} probes in {time.perf_counter() - start:.0f} s; "
          f"results in {run_dir}/")
    if rrd is not None:
        print(f"Rerun recording: {rrd}  (view with: rerun {rrd})")


if __name__ == "__main__":
    main()
