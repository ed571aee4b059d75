"""E4, active object discrimination (docs/experiments.md E4; Kaboli et al. 2018 §8.2.3 A;
Figs. 15, 17).

For each of E3's groups, the observation models ATOL learned after its 45 samples (the
group's first repetition, all properties: re-learned deterministically with E3's
settings, :func:`e3.atol_model`, and checked against E3's saved run), then every one of
the group's 5 objects is discriminated in 5 trials (:func:`tactgp.tasks.recognise.
discriminate`: select-execute-update until MAP > 0.9 or 7 actions) with each action
selector: CMUM, EER and random. Each trial replays its own seeded sequence of recorded
outcomes, the same for every selector and belief update (common random numbers).

First, per group and inside its job, a re-arranged workspace of its 5 objects is explored
and localised on the simulated robot (:mod:`tactgp.experiments.layouts`, ``e4.localise``):
an object localisation missed (not matched within 30 mm and 15 degrees) is a wrong
decision in every trial, with every selector, and is counted separately (``not_localised``).

Replayed, not re-simulated: an observation is a recorded outcome of the simulated robot
(by default from the E2 test set, which no model was trained on; ``e4.observations=pool``
takes the training pool instead); the recordings carry E2's localisation error, which the
actions' touch refinement corrects on the robot (tactgp/robot/refine.py), so a localised
object is observed as E2 observed it.

Both belief updates are run: ``corrected`` (``p(z | o) ∝ p(o | z) / p_train(o)``, the
demo chain's) and ``paper`` (the classifier's output used directly; E4's and E5's
headline: docs/method.md, "Which update, measured").

One command::

    tactgp-e4                     # run (resumable), then the report
    tactgp-e4 e3.groups=2 e4.trials=1 e4.workers=1
    tactgp-e4 e4.stage=report

The groups are one Hydra sweep (:mod:`tactgp.experiments.runner`); writes
``runs/e4/jobs/g<group>/`` (``result.json``, ``layouts/``; a rerun skips finished groups),
the report into ``runs/e4/report/`` and, for a complete paper-scale run,
``docs/results/e4/`` (``report.md``, ``summary.csv``, ``decisions.csv``,
``fig15_17_discrimination.png``). Seeding: :func:`trial_seed`, nowhere else.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from tactgp.config import compose_config
from tactgp.errors import ConfigError
from tactgp.experiments import e3
from tactgp.experiments.data_roles import replay_note
from tactgp.experiments.io import write_atomic
from tactgp.experiments.layouts import localise_layout
from tactgp.experiments.pool import (
    PoolSampler,
    derive_seed,
    run_settings,
    write_table_csv,
)
from tactgp.experiments.runner import Experiment, Job, Plan, is_done, publish_target
from tactgp.experiments.runner import main as run_main
from tactgp.tasks.calibration import (
    HELD_OUT_CALIBRATIONS,
    check_calibration,
    expected_calibration_error,
)
from tactgp.tasks.recognise import ObservationModel, discriminate

#: This experiment's key in every derived seed.
EXPERIMENT = 4
#: The published values (docs/experiments.md E4).
PAPER_ACCURACY = {"cmum": 0.999, "eer": 0.924, "random": 0.932}
PAPER_STEPS_NOTE = "CMUM and EER up to 15% fewer decision steps than random"


# --- seeding: the one place ---------------------------------------------------------------


def trial_seed(settings: dict[str, Any], group: int, obj: int, trial: int) -> int:
    """The seed of one trial: its observation order and the random selector's draws."""
    return derive_seed(settings["e3"]["seed"], EXPERIMENT, group, obj, trial)


# --- settings -----------------------------------------------------------------------------


def make_settings(argv: Sequence[str] = (), experiment: str = "e4") -> dict[str, Any]:
    """Compose ``+experiment=<experiment>`` (e4, or e5 with the same fields) with Hydra
    overrides into :func:`settings_from`."""
    return settings_from(compose_config([f"+experiment={experiment}", *argv]), experiment)


def settings_from(cfg: DictConfig, experiment: str = "e4") -> dict[str, Any]:
    """Plain settings from a composed config: this experiment's node, E3's settings
    (``e3``, :func:`e3.settings_from`) and each selector's ``acquisition/action`` node."""
    settings = OmegaConf.to_container(cfg[experiment], resolve=True)
    settings.pop("group", None)  # set by the sweep, per job
    settings["e3"] = e3.settings_from(cfg)
    settings["acquisition"] = {
        name: e3.option_node("acquisition/action", option, int(cfg.seed))
        for name, option in settings["selectors"].items()}
    if settings["stage"] not in ("all", "run", "report"):
        raise ConfigError(
            f"{experiment}.stage must be all, run or report, got {settings['stage']!r}")
    check_calibration(settings.get("calibration", "none"), HELD_OUT_CALIBRATIONS)
    if settings["observations"] not in ("test_set", "pool"):
        raise ConfigError(
            f"{experiment}.observations must be test_set or pool, got "
            f"{settings['observations']!r}"
        )
    return settings


def selector_node(settings: dict[str, Any], selector: str, seed: int) -> dict[str, Any]:
    """The selector's ``acquisition/action`` node with the trial's seed (if it has one)."""
    node = dict(settings["acquisition"][selector])
    if "seed" in node:
        node["seed"] = seed
    return node


def observation_table(settings: dict[str, Any]):
    """The recordings observations are replayed from (test set or pool)."""
    test, pool = e3.tables(settings["e3"])
    return test if settings["observations"] == "test_set" else pool


# --- one group ----------------------------------------------------------------------------


def layout_seed(settings: dict[str, Any], group: int, trial: int = 0) -> int:
    """The seed of a group's (E5: a trial's) re-arranged layout."""
    return derive_seed(settings["e3"]["seed"], EXPERIMENT, 1000, group, trial) % 2**31


def layout_jobs(settings: dict[str, Any]) -> list[tuple[str, list[str], int]]:
    """Per group: (key, its objects' names, the layout's seed)."""
    table = observation_table(settings)
    groups = e3.group_labels(settings["e3"], table.labels)
    return [(f"g{g:02d}", [table.object_names[v] for v in groups[g]], layout_seed(settings, g))
            for g in range(int(settings["e3"]["groups"]))]


def localise_layouts(settings: dict[str, Any], jobs: Sequence[tuple[str, list[str], int]],
                     folder: Path) -> None:
    """Explore and localise the layouts ``jobs`` (key, names, seed) on the robot into
    ``folder/layouts/<key>.json`` (with ``localise`` on)."""
    if not settings.get("localise", False):
        return
    for key, names, seed in jobs:
        localise_layout(key, names, seed, folder / "layouts",
                        list(settings.get("layout_overrides") or []))


def localised_objects(settings: dict[str, Any], key: str, folder: Path
                      ) -> dict[str, bool] | None:
    """Which objects the layout ``key`` (in the job ``folder``) localised (None with
    ``localise`` off)."""
    if not settings.get("localise", False):
        return None
    rec = json.loads((folder / "layouts" / f"{key}.json").read_text())
    return {n: bool(o["localised"]) for n, o in rec["objects"].items()}


def missed_row(**fields: Any) -> dict[str, Any]:
    """A decision that failed because localisation missed the object."""
    return {**fields, "decision": None, "correct": False, "steps": 0,
            "stopped_by": "not_localised", "actions": [], "map": float("nan"),
            "replayed": [], "localised": False}


def job_name(group: int) -> str:
    """The folder name of one group's job."""
    return f"g{group:02d}"


def job_path(settings: dict[str, Any], group: int) -> Path:
    """``out_dir/jobs/g<group>/result.json``, present once the job is finished."""
    return Path(settings["out_dir"]) / "jobs" / job_name(group) / "result.json"


def run_group(settings: dict[str, Any], group: int, folder: Path) -> dict[str, Any]:
    """Localise the group's re-arranged workspace, then discriminate every object of the
    group in every trial, with every selector and belief update; the record (also
    ``folder/result.json``)."""
    t0 = time.perf_counter()
    localise_layouts(settings, [j for j in layout_jobs(settings)
                                if j[0] == job_name(group)], folder)
    result, labels, same_as_e3 = e3.atol_model(settings["e3"], group)
    table = observation_table(settings)
    model = ObservationModel.from_learning(
        result, [table.object_names[v] for v in labels],
        calibration=str(settings.get("calibration", "none")))
    rows = []
    localised = localised_objects(settings, job_name(group), folder)
    for obj in range(len(labels)):
        found = localised is None or localised[table.object_names[labels[obj]]]
        for trial in range(int(settings["trials"])):
            seed = trial_seed(settings, group, obj, trial)
            for update, correction in settings["belief_updates"].items():
                for selector in settings["selectors"]:
                    if not found:
                        rows.append(missed_row(object=obj, label=labels[obj], trial=trial,
                                               update=update, selector=selector))
                        continue
                    # The same seed: every selector replays the same recordings in order.
                    sampler = PoolSampler(table, labels, seed)
                    out = discriminate(
                        sampler, obj, model, selector_node(settings, selector, seed),
                        threshold=float(settings["threshold"]),
                        max_actions=int(settings["max_actions"]),
                        prior_correction=bool(correction),
                    )
                    rows.append({
                        "object": obj, "label": labels[obj], "trial": trial,
                        "update": update, "selector": selector, "decision": out.decision,
                        "correct": out.decision == obj, "steps": out.steps,
                        "stopped_by": out.stopped_by, "actions": out.actions,
                        "map": float(out.beliefs[-1].max()),
                        "replayed": [d[2] for d in sampler.drawn], "localised": True,
                    })
    record = {"group": group, "labels": labels,
              "objects": [table.object_names[v] for v in labels],
              "model_matches_e3": same_as_e3,
              "final_learning_accuracy": result.accuracy[-1],
              "n_training_samples": len(result.samples), "rows": rows,
              "wall_s": time.perf_counter() - t0}
    write_atomic(folder / "result.json", json.dumps(record))
    return record


# --- the report ---------------------------------------------------------------------------


def load_results(settings: dict[str, Any]) -> list[dict[str, Any]]:
    """The group result files that exist, in group order."""
    out = []
    for g in range(int(settings["e3"]["groups"])):
        path = job_path(settings, g)
        if is_done(path.parent) and path.is_file():
            out.append(json.loads(path.read_text()))
    return out


def timing_line(settings: dict[str, Any]) -> str:
    """The run stage's total wall time, from the runner's log ``out_dir/runs.jsonl``."""
    entries = e3.run_log(settings)
    if not entries:
        return "Timing: no run log."
    return (f"Timing: {sum(e['runs'] for e in entries)} groups in "
            f"{sum(e['wall_s'] for e in entries) / 60:.1f} min wall in all "
            f"({len(entries)} invocation(s), {entries[-1]['workers']} workers; this 2-core "
            "machine; each group re-learns its ATOL model first).")


def grouped_rows(results: list[dict[str, Any]], settings: dict[str, Any]):
    """``(update, selector, rows)`` for every belief update and selector with rows (E4's
    and E5's summaries)."""
    rows = [r for res in results for r in res["rows"]]
    for update in settings["belief_updates"]:
        for selector in settings["selectors"]:
            rr = [r for r in rows if r["update"] == update and r["selector"] == selector]
            if rr:
                yield update, selector, rr


def confidence_summary(confidence: Sequence[float], correct: Sequence[bool],
                       threshold: float) -> dict[str, Any]:
    """How far the decisions' confidences can be trusted: of the decisions whose belief
    in what was decided exceeds ``threshold`` (the stop), how many and how many right,
    and the expected calibration error over all (:mod:`tactgp.tasks.calibration`)."""
    c = np.asarray(confidence, dtype=float)
    r = np.asarray(correct, dtype=bool)
    above = c > threshold
    return {"confident": int(above.sum()),
            "confident_accuracy": float(r[above].mean()) if above.any() else float("nan"),
            "ece": expected_calibration_error(c, r) if len(c) else float("nan")}


def calibration_lines(summary: list[dict[str, Any]], threshold: float, what: str
                      ) -> list[str]:
    """The reports' calibration table (E4's and E5's): per update and selector, the
    decisions above the threshold, the share of them right, and the ECE."""
    lines = ["## Calibration", "",
             f"Decisions whose belief in {what} exceeded {threshold} (the stop), the share of "
             "them right (goal: at least that probability), and the expected calibration "
             "error of the final belief over all decisions of localised objects (10 equal "
             "bins).", "",
             "| update | selector | decisions above the threshold | right among them | ECE |",
             "|---|---|---|---|---|"]
    for row in summary:
        lines.append(f"| {row['update']} | {row['selector']} | {row['confident']} | "
                     f"{100 * row['confident_accuracy']:.1f}% | {row['ece']:.3f} |")
    return [*lines, ""]


def summarise(results: list[dict[str, Any]], settings: dict[str, Any]) -> list[dict[str, Any]]:
    """Decision accuracy and steps per belief update and selector, and the decisions'
    calibration (:func:`confidence_summary` of the final MAP belief)."""
    out = []
    for update, selector, rr in grouped_rows(results, settings):
        seen = [r for r in rr if r.get("localised", True)]
        steps = np.array([r["steps"] for r in seen])
        out.append({
            "update": update, "selector": selector, "decisions": len(rr),
            "accuracy": float(np.mean([r["correct"] for r in rr])),
            "not_localised": len(rr) - len(seen),
            "accuracy_localised": float(np.mean([r["correct"] for r in seen]))
            if seen else float("nan"),
            "mean_steps": float(steps.mean()) if seen else float("nan"),
            "std_steps": float(steps.std()) if seen else float("nan"),
            "at_max_actions": float(np.mean([r["stopped_by"] == "max_actions"
                                             for r in seen])) if seen else float("nan"),
            **confidence_summary([r["map"] for r in seen], [r["correct"] for r in seen],
                                 float(settings["threshold"])),
        })
    return out


def report(settings: dict[str, Any]) -> dict[str, Any]:
    """Figures, tables and ``report.md`` from the result files alone."""
    results = load_results(settings)
    out = e3.report_dir(settings)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarise(results, settings)
    write_table_csv(out / "summary.csv", summary)
    lines = ["group,object,trial,update,selector,decision,correct,steps,stopped_by,actions"]
    for res in results:
        for r in res["rows"]:
            lines.append(f"{res['group']},{res['objects'][r['object']]},{r['trial']},"
                         f"{r['update']},{r['selector']},"
                         f"{'-' if r['decision'] is None else res['objects'][r['decision']]},"
                         f"{int(r['correct'])},{r['steps']},{r['stopped_by']},"
                         f"{' '.join(r['actions'])}")
    write_atomic(out / "decisions.csv", "\n".join(lines) + "\n")

    plot_discrimination([{**r, "group": res["group"]} for res in results for r in res["rows"]],
                        list(settings["selectors"]), list(settings["belief_updates"]),
                        int(settings["max_actions"]), out / "fig15_17_discrimination.png")

    _write_report(settings, results, summary, out)
    return {"summary": summary}


def decision_rows(path: Path) -> list[dict[str, Any]]:
    """The decisions of a published ``decisions.csv`` (E4's or E5's) as the figures read
    them: group, update, selector, correct, steps, localised, and E5's kind."""
    import csv

    with open(path, newline="") as f:
        return [{**r, "group": int(r["group"]), "correct": bool(int(r["correct"])),
                 "steps": int(r["steps"]), "localised": r["stopped_by"] != "not_localised"}
                for r in csv.DictReader(f)]


def plot_discrimination(rows: list[dict[str, Any]], selectors: Sequence[str],
                        updates: Sequence[str], max_actions: int, path: Path) -> None:
    """``fig15_17_discrimination.png``: decision accuracy (0..100 %, the paper's values
    on the same axes) and mean decision steps per selector and belief update, error bars
    one standard error over the groups (each group's decisions share its models); below,
    the histogram of the steps. ``rows``: decisions with their ``group``."""
    from tactgp.experiments.figures import (
        PAPER_LABEL,
        group_mean_se,
        grouped_bars,
        percent_axis,
        save,
        two_over_one,
    )

    fig, ax_acc, ax_steps, ax_hist = two_over_one()

    def stat(update: str, selector: str, key: str) -> tuple[float, float, int]:
        rr = [r for r in rows if r["update"] == update and r["selector"] == selector
              and (key == "correct" or r.get("localised", True))]
        return group_mean_se([float(r[key]) for r in rr], [r["group"] for r in rr])

    acc = {(u, s): stat(u, s, "correct") for u in updates for s in selectors}
    steps = {(u, s): stat(u, s, "steps") for u in updates for s in selectors}
    groups = max((v[2] for v in acc.values()), default=0)
    colours = ("tab:blue", "tab:orange", "tab:purple")
    grouped_bars(ax_acc, selectors, [
        (f"tactgp, {u} update", [100 * acc[(u, s)][0] for s in selectors],
         [100 * acc[(u, s)][1] for s in selectors], {"color": colours[k % 3]})
        for k, u in enumerate(updates)],
        paper=[100 * PAPER_ACCURACY.get(s, np.nan) for s in selectors],
        paper_label=f"{PAPER_LABEL} (published)")
    percent_axis(ax_acc, 0, "decision accuracy (%)")
    ax_acc.set_title("accuracy (cf. Fig. 17)")
    x = grouped_bars(ax_steps, selectors, [
        (f"tactgp, {u} update", [steps[(u, s)][0] for s in selectors],
         [steps[(u, s)][1] for s in selectors], {"color": colours[k % 3]})
        for k, u in enumerate(updates)])
    base = steps.get((updates[0], "random"), (np.nan,))[0] if updates else np.nan
    others = [i for i, s in enumerate(selectors) if s != "random"]
    if np.isfinite(base) and others:
        ax_steps.hlines(0.85 * base, x[others[0]] - 0.45, x[others[-1]] + 0.45, colors="black",
                        linestyles="--", label="paper: up to 15 % fewer than random\n"
                        f"(0.85 x tactgp's random, {updates[0]})")
    ax_steps.set_ylim(0, max_actions)
    ax_steps.set_ylabel("mean decision steps (actions)")
    ax_steps.set_title("decision steps (cf. Fig. 15)")
    handles = {lab: h for ax in (ax_acc, ax_steps)
               for h, lab in zip(*ax.get_legend_handles_labels())}
    fig.legend(list(handles.values()), list(handles.keys()), loc="upper center", ncol=2,
               bbox_to_anchor=(0.5, 1.0), title="E4: active object discrimination; error "
               f"bars $\\pm$ 1 standard error over {groups} groups")
    primary = updates[0] if updates else ""
    bins = np.arange(0.5, max_actions + 1.5)
    for s in selectors:
        ax_hist.hist([r["steps"] for r in rows if r["update"] == primary
                      and r["selector"] == s and r.get("localised", True)], bins=bins,
                     histtype="step", linewidth=2, label=s)
    ax_hist.set_title(f"decision steps, {primary} update (localised objects)")
    ax_hist.set_xlabel("actions")
    ax_hist.set_ylabel("decisions")
    ax_hist.legend(loc="upper left")
    fig.tight_layout(rect=(0, 0, 1, 0.87))
    save(fig, path)


def _write_report(settings: dict[str, Any], results: list[dict[str, Any]],
                  summary: list[dict[str, Any]], out: Path) -> None:
    s3 = settings["e3"]
    matches = [r["model_matches_e3"] for r in results]
    by = {(r["update"], r["selector"]): r for r in summary}
    from_test = settings["observations"] == "test_set"
    source = (f"`{s3['test_set']}`, the E2 test set, never trained on" if from_test
              else f"`{s3['pool']}`, the training pool")
    lines = [
        "# E4: active object discrimination (paper §8.2.3 A; Figs. 15, 17)", "",
        "**Replayed outcomes.** No action is simulated here: every observation replays a "
        f"recorded outcome of the simulated robot (from {source}), "
        "each trial its own seeded order, the same for every selector.", "",
        localisation_line(settings), "",
        f"Models: per group ({len(results)} of {s3['groups']}), ATOL's classifiers after "
        f"{s3['budget']} samples (the group's first repetition, all properties), re-learned "
        "deterministically with E3's settings; equal to E3's saved run in "
        f"{sum(m is True for m in matches)} groups, not checked (E3 run not saved) in "
        f"{sum(m is None for m in matches)}, different in {sum(m is False for m in matches)}.",
        f"Protocol: every object x {settings['trials']} trials; stop at MAP > "
        f"{settings['threshold']} or {settings['max_actions']} actions; decision = argmax. "
        "Belief updates: `corrected` = p(z | o) proportional to p(o | z) / p_train(o) "
        "(the demo chain's), `paper` = p(o | z) used directly (the headline: docs/method.md, "
        "\"Which update, measured\").", "",
        timing_line(settings), "",
        replay_note(s3["test_set"], s3["pool"], observations=settings["observations"],
                    groups_seed=s3["seed"],
                    layout_seeds=[layout_seed(settings, g) for g in range(int(s3["groups"]))]),
        "",
        "## Beside the paper", "",
        "| selector | paper accuracy | tactgp accuracy (corrected / paper update) | "
        "mean steps (corrected / paper) | at 7 actions (corrected) |",
        "|---|---|---|---|---|",
    ]
    updates = list(settings["belief_updates"])
    for s in settings["selectors"]:
        cells = [by.get((u, s), {}) for u in updates]
        lines.append(
            f"| {s} | {100 * PAPER_ACCURACY.get(s, float('nan')):.1f}% | "
            + " / ".join(f"{100 * c.get('accuracy', float('nan')):.1f}%" for c in cells)
            + " | " + " / ".join(f"{c.get('mean_steps', float('nan')):.2f}" for c in cells)
            + f" | {100 * cells[0].get('at_max_actions', float('nan')):.1f}% |")
    lines += [""]
    base = {u: by.get((u, "random"), {}).get("mean_steps") for u in updates}
    for u in updates:
        if base[u]:
            fewer = ", ".join(
                f"{s} {100 * (1 - by[(u, s)]['mean_steps'] / base[u]):+.1f}%"
                for s in settings["selectors"] if s != "random" and (u, s) in by)
            lines.append(f"Fewer mean steps than random ({u} update): {fewer} "
                         f"(paper: {PAPER_STEPS_NOTE}).")
    lines += ["", *calibration_lines(summary, float(settings["threshold"]),
                                     "the decided object")]
    lines += ["", f"{sum(len(r['rows']) for r in results)} decisions in all. Per decision: "
              "`decisions.csv`; summary: `summary.csv`; figure: "
              "`fig15_17_discrimination.png` (accuracy and mean steps per selector and "
              "update, +- 1 standard error over groups, the paper's values as markers; step "
              "histogram).", ""]
    write_atomic(out / "report.md", "\n".join(lines))


def localisation_line(settings: dict[str, Any]) -> str:
    """The report's paragraph on the re-arranged workspaces' localisation."""
    if not settings.get("localise", False):
        return ("**Localisation is not part of this run** (`localise=false`): no object "
                "is missed.")
    recs = [json.loads(p.read_text()) for p in sorted(
        (Path(settings["out_dir"]) / "jobs").glob("*/layouts/*.json")) if is_done(p.parents[1])]
    objs = [o for r in recs for o in r["objects"].values()]
    found = [o for o in objs if o["found"]]
    return (f"**Localisation first.** Each re-arranged workspace ({len(recs)} layouts, "
            "tactgp/experiments/layouts.py: geometric probes, maximum-variance acquisition "
            "with the incremental GP, E1's budgets, the tactile localisation) was explored and "
            f"localised on the simulated robot: {sum(o['localised'] for o in objs)} of "
            f"{len(objs)} objects localised (within 30 mm and 15 degrees), "
            f"{len(objs) - len(found)} not matched to any cluster, "
            f"{sum(bool(r['scene_localised']) for r in recs)} of {len(recs)} workspaces fully "
            "localised. A missed object is a wrong decision in every one of its trials "
            "(`not_localised` in summary.csv; `accuracy_localised` scores the others).")


# --- the sweep ---------------------------------------------------------------------------


def at_paper_scale(settings: dict[str, Any]) -> bool:
    """Whether ``settings`` (E4's or E5's) are the paper's full protocol: E3's groups at
    its scale, 5 trials, every selector and both updates, localised first, replayed from
    the test set."""
    return (e3.at_paper_scale(settings["e3"]) and int(settings["trials"]) == 5
            and set(settings["selectors"]) == {"cmum", "eer", "random"}
            and set(settings["belief_updates"]) == {"corrected", "paper"}
            and bool(settings.get("localise")) and settings["observations"] == "test_set")


def group_plan(cfg: DictConfig, experiment: str) -> Plan:
    """E4's or E5's sweep: one job per E3 group (``<experiment>.group=<g>``)."""
    settings = settings_from(cfg, experiment)
    settings["out_dir"] = str(e3.sweep_folder(settings))
    stage = settings["stage"]
    if stage in ("all", "run"):
        e3.check_tables(settings["e3"])
    target, forced = publish_target(settings["publish"], Path(settings["results_dir"]))
    jobs = [Job(job_name(g), (f"{experiment}.group={g}",))
            for g in range(int(settings["e3"]["groups"]))]
    return Plan(out=Path(settings["out_dir"]), jobs=jobs, settings=run_settings(settings),
                run=stage in ("all", "run"), report=stage in ("all", "report"),
                publish=target, paper_scale=at_paper_scale(settings), force_publish=forced,
                workers=int(settings["workers"]), context={"settings": settings})


def describe_group(summary: dict[str, Any]) -> str:
    """The progress line's detail of one finished group."""
    return f"{summary.get('decisions', 0)} decisions"


def plan(cfg: DictConfig, overrides: Sequence[str]) -> Plan:
    """E4's sweep (:func:`group_plan`)."""
    return group_plan(cfg, "e4")


def run_job(cfg: DictConfig, folder: Path) -> dict[str, Any]:
    """One group's job (``e4.group``, set by the sweep) into ``folder``."""
    record = run_group(settings_from(cfg, "e4"), int(cfg.e4.group), folder)
    return {"decisions": len(record["rows"]), "wall_s": record["wall_s"]}


def write_report(cfg: DictConfig, plan: Plan) -> None:
    """The report stage, with its summary printed."""
    for r in report(plan.context["settings"])["summary"]:
        print(f"  {r['update']:9s} {r['selector']:7s}: accuracy {100 * r['accuracy']:.1f}%"
              f", mean steps {r['mean_steps']:.2f} ({r['decisions']} decisions)")


SWEEP = Experiment(name="e4", prog="tactgp-e4", doc=__doc__, plan=plan, run_job=run_job,
                   report=write_report, describe=describe_group)


def main(argv: Sequence[str] | None = None) -> int:
    """``tactgp-e4 [overrides]`` (``python -m tactgp.experiments.e4``): see the module's
    docstring and ``--help``."""
    return run_main("tactgp.experiments.e4", argv)


if __name__ == "__main__":
    sys.exit(main())
