"""The core benchmark: GP models and acquisition functions at the loops' sizes.

Runs ``bench_models.py`` (incremental exploration step vs the BoTorch path and a full
refit; one-vs-all GP classifier vs scikit-learn) and ``bench_acquisition.py`` (integrated
variance reduction vs BoTorch's qNegIntegratedPosteriorVariance) in one process; each
prints ratios against baselines measured in the same run.

Usage: ``python scripts/bench_core.py [--quick]`` (or ``make bench``).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, HERE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--json", type=Path, help="also write the results to this file")
    args = parser.parse_args()
    results = {}
    for name in ("bench_models", "bench_acquisition"):
        print(f"=== {name} ===", flush=True)
        results[name] = _load(name).run(quick=args.quick)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2, default=str))


if __name__ == "__main__":
    main()
