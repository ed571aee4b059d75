"""Exploration where it is hard (issue 15): every probe strategy on three scene families.

One command runs the experiment and writes its report::

    tactgp-e-hard                        # held-out seeds 100..129, everything
                                                    # (max_variance_mle: hard.mle_scenarios)
    tactgp-e-hard hard.split=tuning      # tuning seeds 200..211 (choose settings)
    tactgp-e-hard hard.families=[touching] hard.strategies=[boundary_entropy]
    tactgp-e-hard -m hard.family=touching hard.strategy=ivr,random seed=100,101
                                         # those 4 jobs of the plan, then the report
    tactgp-e-hard hard.stage=report      # the report from the result files
    tactgp-e-hard hard.quick=true        # smoke run: 1 seed a family, tiny budgets
    tactgp-e-hard --help                 # every setting (the hard node)

1. **Families** (:mod:`tactgp.tasks.scene_families`): ``e1`` (E1's layouts: 5 objects,
   footprints >= 20 mm apart), ``close_pairs`` (two pairs 5-30 mm apart, parallel or at an
   angle, and a lone object), ``touching`` (E1's touching variant). Scenario seeds: held
   out 100..129, tuning 200..211 (``hard.split``); the seed also seeds the sensor and the
   random baseline, in :func:`job_overrides` only.
2. **Strategies** (:data:`STRATEGIES`): max variance with fixed hyperparameters (the
   ``incremental`` model) and with hyperparameters refitted by marginal likelihood after
   every probe (``exact``), IVR, random, the raster, an even spread (farthest point), the
   two scene-adaptive acquisitions (``boundary_entropy``, ``expected_error``), and
   ``full_grid``, a diagnostic: every start position probed (328 on the paper's grid;
   the ceiling of any choice among them). Probes are the robot's geometric probe;
   budgets the paper's (6 / 4 initial, 60 / 40 chosen).
3. **Measures.** After every ``hard.checkpoint_every`` (40; a localisation costs 0.2-0.5 s
   and the machine's two cores are shared) probes: the objects localised
   within 30 mm / 15 degrees (matched one to one, docs/method.md section 1, item 6), whether
   the scenario is localised, the clusters against the objects, the matched objects' centre
   and yaw errors. A checkpoint of n probes localises the first k chosen probes of every
   direction, k = f B_d for the fraction f of each budget B_d: every strategy here picks a
   direction's probes from that direction's own probes only, so that prefix is exactly the
   exploration a budget of k would have made (tests/experiments/test_e_hard.py checks it).
   The **stop rule** (``explore.stop=boundary_entropy``) is recorded after every probe; the
   stop at a threshold is likewise a prefix (the rule too reads only the probes so far): the
   probes it uses and the localisation there are scored. Diagnostic: the localisation with
   each contact grouped by the object it touched (the simulator's label, scoring only; the
   same boxes and criterion) separates the clustering's failures from the probes'.
4. **Results**: one folder per job, ``<out>/jobs/<family>_s<seed>_<strategy>/result.json``,
   the jobs one Hydra sweep (:mod:`tactgp.experiments.runner`: joblib with
   ``hard.workers`` processes, or ``hydra/launcher=submitit_slurm``); a job's folder is
   renamed into place when complete and a rerun skips finished jobs (resumable). The
   report (:func:`tactgp.experiments.e_hard_report.make_report`, from the result files
   only) goes to ``<out>/report/`` and, for a complete held-out run, to
   ``docs/results/hard/``.

(``tactgp-e-hard`` is ``python -m tactgp.experiments.e_hard``.)

Units: SI (metres, radians; the report in mm and degrees).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from tactgp.errors import ConfigError
from tactgp.experiments.io import REPO, write_json_atomic
from tactgp.experiments.runner import Experiment, Job, Plan, own_overrides, publish_target
from tactgp.experiments.runner import main as run_main

#: Strategies: name -> (overrides, label). ``full_grid`` is a diagnostic (every start
#: position probed, beyond the paper's budget).
STRATEGIES: dict[str, tuple[tuple[str, ...], str]] = {
    "max_variance": (("acquisition/probe=max_variance",), "max variance (fixed hyp.)"),
    "max_variance_mle": (("acquisition/probe=max_variance", "model/regression=exact",
                          "model.regression.hyperparameters=mle"),
                         "max variance (MLE refit)"),
    "ivr": (("acquisition/probe=ivr",), "IVR"),
    "random": (("acquisition/probe=random",), "random"),
    "raster": (("acquisition/probe=raster",), "raster (uniform)"),
    "even_spread": (("acquisition/probe=even_spread",), "even spread"),
    "boundary_entropy": (("acquisition/probe=boundary_entropy",), "boundary entropy (new)"),
    "expected_error": (("acquisition/probe=expected_error",), "expected error (new)"),
    "full_grid": (("acquisition/probe=raster",), "full grid (every start, diagnostic)"),
}
#: The scene families (tactgp.tasks.scene_families.FAMILIES) in report order.
FAMILY_NAMES: tuple[str, ...] = ("e1", "close_pairs", "touching")
FAMILY_LABELS = {"e1": "E1 (20 mm gaps)", "close_pairs": "close pairs (5-30 mm)",
                 "touching": "touching"}
SPLITS: dict[str, tuple[int, int]] = {"heldout": (100, 30), "tuning": (200, 12)}
STAGES: tuple[str, ...] = ("all", "run", "report", "stop_grid")
DIRECTIONS: tuple[str, ...] = ("X+", "Y-", "X-", "Y+")
PAPER_BUDGETS = (60, 40)
#: The new acquisitions, for the report's headline.
NEW = ("boundary_entropy", "expected_error")


@dataclass
class Settings:
    """What one run is: everything that must be equal for results to be mixed.

    Attributes:
        families, strategies, seeds: the jobs.
        split: "heldout" or "tuning".
        budget_x, budget_y: probes after the initial grid (X+/X-, Y-/Y+).
        checkpoint_every: probes between the localisations of a curve.
        stop_thresholds: the stop rule's thresholds scored in every job (bits).
        mle_scenarios: max_variance_mle only on this many first seeds (None: all).
        extra: further Hydra overrides of every job.
    """

    families: list[str]
    strategies: list[str]
    seeds: list[int]
    split: str = "heldout"
    budget_x: int = PAPER_BUDGETS[0]
    budget_y: int = PAPER_BUDGETS[1]
    checkpoint_every: int = 20
    stop_thresholds: list[float] = field(default_factory=lambda: [0.2])
    mle_scenarios: int | None = None
    extra: list[str] = field(default_factory=list)

    def jobs(self) -> list[tuple[str, int, str]]:
        mle = self.seeds if self.mle_scenarios is None else self.seeds[:self.mle_scenarios]
        # seed-major: every (family, strategy) advances together, so a run cut short
        # leaves the same seeds done for all of them
        return [(f, s, st) for s in self.seeds for f in self.families
                for st in self.strategies if st != "max_variance_mle" or s in mle]

    @property
    def paper_protocol(self) -> bool:
        return (self.budget_x, self.budget_y) == PAPER_BUDGETS


# ----------------------------------------------------------------------------- jobs


def job_name(family: str, seed: int, strategy: str) -> str:
    """The folder name of one job."""
    return f"{family}_s{seed:03d}_{strategy}"


def job_overrides(settings: Settings, family: str, seed: int, strategy: str,
                  n_candidates: tuple[int, int] = (100, 64)) -> list[str]:
    """The Hydra overrides of one job: the experiment, the strategy, the seed (the only
    source of randomness: scene, sensor noise, the random baseline's order), the budgets
    and, for the hard families, touching allowed by the robot's scene check."""
    bx, by = settings.budget_x, settings.budget_y
    if strategy == "full_grid":
        bx, by = n_candidates[0] - 6, n_candidates[1] - 4
    out = ["+experiment=hard", *STRATEGIES[strategy][0], f"seed={seed}",
           f"explore.budget_x={bx}", f"explore.budget_y={by}", f"hard.family={family}",
           f"hard.strategy={strategy}"]
    if family != "e1":
        out += ["scene.allow_touching=true", "scene.min_gap=0.0"]
    return out + list(settings.extra)


def truncated(result, chosen: dict[str, int]):
    """The exploration made of each direction's initial grid and first ``chosen[d]`` chosen
    probes (a prefix: what a budget of ``chosen[d]`` would have explored)."""
    from tactgp.tasks.explore import DirectionResult, ExplorationResult

    parts = []
    for r in result.directions:
        n = r.n_initial + int(chosen[r.direction])
        parts.append(DirectionResult(
            r.direction, r.candidates, order=r.order[:n], n_initial=r.n_initial,
            depths=r.depths[:n], contacts=r.contacts[:n],
            contact_objects=r.contact_objects[:n]))
    return ExplorationResult(parts)


def stop_points(result, threshold: float) -> dict[str, int]:
    """Chosen probes per direction when the stop rule at ``threshold`` fires: the first
    step whose statistic is below it (entry k: after k chosen probes), or all of them."""
    out = {}
    for r in result.directions:
        stat = r.stop_statistic
        n_chosen = len(r.order) - r.n_initial
        k = next((i for i, s in enumerate(stat) if s < threshold), n_chosen)
        out[r.direction] = min(k, n_chosen)
    return out


def score(report: dict) -> dict:
    """What exploration is for, from one localisation report (scene known)."""
    matched = [o for o in report["objects"] if "centre_error" in o]
    return {
        "n_probes": int(report["n_probes"]),
        "localised": bool(report["localised"]),
        "n_clusters": len(report["objects"]),
        "n_true": int(report["n_true"]),
        "objects_localised": int(sum(bool(o["within_tolerance"]) for o in matched)),
        "centre_errors_mm": [1000 * o["centre_error"] for o in matched],
        "yaw_errors_deg": [math.degrees(o["yaw_error"]) for o in matched],
        "nmi": report.get("nmi"),
    }


def oracle_score(result, scene, catalogue) -> dict:
    """Diagnostic: the localisation with every contact grouped by the object it touched
    (the simulator's label; scoring only), the same face boxes and criterion."""
    from tactgp.perception.localisation import face_box, localisation_errors

    pts = result.tactile_point_cloud
    owner = np.array([o or "" for o in result.point_objects])
    dirs = np.array([r.direction for r in result.directions for _ in r.tactile_point_cloud])
    names = [p.name for p in scene.objects]
    est = [face_box(pts[owner == n], dirs[owner == n]) for n in names
           if np.sum(owner == n) >= 5]
    true_xy = np.array([p.position for p in scene.objects], dtype=float)
    true_yaw = np.array([p.yaw for p in scene.objects], dtype=float)
    size = np.array([catalogue[n].size for n in names], dtype=float)
    err = localisation_errors(est, true_xy, true_yaw, size)
    ok = (err.centre <= 0.030) & (err.yaw <= math.radians(15.0))
    return {"objects_localised": int(ok.sum()),
            "localised": bool(len(est) == len(names) and ok.all())}


def run_job(cfg: DictConfig, folder: Path) -> dict:
    """One (family, seed, strategy) job on its composed config: ``folder/result.json``;
    returns the progress line's numbers."""
    import torch
    from hydra.core.hydra_config import HydraConfig

    from tactgp.robot.objects import load_catalogue
    from tactgp.tasks.explore import explore, localise_exploration
    from tactgp.tasks.from_config import (
        exploration_settings,
        localisation_settings,
        make_robot,
        make_workspace,
        stop_rule,
    )
    from tactgp.tasks.scene_families import family_scene, min_pair_gaps

    family, seed, strategy = str(cfg.hard.family), int(cfg.seed), str(cfg.hard.strategy)
    torch.manual_seed(seed)
    settings = settings_from(cfg, own_overrides(HydraConfig.get().overrides.task, JOB_KEYS))
    ws = make_workspace(cfg)
    overrides = job_overrides(settings, family, seed, strategy, n_candidates(cfg))
    _check_protocol(cfg, settings, strategy)
    catalogue = load_catalogue()
    scene = family_scene(family, catalogue, seed, ws)
    robot = make_robot(cfg, scene, catalogue, ws)
    ex = exploration_settings(cfg)
    loc = localisation_settings(cfg)
    mode = str(cfg.explore.probe_mode)
    t0 = time.time()
    result = explore(lambda d, c: robot.probe(d, c, mode=mode), ws, cfg.model.regression,
                     cfg.acquisition.probe, budgets=ex["budgets"], tau=0.0,
                     directions=tuple(cfg.explore.directions), initial=ex["initial"],
                     stop=stop_rule(cfg))
    t_explore = time.time() - t0

    def localise(chosen: dict[str, int], **changed) -> dict:
        rep = localise_exploration(truncated(result, chosen), scene=scene,
                                   catalogue=catalogue, workspace=ws, **{**loc, **changed})
        return score(rep)

    budgets = {r.direction: len(r.order) - r.n_initial for r in result.directions}
    checkpoints = []
    if strategy != "full_grid":
        total = sum(budgets.values())
        n_steps = max(1, round(total / settings.checkpoint_every))
        seen = set()
        for c in range(n_steps + 1):
            chosen = {d: round(c / n_steps * b) for d, b in budgets.items()}
            key = tuple(chosen.values())
            if key not in seen:
                seen.add(key)
                checkpoints.append(localise(chosen))
    final = (checkpoints[-1] if checkpoints and checkpoints[-1]["n_probes"] == result.n_probes
             else localise(budgets))
    stops = {}
    if strategy != "full_grid":
        for t in settings.stop_thresholds:
            chosen = stop_points(result, t)
            stops[f"{t:g}"] = {"chosen": chosen, **localise(chosen)}
    record = {
        "family": family, "seed": seed, "strategy": strategy, "split": settings.split,
        "overrides": overrides, "scene": scene.to_dict(),
        "min_gaps_mm": [1000 * g for g in min_pair_gaps(scene, catalogue)],
        "explore_s": t_explore, "elapsed_s": time.time() - t0,
        "n_probes": result.n_probes,
        "directions": {r.direction: {
            "n_initial": r.n_initial, "order": [int(i) for i in r.order],
            "depths": [float(v) for v in r.depths],
            "contacts": [None if not np.all(np.isfinite(c)) else [float(v) for v in c]
                         for c in r.contacts],
            "objects": list(r.contact_objects),
            "stop_statistic": [float(v) for v in r.stop_statistic],
        } for r in result.directions},
        "localisation": loc,
        "checkpoints": checkpoints, "final": final, "stops": stops,
        # the full budget localised without the re-cut (a diagnostic of what it adds)
        "final_without_recut": (localise(budgets, recut=False) if loc.get("recut")
                                else final),
        "oracle": oracle_score(result, scene, catalogue),
    }
    write_json_atomic(folder / "result.json", record, indent=1)
    return {"elapsed_s": record["elapsed_s"], "localised": final["localised"],
            "objects": final["objects_localised"]}


def describe(summary: dict) -> str:
    """The progress line's detail of one finished job."""
    return f"localised {summary.get('localised')} ({summary.get('objects')} objects)"


def n_candidates(cfg: DictConfig) -> tuple[int, int]:
    """Start positions of the X and Y start planes (``full_grid`` probes them all)."""
    from tactgp.tasks.from_config import make_workspace

    ws = make_workspace(cfg)
    return len(ws.candidates("X+")), len(ws.candidates("Y-"))


def _check_protocol(cfg, settings: Settings, strategy: str) -> None:
    """Fail loudly if the composed config does not say what the experiment needs."""
    problems = []
    if str(cfg.explore.probe_mode) != "geometric":
        problems.append(f"probe_mode {cfg.explore.probe_mode!r}")
    if tuple(cfg.explore.directions) != DIRECTIONS:
        problems.append(f"directions {list(cfg.explore.directions)}")
    if [list(cfg.explore.initial_grid_x), list(cfg.explore.initial_grid_y)] != [[3, 2], [2, 2]]:
        problems.append("initial grids")
    if str(cfg.explore.stop) != "boundary_entropy" or float(cfg.explore.stop_threshold) != 0:
        problems.append("the stop rule must be recorded without stopping "
                        "(explore.stop=boundary_entropy, explore.stop_threshold=0)")
    if strategy != "full_grid" and (int(cfg.explore.budget_x), int(cfg.explore.budget_y)) != (
            settings.budget_x, settings.budget_y):
        problems.append("budgets")
    if problems:
        raise ConfigError("configs/experiment/hard.yaml no longer gives the experiment's "
                          "protocol: " + "; ".join(problems))


# ------------------------------------------------------------------------------ main


def settings_from(cfg: DictConfig, extra: Sequence[str] = ()) -> Settings:
    """The run's :class:`Settings` from the composed ``+experiment=hard`` config.

    Raises:
        ConfigError: an unknown family, strategy, split or stage, or no scenario.
    """
    from tactgp.tasks.scene_families import FAMILIES

    h = cfg.hard
    if str(h.stage) not in STAGES:
        raise ConfigError(f"hard.stage must be one of {', '.join(STAGES)}, got {h.stage!r}")
    if str(h.split) not in SPLITS:
        raise ConfigError(f"hard.split must be one of {', '.join(SPLITS)}, got {h.split!r}")
    bad = [f for f in h.families if f not in FAMILIES]
    if bad or not h.families:
        raise ConfigError(f"hard.families must be a non-empty list of {', '.join(FAMILIES)}, "
                          f"got {list(h.families)}")
    bad = [s for s in h.strategies if s not in STRATEGIES]
    if bad or not h.strategies:
        raise ConfigError(f"hard.strategies must be a non-empty list of "
                          f"{', '.join(STRATEGIES)}, got {list(h.strategies)}")
    first, count = SPLITS[str(h.split)]
    if h.quick:
        count = 1
    elif h.scenarios is not None:
        count = int(h.scenarios)
    seeds = [int(s) for s in h.seeds] if h.seeds is not None else list(range(first, first + count))
    if not seeds:
        raise ConfigError(f"hard needs at least one scenario: hard.scenarios={h.scenarios}, "
                          f"hard.seeds={h.seeds}")
    lo, hi = SPLITS["heldout"][0], SPLITS["heldout"][0] + SPLITS["heldout"][1]
    if str(h.split) == "tuning" and any(lo <= s < hi for s in seeds):
        raise ConfigError(f"hard.split=tuning may not use held-out seeds {lo}..{hi - 1}, "
                          f"got {seeds}")
    every = h.checkpoint_every
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ConfigError(f"hard.checkpoint_every must be a positive number of probes, "
                          f"got {every!r}")
    thresholds = ([float(t) for t in h.stop_grid] if str(h.split) == "tuning"
                  else [float(h.stop_threshold)])
    if any(not 0 < t <= 1 for t in thresholds):
        raise ConfigError(f"stop thresholds must be in (0, 1] bits, got {thresholds}")
    bx, by = ((4, 4) if h.quick else (int(cfg.explore.budget_x), int(cfg.explore.budget_y)))
    mle = None if h.mle_scenarios is None else int(h.mle_scenarios)
    return Settings(families=[str(f) for f in h.families],
                    strategies=[str(s) for s in h.strategies], seeds=seeds,
                    split=str(h.split), budget_x=bx, budget_y=by,
                    checkpoint_every=int(every), stop_thresholds=thresholds,
                    mle_scenarios=mle, extra=list(extra))


#: The keys the study's settings and jobs set: a user's override of one is not an "extra".
JOB_KEYS = ("hard.", "explore.budget_x", "explore.budget_y", "acquisition/probe", "seed",
            "scene.allow_touching", "scene.min_gap", "model/regression",
            "model.regression.hyperparameters")


def plan(cfg: DictConfig, overrides: Sequence[str]) -> Plan:
    """The study's sweep: every (family, seed, strategy) job and where it publishes."""
    settings = settings_from(cfg, own_overrides(overrides, JOB_KEYS))
    h = cfg.hard
    default = ("hard_quick" if h.quick else "hard_tuning" if settings.split == "tuning"
               else "hard")
    out = Path(str(h.out_dir)) if h.out_dir else REPO / "runs" / default
    n_cand = n_candidates(cfg)
    jobs = [Job(job_name(f, seed, st), tuple(job_overrides(settings, f, seed, st, n_cand)[1:]))
            for f, seed, st in settings.jobs()]
    paper_scale = (settings.split == "heldout" and settings.paper_protocol
                   and not settings.extra and not h.quick
                   and len(settings.seeds) >= SPLITS["heldout"][1]
                   and set(settings.families) == set(FAMILY_NAMES)
                   and set(settings.strategies) == set(STRATEGIES))
    target, forced = publish_target(h.publish, REPO / "docs" / "results" / "hard")
    stage = str(h.stage)
    if stage == "stop_grid" and settings.split != "tuning":
        raise ConfigError("hard.stage=stop_grid chooses the stop's settings: it runs on "
                          "hard.split=tuning only")
    return Plan(out=out, jobs=jobs, settings=asdict(settings),
                merge=("seeds", "strategies", "families"), run=stage in ("all", "run"),
                report=stage != "run", publish=None if stage == "stop_grid" else target,
                paper_scale=paper_scale, force_publish=forced, workers=int(h.workers),
                context={"settings": settings, "stage": stage})


def report(cfg: DictConfig, plan: Plan) -> None:
    """The report stage, or (``hard.stage=stop_grid``) the stop rule's tuning grid."""
    from tactgp.experiments import e_hard_report as rep

    settings, h = plan.context["settings"], cfg.hard
    if plan.context["stage"] == "stop_grid":
        rep.write_stop_grid(plan.out, [float(z) for z in h.stop_z_grid],
                            settings.stop_thresholds)
        return
    threshold = (float(h.stop_threshold) if settings.split == "heldout"
                 else settings.stop_thresholds[0])
    rep.make_report(plan.out, threshold)
    if settings.split == "tuning":
        rep.tuning_table(plan.out, settings.stop_thresholds)


SWEEP = Experiment(name="hard", prog="tactgp-e-hard", doc=__doc__, plan=plan,
                   run_job=run_job, report=report, describe=describe,
                   job_keys=("hard.family", "seed", "hard.strategy"))


def main(argv: Sequence[str] | None = None) -> int:
    """``tactgp-e-hard [overrides]`` (``python -m tactgp.experiments.e_hard``): see the
    module's docstring and ``--help``."""
    return run_main("tactgp.experiments.e_hard", argv)


if __name__ == "__main__":
    sys.exit(main())
