"""E3's report (:mod:`tactgp.experiments.e3`), from its finished runs only: the Fig. 11
and Fig. 13 accuracy curves, ``curves.csv``, ``summary.csv`` / ``summary.json`` and
``report.md`` beside the paper's numbers, into the sweep's ``report/`` folder (published
to ``docs/results/e3/`` by the runner for a complete paper-scale run). Kept apart from
the runs so that each module holds one thing.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tactgp.experiments.data_roles import replay_note
from tactgp.experiments.e3 import (
    MODES,
    PAPER,
    PROPERTIES,
    all_jobs,
    job_path,
    pool_differences,
    report_dir,
    run_log,
    tables,
)
from tactgp.experiments.io import shown, write_atomic
from tactgp.experiments.pool import write_table_csv
from tactgp.experiments.runner import is_done


def load_results(settings: dict[str, Any]) -> list[dict[str, Any]]:
    """The result files of this configuration's jobs that exist."""
    out = []
    for job in all_jobs(settings):
        path = job_path(settings, job)
        if is_done(path.parent) and path.is_file():
            out.append(json.loads(path.read_text()))
    return out


def curves(results: list[dict[str, Any]], mode: str, strategy: str
           ) -> tuple[np.ndarray, np.ndarray]:
    """(`T` sample counts, `runs x T` accuracies) of one mode and strategy."""
    rows = [r for r in results if r["mode"] == mode and r["strategy"] == strategy]
    if not rows:
        return np.zeros(0), np.zeros((0, 0))
    length = min(len(r["accuracy"]) for r in rows)
    return (np.array(rows[0]["n_samples"][:length]),
            np.array([r["accuracy"][:length] for r in rows]))


def at(n: np.ndarray, acc: np.ndarray, samples: int) -> float:
    """Mean accuracy after ``samples`` samples (NaN if not recorded)."""
    hit = np.flatnonzero(n == samples)
    return float(acc[:, hit[0]].mean()) if hit.size and acc.size else float("nan")


def gains(results: list[dict[str, Any]], mode: str, strategies: Sequence[str],
          ) -> dict[str, dict[str, float]]:
    """ATOL's gain over each baseline: percentage points and relative, at the end and
    the largest over the samples ("up to"), on the mean curves."""
    n, atol = curves(results, mode, "atol")
    out = {}
    for s in strategies:
        if s == "atol":
            continue
        _, base = curves(results, mode, s)
        if not atol.size or not base.size:
            continue
        a, b = atol.mean(0), base.mean(0)
        points, rel = a - b, a / b - 1
        best = int(np.argmax(points))
        out[s] = {"points_end": float(points[-1]), "relative_end": float(rel[-1]),
                  "points_max": float(points[best]), "at_max": int(n[best]),
                  "relative_max": float(rel.max()), "at_relative_max": int(n[np.argmax(rel)])}
    return out


#: One curve: (sample counts, mean accuracy, its standard error over runs, runs).
Curve = tuple[np.ndarray, np.ndarray, np.ndarray, int]
#: The strategies' colours in every E3 figure.
COLOURS = {"atol": "tab:red", "random": "tab:blue", "uniform": "tab:green"}
#: Where Fig. 11's accuracy axis starts (%, said on the axis).
FIG11_FLOOR = 50.0


def curve_stats(n: np.ndarray, acc: np.ndarray) -> Curve | None:
    """A curve's mean and standard error of the mean over its runs (None: no runs)."""
    from tactgp.experiments.figures import mean_se

    if not acc.size:
        return None
    m, se = mean_se(acc)
    return n, m, se, len(acc)


def curves_from_csv(path: Path) -> dict[tuple[str, str], Curve]:
    """The curves of a published ``curves.csv`` (mean, population std and runs per
    sample count): the figures drawn again without the runs."""
    import csv

    from tactgp.experiments.figures import se_from_std

    rows: dict[tuple[str, str], list[dict[str, str]]] = {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            rows.setdefault((r["mode"], r["strategy"]), []).append(r)
    out = {}
    for key, rr in rows.items():
        runs = int(rr[0]["runs"])
        out[key] = (np.array([int(r["n_samples"]) for r in rr]),
                    np.array([float(r["mean_accuracy"]) for r in rr]),
                    se_from_std(np.array([float(r["std_accuracy"]) for r in rr]), runs), runs)
    return out


def _plot_curves(ax, stats: dict[tuple[str, str], Curve], mode: str,
                 strategies: Sequence[str], group_size: int, floor: float = 0.0) -> None:
    """One mode's mean curves with their standard-error bands, on ``floor``..100 %
    (a floor above 0 said in the axis label)."""
    from tactgp.experiments.figures import percent_axis

    for s in strategies:
        if (mode, s) not in stats:
            continue
        n, m, se, runs = stats[(mode, s)]
        ax.plot(n, 100 * m, color=COLOURS.get(s), label=f"{s} ({runs} runs)")
        ax.fill_between(n, 100 * (m - se), 100 * (m + se), color=COLOURS.get(s), alpha=0.25,
                        linewidth=0)
    if 100 / group_size > floor:
        ax.axhline(100 / group_size, color="grey", linestyle=":",
                   label=f"chance (1/{group_size})")
    percent_axis(ax, floor, "test accuracy (%)" if floor == 0
                 else f"test accuracy (%), axis from {floor:.0f} %")
    ax.set_xlabel("samples (start included)")


def plot_figures(stats: dict[tuple[str, str], Curve], strategies: Sequence[str], out: Path,
                 group_size: int = 5) -> None:
    """``fig11_accuracy.png`` (all properties, the paper's values on the same axes) and
    ``fig13_single_property.png`` (one property per row), from the curves alone."""
    from tactgp.experiments.figures import PAPER_STYLE, SE_NOTE, WIDTH, pyplot, save

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(WIDTH, 0.62 * WIDTH))
    # from 50 %: the combined curves and the paper's values all lie above it
    _plot_curves(ax, stats, "all", strategies, group_size, floor=FIG11_FLOOR)
    ax.plot([20], [100 * PAPER["atol_at_20"]], **{**PAPER_STYLE, "marker": "^",
                                                  "markerfacecolor": COLOURS["atol"]},
            label=f"paper: ATOL > {100 * PAPER['atol_at_20']:.0f} % at 20 (lower bound)")
    ax.plot([20], [100 * PAPER["baselines_at_20"]], **PAPER_STYLE,
            label=f"paper: random, uniform ~{100 * PAPER['baselines_at_20']:.0f} % at 20")
    ax.set_title("E3: all properties (cf. paper Fig. 11); " + SE_NOTE + " over runs")
    ax.legend(loc="lower right", ncol=2)
    save(fig, out / "fig11_accuracy.png")

    axes = np.atleast_1d(plt.subplots(len(PROPERTIES), 1, sharex=True,
                                      figsize=(WIDTH, 0.38 * WIDTH * len(PROPERTIES)))[1])
    fig = axes[0].figure
    for k, (ax, prop) in enumerate(zip(axes, PROPERTIES)):
        _plot_curves(ax, stats, prop, strategies, group_size)
        ax.set_title(f"{prop} alone")
        if k < len(PROPERTIES) - 1:
            ax.set_xlabel("")
    axes[0].legend(loc="lower right", ncol=2)
    fig.suptitle("E3: one property learned alone (cf. paper Fig. 13); " + SE_NOTE
                 + " over runs.\nNo per-sample values published (paper: ATOL up to "
                 f"{100 * PAPER['single_property_gain']:.0f} % above the baselines)")
    fig.tight_layout()
    save(fig, out / "fig13_single_property.png")


def _fmt(x: float, pct: bool = True) -> str:
    return "-" if not np.isfinite(x) else (f"{100 * x:.1f}%" if pct else f"{x:.3f}")


def report(settings: dict[str, Any]) -> dict[str, Any]:
    """Figures, tables and ``report.md`` from the result files alone."""
    results = load_results(settings)
    out = report_dir(settings)
    out.mkdir(parents=True, exist_ok=True)
    strategies = list(settings["strategies"])
    # curves.csv: mean and std per mode, strategy and number of samples.
    lines = ["mode,strategy,n_samples,mean_accuracy,std_accuracy,runs"]
    for mode in MODES:
        for s in strategies:
            n, acc = curves(results, mode, s)
            for j in range(len(n)):
                lines.append(f"{mode},{s},{n[j]},{acc[:, j].mean():.4f},"
                             f"{acc[:, j].std():.4f},{len(acc)}")
    write_atomic(out / "curves.csv", "\n".join(lines) + "\n")

    stats = {(mode, st): curve_stats(*curves(results, mode, st))
             for mode in MODES for st in strategies}
    plot_figures({k: v for k, v in stats.items() if v is not None}, strategies, out,
                 int(settings["group_size"]))

    # summary.csv and report.md.
    summary = []
    for mode in MODES:
        for s in strategies:
            n, acc = curves(results, mode, s)
            if not acc.size:
                continue
            rows = [r for r in results if r["mode"] == mode and r["strategy"] == s]
            summary.append({
                "mode": mode, "strategy": s, "runs": len(acc),
                "start": int(n[0]), "at_start": at(n, acc, int(n[0])),
                "at_10": at(n, acc, 10), "at_20": at(n, acc, 20), "at_30": at(n, acc, 30),
                "at_45": at(n, acc, int(n[-1])), "end": int(n[-1]),
                "runs_reusing_pool": sum(r["pool_reused"] > 0 for r in rows),
                "mean_pool_reused": float(np.mean([r["pool_reused"] for r in rows])),
                "mean_wall_s": float(np.mean([r["wall_s"] for r in rows])),
            })
    write_table_csv(out / "summary.csv", summary)
    gain = {mode: gains(results, mode, strategies) for mode in MODES}
    write_atomic(out / "summary.json", json.dumps({"summary": summary, "gains": gain},
                                                  indent=1))
    _write_report(settings, results, summary, gain, out)
    return {"summary": summary, "gains": gain}



def _timing_lines(settings: dict[str, Any]) -> list[str]:
    entries = run_log(settings)
    if not entries:
        return ["Timing: no run log."]
    total = sum(e["wall_s"] for e in entries)
    runs = sum(e["runs"] for e in entries)
    return [f"Timing: {runs} runs in {total / 60:.1f} min wall in all "
            f"({len(entries)} invocation(s), {entries[-1]['workers']} workers; "
            "this 2-core machine)."]


def _kernel_words(settings: dict[str, Any]) -> str:
    """The classifier's kernel in words, from its config node."""
    from tactgp.models.classification import (
        DEFAULT_FINE_LENGTHSCALE,
        DEFAULT_FINE_OUTPUTSCALES,
    )

    node = settings.get("classifier") or {}
    # "fixed" hyperparameters use fine_outputscale (None: 0), "mle" chooses from
    # fine_outputscales; a key left out is the model's default.
    if node.get("hyperparameters") == "fixed":
        fixed = node.get("fine_outputscale")
        scales = [0.0] if fixed is None else np.atleast_1d(fixed).tolist()
    else:
        scales = node.get("fine_outputscales") or DEFAULT_FINE_OUTPUTSCALES
    scales = [float(v) for v in scales]
    if not any(scales):
        return "RBF kernel on standardised features"
    lengthscale = node.get("fine_lengthscale") or DEFAULT_FINE_LENGTHSCALE
    how = (f"fixed at {scales}" if node.get("hyperparameters") == "fixed" else
           f"chosen per class by the evidence among {scales}")
    return ("two-scale kernel on standardised features: an RBF plus a fine RBF of "
            f"lengthscale {lengthscale} whose outputscale is {how}; docs/method.md "
            "section 3")


def _write_report(settings: dict[str, Any], results: list[dict[str, Any]],
                  summary: list[dict[str, Any]], gain: dict[str, Any], out: Path) -> None:
    test, pool = tables(settings)
    diffs = pool_differences(settings)
    by = {(r["mode"], r["strategy"]): r for r in summary}
    lines = [
        "# E3: active object learning (paper §8.2.2 C, D; Figs. 11, 13)", "",
        "**Replayed outcomes.** No action is simulated in this experiment: every sample "
        "replays a recorded outcome of the simulated robot (MuJoCo UR10 + 3-finger "
        f"gripper) from a training pool (`{settings['pool']}`, recorded by "
        "`tactgp-e2` with another seed than the test set), drawn without replacement "
        "within a run; accuracy is measured on the E2 test set "
        f"(`{settings['test_set']}`). Localisation is not part of this run: the "
        "recordings used E2's placement and localisation error.", "",
        f"Protocol: {settings['groups']} groups of {settings['group_size']} objects drawn "
        f"uniformly from the {len(test.labels)} (seed {settings['seed']}), "
        f"{settings['repetitions']} repetitions per group and strategy, "
        f"{settings['budget']} samples per run (start included); single-property runs: "
        f"{settings['single_property_runs']} per property and strategy, "
        f"{settings['single_property_budget']} samples. ATOL = entropy with eps_Phi = "
        f"{settings['epsilon']}; random = object and property uniform; uniform = round "
        "robin (each object slid, pressed, lifted in turn).",
        "",
        f"Classifier: one OneVsAllGPC per property ({_kernel_words(settings)}). "
        f"Refit policy: every sample refits its property's classifier; retune_every = "
        f"{settings['retune_every']}: "
        + ("the hyperparameters are re-estimated (Laplace marginal likelihood on the "
           "classifier's grid) at every refit." if int(settings["retune_every"]) == 1 else
           f"every {settings['retune_every']}-th refit re-estimates the hyperparameters, "
           "the others keep the last estimate (warm start)."),
        f"Features: {settings['features']}. Combined accuracy: "
        "p(o | s_1..s_K) proportional to p(o) prod_k p(o | s_k) / p_train^k(o) "
        "(tactgp.tasks.learn.combine_properties).", "",
        f"Pool: {sum(len(x) for o in pool.features.values() for x in o.values())} valid "
        f"recordings; test set: {sum(len(x) for o in test.features.values() for x in o.values())}"
        f". Rows without a valid recording, left out (not recorded, or the action failed; "
        "pool / test): "
        f"{sum(v for o in pool.failures().values() for v in o.values())} / "
        f"{sum(v for o in test.failures().values() for v in o.values())}. "
        "Pool vs test-set settings: "
        + ("recorded alike (seed excepted)." if not diffs else "; ".join(diffs)), "",
        *_timing_lines(settings), "",
        replay_note(settings["test_set"], settings["pool"], observations="test_set",
                    groups_seed=settings["seed"]), "",
        "## Beside the paper", "",
        "| quantity | paper | tactgp (mean over runs) |", "|---|---|---|",
    ]

    def acc(mode: str, s: str, key: str) -> float:
        return by.get((mode, s), {}).get(key, float("nan"))

    lines += [
        f"| ATOL accuracy after 20 samples (all properties) | > 81% | "
        f"{_fmt(acc('all', 'atol', 'at_20'))} |",
        f"| random after 20 | ~71% | {_fmt(acc('all', 'random', 'at_20'))} |",
        f"| uniform after 20 | ~71% | {_fmt(acc('all', 'uniform', 'at_20'))} |",
        f"| ATOL / random / uniform after 45 | - | {_fmt(acc('all', 'atol', 'at_45'))} / "
        f"{_fmt(acc('all', 'random', 'at_45'))} / {_fmt(acc('all', 'uniform', 'at_45'))} |",
    ]
    for s, paper in (("uniform", PAPER["gain_vs_uniform"]), ("random", PAPER["gain_vs_random"])):
        g = gain["all"].get(s)
        if g:
            lines.append(
                f"| ATOL gain vs {s} (abstract: +{100 * paper:.0f}%) | +{100 * paper:.0f}% | "
                f"{100 * (acc('all', 'atol', 'at_20') - acc('all', s, 'at_20')):+.1f} points "
                f"at 20; up to {100 * g['points_max']:+.1f} points (at {g['at_max']}), up to "
                f"{100 * g['relative_max']:+.1f}% relative (at {g['at_relative_max']}) |")
    for prop in PROPERTIES:
        best = [g["points_max"] for g in gain[prop].values()]
        if best:
            lines.append(
                f"| {prop} alone: ATOL's largest gain over each baseline | up to +30% | "
                + ", ".join(f"vs {s} {100 * g['points_max']:+.1f} points (at {g['at_max']})"
                            for s, g in gain[prop].items()) + " |")
    single = {p: (acc(p, "atol", "at_10"), acc(p, "atol", "at_45")) for p in PROPERTIES}
    fastest = max(single, key=lambda p: single[p][0])
    best = max(single, key=lambda p: single[p][1])
    lines += [
        "| texture learned fastest and best | yes | ATOL alone, at 10 / at the end: "
        + ", ".join(f"{p} {_fmt(a)} / {_fmt(b)}" for p, (a, b) in single.items())
        + f"; fastest: {fastest}, best: {best} |", "",
        "## Accuracy per mode and strategy", "",
        "| mode | strategy | runs | at start | at 10 | at 20 | at 30 | at end | "
        "runs reusing pool | mean reused samples |", "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in summary:
        lines.append(
            f"| {r['mode']} | {r['strategy']} | {r['runs']} | {_fmt(r['at_start'])} "
            f"({r['start']}) | {_fmt(r['at_10'])} | {_fmt(r['at_20'])} | {_fmt(r['at_30'])} "
            f"| {_fmt(r['at_45'])} ({r['end']}) | {r['runs_reusing_pool']} | "
            f"{r['mean_pool_reused']:.2f} |")
    lines += [
        "", "A run reuses the pool when it asks one (object, property) for more samples "
        "than the pool recorded; the recordings are then handed out again in a new order "
        "(counted above).", "",
        "Figures: `fig11_accuracy.png` (all properties, mean +- standard error over runs, "
        "the paper's values as black-edged markers), `fig13_single_property.png`. "
        "Curves: `curves.csv`; per-run "
        f"results: `{shown(settings['out_dir'])}/jobs/*/result.json`.", "",
    ]
    write_atomic(out / "report.md", "\n".join(lines))
