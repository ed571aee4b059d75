r"""The whole method on one robot: explore, learn, recognise (the demo's main job).

1. **Explore and localise** the workspace (Algorithm 1, :mod:`tactgp.tasks.explore`).
2. **Learn** the localised objects actively (Algorithm 2, :func:`~tactgp.tasks.learn.
   learn_objects`): every action runs on the simulated robot at the object's estimated
   pose (:func:`robot_sampler`). The robot does not know what the objects are: each
   localised object is a class ("object 0", "object 1", ...); the simulation's names
   are used only to score the result.
3. **Re-arrange** the same objects (a new layout from ``recognise.layout_seed``), explore
   and localise that workspace with a fresh robot, and
4. **recognise** every localised object: discrimination (Algorithm 3) over the learned
   objects, or target search (Algorithm 4) for ``recognise.target`` with
   ``recognise.n_unknown`` learned objects replaced by never-learned catalogue objects.

Choices where the method is silent (written here as docs/method.md asks):

- An object whose one-shot start action fails on the robot (e.g. a box that merged two
  objects, too wide to grasp) is not learned; it is listed in ``learning.json`` with the
  error. Learning needs at least two learned objects.
- With ``robot.join_pieces``, two clusters one straight object runs through (touched
  across their gap, :mod:`tactgp.tasks.pieces`) become one object before learning and
  before recognising; ``summary.json`` lists the joins (``joined_pieces``).
- Each learned object is named after the true object its cluster matched (Hungarian on
  centres, :func:`~tactgp.tasks.explore.localise_exploration`) for scoring only.
- In the re-arranged workspace a true object that localisation missed, or whose actions
  failed, counts as a wrong decision (docs/experiments.md E4); the summary lists both. A
  cluster that no true object was matched to (an object split in two, stray contacts)
  is examined like any other (the robot cannot tell), listed, and not scored.
- A CoM sample is one whole binary search of lifts (as in E2), its feature eta with the
  paper's torque condition (gamma = 0.9, ``learn.com_gamma``).

Files (``run_dir``): ``learn/`` and ``recognise/`` each hold the exploration's files
(:func:`tactgp.tasks.from_config.explore_scene`) and a Rerun recording ``run.rrd``;
``learning.json`` (the samples, entropies, failed objects), ``decisions.csv`` and
``summary.json`` (its ``decisions`` also hold each object's recognition: every action's
``observations``, property and features, and the ``beliefs`` before and after each).
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from tactgp.errors import (
    ActionFailedError,
    ConfigError,
    PieceError,
    RobotError,
)
from tactgp.recording import RobotLogger
from tactgp.robot.objects import load_catalogue
from tactgp.robot.refine import RefineOptions
from tactgp.robot.robot import TactileRobot
from tactgp.robot.scene import Scene, generate_scene
from tactgp.tasks.acting import DESCRIPTORS, estimates_from_report, robot_sampler
from tactgp.tasks.calibration import check_calibration
from tactgp.tasks.from_config import (
    exploration_settings,
    explore_scene,
    load_scene,
    localisation_settings,
    make_robot,
    make_workspace,
    summary_table,
)
from tactgp.tasks.learn import LearnResult, learn_objects, resolve_properties
from tactgp.tasks.pieces import join_pieces
from tactgp.tasks.pool_calibration import pool_exponents
from tactgp.tasks.recognise import (
    ObservationModel,
    discriminate,
    search_target,
    target_observation_model,
)

#: ``recognise.task`` values.
TASKS = ("discriminate", "target_search")
@dataclass
class ChainResult:
    """What the chain produced (see the module docstring for the files)."""

    learned: list[str]                      # per class: the true object it matched
    failed_learning: dict[int, str]         # localised object -> why it was not learned
    learning: LearnResult | None
    rows: list[dict] = field(default_factory=list)   # one per true object of layout 2
    accuracy: float = float("nan")
    seconds: float = 0.0
    rrd: list[Path] = field(default_factory=list)
    task: str = "discriminate"
    # per phase ("learn", "recognise"): the robot's disturbance summary (objects it moved)
    disturbances: dict[str, dict] = field(default_factory=dict)


def check_chain_config(cfg: DictConfig, n_objects: int | None = None) -> None:
    """Fail before anything runs on settings that cannot work, naming the value.

    Raises:
        ConfigError: a budget below the one-shot start (K properties x the scene's
            objects: ``n_objects``, default ``scene.n_objects``), thresholds outside
            (0, 1) or misordered, max_actions < 1, an
            unknown task, descriptor or property, a layout seed that is neither a
            non-negative integer nor null, a target that is not one of the scene's
            objects, more unknown objects than the catalogue holds, or a robot switch
            (``touch_ends``, ``relocalise``, ``join_pieces``) that is not a boolean.
    """
    props = resolve_properties(list(cfg.learn.properties))
    n = int(cfg.scene.n_objects if n_objects is None else n_objects)
    budget = cfg.learn.budget
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < len(props) * n:
        raise ConfigError(
            f"learn.budget must be an integer >= the {len(props) * n} one-shot start "
            f"samples ({len(props)} properties x {n} objects), got {budget!r}")
    rc = cfg.recognise
    if rc.task not in TASKS:
        raise ConfigError(f"recognise.task must be one of {TASKS}, got {rc.task!r}")
    for key in ("threshold", "target_threshold", "non_target_threshold"):
        v = rc[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < 1:
            raise ConfigError(f"recognise.{key} must be in (0, 1), got {v!r}")
    if rc.non_target_threshold >= rc.target_threshold:
        raise ConfigError(f"recognise.non_target_threshold ({rc.non_target_threshold}) must "
                          f"be below recognise.target_threshold ({rc.target_threshold})")
    m = rc.max_actions
    if isinstance(m, bool) or not isinstance(m, int) or m < 1:
        raise ConfigError(f"recognise.max_actions must be an integer >= 1, got {m!r}")
    if cfg.learn.texture_descriptor not in DESCRIPTORS:
        raise ConfigError(f"learn.texture_descriptor must be one of {DESCRIPTORS}, "
                          f"got {cfg.learn.texture_descriptor!r}")
    g = cfg.learn.com_gamma
    if isinstance(g, bool) or not isinstance(g, (int, float)) or not -1 <= g <= 1:
        raise ConfigError(f"learn.com_gamma must be a number in [-1, 1] (a correlation "
                          f"threshold), got {g!r}")
    check_calibration(rc.get("calibration", "none"))
    if rc.get("calibration", "none") == "pool":
        pool_exponents_of(cfg)
    layout_seed(cfg)
    for key in ("touch_ends", "relocalise", "join_pieces"):
        v = cfg.robot.get(key, False)
        if not isinstance(v, bool):
            raise ConfigError(f"robot.{key} must be true or false, got {v!r}")
    if rc.task == "target_search":
        k = rc.n_unknown
        if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < n:
            raise ConfigError(f"recognise.n_unknown must be an integer in [0, {n - 1}] "
                              f"(objects replaced by never-learned ones), got {k!r}")


def pool_exponents_of(cfg: DictConfig) -> dict[str, float]:
    """The ``pool`` calibration's exponents for this run's classifier, texture
    descriptor, CoM feature, update and task (:mod:`tactgp.tasks.pool_calibration`)."""
    return pool_exponents(cfg.model.classification, str(cfg.learn.texture_descriptor),
                          float(cfg.learn.com_gamma), bool(cfg.recognise.prior_correction),
                          task=str(cfg.recognise.task))


def refine_options(cfg: DictConfig) -> RefineOptions:
    """The touch refinement's limits from ``robot.refine_max_yaw_deg`` and
    ``robot.refine_max_shift``: corrections up to the localisation criterion's 15 degrees
    are accepted here (a localised object may be that far off; the refinement's own
    default, 10 degrees, covers E2's errors)."""
    return RefineOptions(max_yaw_correction=math.radians(float(cfg.robot.refine_max_yaw_deg)),
                         max_shift=float(cfg.robot.refine_max_shift))


def _config_sampler(cfg: DictConfig, robot: TactileRobot, estimates, on_sample
                    ) -> Callable[[int, str], np.ndarray]:
    """:func:`robot_sampler` with the chain's settings (``learn`` and ``robot``)."""
    return robot_sampler(robot, estimates, texture_descriptor=str(cfg.learn.texture_descriptor),
                         com_gamma=float(cfg.learn.com_gamma), refine=refine_options(cfg),
                         touch_ends=bool(cfg.robot.get("touch_ends", False)),
                         relocalise=bool(cfg.robot.get("relocalise", False)),
                         on_sample=on_sample)


def _target_index(target: object, learned: Sequence[str]) -> int:
    """The learned class index of ``recognise.target`` (a learned object's true name or
    its class index)."""
    if isinstance(target, str) and target in learned:
        return list(learned).index(target)
    if isinstance(target, int) and not isinstance(target, bool) and 0 <= target < len(learned):
        return target
    raise ConfigError(f"recognise.target {target!r} is not among the learned objects "
                      f"{list(learned)} (a name or a class index)")


def _feature_text(x: np.ndarray) -> str:
    """A feature vector for the progress lines: its first three values."""
    return f"{np.array2string(x[:3], precision=3)}{' ...' if x.size > 3 else ''}"


def _log(show: bool, msg: str) -> None:
    if show:
        print(msg, flush=True)


def run_chain(cfg: DictConfig, run_dir: Path, *, show_progress: bool = True) -> ChainResult:
    """Explore, learn, re-arrange, explore again, recognise (module docstring).

    Raises:
        ConfigError: bad settings (:func:`check_chain_config`), fewer than two
            learnable objects, or a target not among the learned objects.
        RobotError: an action failed during the chosen learning samples.
    """
    t0 = time.perf_counter()
    torch.manual_seed(int(cfg.seed))
    catalogue = load_catalogue()
    workspace = make_workspace(cfg)
    scene1 = load_scene(cfg, catalogue, workspace)
    check_chain_config(cfg, len(scene1.objects))
    exploration_settings(cfg)
    localisation_settings(cfg)
    if cfg.recognise.task == "target_search" and isinstance(cfg.recognise.target, str) and (
            cfg.recognise.target not in [p.name for p in scene1.objects]):
        raise ConfigError(f"recognise.target {cfg.recognise.target!r} is not among the "
                          f"objects to learn {[p.name for p in scene1.objects]}")
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    props = resolve_properties(list(cfg.learn.properties))
    show = show_progress
    rrds: list[Path] = []
    joins: dict[str, list[dict]] = {"learn": [], "recognise": []}

    def logger_for(name: str) -> RobotLogger | None:
        if not cfg.run.rerun:
            return None
        path = run_dir / name / "run.rrd"
        rrds.append(path)
        return RobotLogger(path, recording_id=f"{run_dir.name}-{name}")

    # 1-2. Explore, localise and learn the first layout.
    log1 = logger_for("learn")
    try:
        robot1 = make_robot(cfg, scene1, catalogue, workspace, log1)
        _log(show, f"[1/4] exploring a {len(scene1.objects)}-object workspace by touch "
                   f"({cfg.explore.probe_mode} probes)")
        _, report1 = explore_scene(cfg, robot1, scene1, catalogue, run_dir / "learn", log1,
                                   show_progress=show)
        _log(show, summary_table(scene1, report1))
        report1, joins["learn"] = _join_pieces(cfg, robot1, report1, show)
        estimates = estimates_from_report(report1)
        names1 = [o.get("true_object") or f"object {k}"
                  for k, o in enumerate(report1["objects"])]
        learning, learned_idx, failed, learned = _learn(cfg, robot1, estimates, names1, props,
                                                        log1, show, len(scene1.objects))
    finally:
        if log1 is not None:
            log1.close()
    (run_dir / "learning.json").write_text(json.dumps(_learning_record(
        learning, learned, learned_idx, failed), indent=1))

    # 3. The re-arranged workspace.
    target = (_target_index(cfg.recognise.target, learned)
              if cfg.recognise.task == "target_search" else None)
    scene2, unknown = _rearranged(cfg, scene1, catalogue, workspace,
                                  keep=None if target is None else learned[target])
    log2 = logger_for("recognise")
    try:
        robot2 = make_robot(cfg, scene2, catalogue, workspace, log2, seed_offset=1)
        _log(show, f"[3/4] re-arranged workspace (layout seed {layout_seed(cfg)}): "
                   "exploring and localising again")
        _, report2 = explore_scene(cfg, robot2, scene2, catalogue, run_dir / "recognise",
                                   log2, show_progress=show)
        _log(show, summary_table(scene2, report2))
        report2, joins["recognise"] = _join_pieces(cfg, robot2, report2, show)
        estimates2 = estimates_from_report(report2)
        rows = _recognise(cfg, robot2, estimates2, report2, scene2, learning, learned,
                          unknown, target, log2, show)
    finally:
        if log2 is not None:
            log2.close()
    correct = [r["correct"] for r in rows if r["true_object"] is not None]
    result = ChainResult(learned=learned, failed_learning=failed, learning=learning, rows=rows,
                         accuracy=float(np.mean(correct)) if correct else float("nan"),
                         seconds=time.perf_counter() - t0, rrd=rrds,
                         task=str(cfg.recognise.task),
                         disturbances={"learn": robot1.disturbance_summary(),
                                       "recognise": robot2.disturbance_summary()})
    _write_decisions(run_dir / "decisions.csv", rows)
    (run_dir / "summary.json").write_text(json.dumps({
        "task": result.task, "learned": learned, "layout_seed": layout_seed(cfg),
        "failed_learning": {str(k): v for k, v in failed.items()},
        "accuracy": result.accuracy, "seconds": result.seconds,
        "disturbances": result.disturbances, "joined_pieces": joins,
        "decisions": rows, "rrd": [str(p) for p in rrds]}, indent=1))
    return result


def _join_pieces(cfg, robot, report: dict, show: bool) -> tuple[dict, list[dict]]:
    """With ``robot.join_pieces``, touch the gaps of clusters one box explains and join
    those one object runs through (:func:`tactgp.tasks.pieces.join_pieces`); the report
    with each joined pair as one object (named, for scoring, after whichever of the two
    a true object was matched to), and the joins."""
    if not bool(cfg.robot.get("join_pieces", False)):
        return report, []
    estimates, joins = join_pieces(robot, estimates_from_report(report))
    if not joins:
        return report, []
    objects = [dict(o) for o in report["objects"]]
    records = []
    for jn in joins:
        kept, dropped = objects[jn.kept], objects[jn.dropped]
        truth = kept.get("true_object") or dropped.get("true_object")
        records.append({"kept": jn.kept, "dropped": jn.dropped,
                        "estimate": jn.estimate.to_dict(),
                        "widths_mm": [round(w * 1e3, 1) for w in jn.widths],
                        "true_objects": [kept.get("true_object"), dropped.get("true_object")]})
        _log(show, f"      clusters {jn.kept} and {jn.dropped}: one object runs through the "
                   f"gap (touched widths {', '.join(f'{w * 1e3:.0f}' for w in jn.widths)} mm)"
                   f"; joined as a {jn.estimate.size[0] * 1e3:.0f} mm box")
        kept.update(jn.estimate.to_dict(), true_object=truth, within_tolerance=None,
                    joined=True)
    out = dict(report)
    out["objects"] = [o for o, e in zip(objects, estimates) if e is not None]
    return out, records


def _learn(cfg, robot, estimates, names, props, logger, show, n_true):
    """One-shot start on every localised object (dropping those whose actions fail), then
    ATOL's chosen samples. Returns (result, learned indices, failures, learned names)."""
    lc = cfg.learn
    start: dict[tuple[int, str], np.ndarray] = {}
    failed: dict[int, str] = {}
    n_actions = [0]

    def on_sample(i, prop, x, seconds):
        n_actions[0] += 1
        _log(show, f"      sample {n_actions[0]:>2}: {prop:<9} on object {i} "
                   f"({names[i]}): {_feature_text(x)}  {seconds:.1f} s")

    sample = _config_sampler(cfg, robot, estimates, on_sample)
    _log(show, f"[2/4] learning the objects actively: one-shot start, then "
               f"{cfg.acquisition.learning._target_.rsplit('.', 1)[-1]} up to "
               f"{lc.budget} samples in all")
    for i in range(len(estimates)):
        try:
            for prop in props:
                start[i, prop] = sample(i, prop)
        except RobotError as exc:
            failed[i] = str(exc)
            _log(show, f"      object {i} ({names[i]}) cannot be learned: {exc}")
    learned_idx = [i for i in range(len(estimates)) if i not in failed]
    if len(learned_idx) < 2:
        raise ConfigError(f"learning needs at least 2 localised objects whose actions "
                          f"succeed; got {len(learned_idx)} of {len(estimates)} localised")
    budget = int(lc.budget) - len(props) * (n_true - len(learned_idx))
    budget = max(budget, len(props) * len(learned_idx))

    def replay_then_act(c: int, prop: str) -> np.ndarray:
        i = learned_idx[c]
        x = start.pop((i, prop), None)
        return x if x is not None else sample(i, prop)

    def observer(res: LearnResult) -> None:
        if logger is not None and res.samples:
            s = res.samples[-1]
            logger.log_learning(len(res.samples), res.pair_entropy[-1], props,
                                (s.object_index, s.property) if len(res.samples) > res.n_start
                                else None)

    result = learn_objects(replay_then_act, len(learned_idx), cfg.model.classification,
                           cfg.acquisition.learning, properties=props, budget=budget,
                           retune_every=int(lc.retune_every), observer=observer)
    learned = [names[i] for i in learned_idx]
    return result, learned_idx, failed, learned


def _learning_record(result: LearnResult, learned, learned_idx, failed) -> dict:
    return {
        "learned": learned, "localised_index": learned_idx,
        "failed": {str(k): v for k, v in failed.items()},
        "samples": [{"object": s.object_index, "property": s.property,
                     "features": np.asarray(s.features).tolist()} for s in result.samples],
        "n_start": result.n_start, "mean_entropy": result.mean_entropy,
        "stopped_by": result.stopped_by,
    }


LAYOUT_SEED_OFFSET = 1000


def layout_seed(cfg: DictConfig) -> int:
    """The re-arranged layout's seed: ``recognise.layout_seed``, or when it is null
    ``LAYOUT_SEED_OFFSET + seed``, so every run seed re-arranges its objects its own way
    (a fixed default gave every seed the same second-layout poses).

    Raises:
        ConfigError: a layout seed that is not a non-negative integer or null.
    """
    v = cfg.recognise.get("layout_seed", None)
    if v is None:
        return LAYOUT_SEED_OFFSET + int(cfg.seed)
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise ConfigError(f"recognise.layout_seed must be a non-negative integer or null "
                          f"(null: {LAYOUT_SEED_OFFSET} + seed), got {v!r}")
    return v


def _rearranged(cfg, scene1: Scene, catalogue, workspace, keep: str | None
                ) -> tuple[Scene, list[str]]:
    """The second layout: the first layout's objects at new poses; for target search,
    ``n_unknown`` of them (never ``keep``, the target) swapped for never-learned ones."""
    names = [p.name for p in scene1.objects]
    unknown: list[str] = []
    rc = cfg.recognise
    if rc.task == "target_search" and rc.n_unknown:
        rng = np.random.default_rng(layout_seed(cfg))
        replaceable = [n for n in names if n != keep]
        out = set(rng.choice(replaceable, size=int(rc.n_unknown), replace=False).tolist())
        pool = [n for n in catalogue if n not in names]
        unknown = rng.choice(pool, size=len(out), replace=False).tolist()
        names = [n for n in names if n not in out] + unknown
    min_gap = 0.0 if cfg.scene.allow_touching else float(cfg.scene.min_gap)
    scene = generate_scene(catalogue, len(names), layout_seed(cfg), workspace,
                           min_gap=min_gap, names=names,
                           allow_touching=bool(cfg.scene.allow_touching))
    return scene, unknown


def _recognise(cfg, robot, estimates, report, scene, learning, learned, unknown, target,
               logger, show) -> list[dict]:
    rc = cfg.recognise
    calibration = str(rc.get("calibration", "none"))
    exponents = pool_exponents_of(cfg) if calibration == "pool" else None
    if target is None:
        model = ObservationModel.from_learning(learning, class_names=tuple(learned),
                                               calibration=calibration, exponents=exponents)
    else:
        features, labels = learning.training_data()
        model = target_observation_model(cfg.model.classification, features, labels, target,
                                         calibration=calibration, exponents=exponents)
    names2 = [o.get("true_object") for o in report["objects"]]
    step = 0

    observed: dict[int, list[dict]] = {}   # per object: each action's features

    def on_sample(i, prop, x, seconds):
        _log(show, f"      {prop:<9} on object {i}: {_feature_text(x)}  {seconds:.1f} s")
        observed.setdefault(i, []).append(
            {"property": prop, "features": np.asarray(x, dtype=float).round(6).tolist()})

    act = _config_sampler(cfg, robot, estimates, on_sample)

    pieces: dict[int, int] = {}   # object dropped as a piece -> the object it belongs to

    def sample(i: int, prop: str) -> np.ndarray:
        try:
            return act(i, prop)
        except ActionFailedError as exc:
            _log(show, f"      {prop:<9} on object {i} failed: {exc}")
            if isinstance(exc, PieceError):
                pieces[exc.index] = exc.of
            raise

    what = ("discriminating" if target is None
            else f"searching for the target {learned[target]!r}")
    selector = cfg.acquisition.action._target_.rsplit('.', 1)[-1]
    _log(show, f"[4/4] {what} with {selector}: every localised object until "
               f"MAP > {rc.threshold if target is None else rc.target_threshold} or "
               f"{rc.max_actions} actions")
    def judge(row: dict, truth: str | None) -> bool:
        """Whether ``row``'s decision is right for the true object ``truth``."""
        if target is None:
            return truth is not None and row["decision"] == truth
        return row["steps"] > 0 and (row["decision"] == "target") == (
            truth == learned[target])

    rows = []
    for j in range(len(estimates)):
        truth = names2[j]  # None: a cluster no true object was matched to
        row = {"object": j, "true_object": truth, "localised": True,
               "within_tolerance": report["objects"][j].get("within_tolerance", False)}
        try:
            if target is None:
                out = discriminate(sample, j, model, cfg.acquisition.action,
                                   threshold=float(rc.threshold), max_actions=int(rc.max_actions),
                                   prior_correction=bool(rc.prior_correction), step=step)
                decision = (None if out.steps == 0 and out.stopped_by == "action_failed"
                            else learned[out.decision])
                row.update(decision=decision, steps=out.steps, actions=" ".join(out.actions),
                           belief=float(out.beliefs[-1].max()), stopped_by=out.stopped_by)
                trace = out.beliefs
            else:
                (out,) = search_target(
                    sample, [j], model, cfg.acquisition.action,
                    target_threshold=float(rc.target_threshold),
                    non_target_threshold=float(rc.non_target_threshold),
                    max_actions=int(rc.max_actions),
                    prior_correction=bool(rc.prior_correction), step=step)
                row.update(decision=(None if out.steps == 0 else
                                     "target" if out.is_target else "non-target"),
                           steps=out.steps, actions=" ".join(out.actions),
                           belief=float(out.p_target[-1]), stopped_by=out.stopped_by,
                           unknown=truth in unknown)
                trace = np.stack([1 - out.p_target, out.p_target], axis=1)
            row["correct"] = judge(row, truth)
            step += out.steps
        except RobotError as exc:
            row.update(decision=None, steps=0, actions="", belief=float("nan"),
                       stopped_by=f"robot error: {exc}", correct=False)
            trace = None
        row["observations"] = observed.get(j, [])
        if trace is not None:
            row["beliefs"] = np.asarray(trace, dtype=float).round(4).tolist()
        if logger is not None and trace is not None:
            classes = list(learned) if target is None else ["non-target", "target"]
            logger.log_beliefs(f"object_{j}", trace, classes, out.actions)
        _log(show, f"      object {j} (truly {truth}): {row['decision']} after {row['steps']} "
                   f"actions [{row['actions']}] -> {'right' if row['correct'] else 'WRONG'}")
        rows.append(row)
    _score_pieces(rows, pieces, judge, unknown, show)
    found = set(names2)
    for p in scene.objects:
        if p.name not in found:
            rows.append({"object": None, "true_object": p.name, "localised": False,
                         "decision": None, "steps": 0, "actions": "", "belief": float("nan"),
                         "stopped_by": "not localised", "correct": False})
    return rows


def _score_pieces(rows: list[dict], pieces: dict[int, int],
                  judge: Callable[[dict, str | None], bool], unknown: list[str], show: bool
                  ) -> None:
    """Score a true object whose cluster the robot dropped as a piece of another cluster
    (:class:`~tactgp.errors.PieceError`) by the decision on that cluster, when no true
    object was matched to it: the robot found by touch that the two are one object and
    decided that object (as :func:`_join_pieces` gives a joined object the truth of
    either cluster). The piece's row keeps its truth under ``piece_of``, and the other
    row records ``scored_for``; the rows' ``correct`` change accordingly (``judge(row,
    truth)``: whether the row's decision is right for that true object)."""
    for i, j in pieces.items():
        piece, whole = rows[i], rows[j]
        truth = piece["true_object"]
        piece["piece_of"] = j
        if truth is None or whole["true_object"] is not None:
            continue
        whole["true_object"] = truth
        whole["scored_for"] = i
        whole["correct"] = bool(judge(whole, truth))
        if "unknown" in whole:
            whole["unknown"] = truth in unknown
        whole["within_tolerance"] = piece["within_tolerance"]
        piece["true_object"] = None
        piece["correct"] = False
        piece["piece_true_object"] = truth
        _log(show, f"      object {i} (truly {truth}) is a piece of object {j}: {truth} is "
                   f"scored by object {j}'s decision {whole['decision']} -> "
                   f"{'right' if whole['correct'] else 'WRONG'}")


def _write_decisions(path: Path, rows: list[dict]) -> None:
    keys = ["object", "true_object", "localised", "within_tolerance", "decision", "correct",
            "steps", "actions", "belief", "stopped_by", "unknown"]
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


def summary_text(result: ChainResult) -> str:
    """The chain's summary: learned objects, decisions, steps, accuracy."""
    lines = [f"learned objects: {', '.join(result.learned)}"]
    if result.failed_learning:
        lines.append(f"not learned (actions failed): {len(result.failed_learning)} "
                     "localised object(s)")
    if result.learning is not None:
        h = result.learning.mean_entropy
        lines.append(f"learning: {len(result.learning.samples)} samples "
                     f"({result.learning.n_start} one-shot start); mean entropy "
                     f"{h[0]:.3f} -> {h[-1]:.3f} nats")
        if result.learning.stopped_by == "action_failed":
            lines.append(f"learning ended early, an action failed: {result.learning.failure}")
    lines.append(f"{'true object':<22} {'decision':<22} {'steps':>5}  actions")
    for r in result.rows:
        lines.append(f"{r['true_object'] or '(no match)':<22} {r['decision']!s:<22} "
                     f"{r['steps']:>5}  {r['actions'] or r['stopped_by']}")
    true_rows = [r for r in result.rows if r["true_object"] is not None]
    steps = [r["steps"] for r in true_rows if r["localised"] and r["decision"] is not None]
    lines.append(f"{result.task}: {sum(r['correct'] for r in true_rows)} / {len(true_rows)} "
                 f"objects right (accuracy {result.accuracy:.0%}); mean steps "
                 f"{np.mean(steps) if steps else float('nan'):.1f}; "
                 f"{sum(not r['localised'] for r in true_rows)} not localised, "
                 f"{sum(r['localised'] and not r.get('within_tolerance', True) for r in true_rows)}"
                 " localised beyond 30 mm / 15 deg, "
                 f"{sum(r['decision'] is None and r['localised'] for r in true_rows)} with "
                 f"failed actions, {len(result.rows) - len(true_rows)} extra cluster(s)")
    moves = {k: v["moves"] for k, v in result.disturbances.items()}
    if moves:
        lines.append("objects moved by the robot beyond the disturbance limits: "
                     + ", ".join(f"{k} {n}" for k, n in moves.items())
                     + (" (summary.json lists them)" if any(moves.values()) else ""))
    return "\n".join(lines)


__all__ = ["DESCRIPTORS", "TASKS", "ChainResult", "check_chain_config",
           "estimates_from_report", "robot_sampler", "run_chain", "summary_text"]
