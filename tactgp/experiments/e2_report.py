"""E2's features table and report (:mod:`tactgp.experiments.e2`), from the shards and the
table only: ``features.{npz,csv}`` (the test set E3-E5 read), feature distributions,
cross-validated GP accuracy per property, confusion matrices and the most confused pairs,
into the sweep's ``report/`` folder (published to ``docs/results/e2/`` by the runner for
a complete run).
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from tactgp.experiments.data_roles import data_note, e2_overlap
from tactgp.experiments.e2_record import (
    ACTIONS,
    EXTRA_TEXTURE_FEATURES,
    LIFT_MEASURES,
    _nan,
    shard_path,
)
from tactgp.experiments.io import write_atomic, write_dict_csv
from tactgp.perception.texture import EXTENDED_FEATURES, PAPER_FEATURES
from tactgp.robot.objects import load_catalogue
from tactgp.tasks.calibration import expected_calibration_error, reliability

# --- the features table -----------------------------------------------------------------


def build_table(cfg: DictConfig, objects: Sequence[tuple[str, int]], out_dir: Path,
                results: Path) -> dict[str, np.ndarray]:
    """Gather the finished shards of the sweep ``out_dir`` for ``objects`` (name, label)
    into ``results/features.npz`` and ``features.csv``.

    One row per (object, repetition); the three actions of a row are independent
    recordings (own placement, error and noise), joined by the repetition index.
    """
    e2 = cfg.e2
    reps = int(e2.repetitions)
    n = len(objects) * reps
    n_max = int(e2.com.max_lifts)
    t: dict[str, np.ndarray] = {
        "object": np.array([o for o, _ in objects for _ in range(reps)]),
        "label": np.array([lab for _, lab in objects for _ in range(reps)]),
        "rep": np.tile(np.arange(reps), len(objects)),
        "stiffness": _nan(n),
        "texture_paper": np.full((n, len(PAPER_FEATURES)), np.nan),
        "texture_extended": np.full((n, len(EXTENDED_FEATURES)), np.nan),
        "eta": _nan(n), "eta_gamma": _nan(n),
        "com_estimate": _nan(n), "com_estimate_gamma": _nan(n),
        "true_com_in_estimate": _nan(n), "n_lifts": _nan(n), "n_lifts_gamma": _nan(n),
        "stopped_by": np.full(n, "missing", dtype="<U9"),
        "stopped_by_gamma": np.full(n, "missing", dtype="<U9"),
        "lift_positions": np.full((n, n_max), np.nan),
        "lift_measures": np.full((n, n_max, len(LIFT_MEASURES)), np.nan),
        "true_eta": np.array([load_catalogue()[o].eta for o, _ in objects
                              for _ in range(reps)]),
        "true_stiffness": np.array([load_catalogue()[o].stiffness for o, _ in objects
                                    for _ in range(reps)]),
    }
    for action in ACTIONS:
        t[f"{action}_failed"] = np.ones(n, dtype=bool)
        t[f"{action}_wall_s"] = _nan(n)
    for k, (name, _) in enumerate(objects):
        for action in e2.actions:
            path = shard_path(out_dir, name, action)
            if not path.is_file():
                continue
            with np.load(path, allow_pickle=False) as z:
                m = min(reps, len(z["rep"]))
                r = slice(k * reps, k * reps + m)
                failed = z["failed"][:m]
                t[f"{action}_failed"][r] = failed
                t[f"{action}_wall_s"][r] = z["wall_s"][:m]
                if action == "press":
                    t["stiffness"][r] = z["f_stiffness"][:m]
                elif action == "slide":
                    t["texture_paper"][r] = z["f_texture_paper"][:m]
                    t["texture_extended"][r] = z["f_texture_extended"][:m]
                else:
                    for key in ("eta", "eta_gamma", "com_estimate", "com_estimate_gamma",
                                "true_com_in_estimate", "n_lifts", "n_lifts_gamma",
                                "stopped_by", "stopped_by_gamma"):
                        t[key][r] = z[f"f_{key}"][:m]
                    t["lift_positions"][r] = z["f_positions"][:m, :n_max]
                    t["lift_measures"][r] = z["f_lift_measures"][:m, :n_max]
    buf = io.BytesIO()
    np.savez_compressed(buf, **t, paper_features=np.array(PAPER_FEATURES),
                        lift_measure_names=np.array(LIFT_MEASURES),
                        extended_features=np.array(EXTENDED_FEATURES))
    write_atomic(results / "features.npz", buf.getvalue())
    _write_csv(results / "features.csv", t)
    return t


def _write_csv(path: Path, t: Mapping[str, np.ndarray]) -> None:
    import csv

    header = (["object", "label", "rep", "press_failed", "slide_failed", "lift_failed",
               "stiffness_N"]
              + [f"tex_{f}" for f in PAPER_FEATURES]
              + [f"tex_{f}" for f in EXTRA_TEXTURE_FEATURES]
              + ["eta", "com_estimate_mm", "n_lifts", "stopped_by", "eta_gamma",
                 "com_estimate_gamma_mm", "n_lifts_gamma", "stopped_by_gamma",
                 "true_com_in_estimate_mm", "true_eta", "lift_positions_mm"])
    extra = slice(len(PAPER_FEATURES), len(EXTENDED_FEATURES))

    def fmt(x: float) -> str:
        return "" if not np.isfinite(x) else f"{x:.6g}"

    fh = io.StringIO(newline="")
    w = csv.writer(fh)
    w.writerow(header)
    for i in range(len(t["object"])):
        pos = t["lift_positions"][i]
        w.writerow(
            [t["object"][i], int(t["label"][i]), int(t["rep"][i]),
             int(t["press_failed"][i]), int(t["slide_failed"][i]),
             int(t["lift_failed"][i]), fmt(t["stiffness"][i])]
            + [fmt(x) for x in t["texture_paper"][i]]
            + [fmt(x) for x in t["texture_extended"][i][extra]]
            + [fmt(t["eta"][i]), fmt(1e3 * t["com_estimate"][i]), fmt(t["n_lifts"][i]),
               t["stopped_by"][i], fmt(t["eta_gamma"][i]),
               fmt(1e3 * t["com_estimate_gamma"][i]), fmt(t["n_lifts_gamma"][i]),
               t["stopped_by_gamma"][i], fmt(1e3 * t["true_com_in_estimate"][i]),
               fmt(t["true_eta"][i]),
               " ".join(f"{1e3 * p:.3f}" for p in pos[np.isfinite(pos)])]
        )
    write_atomic(path, fh.getvalue())


# --- the report -------------------------------------------------------------------------

#: The recognition's stop (docs/method.md section 4: MAP belief above 0.9), against which
#: the report counts the classifiers' confident predictions.
STOP_THRESHOLD = 0.9

#: Property -> (features table key, title): what the report classifies.
PROPERTIES: dict[str, tuple[str, str]] = {
    "stiffness": ("stiffness", "stiffness S (press)"),
    "texture_paper": ("texture_paper", "texture, paper's 15 (slide)"),
    "texture_extended": ("texture_extended", "texture, extended 21 (slide)"),
    "com": ("eta", "CoM eta, step rule (lift)"),
    "com_gamma": ("eta_gamma", "CoM eta, paper's gamma = 0.9 (lift)"),
}


def cross_validate(problems: Mapping[str, tuple[np.ndarray, np.ndarray]], folds: int,
                   seed: int, workers: int = 1,
                   lengthscale_factors: Sequence[float] | None = None,
                   ) -> dict[str, tuple[np.ndarray, np.ndarray, list[int], np.ndarray]]:
    """Stratified k-fold GP classification of several feature sets: scikit-learn's
    ``cross_val_predict`` of a :class:`~tactgp.models.OneVsAllGPC` ("mle" over its grid)
    for the class probabilities, folds in parallel; the prediction is the most probable
    class, and ``confusion_matrix`` counts the out-of-fold predictions.

    Args:
        problems: name -> (`n x d` features, `n` labels).
        folds: k.
        seed: the fold split's seed (``StratifiedKFold(k, shuffle=True,
            random_state=seed)``, the same split as :func:`nearest_neighbour_accuracy`).
        workers: joblib processes (``n_jobs``).
        lengthscale_factors: the classifier's lengthscale grid (``l / sqrt(d)``); None:
            its default.

    Returns:
        name -> (per-fold accuracies, `C x C` confusion counts summed over the folds, rows
        the true class, the classes in order, and the `n x C` out-of-fold class
        probabilities, columns in that order).
    """
    from sklearn.metrics import confusion_matrix
    from sklearn.model_selection import StratifiedKFold, cross_val_predict

    from tactgp.models.classification import OneVsAllGPC

    kwargs = {} if lengthscale_factors is None else {
        "lengthscale_factors": tuple(float(v) for v in lengthscale_factors)}
    out: dict[str, tuple[np.ndarray, np.ndarray, list[int], np.ndarray]] = {}
    for name, (X, y) in problems.items():
        X = X.reshape(len(X), -1)
        splitter = StratifiedKFold(n_splits=folds, shuffle=True, random_state=seed)
        # Every training fold holds every class (stratified, >= k samples per class), so
        # the probability columns are the sorted classes in every fold.
        proba = cross_val_predict(OneVsAllGPC(**kwargs), X, y, cv=splitter, n_jobs=workers,
                                  method="predict_proba")
        classes = sorted(set(int(v) for v in y))
        pred = np.asarray(classes)[np.argmax(proba, axis=1)]
        # An int random_state makes split() repeat itself: these are cross_val_predict's folds.
        accs = np.array([float(np.mean(pred[test] == y[test]))
                         for _, test in splitter.split(X, y)])
        out[name] = (accs, confusion_matrix(y, pred, labels=classes), classes, proba)
    return out


def calibration(proba: np.ndarray, classes: Sequence[int], y: np.ndarray
                ) -> dict[str, Any]:
    """How well out-of-fold class probabilities are calibrated: ``mean_confidence`` (the
    largest probability, averaged), ``ece`` (10 equal bins), ``confident`` (predictions
    above :data:`STOP_THRESHOLD`), ``confident_accuracy`` (the share of them right; NaN
    for none) and ``bins`` (the reliability diagram's rows)."""
    confidence = proba.max(axis=1)
    correct = np.asarray(classes)[np.argmax(proba, axis=1)] == np.asarray(y)
    stop = confidence > STOP_THRESHOLD
    return {"mean_confidence": float(confidence.mean()),
            "ece": expected_calibration_error(confidence, correct),
            "confident": int(stop.sum()),
            "confident_accuracy": float(correct[stop].mean()) if stop.any() else np.nan,
            "bins": reliability(confidence, correct)}


def nearest_neighbour_accuracy(X: np.ndarray, y: np.ndarray, folds: int, seed: int
                               ) -> float:
    """Reference: 1-nearest-neighbour accuracy on standardised features, same folds."""
    from sklearn.model_selection import StratifiedKFold, cross_val_score
    from sklearn.neighbors import KNeighborsClassifier
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    splitter = StratifiedKFold(n_splits=folds, shuffle=True, random_state=seed)
    model = make_pipeline(StandardScaler(), KNeighborsClassifier(1))
    return float(cross_val_score(model, X.reshape(len(X), -1), y, cv=splitter).mean())


def confused_pairs(conf: np.ndarray, names: Sequence[str], top: int) -> list[dict[str, Any]]:
    """The object pairs most often mistaken for each other (both directions summed)."""
    pairs = []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            count = int(conf[i, j] + conf[j, i])
            if count:
                total = int(conf[i].sum() + conf[j].sum())
                pairs.append({"object_a": names[i], "object_b": names[j], "confusions": count,
                              "a_as_b": int(conf[i, j]), "b_as_a": int(conf[j, i]),
                              "rate": count / total})
    pairs.sort(key=lambda p: (-p["confusions"], p["object_a"], p["object_b"]))
    return pairs[:top]


def report(cfg: DictConfig, results: Path) -> dict[str, Any]:
    """Write the report into ``results`` from its ``features.npz`` only (no shard is
    read)."""
    from tactgp.experiments.figures import pyplot

    plt = pyplot()
    e2 = cfg.e2
    with np.load(results / "features.npz", allow_pickle=False) as z:
        t = {k: z[k] for k in z.files}
    labels = t["label"].astype(int)
    names_by_label = {int(lab): str(o) for lab, o in zip(t["label"], t["object"])}
    summary: dict[str, Any] = {}
    rows = []
    problems = {}
    k = int(e2.report.folds)
    for prop, (key, title) in PROPERTIES.items():
        X = t[key].reshape(len(labels), -1)
        ok = np.all(np.isfinite(X), axis=1)
        # A class with fewer than k valid samples (failed actions) cannot be stratified:
        # it is left out of this property's classification, and named.
        counts = np.bincount(labels[ok], minlength=labels.max() + 1)
        dropped = sorted({names_by_label[int(c)] for c in labels if counts[c] < k})
        ok &= counts[labels] >= k
        rows.append({"property": prop, "title": title, "samples": int(ok.sum()),
                     "classes": len(set(labels[ok].tolist())), "folds": k,
                     "accuracy_mean": np.nan, "accuracy_std": np.nan,
                     "nn_accuracy": np.nan, "mean_confidence": np.nan, "ece": np.nan,
                     "confident": 0, "confident_accuracy": np.nan,
                     "left_out": " ".join(dropped)})
        if rows[-1]["classes"] >= 2:
            problems[prop] = (X[ok], labels[ok])
    reliability_rows: dict[str, list[dict[str, float]]] = {}
    grid = e2.report.get("lengthscale_factors")
    cv = cross_validate(problems, k, int(cfg.seed), int(e2.workers),
                        None if grid is None else list(grid)) if problems else {}
    for row in rows:
        prop = row["property"]
        if prop not in cv:
            continue
        accs, conf, classes, proba = cv[prop]
        title = row["title"]
        cal = calibration(proba, classes, problems[prop][1])
        reliability_rows[prop] = cal.pop("bins")
        row.update(cal)
        names = [names_by_label[c] for c in classes]
        pairs = confused_pairs(conf, names, int(e2.report.top_pairs))
        summary[prop] = {"accuracy": accs, "confusion": conf, "names": names, "pairs": pairs}
        row.update(accuracy_mean=float(accs.mean()), accuracy_std=float(accs.std()),
                   nn_accuracy=nearest_neighbour_accuracy(*problems[prop], k, int(cfg.seed)))
        _plot_confusion(plt, conf, names, f"{title}\nGP accuracy {100 * accs.mean():.1f} % "
                        f"(mean over {k} folds)",
                        results / f"confusion_{prop}.png")
        write_dict_csv(results / f"confused_pairs_{prop}.csv", pairs,
                       ["object_a", "object_b", "confusions", "a_as_b", "b_as_a", "rate"])
    write_dict_csv(results / "accuracy.csv", rows,
                   ["property", "title", "samples", "classes", "folds", "accuracy_mean",
                    "accuracy_std", "nn_accuracy", "mean_confidence", "ece", "confident",
                    "confident_accuracy", "left_out"])
    write_dict_csv(results / "reliability.csv",
                   [{"property": prop, **b} for prop, bins in reliability_rows.items()
                    for b in bins], ["property", "lo", "hi", "n", "confidence", "accuracy"])
    if reliability_rows:
        _plot_reliability(plt, reliability_rows, results / "reliability.png")
    _plot_distributions(plt, t, results / "feature_distributions.png")
    _write_report_md(results / "report.md", t, rows, summary, cfg)
    return {"rows": rows, "summary": summary}


def direction_check(t: Mapping[str, np.ndarray], near: float = 0.002
                    ) -> list[tuple[str, int, int]]:
    """How often each direction rule, applied to every recorded lift, keeps the half that
    holds the true CoM: [(rule, right, lifts)] over lifts more than ``near`` (m) from it."""
    pos = t["lift_positions"]
    truth = t["true_com_in_estimate"][:, None]
    m = t["lift_measures"]
    names = list(LIFT_MEASURES)
    valid = np.isfinite(pos) & np.isfinite(truth) & (np.abs(truth - pos) > near)
    towards_b = truth > pos
    rules = {
        "force_difference": m[..., names.index("force_difference_BC")] > 0,
        "paper": m[..., names.index("rho_AB")] > m[..., names.index("rho_AC")],
    }
    return [(r, int(np.sum((says_b == towards_b) & valid)), int(valid.sum()))
            for r, says_b in rules.items()]


def _plot_reliability(plt, bins_by_prop: Mapping[str, list[dict[str, float]]],
                      path: Path) -> None:
    """Reliability diagram: per property, each confidence bin's accuracy against its mean
    confidence (marker area ~ samples); the diagonal is perfect calibration."""
    fig, ax = plt.subplots(figsize=(5.2, 5))
    ax.plot([0, 1], [0, 1], color="0.6", lw=1, ls="--")
    for prop, bins in bins_by_prop.items():
        c = [b["confidence"] for b in bins]
        a = [b["accuracy"] for b in bins]
        ax.plot(c, a, marker="o", lw=1, label=PROPERTIES[prop][1])
        ax.scatter(c, a, s=[4 + 0.5 * b["n"] for b in bins], alpha=0.3)
    ax.axvline(STOP_THRESHOLD, color="0.8", lw=1)
    ax.set(xlim=(0, 1), ylim=(0, 1), xlabel="confidence (largest class probability)",
           ylabel="accuracy", title="E2: out-of-fold reliability of the GP classifiers")
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_confusion(plt, conf: np.ndarray, names: Sequence[str], title: str,
                    path: Path) -> None:
    """Row-normalised confusion matrix in percent, the counts written in the cells."""
    from tactgp.experiments.figures import WIDTH, save

    fig, ax = plt.subplots(figsize=(WIDTH, 0.9 * WIDTH))
    rate = 100 * conf / np.maximum(conf.sum(axis=1, keepdims=True), 1)
    im = ax.imshow(rate, cmap="Blues", vmin=0, vmax=100)
    ax.grid(False)
    for i, j in zip(*np.nonzero(conf)):
        ax.text(j, i, str(int(conf[i, j])), ha="center", va="center", fontsize=7,
                color="white" if rate[i, j] > 60 else "black")
    ax.set_xticks(range(len(names)), names, rotation=90, fontsize=9)
    ax.set_yticks(range(len(names)), names, fontsize=9)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(title)
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02,
                 label="% of the true object's samples (cells: counts)")
    save(fig, path)


def _plot_distributions(plt, t: Mapping[str, np.ndarray], path: Path) -> None:
    """Like the paper's Fig. 10: each property's feature per object, one panel per row
    (the two texture projections side by side)."""
    from tactgp.experiments.figures import WIDTH, save

    names = list(dict.fromkeys(str(o) for o in t["object"]))
    order_s = sorted(names, key=lambda n: t["true_stiffness"][t["object"] == n][0])
    order_e = sorted(names, key=lambda n: t["true_eta"][t["object"] == n][0])
    reps = int(t["rep"].max()) + 1 if len(t["rep"]) else 0
    fig = plt.figure(figsize=(WIDTH, 1.6 * WIDTH))
    grid = fig.add_gridspec(3, 2, height_ratios=(1, 1, 1.15))
    axes = np.array([[fig.add_subplot(grid[0, :]), None], [fig.add_subplot(grid[1, :]), None],
                     [fig.add_subplot(grid[2, 0]), fig.add_subplot(grid[2, 1])]], dtype=object)

    def box(ax, key, order, title, ylabel, truth=None):
        data = [t[key][(t["object"] == n)] for n in order]
        data = [d[np.isfinite(d)] for d in data]
        ax.boxplot(data, showfliers=True)
        from matplotlib.patches import Patch

        ax.add_artist(ax.legend(handles=[Patch(fill=False, label=f"{reps} repetitions: box "
                                               "quartiles, whiskers 1.5 IQR, o beyond")],
                                fontsize=9, loc="lower right"))
        ax.set_xticks(range(1, len(order) + 1), order, rotation=90, fontsize=9)
        if truth is not None:
            ax.plot(range(1, len(order) + 1),
                    [t[truth][t["object"] == n][0] for n in order], "r_", ms=14,
                    mew=2, label="true")
            ax.legend(fontsize=9, loc="upper left")
        ax.set_title(title)
        ax.set_ylabel(ylabel)

    box(axes[0, 0], "stiffness", order_s, "stiffness S per object (ordered by pad stiffness)",
        "S (N)")
    if np.any(t["stiffness"] > 0):
        axes[0, 0].set_yscale("log")
    box(axes[1, 0], "eta", order_e, "CoM eta per object (step rule; ordered by true eta)",
        "eta = l_s / l_l", truth="true_eta")
    for ax, key, title in ((axes[2, 0], "texture_paper", "texture, paper's 15"),
                           (axes[2, 1], "texture_extended", "texture, extended 21")):
        X = t[key]
        ok = np.all(np.isfinite(X), axis=1)
        if ok.sum() < 3:
            continue
        Z = (X[ok] - X[ok].mean(0)) / np.where(X[ok].std(0) > 0, X[ok].std(0), 1)
        _, _, vt = np.linalg.svd(Z, full_matrices=False)
        P = Z @ vt[:2].T
        objs = t["object"][ok]
        cmap = plt.get_cmap("tab20")
        for i, n in enumerate(names):
            sel = objs == n
            ax.scatter(P[sel, 0], P[sel, 1], s=12, color=cmap(i % 20), label=n)
        ax.set_title(f"{title}: first 2 principal\ncomponents (standardised)")
        ax.set_xlabel("PC 1")
        ax.set_ylabel("PC 2")
    handles, labels = axes[2, 1].get_legend_handles_labels()
    fig.tight_layout(rect=(0, 0.08 if handles else 0, 1, 1))
    if handles:
        fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=9,
                   title="texture panels: object", bbox_to_anchor=(0.5, 0.0))
    save(fig, path)


def _write_report_md(path: Path, t: Mapping[str, np.ndarray], rows: list[dict[str, Any]],
                     summary: Mapping[str, Any], cfg: DictConfig) -> None:
    n_obj = len(set(t["object"].tolist()))
    reps = int(t["rep"].max()) + 1 if len(t["rep"]) else 0
    lines = [
        "# E2: the test set, its features and how well each property tells objects apart",
        "",
        f"{n_obj} objects x {reps} repetitions per action (seed {int(cfg.seed)}); generated "
        "by `python -m tactgp.experiments.e2` from `features.npz` only. Format and "
        "variation: README.md.",
        "",
        data_note(f"the E2 recording with seed {int(cfg.seed)}, its classifiers "
                  f"cross-validated within it", e2_overlap(int(cfg.seed))),
        "",
        "## Recording",
        "",
        "| action | recorded | failed | mean wall time per repetition (s) |",
        "|---|---|---|---|",
    ]
    for action in ACTIONS:
        wall = t[f"{action}_wall_s"]
        rec = np.isfinite(wall)
        failed = t[f"{action}_failed"] & rec
        lines.append(f"| {action} | {int(rec.sum())} | {int(failed.sum())} | "
                     f"{np.nanmean(wall) if rec.any() else float('nan'):.2f} |")
    s_ok = np.isfinite(t["stiffness"])
    if s_ok.any():
        lines += ["", "## Stiffness", "",
                  "| object | pad stiffness (N/m) | median S (N) | CV | presses off the median "
                  "by > 20 % |", "|---|---|---|---|---|"]
        total_off = 0
        for name in sorted(set(t["object"].tolist()),
                           key=lambda n: t["true_stiffness"][t["object"] == n][0]):
            sel = (t["object"] == name) & s_ok
            sv = t["stiffness"][sel]
            if not len(sv):
                continue
            med = np.median(sv)
            off = int(np.sum(np.abs(sv / med - 1) > 0.2))
            total_off += off
            lines.append(f"| {name} | {t['true_stiffness'][sel][0]:.0f} | {med:.3f} | "
                         f"{sv.std() / sv.mean():.3f} | {off}/{len(sv)} |")
        lines += ["", f"Presses off their object's median by more than 20 %: {total_off} of "
                  f"{int(s_ok.sum())} (README.md, \"Variation\": the press's sensitivity to "
                  "yaw and across-width errors)."]
    err = 1e3 * (t["com_estimate"] - t["true_com_in_estimate"])
    err_g = 1e3 * (t["com_estimate_gamma"] - t["true_com_in_estimate"])
    ok = np.isfinite(err)
    if ok.any():
        torque = int(np.sum(t["stopped_by_gamma"] == "torque"))
        lines += [
            "",
            "## CoM search",
            "",
            f"Rule `{cfg.e2.com.rule}`, recorded with the torque condition off; the paper's "
            f"gamma = {cfg.e2.com.report_gamma} is applied to the same lifts afterwards.",
            "",
            "| stop | searches | |error| median (mm) | |error| 90th pct (mm) | within 5 mm | "
            "mean lifts |",
            "|---|---|---|---|---|---|",
            f"| step rule only | {int(ok.sum())} | {np.median(np.abs(err[ok])):.2f} | "
            f"{np.percentile(np.abs(err[ok]), 90):.2f} | {np.mean(np.abs(err[ok]) < 5):.3f} | "
            f"{np.nanmean(t['n_lifts']):.1f} |",
            f"| with gamma (torque stops: {torque}) | {int(ok.sum())} | "
            f"{np.median(np.abs(err_g[ok])):.2f} | {np.percentile(np.abs(err_g[ok]), 90):.2f} "
            f"| {np.mean(np.abs(err_g[ok]) < 5):.3f} | {np.nanmean(t['n_lifts_gamma']):.1f} |",
            "",
            "Errors are against the true CoM in the estimate's frame (the estimate's centre "
            "and yaw carry the localisation error, which the search cannot see).",
            "",
            "| object | CoM offset (mm) | true eta | median eta | median |error| (mm) | "
            "max |error| (mm) | with gamma: max |error| (mm) |",
            "|---|---|---|---|---|---|---|",
        ]
        offsets = {n: float(np.nanmedian(t["true_com_in_estimate"][t["object"] == n]))
                   if np.isfinite(t["true_com_in_estimate"][t["object"] == n]).any()
                   else np.nan for n in set(t["object"].tolist())}
        for name in sorted(offsets, key=lambda n: (np.nan_to_num(offsets[n]), n)):
            sel = (t["object"] == name) & ok
            if not sel.any():
                lines.append(f"| {name} | | | | (no search) | | |")
                continue
            lines.append(
                f"| {name} | {1e3 * offsets[name]:+.0f} | {t['true_eta'][sel][0]:.3f} | "
                f"{np.median(t['eta'][sel]):.3f} | {np.median(np.abs(err[sel])):.2f} | "
                f"{np.abs(err[sel]).max():.2f} | {np.abs(err_g[sel]).max():.2f} |")
        lines += [
            "",
            "Direction rules on the recorded lifts (lifts more than 2 mm from the true CoM; "
            "right = the half the rule keeps holds the true CoM):",
            "",
            "| rule | lifts | right |",
            "|---|---|---|",
        ]
        for rule, right, total in direction_check(t):
            lines.append(f"| {rule} | {total} | {right / max(total, 1):.3f} |")
    lines += [
        "",
        "## Cross-validated GP classification per property",
        "",
        "OneVsAllGPC (hyperparameters by Laplace marginal likelihood on its grid; "
        f"lengthscale factors {list(cfg.e2.report.get('lengthscale_factors') or [])} "
        "x sqrt(d), [] = the classifier's default), "
        "stratified k-fold over the repetitions; features standardised on the training "
        "folds by the classifier. Chance: 1/20 = 0.05.",
        "",
        "| property | samples | objects | folds | GP accuracy (mean +- std over folds) | "
        "1-NN accuracy (reference) | left out (fewer valid samples than folds) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['title']} | {r['samples']} | {r['classes']} | {r['folds']} | "
                     f"{r['accuracy_mean']:.3f} +- {r['accuracy_std']:.3f} | "
                     f"{r['nn_accuracy']:.3f} | {r['left_out'] or '-'} |")
    lines += ["", "1-NN: scikit-learn's nearest neighbour on the standardised features, same "
              "folds; a reference for how separable the features are, not the paper's "
              "classifier."]
    lines += ["", "## Calibration of the classifiers", "",
              "The out-of-fold class probabilities above: the largest one is the "
              "classifier's confidence. Expected calibration error over 10 equal bins, and "
              f"the predictions whose confidence exceeds {STOP_THRESHOLD} (the recognition's "
              "stop) with the share of them right. These are single observations of one "
              "property among 20 objects, before any tempering (the recognition loops "
              "temper each property's likelihood: docs/method.md section 4). Reliability "
              "diagram: `reliability.png`; its bins: `reliability.csv`.", "",
              "| property | mean confidence | GP accuracy | ECE | above the stop | right "
              "among them |", "|---|---|---|---|---|---|"]
    for r in rows:
        if not np.isfinite(r["ece"]):
            continue
        right = ("-" if not r["confident"] else f"{100 * r['confident_accuracy']:.1f} %")
        lines.append(f"| {r['title']} | {r['mean_confidence']:.3f} | "
                     f"{r['accuracy_mean']:.3f} | {r['ece']:.3f} | {r['confident']} | "
                     f"{right} |")
    lines += ["", "Figures: `feature_distributions.png` (like the paper's Fig. 10), "
              "`confusion_<property>.png`.", ""]
    for prop, s in summary.items():
        lines += [f"## Most confused pairs: {PROPERTIES[prop][1]}", "",
                  "| object a | object b | confusions | a as b | b as a | rate |",
                  "|---|---|---|---|---|---|"]
        for p in s["pairs"]:
            lines.append(f"| {p['object_a']} | {p['object_b']} | {p['confusions']} | "
                         f"{p['a_as_b']} | {p['b_as_a']} | {p['rate']:.3f} |")
        if not s["pairs"]:
            lines.append("| (none) | | | | | |")
        lines.append("")
    write_atomic(path, "\n".join(lines))
