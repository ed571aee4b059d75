"""E1's report (:mod:`tactgp.experiments.e1`), from its finished job folders only.

The Fig. 9-like total variance curves, the Table 1-like NMI table, the relative
reductions 1 - TV_A(n) / TV_B(n) of scenario-mean total variances: PNG, markdown, CSV and
``summary.json`` into ``<out>/report/`` (the runner publishes them to
``docs/results/e1/`` for a complete paper-scale run). Kept apart from the jobs so that
each module holds one thing.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from tactgp.errors import ConfigError
from tactgp.experiments.data_roles import data_note, e1_overlap, seed_span
from tactgp.experiments.e1 import DIRECTIONS, STRATEGIES, job_name
from tactgp.experiments.io import shown, write_atomic, write_dict_csv, write_json_atomic
from tactgp.experiments.runner import is_done

#: Table 1 of the paper: NMI of scenarios 1..30.
PAPER_NMI: tuple[float, ...] = (
    1.00, 0.94, 0.84, 0.80, 0.86, 0.93, 0.96, 1.00, 0.90, 0.91, 0.87, 1.00, 1.00, 0.91,
    0.82, 1.00, 0.85, 0.87, 1.00, 0.95, 1.00, 0.85, 0.91, 0.83, 0.88, 0.90, 1.00, 1.00,
    0.93, 0.90)
#: The paper's summary of Table 1 and its reductions (docs/experiments.md, E1).
PAPER_SUMMARY = {"mean_nmi": 0.92, "perfect": 9, "imperfect_localised": 16, "failed": 5,
                 "reduction_vs_uniform": 0.65, "reduction_vs_random": 0.70}
#: Pairs (A, B) whose reduction 1 - TV_A / TV_B is reported.
REDUCTION_PAIRS: tuple[tuple[str, str], ...] = (
    ("max_variance", "raster"), ("max_variance", "random"),
    ("ivr", "raster"), ("ivr", "random"), ("ivr", "max_variance"))
#: A scenario is "perfect" when its NMI prints as 1.00, as in the paper's table.
PERFECT_NMI = 0.995


def load_results(out: Path) -> list[dict]:
    """Every finished job's ``result.json`` under ``out/jobs``."""
    return [json.loads(p.read_text()) for p in sorted((out / "jobs").glob("*/result.json"))
            if is_done(p.parent)]


def _curves(results: list[dict], strategy: str, direction: str, key: str,
            seeds: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """`n_probes` and `scenarios x n` total variances of one strategy and direction."""
    by_seed = {r["seed"]: r["directions"][direction] for r in results
               if r["strategy"] == strategy}
    rows = [by_seed[s][key] for s in seeds]
    n = min(len(r) for r in rows)
    return (np.asarray(by_seed[seeds[0]]["n_probes"][:n]),
            np.asarray([r[:n] for r in rows], dtype=float))


def common_seeds(results: list[dict], strategies: Sequence[str]) -> list[int]:
    """Seeds finished by every strategy present: comparisons use only these."""
    sets = [{r["seed"] for r in results if r["strategy"] == st} for st in strategies]
    return sorted(set.intersection(*sets)) if sets else []


def _band(tv: np.ndarray, key: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The curve and its band over scenarios: mean +- 1 standard error of the mean for
    the reference GP; for the own models (orders of magnitude apart between scenarios)
    the geometric mean x/÷ 10^(standard error of log10)."""
    from tactgp.experiments.figures import mean_se

    if key == "reference_variance":
        m, se = mean_se(tv)
        return m, m - se, m + se
    lm, lse = mean_se(np.log10(tv))
    return 10**lm, 10 ** (lm - lse), 10 ** (lm + lse)


#: The band's caption per model (legend and title).
BAND_NOTE = {"reference_variance": "mean $\\pm$ 1 standard error",
             "total_variance": "geometric mean $\\times/\\div$ 1 standard error of log10"}
#: Which strategy the paper's reductions compare the active one with.
PAPER_REDUCTIONS = {"raster": ("reduction_vs_uniform", "uniform"),
                    "random": ("reduction_vs_random", "random")}


def _plot_tv(ax, results: list[dict], strategies: Sequence[str], seeds: Sequence[int],
             key: str, direction: str) -> None:
    for st in strategies:
        n, tv = _curves(results, st, direction, key, seeds)
        m, lo, hi = _band(tv, key)
        line, = ax.plot(n, m, label=STRATEGIES.get(st, st), linewidth=1.8)
        ax.fill_between(n, lo, hi, alpha=0.25, color=line.get_color(), linewidth=0)
    ax.set_xlabel("number of probes (initial grid included)")
    ax.set_ylabel("total variance (m$^2$)")
    if key != "reference_variance":
        ax.set_yscale("log")
    else:
        ax.set_ylim(bottom=0)


def _plot_reduction(ax, results: list[dict], strategies: Sequence[str],
                    seeds: Sequence[int], key: str, direction: str) -> None:
    """1 - TV_active(n) / TV_B(n) in percent, against uniform and random, with the
    paper's "up to" reductions as dashed lines on the same axes."""
    from tactgp.experiments.figures import PAPER_LABEL, percent_axis

    active = "max_variance" if "max_variance" in strategies else strategies[0]
    n, tva = _curves(results, active, direction, key, seeds)
    floor = 0.0
    for b, (paper_key, name) in PAPER_REDUCTIONS.items():
        if b not in strategies or b == active:
            continue
        _, tvb = _curves(results, b, direction, key, seeds)
        red = 100 * (1 - tva.mean(0) / tvb.mean(0))
        # coloured as strategy B in the curves above
        colour = f"C{list(strategies).index(b)}"
        ax.plot(n, red, linewidth=1.8, color=colour, label=f"{STRATEGIES[active]} vs {name}")
        ax.axhline(100 * PAPER_SUMMARY[paper_key], color=colour, linestyle="--",
                   label=f"{PAPER_LABEL}: up to {100 * PAPER_SUMMARY[paper_key]:.0f} % vs "
                   f"{name}")
        floor = min(floor, 10 * np.floor(np.nanmin(red) / 10))
    percent_axis(ax, floor, "reduction 1 - TV$_A$ / TV$_B$ (%)")
    ax.set_xlabel("number of probes (initial grid included)")
    ax.set_title(f"{direction}: reduction of the scenario-mean total variance")
    ax.legend(loc="best")


def plot_fig9(results: list[dict], strategies: Sequence[str], seeds: Sequence[int],
              key: str, path: Path, directions: Sequence[str] = ("X+",)) -> None:
    """Total variance vs number of probes over scenarios, one curve per strategy.

    The reference GP's (fixed hyperparameters): mean +- 1 standard error of the mean on
    a linear axis (the paper's Fig. 9 shows mean and std). The strategies' own models'
    (re-estimated) span orders of magnitude between scenarios, so there the mean and
    standard error are of log10 of the total variance on a log axis. One direction: the
    curves, and below them the active strategy's reduction against uniform and random
    with the paper's values; several: one panel each, two per row.
    """
    from tactgp.experiments.figures import WIDTH, pyplot, save

    plt = pyplot()
    what = ("reference GP (fixed hyperparameters)" if key == "reference_variance"
            else "own GP (marginal likelihood)")
    note = f"band: {BAND_NOTE[key]} over {len(seeds)} scenarios"
    if len(directions) == 1:
        fig, (ax, ax_red) = plt.subplots(2, 1, figsize=(WIDTH, 1.05 * WIDTH), sharex=True)
        _plot_tv(ax, results, strategies, seeds, key, directions[0])
        ax.set_xlabel("")
        ax.set_title(f"E1, {directions[0]}: total variance, {what} (cf. paper Fig. 9)\n{note}")
        ax.legend(loc="upper right")
        _plot_reduction(ax_red, results, strategies, seeds, key, directions[0])
    else:
        rows = (len(directions) + 1) // 2
        fig, axes = plt.subplots(rows, 2, figsize=(WIDTH, 0.42 * WIDTH * rows + 0.8),
                                 squeeze=False)
        for ax, d in zip(axes.flat, directions):
            _plot_tv(ax, results, strategies, seeds, key, d)
            ax.set_title(d)
        for ax in list(axes.flat)[len(directions):]:
            ax.set_visible(False)
        handles, labels = axes[0][0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=len(labels),
                   bbox_to_anchor=(0.5, -0.04))
        fig.suptitle(f"E1: total variance, {what}\n{note}")
    fig.tight_layout()
    save(fig, path)


def reduction_rows(results: list[dict], strategies: Sequence[str],
                   seeds: Sequence[int]) -> list[dict]:
    """1 - TV_A(n) / TV_B(n) of scenario-mean total variances, per direction and pair.

    The maximum over n is taken over the probes after the initial grid (at the grid all
    strategies are equal).
    """
    rows = []
    for key in ("reference_variance", "total_variance"):
        for d in DIRECTIONS:
            for a, b in REDUCTION_PAIRS:
                if a not in strategies or b not in strategies:
                    continue
                n, tva = _curves(results, a, d, key, seeds)
                _, tvb = _curves(results, b, d, key, seeds)
                red = 1.0 - tva.mean(0) / tvb.mean(0)
                k = int(np.argmax(red[1:])) + 1 if len(red) > 1 else 0
                rows.append({"model": "reference" if key == "reference_variance" else "own",
                             "direction": d, "A": a, "B": b,
                             "n_final": int(n[-1]), "reduction_final": float(red[-1]),
                             "reduction_max": float(red[k]), "n_at_max": int(n[k]),
                             "tv_A_final": float(tva.mean(0)[-1]),
                             "tv_B_final": float(tvb.mean(0)[-1])})
    return rows


def nmi_rows(results: list[dict], strategies: Sequence[str], seeds: Sequence[int],
             jobs_dir: Path | None = None) -> list[dict]:
    """Table 1: per scenario the NMI and localisation of every strategy, and the paper's."""
    by = {(r["seed"], r["strategy"]): r["localisation"] for r in results}
    rows = []
    for k, s in enumerate(seeds, 1):
        row: dict = {"scenario": k, "seed": s,
                     "paper_nmi": PAPER_NMI[k - 1] if k <= len(PAPER_NMI) else None}
        for st in strategies:
            loc = by.get((s, st))
            if loc is None:
                continue
            row[f"{st}_nmi"] = loc.get("nmi")
            row[f"{st}_localised"] = loc.get("localised")
            row[f"{st}_found"] = len(loc.get("objects", []))
            if st == strategies[0]:
                row.update(_localisation_errors(loc))
                if jobs_dir is not None:
                    row["localised_true_labels"] = oracle_localised(jobs_dir / job_name(s, st))
        rows.append(row)
    return rows


def _localisation_errors(loc: dict) -> dict:
    """The worst matched centre and yaw errors and why a scenario failed localisation.

    Uses docs/method.md's criterion as ``is_localised`` applies it: 5 clusters, every centre
    within 30 mm and every yaw within 15 degrees.
    """
    matched = [o for o in loc.get("objects", []) if "centre_error" in o]
    ce = max((o["centre_error"] for o in matched), default=float("nan"))
    ye = max((o["yaw_error"] for o in matched), default=float("nan"))
    why = []
    if len(loc.get("objects", [])) != loc.get("n_true"):
        why.append(f"{len(loc.get('objects', []))} clusters")
    if ce > 0.03:
        why.append("centre > 30 mm")
    if ye > np.radians(15):
        why.append("yaw > 15 deg")
    return {"max_centre_error_mm": 1000 * ce, "max_yaw_error_deg": float(np.degrees(ye)),
            "failure": "; ".join(why) if not loc.get("localised") else ""}


def oracle_localised(job_dir: Path, min_points: int = 5) -> bool:
    """Diagnostic: would the job's point cloud be localised with a perfect clustering?

    Groups the saved contact points (``point_cloud.csv``) by the object each touched
    instead of by mean-shift cluster, and applies the same boxes and the same criterion.
    It separates the clustering's failures from the bounding boxes'.
    """
    from tactgp.perception.localisation import bounding_box, face_box, is_localised
    from tactgp.robot.objects import load_catalogue

    result = json.loads((job_dir / "result.json").read_text())
    with open(job_dir / "point_cloud.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    pts = np.array([[float(r["x"]), float(r["y"]), float(r["z"])] for r in rows]).reshape(-1, 3)
    owner = np.array([r["object"] for r in rows])
    dirs = np.array([r["direction"] for r in rows])
    placed = result["scene"]["objects"]
    names = [o["name"] for o in placed]
    # jobs from before the tactile localisation (no settings recorded) used the paper's
    used = (result.get("relocalised", {}).get("localisation")
            or result.get("localisation_settings") or {"method": "paper"})
    paper = used.get("method", "tactile") == "paper"

    def box(n: str):
        # the boxes the job's localisation fits: face-wise (tactile) or minimum-area (paper)
        return bounding_box(pts[owner == n]) if paper else face_box(pts[owner == n],
                                                                     dirs[owner == n])

    estimates = [box(n) for n in names if np.sum(owner == n) >= min_points]
    catalogue = load_catalogue()
    return bool(is_localised(estimates, np.array([o["position"] for o in placed]),
                             np.array([o.get("yaw", 0.0) for o in placed]),
                             np.array([catalogue[n].size for n in names])))


def nmi_summary(rows: list[dict], strategy: str) -> dict:
    """Mean NMI and the paper's three counts for one strategy."""
    nmi = np.array([r.get(f"{strategy}_nmi") or 0.0 for r in rows if f"{strategy}_nmi" in r])
    loc = np.array([bool(r.get(f"{strategy}_localised")) for r in rows
                    if f"{strategy}_nmi" in r])
    perfect = nmi >= PERFECT_NMI
    return {"n": len(nmi), "mean_nmi": float(nmi.mean()) if len(nmi) else float("nan"),
            "perfect": int(np.sum(perfect & loc)),
            "imperfect_localised": int(np.sum(~perfect & loc)),
            "failed": int(np.sum(~loc)), "nmi_perfect_not_localised": int(np.sum(perfect & ~loc))}


def _fmt(v: object, pct: bool = False) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "**no**"
    if isinstance(v, float):
        return f"{100 * v:.1f}%" if pct else f"{v:.2f}"
    return str(v)


def make_report(out: Path) -> dict:
    """Figures, tables and a markdown summary from the result files in ``out``, into
    ``out/report/``.

    Returns:
        The summary numbers (also written as ``summary.json``).
    """
    results = load_results(out)
    if not results:
        raise ConfigError(f"no finished jobs in {out / 'jobs'}")
    settings = json.loads((out / "settings.json").read_text())
    strategies = [s for s in STRATEGIES if any(r["strategy"] == s for r in results)]
    seeds = common_seeds(results, strategies)
    if not seeds:
        raise ConfigError("no scenario has been finished by every strategy yet")
    rep = out / "report"
    rep.mkdir(parents=True, exist_ok=True)

    plot_fig9(results, strategies, seeds, "reference_variance", rep / "fig9_reference_xplus.png")
    plot_fig9(results, strategies, seeds, "total_variance", rep / "fig9_own_model_xplus.png")
    plot_fig9(results, strategies, seeds, "reference_variance",
              rep / "total_variance_reference_all.png", DIRECTIONS)
    plot_fig9(results, strategies, seeds, "total_variance",
              rep / "total_variance_own_model_all.png", DIRECTIONS)

    red = reduction_rows(results, strategies, seeds)
    write_dict_csv(rep / "reduction.csv", red)
    table = nmi_rows(results, strategies, seeds, out / "jobs")
    write_dict_csv(rep / "nmi_table.csv", table)
    active = "max_variance" if "max_variance" in strategies else strategies[0]
    summaries = {st: nmi_summary(table, st) for st in strategies}
    curves = []
    for st in strategies:
        for d in DIRECTIONS:
            for key in ("reference_variance", "total_variance"):
                n, tv = _curves(results, st, d, key, seeds)
                curves += [{"strategy": st, "direction": d, "model": key, "n_probes": int(k),
                            "mean": float(m), "std": float(s)}
                           for k, m, s in zip(n, tv.mean(0), tv.std(0))]
    write_dict_csv(rep / "total_variance_curves.csv", curves)
    elapsed = [r["elapsed_s"] for r in results]
    runs = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()] \
        if (out / "runs.jsonl").is_file() else []
    summary = {"n_scenarios": len(seeds), "seeds": seeds, "strategies": strategies,
               "touching": settings.get("touching"), "budgets": {
                   "x": settings.get("budget_x"), "y": settings.get("budget_y")},
               "nmi": summaries, "paper": PAPER_SUMMARY, "reductions": red,
               "job_seconds": {"mean": float(np.mean(elapsed)), "sum": float(np.sum(elapsed))},
               "wall_seconds_all_invocations": float(sum(r["wall_s"] for r in runs))}
    write_json_atomic(rep / "summary.json", summary, indent=1)

    md = [f"# E1 results ({'touching allowed' if settings.get('touching') else 'min gap 20 mm'})",
          "",
          f"Generated by `python -m tactgp.experiments.e1` from {len(results)} result files "
          f"in `{shown(out)}`: "
          f"{len(seeds)} scenarios (seeds {seeds[0]}..{seeds[-1]}) x {len(strategies)} "
          f"strategies ({', '.join(strategies)}); budgets after the initial grid "
          f"{settings.get('budget_x')} (X+/X-) and {settings.get('budget_y')} (Y-/Y+); "
          "geometric probe. Job time: mean "
          f"{np.mean(elapsed):.0f} s, sum {np.sum(elapsed) / 60:.0f} min.", "",
          data_note(f"E1 scenario seeds {seed_span(seeds)}", e1_overlap(seeds)), "",
          "## Relative reduction of total variance, 1 - TV_A(n) / TV_B(n)", "",
          "Scenario-mean total variances; `final` at the last probe, `max` the largest over "
          "the probes after the initial grid (at n probes, initial grid included). "
          f"Paper: up to {PAPER_SUMMARY['reduction_vs_uniform']:.0%} vs uniform, up to "
          f"{PAPER_SUMMARY['reduction_vs_random']:.0%} vs random.", ""]
    titles = {"reference": "the reference GP (fixed hyperparameters)",
              "own": "each strategy's own GP (marginal likelihood)"}
    for model in ("reference", "own"):
        head = " | ".join(f"{d} final | {d} max (n)" for d in DIRECTIONS)
        md += [f"### Measured with {titles[model]}", "", f"| A vs B | {head} |",
               "|---|" + "---|---|" * len(DIRECTIONS)]
        for a, b in REDUCTION_PAIRS:
            cells = [r for r in red if r["model"] == model and r["A"] == a and r["B"] == b]
            if not cells:
                continue
            cells.sort(key=lambda r: DIRECTIONS.index(r["direction"]))
            md.append(f"| {a} vs {b} | " + " | ".join(
                f"{_fmt(c['reduction_final'], True)} | {_fmt(c['reduction_max'], True)} "
                f"({c['n_at_max']})" for c in cells) + " |")
        md.append("")
    md += ["### Total variance at the final budget (reference GP), mean +- std (m^2)", "",
           "| strategy | " + " | ".join(DIRECTIONS) + " |", "|---|" + "---|" * len(DIRECTIONS)]
    for st in strategies:
        cells = []
        for d in DIRECTIONS:
            _, tv = _curves(results, st, d, "reference_variance", seeds)
            cells.append(f"{tv[:, -1].mean():.4f} +- {tv[:, -1].std():.4f}")
        md.append(f"| {st} | " + " | ".join(cells) + " |")
    md += ["", "## NMI and localisation (cf. paper Table 1)", "",
           "| strategy | mean NMI | perfect (1.00, localised) | imperfect but localised | "
           "failed (not localised) | NMI 1.00 but not localised |", "|---|---|---|---|---|---|",
           f"| paper (active) | {PAPER_SUMMARY['mean_nmi']:.2f} | {PAPER_SUMMARY['perfect']} "
           f"| {PAPER_SUMMARY['imperfect_localised']} | {PAPER_SUMMARY['failed']} | - |"]
    for st, s in summaries.items():
        md.append(f"| {st} | {s['mean_nmi']:.3f} | {s['perfect']} | {s['imperfect_localised']}"
                  f" | {s['failed']} | {s['nmi_perfect_not_localised']} |")
    md += ["", f"Per scenario ({active}; the other strategies in nmi_table.csv):", "",
           "| scenario | seed | NMI | paper NMI | found / 5 | localised | worst centre error"
           " (mm) | worst yaw error (deg) | why not localised | localised with true labels |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in table:
        md.append(f"| {r['scenario']} | {r['seed']} | {_fmt(r.get(active + '_nmi'))} | "
                  f"{_fmt(r['paper_nmi'])} | {r.get(active + '_found', '-')} | "
                  f"{_fmt(r.get(active + '_localised'))} | "
                  f"{r.get('max_centre_error_mm', float('nan')):.0f} | "
                  f"{r.get('max_yaw_error_deg', float('nan')):.0f} | {r.get('failure', '')} | "
                  f"{_fmt(r.get('localised_true_labels'))} |")
    fails = [r.get("failure", "") for r in table if r.get("failure")]
    md += ["", "Failures of the active strategy by cause: " + ", ".join(
        f"{c}: {sum(c in f for f in fails)}"
        for c in ("clusters", "centre > 30 mm", "yaw > 15 deg")) + ". With the points "
        "grouped by the object they touched instead of by mean-shift (a diagnostic: same "
        "boxes, same criterion), "
        f"{sum(bool(r.get('localised_true_labels')) for r in table)} of {len(table)} "
        "scenarios would be localised."]
    md += ["", "## Figures", "",
           "- `fig9_reference_xplus.png`: X+, reference GP (the paper's Fig. 9; mean +- "
           "standard error over scenarios), and the reduction against uniform and random "
           "beside the paper's",
           "- `fig9_own_model_xplus.png`: X+, each strategy's own GP (geometric mean, "
           "standard error of log10)",
           "- `total_variance_reference_all.png`, `total_variance_own_model_all.png`: "
           "all four directions", ""]
    write_atomic(rep / "report.md", "\n".join(md))
    return summary

