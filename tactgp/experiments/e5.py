"""E5, active target search (docs/experiments.md E5; Kaboli et al. 2018 §8.2.3 B; Fig. 18).

For each of E3's groups, ATOL's models after its 45 samples (the group's first
repetition, re-learned as in E4, :func:`e3.atol_model`); then, in each trial, 2 of the 5
learned objects are replaced by 2 objects drawn from the 15 not learned in this group,
one target is drawn among the 3 remaining learned objects, the learned training data are
relabelled target / non-target and one binary GPC per property fitted
(:func:`tactgp.tasks.recognise.target_observation_model`), and every one of the 5
workspace objects is examined (:func:`tactgp.tasks.recognise.search_target`): target when
p(target) > 0.9, non-target when p(target) < 0.1, after 7 actions the larger one. Each
selector (CMUM, EER, random) and each belief update replays the same seeded recordings.

Both belief updates are reported: ``corrected`` (``p(z | o) ∝ p(o | z) / p_train(o)``,
the demo chain's) and ``paper`` (the classifier's output directly; the headline:
docs/method.md, "Which update, measured"). The loops' author
found that the correction pushes an object unlike anything learned (binary outputs 1/2
far from the data) towards the minority class, i.e. the target: the unknown objects'
rows show how much that matters here.

Replayed, not re-simulated: an observation is a recorded outcome of the simulated robot
(by default from the E2 test set; the unknown objects' recordings come from it too).
First, each trial's workspace (its 5 objects at new poses) is explored and localised on
the simulated robot (:mod:`tactgp.experiments.layouts`, ``e5.localise``, in the group's
job), as in E4: an object localisation missed is not examined and counts as a wrong
decision (``stopped_by`` "not_localised").

One command::

    tactgp-e5                     # run (resumable), then the report
    tactgp-e5 e3.groups=2 e5.trials=1 e5.workers=1
    tactgp-e5 e5.stage=report

The groups are one Hydra sweep (:mod:`tactgp.experiments.runner`). Writes
``runs/e5/jobs/g<group>/``, ``runs/e5/report/`` and, for a complete paper-scale run,
``docs/results/e5/`` (``report.md``,
``summary.csv``, ``decisions.csv``, ``fig18_target_search.png``). Seeding:
:func:`trial_seed`, nowhere else.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from tactgp.errors import ConfigError
from tactgp.experiments import e3, e4
from tactgp.experiments.data_roles import replay_note
from tactgp.experiments.io import write_atomic
from tactgp.experiments.pool import PoolSampler, derive_seed, write_table_csv
from tactgp.experiments.runner import Experiment, Plan
from tactgp.experiments.runner import main as run_main
from tactgp.tasks.recognise import search_target, target_observation_model

#: This experiment's key in every derived seed.
EXPERIMENT = 5
#: The published values (docs/experiments.md E5): (finding the target, leaving non-targets).
PAPER = {"cmum": (0.99, 0.97), "eer": (0.87, 0.92), "random": (0.90, 0.94)}
PAPER_STEPS_NOTE = "CMUM and EER up to 24% fewer decision steps than random to find the target"


# --- seeding: the one place ---------------------------------------------------------------


def trial_seed(settings: dict[str, Any], group: int, trial: int) -> int:
    """The seed of one trial: which objects are replaced, by which unknown objects, the
    target, the observation order and the random selector's draws."""
    return derive_seed(settings["e3"]["seed"], EXPERIMENT, group, trial)


def draw_workspace(settings: dict[str, Any], labels: Sequence[int], all_labels: Sequence[int],
                   seed: int) -> tuple[list[int], int]:
    """One trial's workspace and target.

    Returns:
        (catalogue labels of the workspace's objects: the kept learned ones in group
        order, then the unknown ones; the target's object index among the learned).
    """
    n_unknown = int(settings["n_unknown"])
    others = [v for v in all_labels if v not in labels]
    if not 0 <= n_unknown < len(labels) or n_unknown > len(others):
        raise ConfigError(
            f"e5.n_unknown must be in [0, {min(len(labels) - 1, len(others))}] for groups "
            f"of {len(labels)} among {len(all_labels)} objects, got {n_unknown}"
        )
    rng = np.random.default_rng(seed)
    replaced = set(rng.choice(len(labels), n_unknown, replace=False).tolist())
    unknown = [int(v) for v in rng.choice(others, n_unknown, replace=False)]
    kept = [i for i in range(len(labels)) if i not in replaced]
    target = int(rng.choice(kept))
    return [labels[i] for i in kept] + unknown, target


# --- one group ----------------------------------------------------------------------------


def prior_target(settings: dict[str, Any], n_objects: int) -> float:
    """Each examined object's ``p(target)`` before its first action
    (``e5.prior_target``): a probability, or ``one_in_workspace`` for 1 / the
    workspace's objects (exactly one of them is the target).

    Raises:
        ConfigError: anything else, naming it.
    """
    value = settings.get("prior_target", 0.5)
    if value == "one_in_workspace":
        return 1.0 / n_objects
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < 1:
        raise ConfigError(f"e5.prior_target must be a probability in (0, 1) or "
                          f"'one_in_workspace', got {value!r}")
    return float(value)


def layout_jobs(settings: dict[str, Any]) -> list[tuple[str, list[str], int]]:
    """Per (group, trial): (key, its workspace's object names, the layout's seed)."""
    table = e4.observation_table(settings)
    groups = e3.group_labels(settings["e3"], table.labels)
    jobs = []
    for g in range(int(settings["e3"]["groups"])):
        for t in range(int(settings["trials"])):
            workspace, _ = draw_workspace(settings, groups[g], table.labels,
                                          trial_seed(settings, g, t))
            jobs.append((f"g{g:02d}_t{t}", [table.object_names[v] for v in workspace],
                         e4.layout_seed(settings, g, t)))
    return jobs


def run_group(settings: dict[str, Any], group: int, folder: Path) -> dict[str, Any]:
    """Localise every trial's workspace of one group, then every trial with every
    selector and belief update; the record (also ``folder/result.json``)."""
    t0 = time.perf_counter()
    e4.localise_layouts(settings, [j for j in layout_jobs(settings)
                                   if j[0].startswith(f"{e4.job_name(group)}_")], folder)
    s3 = settings["e3"]
    result, labels, same_as_e3 = e3.atol_model(s3, group)
    table = e4.observation_table(settings)
    features, train_labels = result.training_data()
    rows = []
    for trial in range(int(settings["trials"])):
        seed = trial_seed(settings, group, trial)
        workspace, target = draw_workspace(settings, labels, table.labels, seed)
        model = target_observation_model(s3["classifier"], features, train_labels, target,
                                         calibration=str(settings.get("calibration", "none")))
        localised = e4.localised_objects(settings, f"{e4.job_name(group)}_t{trial}", folder)
        seen = [i for i in range(len(workspace))
                if localised is None or localised[table.object_names[workspace[i]]]]

        def kind_of(label: int, target: int = target) -> str:
            return ("target" if label == labels[target]
                    else "known" if label in labels else "unknown")

        for update, correction in settings["belief_updates"].items():
            for selector in settings["selectors"]:
                for i in range(len(workspace)):
                    if i not in seen:
                        rows.append(e4.missed_row(
                            trial=trial, update=update, selector=selector,
                            object=table.object_names[workspace[i]],
                            kind=kind_of(workspace[i]), is_target=False, p_target=0.5))
                sampler = PoolSampler(table, workspace, seed)
                decisions = search_target(
                    sampler, seen, model,
                    e4.selector_node(settings, selector, seed),
                    target_threshold=float(settings["target_threshold"]),
                    non_target_threshold=float(settings["non_target_threshold"]),
                    max_actions=int(settings["max_actions"]),
                    prior_correction=bool(correction),
                    prior_target=prior_target(settings, len(workspace)),
                )
                for d in decisions:
                    label = workspace[d.object]
                    kind = kind_of(label)
                    rows.append({
                        "trial": trial, "update": update, "selector": selector,
                        "object": table.object_names[label], "kind": kind,
                        "is_target": d.is_target,
                        "correct": d.is_target == (kind == "target"), "steps": d.steps,
                        "stopped_by": d.stopped_by, "p_target": float(d.p_target[-1]),
                        "actions": d.actions, "localised": True,
                    })
    record = {"group": group, "labels": labels,
              "objects": [table.object_names[v] for v in labels],
              "model_matches_e3": same_as_e3, "rows": rows,
              "wall_s": time.perf_counter() - t0}
    write_atomic(folder / "result.json", json.dumps(record))
    return record


# --- the report ---------------------------------------------------------------------------


def summarise(results: list[dict[str, Any]], settings: dict[str, Any]) -> list[dict[str, Any]]:
    """Per belief update and selector: accuracy and steps for the target, all
    non-targets, and the known and unknown non-targets apart."""
    out = []
    for update, selector, rr in e4.grouped_rows(results, settings):

        def of(kinds: tuple[str, ...], key: str, rr=rr) -> float:
            # steps: of the objects examined; accuracy: missed objects count as wrong
            vals = [r[key] for r in rr if r["kind"] in kinds
                    and (key != "steps" or r.get("localised", True))]
            return float(np.mean(vals)) if vals else float("nan")

        out.append({
            "update": update, "selector": selector,
            "targets": sum(r["kind"] == "target" for r in rr),
            "non_targets": sum(r["kind"] != "target" for r in rr),
            "target_accuracy": of(("target",), "correct"),
            "non_target_accuracy": of(("known", "unknown"), "correct"),
            "known_non_target_accuracy": of(("known",), "correct"),
            "unknown_accuracy": of(("unknown",), "correct"),
            "target_steps": of(("target",), "steps"),
            "non_target_steps": of(("known", "unknown"), "steps"),
            "known_non_target_steps": of(("known",), "steps"),
            "unknown_steps": of(("unknown",), "steps"),
            "not_localised": sum(not r.get("localised", True) for r in rr),
            # the belief in what was decided: p(target) for a target, else 1 - p(target)
            **e4.confidence_summary(
                [r["p_target"] if r["is_target"] else 1 - r["p_target"]
                 for r in rr if r.get("localised", True)],
                [r["correct"] for r in rr if r.get("localised", True)],
                float(settings["target_threshold"])),
        })
    return out


def report(settings: dict[str, Any]) -> dict[str, Any]:
    """Figures, tables and ``report.md`` from the result files alone."""
    results = e4.load_results(settings)
    out = e3.report_dir(settings)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarise(results, settings)
    write_table_csv(out / "summary.csv", summary)
    lines = ["group,trial,update,selector,object,kind,decided_target,correct,steps,"
             "stopped_by,p_target,actions"]
    for res in results:
        for r in res["rows"]:
            lines.append(f"{res['group']},{r['trial']},{r['update']},{r['selector']},"
                         f"{r['object']},{r['kind']},{int(r['is_target'])},"
                         f"{int(r['correct'])},{r['steps']},{r['stopped_by']},"
                         f"{r['p_target']:.4f},{' '.join(r['actions'])}")
    write_atomic(out / "decisions.csv", "\n".join(lines) + "\n")

    plot_target_search([{**r, "group": res["group"]} for res in results for r in res["rows"]],
                       list(settings["selectors"]), list(settings["belief_updates"]),
                       int(settings["max_actions"]), out / "fig18_target_search.png")
    _write_report(settings, results, summary, out)
    return {"summary": summary}


def plot_target_search(rows: list[dict[str, Any]], selectors: Sequence[str],
                       updates: Sequence[str], max_actions: int, path: Path) -> None:
    """``fig18_target_search.png``: accuracy finding the target and leaving the
    non-targets (0..100 %, the paper's values on the same axes), and the mean decision
    steps, per selector and belief update; error bars one standard error over the groups
    (each group's decisions share its models). ``rows``: decisions with their ``group``
    and ``kind`` (:func:`e4.decision_rows` reads them back from ``decisions.csv``)."""
    from tactgp.experiments.figures import (
        PAPER_LABEL,
        group_mean_se,
        grouped_bars,
        percent_axis,
        save,
        two_over_one,
    )

    fig, ax_t, ax_n, ax_steps = two_over_one()
    kinds = {"target": ("target",), "non_target": ("known", "unknown")}

    def stat(update: str, selector: str, kind: str, key: str) -> tuple[float, float, int]:
        rr = [r for r in rows if r["update"] == update and r["selector"] == selector
              and r["kind"] in kinds[kind] and (key == "correct" or r.get("localised", True))]
        return group_mean_se([float(r[key]) for r in rr], [r["group"] for r in rr])

    colours = ("tab:blue", "tab:orange", "tab:purple")
    groups = 0
    for ax, kind, index, title in ((ax_t, "target", 0, "finding the target"),
                                   (ax_n, "non_target", 1, "leaving non-targets")):
        cells = {(u, s): stat(u, s, kind, "correct") for u in updates for s in selectors}
        groups = max([groups, *(v[2] for v in cells.values())])
        grouped_bars(ax, selectors, [
            (f"tactgp, {u} update", [100 * cells[(u, s)][0] for s in selectors],
             [100 * cells[(u, s)][1] for s in selectors], {"color": colours[k % 3]})
            for k, u in enumerate(updates)],
            paper=[100 * PAPER.get(s, (np.nan, np.nan))[index] for s in selectors],
            paper_label=f"{PAPER_LABEL} (published)")
        percent_axis(ax, 0, f"accuracy {title} (%)")
        ax.set_title(f"{title} (cf. Fig. 18)")
    series = []
    for k, u in enumerate(updates):
        for kind, hatch in (("target", None), ("non_target", "//")):
            cells = [stat(u, s, kind, "steps") for s in selectors]
            series.append((f"{kind.replace('_', '-')}s, {u} update" if kind != "target"
                           else f"target, {u} update", [c[0] for c in cells],
                           [c[1] for c in cells],
                           {"color": colours[k % 3], "hatch": hatch,
                            "alpha": 1.0 if hatch is None else 0.6}))
    x = grouped_bars(ax_steps, selectors, series)
    base = stat(updates[0], "random", "target", "steps")[0] if updates else np.nan
    others = [i for i, s in enumerate(selectors) if s != "random"]
    if np.isfinite(base) and others:
        ax_steps.hlines(0.76 * base, x[others[0]] - 0.45, x[others[-1]] + 0.45,
                        colors="black", linestyles="--",
                        label="paper: targets found in up to 24 % fewer steps than\n"
                        f"random (0.76 x tactgp's random, {updates[0]} update)")
    ax_steps.set_ylim(0, max_actions)
    ax_steps.set_ylabel("mean decision steps")
    ax_steps.set_title("decision steps per examined object (cf. Fig. 18)")
    ax_steps.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3, fontsize=9)
    handles = dict(zip(*reversed(ax_t.get_legend_handles_labels())))
    fig.legend(list(handles.values()), list(handles.keys()), loc="upper center", ncol=3,
               bbox_to_anchor=(0.5, 1.0), title="E5: active target search; error bars "
               f"$\\pm$ 1 standard error over {groups} groups")
    fig.tight_layout(rect=(0, 0, 1, 0.9))
    save(fig, path)


def _pct(x: float) -> str:
    return "-" if not np.isfinite(x) else f"{100 * x:.1f}%"


def _write_report(settings: dict[str, Any], results: list[dict[str, Any]],
                  summary: list[dict[str, Any]], out: Path) -> None:
    s3 = settings["e3"]
    matches = [r["model_matches_e3"] for r in results]
    updates = list(settings["belief_updates"])
    lines = [
        "# E5: active target search (paper §8.2.3 B; Fig. 18)", "",
        "**Replayed outcomes.** No action is simulated here: every observation replays a "
        "recorded outcome of the simulated robot (from "
        f"`{s3['test_set'] if settings['observations'] == 'test_set' else s3['pool']}`), "
        "each trial its own seeded order, the same for every selector and update.", "",
        e4.localisation_line(settings), "",
        f"Protocol: {len(results)} groups x {settings['trials']} trials; per trial "
        f"{settings['n_unknown']} of the 5 learned objects replaced by as many drawn from the "
        "objects not learned in the group, one target among the remaining learned ones, "
        "every workspace object examined: target when p(target) > "
        f"{settings['target_threshold']}, non-target when p(target) < "
        f"{settings['non_target_threshold']}, else after {settings['max_actions']} actions "
        "the larger. Models: ATOL's training data after "
        f"{s3['budget']} samples (first repetition; equal to E3's saved run in "
        f"{sum(m is True for m in matches)} groups, unchecked in "
        f"{sum(m is None for m in matches)}, different in {sum(m is False for m in matches)}),"
        " relabelled target / non-target, one binary OneVsAllGPC per property "
        "(hyperparameters by marginal likelihood).",
        "Belief updates: `corrected` = p(z | o) proportional to p(o | z) / p_train(o) "
        "(the demo chain's), `paper` = p(o | z) directly (the headline). With the correction, an "
        "object unlike anything learned (binary outputs near 1/2) is pushed towards the "
        "minority class, the target: compare the unknown objects' columns.", "",
        e4.timing_line(settings), "",
        replay_note(s3["test_set"], s3["pool"], observations=settings["observations"],
                    groups_seed=s3["seed"],
                    layout_seeds=[e4.layout_seed(settings, g, t)
                                  for g in range(int(s3["groups"]))
                                  for t in range(int(settings["trials"]))]), "",
        "## Beside the paper", "",
        "| selector | update | finding the target (paper) | leaving non-targets (paper) | "
        "known non-targets | unknown objects | steps: target | steps: non-targets | "
        "steps: unknown |", "|---|---|---|---|---|---|---|---|---|",
    ]
    for s in settings["selectors"]:
        for r in (x for x in summary if x["selector"] == s):
            p = PAPER.get(s, (float("nan"), float("nan")))
            lines.append(
                f"| {s} | {r['update']} | {_pct(r['target_accuracy'])} ({_pct(p[0])}) | "
                f"{_pct(r['non_target_accuracy'])} ({_pct(p[1])}) | "
                f"{_pct(r['known_non_target_accuracy'])} | {_pct(r['unknown_accuracy'])} | "
                f"{r['target_steps']:.2f} | {r['non_target_steps']:.2f} | "
                f"{r['unknown_steps']:.2f} |")
    lines.append("")
    by = {(r["update"], r["selector"]): r for r in summary}
    for u in updates:
        base = by.get((u, "random"), {}).get("target_steps")
        if base:
            fewer = ", ".join(
                f"{s} {100 * (1 - by[(u, s)]['target_steps'] / base):+.1f}%"
                for s in settings["selectors"] if s != "random" and (u, s) in by)
            lines.append(f"Fewer steps than random to find the target ({u} update): "
                         f"{fewer} (paper: {PAPER_STEPS_NOTE}).")
    lines += ["", *e4.calibration_lines(
        summary, float(settings["target_threshold"]),
        "the decision (p(target) for a target, 1 - p(target) for a non-target)")]
    lines += ["", "Per decision: `decisions.csv`; summary: `summary.csv`; figure: "
              "`fig18_target_search.png`.", ""]
    write_atomic(out / "report.md", "\n".join(lines))


# --- the sweep ---------------------------------------------------------------------------


def plan(cfg: DictConfig, overrides: Sequence[str]) -> Plan:
    """E5's sweep: one job per E3 group (:func:`tactgp.experiments.e4.group_plan`)."""
    return e4.group_plan(cfg, "e5")


def run_job(cfg: DictConfig, folder: Path) -> dict[str, Any]:
    """One group's job (``e5.group``, set by the sweep) into ``folder``."""
    record = run_group(e4.settings_from(cfg, "e5"), int(cfg.e5.group), folder)
    return {"decisions": len(record["rows"]), "wall_s": record["wall_s"]}


def write_report(cfg: DictConfig, plan: Plan) -> None:
    """The report stage, with its summary printed."""
    for r in report(plan.context["settings"])["summary"]:
        print(f"  {r['update']:9s} {r['selector']:7s}: target {_pct(r['target_accuracy'])}"
              f", non-targets {_pct(r['non_target_accuracy'])} (unknown "
              f"{_pct(r['unknown_accuracy'])}), steps {r['target_steps']:.2f} / "
              f"{r['non_target_steps']:.2f}")


SWEEP = Experiment(name="e5", prog="tactgp-e5", doc=__doc__, plan=plan, run_job=run_job,
                   report=write_report, describe=e4.describe_group)


def main(argv: Sequence[str] | None = None) -> int:
    """``tactgp-e5 [overrides]`` (``python -m tactgp.experiments.e5``): see the module's
    docstring and ``--help``."""
    return run_main("tactgp.experiments.e5", argv)


if __name__ == "__main__":
    sys.exit(main())
