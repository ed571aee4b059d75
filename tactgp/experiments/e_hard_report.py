"""The report of the hard-scene study (:mod:`tactgp.experiments.e_hard`), from its
finished job folders only: per family the curves of every metric against the probes, the
summary at the full budget and at the budget-free stop (``<out>/report/``: PNG, CSV,
markdown, ``summary.json``), and the tuning tables of the stop rule (``hard.split=tuning``,
``hard.stage=stop_grid``). Kept apart from the jobs so that each module holds one thing.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from tactgp.errors import ConfigError
from tactgp.experiments.e_hard import (
    FAMILY_LABELS,
    FAMILY_NAMES,
    NEW,
    STRATEGIES,
    score,
    stop_points,
    truncated,
)
from tactgp.experiments.io import shown, write_atomic, write_dict_csv, write_json_atomic
from tactgp.experiments.runner import is_done


def load_results(out: Path) -> list[dict]:
    """Every finished job's result file under ``out/jobs``."""
    return [json.loads(p.read_text()) for p in sorted((out / "jobs").glob("*/result.json"))
            if is_done(p.parent)]


def _mean_se(values: Sequence[float]) -> tuple[float, float]:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return math.nan, math.nan
    return float(v.mean()), float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else 0.0


def _per_scene(s: dict) -> dict:
    """One checkpoint's per-scene numbers the curves average."""
    ce, ye = s["centre_errors_mm"], s["yaw_errors_deg"]
    return {"objects": s["objects_localised"] / s["n_true"], "localised": float(s["localised"]),
            "centre_mm": float(np.mean(ce)) if ce else math.nan,
            "yaw_deg": float(np.mean(ye)) if ye else math.nan,
            "count_error": float(abs(s["n_clusters"] - s["n_true"]))}


METRICS = {"objects": "objects localised (fraction)",
           "localised": "scenarios localised (fraction)",
           "centre_mm": "mean centre error of matched objects (mm)",
           "yaw_deg": "mean yaw error of matched objects (deg)",
           "count_error": "|clusters - objects|"}


def curves(results: list[dict], family: str, strategy: str, seeds: Sequence[int]
           ) -> tuple[np.ndarray, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """Probes and, per metric, the mean and standard error over ``seeds``."""
    by = {r["seed"]: r for r in results if r["family"] == family and r["strategy"] == strategy}
    rows = [by[s]["checkpoints"] for s in seeds if s in by and by[s]["checkpoints"]]
    if not rows:
        return np.zeros(0), {}
    n = min(len(r) for r in rows)
    probes = np.array([rows[0][k]["n_probes"] for k in range(n)])
    out = {}
    for m in METRICS:
        vals = np.array([[_per_scene(r[k])[m] for k in range(n)] for r in rows])
        mean, se = zip(*(_mean_se(vals[:, k]) for k in range(n)))
        out[m] = (np.array(mean), np.array(se))
    return probes, out


def common_seeds(results: list[dict], family: str, strategies: Sequence[str]) -> list[int]:
    sets = [{r["seed"] for r in results if r["family"] == family and r["strategy"] == st}
            for st in strategies]
    sets = [s for s in sets if s]
    return sorted(set.intersection(*sets)) if sets else []


#: The metrics the family figures draw, two panels per row; the fractions in percent.
PANELS: tuple[str, ...] = ("objects", "localised", "centre_mm", "count_error")
PERCENT = {"objects": "objects localised (%)", "localised": "scenarios localised (%)"}


def plot_family(results: list[dict], family: str, strategies: Sequence[str],
                path: Path) -> None:
    """One family's metrics against the probes, mean +- 1 standard error over its
    scenarios: the localised fractions on 0..100 %, two panels per row, one legend."""
    from tactgp.experiments.figures import SE_NOTE, WIDTH, percent_axis, pyplot, save

    plt = pyplot()
    shown = [st for st in strategies if st != "full_grid"]
    fig, axes = plt.subplots(2, 2, figsize=(WIDTH, 0.8 * WIDTH), sharex=True)
    for st in shown:
        seeds = sorted({r["seed"] for r in results
                        if r["family"] == family and r["strategy"] == st})
        n, cv = curves(results, family, st, seeds)
        if not len(n):
            continue
        for ax, m in zip(axes.flat, PANELS):
            mean, se = cv[m]
            scale = 100.0 if m in PERCENT else 1.0
            style = "-" if st in NEW else "--"
            line, = ax.plot(n, scale * mean, style, linewidth=1.6,
                            label=f"{STRATEGIES[st][1]} (n={len(seeds)})")
            ax.fill_between(n, scale * (mean - se), scale * (mean + se), alpha=0.2,
                            color=line.get_color(), linewidth=0)
    for k, (ax, m) in enumerate(zip(axes.flat, PANELS)):
        if m in PERCENT:
            percent_axis(ax, 0)
        else:
            ax.set_ylim(bottom=0)
        ax.set_title(PERCENT.get(m, METRICS[m]), fontsize=11)
        if k >= 2:
            ax.set_xlabel("probes (initial grids included)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="upper center", ncol=3, bbox_to_anchor=(0.5, 0.0))
    fig.suptitle(f"{FAMILY_LABELS.get(family, family)}\n{SE_NOTE} over each strategy's "
                 "scenarios (n in the legend); solid: new strategies, dashed: baselines")
    fig.tight_layout()
    save(fig, path)


def summary_rows(results: list[dict], threshold: str) -> list[dict]:
    """Per family and strategy: the full budget, the stop at ``threshold``, the ceiling."""
    rows = []
    families = [f for f in FAMILY_NAMES if any(r["family"] == f for r in results)]
    for f in families:
        for st in STRATEGIES:
            rs = sorted((r for r in results if r["family"] == f and r["strategy"] == st),
                        key=lambda r: r["seed"])
            if not rs:
                continue
            fin = [r["final"] for r in rs]
            ce = [e for s in fin for e in s["centre_errors_mm"]]
            ye = [e for s in fin for e in s["yaw_errors_deg"]]
            row = {"family": f, "strategy": st, "scenarios": len(rs),
                   "probes": float(np.mean([s["n_probes"] for s in fin])),
                   "localised": sum(s["localised"] for s in fin),
                   "objects": sum(s["objects_localised"] for s in fin),
                   "n_objects": sum(s["n_true"] for s in fin),
                   "count_errors": sum(s["n_clusters"] != s["n_true"] for s in fin),
                   "centre_med_mm": float(np.median(ce)) if ce else math.nan,
                   "centre_p90_mm": float(np.percentile(ce, 90)) if ce else math.nan,
                   "yaw_med_deg": float(np.median(ye)) if ye else math.nan,
                   "yaw_p90_deg": float(np.percentile(ye, 90)) if ye else math.nan,
                   "oracle_localised": sum(r["oracle"]["localised"] for r in rs),
                   "without_recut_localised": sum(
                       r.get("final_without_recut", r["final"])["localised"] for r in rs)}
            stops = [r["stops"].get(threshold) for r in rs]
            if all(s is not None for s in stops) and st != "full_grid":
                pm, pse = _mean_se([s["n_probes"] for s in stops])
                row.update({"stop_probes": pm, "stop_probes_se": pse,
                            "stop_probes_max": max(s["n_probes"] for s in stops),
                            "stop_fraction": pm / row["probes"],
                            "stop_localised": sum(s["localised"] for s in stops),
                            "stop_objects": sum(s["objects_localised"] for s in stops),
                            "stop_lost_objects": sum(
                                max(0, a["objects_localised"] - b["objects_localised"])
                                for a, b in zip(fin, stops))})
            rows.append(row)
    return rows


def full_grid_note(results: list[dict]) -> str:
    """The report's words on ``full_grid``: how many start positions it probed (328 on
    the paper's grid, more with a finer grid or more levels)."""
    n = sorted({int(r["n_probes"]) for r in results if r["strategy"] == "full_grid"})
    if not n:
        return ""
    return (f"; `full_grid` probes all {' / '.join(map(str, n))} start positions "
            "(a diagnostic ceiling)")


def make_report(out: Path, threshold: float) -> dict:
    """Figures and tables from the result files in ``out``, into ``out/report/``."""
    results = load_results(out)
    if not results:
        raise ConfigError(f"no result files in {out / 'jobs'}: run the experiment first")
    rep = out / "report"
    rep.mkdir(parents=True, exist_ok=True)
    key = f"{threshold:g}"
    strategies = [st for st in STRATEGIES if any(r["strategy"] == st for r in results)]
    families = [f for f in FAMILY_NAMES if any(r["family"] == f for r in results)]
    for f in families:
        plot_family(results, f, strategies, rep / f"curves_{f}.png")
    rows = summary_rows(results, key)
    curve_rows = []
    for f in families:
        for st in strategies:
            seeds = sorted({r["seed"] for r in results
                            if r["family"] == f and r["strategy"] == st})
            n, cv = curves(results, f, st, seeds)
            for k in range(len(n)):
                curve_rows.append({"family": f, "strategy": st, "probes": int(n[k]),
                                   **{f"{m}_mean": float(cv[m][0][k]) for m in METRICS},
                                   **{f"{m}_se": float(cv[m][1][k]) for m in METRICS}})
    for name, data in (("summary.csv", rows), ("curves.csv", curve_rows)):
        write_dict_csv(rep / name, data)
    splits = sorted({r["split"] for r in results})
    seeds = sorted({r["seed"] for r in results})
    md = ["# Exploration where it is hard (issue 15)", "",
          f"Generated by `python -m tactgp.experiments.e_hard` from {len(results)} result files in "
          f"`{shown(out)}` (split: {', '.join(splits)}; seeds {seeds[0]}..{seeds[-1]}). "
          "Geometric probes, the paper's initial grids and budgets (60 / 40 after them, 220 "
          f"probes){full_grid_note(results)}. "
          f"Job time: mean {np.mean([r['elapsed_s'] for r in results]):.1f} s, sum "
          f"{sum(r['elapsed_s'] for r in results) / 60:.0f} min.", "",
          "## At the full budget", "",
          "Scenarios localised (as many clusters as objects, every object within 30 mm / "
          "15 deg), objects localised (matched one to one, within tolerance), scenarios "
          "with the wrong number of clusters, errors of the matched objects; *oracle*: "
          "the same boxes with every contact grouped by the object it touched (the "
          "simulator's label, a diagnostic of the clustering); *without re-cut*: the same "
          "contacts localised with `localisation.recut=false`.", "",
          "| family | strategy | n | probes | scenarios localised | objects localised | "
          "cluster-count errors | centre med / p90 (mm) | yaw med / p90 (deg) | "
          "without re-cut: scenarios | oracle clustering: scenarios |",
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['family']} | {r['strategy']} | {r['scenarios']} | {r['probes']:.0f} | "
                  f"{r['localised']} / {r['scenarios']} | {r['objects']} / {r['n_objects']} | "
                  f"{r['count_errors']} | {r['centre_med_mm']:.1f} / {r['centre_p90_mm']:.0f} | "
                  f"{r['yaw_med_deg']:.1f} / {r['yaw_p90_deg']:.0f} | "
                  f"{r['without_recut_localised']} / {r['scenarios']} | "
                  f"{r['oracle_localised']} / {r['scenarios']} |")
    md += ["", f"## The budget-free stop (`explore.stop=boundary_entropy`, threshold "
           f"{threshold:g} bits)", "",
           "Probes the stop uses (mean +- standard error, largest; initial grids included) "
           "against the full budget's, and the localisation at the stop.", "",
           "| family | strategy | n | probes at stop | max | share of full budget | "
           "scenarios localised at stop (full) | objects at stop (full) | "
           "objects lost vs full |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "stop_probes" not in r:
            continue
        md.append(f"| {r['family']} | {r['strategy']} | {r['scenarios']} | "
                  f"{r['stop_probes']:.1f} +- {r['stop_probes_se']:.1f} | "
                  f"{r['stop_probes_max']} | {100 * r['stop_fraction']:.0f}% | "
                  f"{r['stop_localised']} ({r['localised']}) | {r['stop_objects']} "
                  f"({r['objects']}) | {r['stop_lost_objects']} |")
    md += ["", "## Figures", ""]
    md += [f"- `curves_{f}.png`: {FAMILY_LABELS.get(f, f)}, every metric against the probes"
           for f in families]
    write_atomic(rep / "report.md", "\n".join(md) + "\n")
    summary = {"rows": rows, "threshold": threshold, "splits": splits, "seeds": seeds}
    write_json_atomic(rep / "summary.json", summary, indent=1)
    return summary


@functools.cache
def _workspace(overrides: tuple[str, ...]):
    from tactgp.config import compose_config
    from tactgp.tasks.from_config import make_workspace

    return make_workspace(compose_config(["+experiment=hard", *overrides]))


def job_workspace(record: dict):
    """The workspace a stored job explored: the study's, with the job's own workspace
    overrides (a finer grid, more probe levels), on which its candidates and free paths
    depend; composed once per set of overrides."""
    return _workspace(tuple(o for o in record["overrides"] if o.startswith("workspace.")))


def rebuild(record: dict):
    """The :class:`~tactgp.tasks.explore.ExplorationResult` of a stored job (its probes),
    on the workspace it explored (:func:`job_workspace`)."""
    from tactgp.tasks.explore import DirectionResult, ExplorationResult

    ws = job_workspace(record)
    parts = []
    for d, r in record["directions"].items():
        parts.append(DirectionResult(
            d, ws.candidates(d), order=list(r["order"]), n_initial=r["n_initial"],
            depths=list(r["depths"]),
            contacts=[np.full(3, np.nan) if c is None else np.asarray(c) for c in r["contacts"]],
            contact_objects=list(r["objects"]), stop_statistic=list(r["stop_statistic"])))
    return ExplorationResult(parts)


def stop_grid_table(out: Path, z_lengthscales: Sequence[float],
                    thresholds: Sequence[float]) -> list[dict]:
    """Tuning of the stop rule without simulating: for stored jobs, the statistic
    recomputed with each classifier Z length scale, the stop at each threshold localised.

    Returns:
        Rows per (family, strategy, z length scale, threshold): mean and largest probes
        at the stop, objects lost against the full budget, scenarios localised.
    """
    import torch

    from tactgp.config import compose_config
    from tactgp.robot.objects import load_catalogue
    from tactgp.robot.scene import Scene
    from tactgp.tasks.explore import StopRule, localise_exploration
    from tactgp.tasks.from_config import localisation_settings

    cfg = compose_config(["+experiment=hard"])
    loc, catalogue = localisation_settings(cfg), load_catalogue()
    rows: list[dict] = []
    results = [r for r in load_results(out) if r["strategy"] != "full_grid"]
    for zl in z_lengthscales:
        rule = StopRule("boundary_entropy", 0.0, z_lengthscale=float(zl))
        per: dict[tuple, list] = {}
        for rec in results:
            res = rebuild(rec)
            for r in res.directions:
                C = torch.as_tensor(r.candidates, dtype=torch.float64)
                r.stop_statistic = [
                    rule.statistic(truncated_direction(r, k).observations, C,
                                   r.order[:r.n_initial + k])
                    for k in range(len(r.order) - r.n_initial + 1)]
            scene, ws = Scene.from_dict(rec["scene"]), job_workspace(rec)
            for t in thresholds:
                chosen = stop_points(res, float(t))
                sc = score(localise_exploration(truncated(res, chosen), scene=scene,
                                                catalogue=catalogue, workspace=ws, **loc))
                per.setdefault((rec["family"], rec["strategy"], t), []).append((rec, sc))
        for (f, st, t), items in per.items():
            rows.append({"family": f, "strategy": st, "z_lengthscale": float(zl),
                         "threshold": float(t), "n": len(items),
                         "probes_mean": float(np.mean([x["n_probes"] for _, x in items])),
                         "probes_max": int(max(x["n_probes"] for _, x in items)),
                         "objects_lost": int(sum(max(0, r["final"]["objects_localised"]
                                                     - x["objects_localised"])
                                                 for r, x in items)),
                         "localised": int(sum(x["localised"] for _, x in items)),
                         "localised_full": int(sum(r["final"]["localised"]
                                                   for r, _ in items))})
    return rows


def truncated_direction(r, k: int):
    """One direction's result after its initial grid and ``k`` chosen probes."""
    from tactgp.tasks.explore import DirectionResult

    n = r.n_initial + k
    return DirectionResult(r.direction, r.candidates, order=r.order[:n], n_initial=r.n_initial,
                           depths=r.depths[:n], contacts=r.contacts[:n],
                           contact_objects=r.contact_objects[:n])


def tuning_table(out: Path, thresholds: Sequence[float]) -> None:
    """Per family and strategy, the stop at every threshold: probes and objects lost."""
    results = load_results(out)
    lines = ["| family | strategy | threshold | probes at stop (mean) | max | objects lost "
             "vs full | scenarios localised at stop (full) |", "|---|---|---|---|---|---|---|"]
    for f in FAMILY_NAMES:
        for st in STRATEGIES:
            rs = [r for r in results if r["family"] == f and r["strategy"] == st]
            if not rs or st == "full_grid":
                continue
            for t in thresholds:
                s = [r["stops"][f"{t:g}"] for r in rs]
                lost = sum(max(0, r["final"]["objects_localised"] - x["objects_localised"])
                           for r, x in zip(rs, s))
                lines.append(f"| {f} | {st} | {t:g} | "
                             f"{np.mean([x['n_probes'] for x in s]):.1f} | "
                             f"{max(x['n_probes'] for x in s)} | {lost} | "
                             f"{sum(x['localised'] for x in s)} "
                             f"({sum(r['final']['localised'] for r in rs)}) |")
    write_atomic(out / "report" / "tuning.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


def write_stop_grid(out: Path, z_lengthscales: Sequence[float],
                    thresholds: Sequence[float]) -> list[dict]:
    """``hard.stage=stop_grid``: :func:`stop_grid_table` into ``out/report/stop_grid.csv``,
    and printed."""
    rows = stop_grid_table(out, z_lengthscales, thresholds)
    if not rows:
        raise ConfigError(f"no stored tuning jobs in {out / 'jobs'}: run the tuning split first")
    write_dict_csv(out / "report" / "stop_grid.csv", rows)
    for r in rows:
        print(", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                        for k, v in r.items()))
    return rows
