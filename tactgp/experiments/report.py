"""One document over every experiment: regenerate the E1-E5 reports, then combine them.

::

    tactgp-report                 # regenerate each report where its results exist,
                                  # then write docs/results/REPORT.md
    tactgp-report --combine-only  # only combine the reports as they are

(``tactgp-report`` is ``python -m tactgp.experiments.report``.)

Regeneration runs each experiment's own report stage, which reads only that experiment's
stored results (never re-simulates) and publishes it to ``docs/results/<e>/`` where those
results are a complete run at the paper's scale (:func:`tactgp.experiments.runner.publish`):

| experiment | report command | reads |
|---|---|---|
| E1 | ``tactgp-e1 e1.stage=report`` | ``runs/e1/jobs/*/result.json`` |
| E2 | ``tactgp-e2 e2.stage=table`` | ``runs/e2/jobs/*/shard.npz`` |
| E3 | ``tactgp-e3 e3.stage=report`` | ``runs/e3/jobs/`` |
| E4 | ``tactgp-e4 e4.stage=report`` | ``runs/e4/jobs/`` |
| E5 | ``tactgp-e5 e5.stage=report`` | ``runs/e5/jobs/`` |

``runs/`` is not committed: on a machine without an experiment's results its committed
report is used as it is, and the document says so (run the experiment's script to
produce them). The document has an overview table (tactgp beside the paper's published
numbers, read from each experiment's summary files), then every report in full with its
figures embedded, headings moved one level down and links rewritten to the report's
folder.
"""

from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
import time
from pathlib import Path

from tactgp.entry import OneLineArgumentParser
from tactgp.experiments.io import REPO

#: The checkout (the report module lives in tactgp/experiments/).
ROOT = REPO
RESULTS = ROOT / "docs" / "results"
OUT = RESULTS / "REPORT.md"

#: experiment -> (title, report command, the results its report stage needs)
EXPERIMENTS = {
    "e1": ("E1: active workspace exploration", ["tactgp.experiments.e1", "e1.stage=report"],
           ROOT / "runs" / "e1" / "jobs"),
    "e2": ("E2: physical properties, the test set", ["tactgp.experiments.e2", "e2.stage=table"],
           ROOT / "runs" / "e2" / "jobs"),
    "e3": ("E3: active object learning", ["tactgp.experiments.e3", "e3.stage=report"],
           ROOT / "runs" / "e3" / "jobs"),
    "e4": ("E4: active object discrimination", ["tactgp.experiments.e4", "e4.stage=report"],
           ROOT / "runs" / "e4" / "jobs"),
    "e5": ("E5: active target search", ["tactgp.experiments.e5", "e5.stage=report"],
           ROOT / "runs" / "e5" / "jobs"),
}


def regenerate(name: str) -> str:
    """Run one experiment's report stage; return a line saying what happened."""
    _, command, needs = EXPERIMENTS[name]
    if not needs.exists():
        return (f"{name.upper()}: its results ({needs.relative_to(ROOT)}) are not on this "
                f"machine; the committed report is used (run `python -m {command[0]}` to "
                "produce them)")
    start = time.perf_counter()
    print(f"regenerating {name.upper()}: python -m {' '.join(command)}", flush=True)
    done = subprocess.run([sys.executable, "-m", *command], cwd=ROOT, capture_output=True,
                          text=True)
    if done.returncode != 0:
        tail = (done.stderr or done.stdout).strip().splitlines()[-5:]
        raise SystemExit(f"tactgp-report: {' '.join(command)} failed (exit {done.returncode}):\n"
                         + "\n".join(tail))
    return f"{name.upper()}: regenerated in {time.perf_counter() - start:.0f} s"


def _rows(path: Path) -> list[dict]:
    with path.open() as f:
        return list(csv.DictReader(f))


def _pct(v: object) -> str:
    try:
        return f"{100 * float(v):.1f}%"
    except (TypeError, ValueError):
        return "-"


def overview(results: Path = RESULTS) -> list[str]:
    """The headline numbers beside the paper's, from each experiment's summary files."""
    lines = ["| experiment | measure | tactgp | paper |", "|---|---|---|---|"]
    e1 = results / "e1" / "reduction.csv"
    if e1.is_file():
        for r in _rows(e1):
            if r["model"] == "reference" and r["A"] == "max_variance" and r["B"] in (
                    "raster", "random"):
                paper = "up to 65%" if r["B"] == "raster" else "up to 70%"
                lines.append(f"| E1 | total-variance reduction {r['direction']}, active vs "
                             f"{r['B']} (final, reference GP) | {_pct(r['reduction_final'])} | "
                             f"{paper} |")
    e1s = results / "e1" / "summary.json"
    if e1s.is_file():
        nmi = json.loads(e1s.read_text()).get("nmi", {}).get("max_variance", {})
        if nmi:
            lines.append(f"| E1 | mean NMI (active) | {nmi['mean_nmi']:.3f} | 0.92 |")
            lines.append(f"| E1 | scenarios localised (active) | "
                         f"{nmi['perfect'] + nmi['imperfect_localised']} / {nmi['n']} | "
                         "25 / 30 |")
    for exp, file, keep, measure, value, paper in _SUMMARY_ROWS:
        path = results / exp / file
        if path.is_file():
            lines += [f"| {exp.upper()} | {measure(r)} | {value(r)} | {paper(r)} |"
                      for r in _rows(path) if keep(r)]
    return lines


_E3_PAPER = {"atol": "> 81%", "random": "about 71%", "uniform": "about 71%"}
_E4_PAPER = {"cmum": "99.9%", "eer": "92.4%", "random": "93.2%"}
_E5_PAPER = {"cmum": "99% / 97%", "eer": "87% / 92%", "random": "90% / 94%"}
#: The overview's rows from summary CSVs: (experiment, file, which rows, the measure,
#: tactgp's value, the paper's).
_SUMMARY_ROWS = (
    ("e2", "accuracy.csv", lambda r: True,
     lambda r: f"cross-validated accuracy, {r['title']}",
     lambda r: _pct(r["accuracy_mean"]), lambda r: "-"),
    ("e3", "summary.csv", lambda r: r["mode"] == "all",
     lambda r: f"accuracy after 20 / 45 samples, {r['strategy']}",
     lambda r: f"{_pct(r['at_20'])} / {_pct(r['at_45'])}",
     lambda r: f"{_E3_PAPER.get(r['strategy'], '-')} at 20"),
    ("e4", "summary.csv", lambda r: True,
     lambda r: f"decision accuracy ({r['update']} update), {r['selector']}; mean steps",
     lambda r: f"{_pct(r['accuracy'])}; {float(r['mean_steps']):.2f}",
     lambda r: _E4_PAPER.get(r["selector"], "-")),
    ("e5", "summary.csv", lambda r: True,
     lambda r: f"target found / non-targets left ({r['update']} update), {r['selector']}",
     lambda r: f"{_pct(r['target_accuracy'])} / {_pct(r['non_target_accuracy'])}",
     lambda r: _E5_PAPER.get(r["selector"], "-")),
)

_HEADING = re.compile(r"^(#+)(\s)", re.M)
_LINK = re.compile(r"(\]\()(?!https?:|/|#)([^)]+)(\))")
_CODE_FILE = re.compile(r"`([\w./-]+\.(?:png|csv|md|json|yaml))`")


def section(name: str, results: Path = RESULTS) -> list[str]:
    """One experiment's report, headings one level down, links into its folder, and its
    figures embedded."""
    title = EXPERIMENTS[name][0]
    folder = results / name
    report = folder / "report.md"
    if not report.is_file():
        return [f"## {title}", "", f"No report yet: run `python -m {EXPERIMENTS[name][1][0]}`.",
                ""]
    text = report.read_text()
    text = _HEADING.sub(lambda m: "#" + m.group(1) + m.group(2), text)
    text = _LINK.sub(lambda m: f"{m.group(1)}{name}/{m.group(2)}{m.group(3)}", text)
    text = _CODE_FILE.sub(
        lambda m: f"[`{m.group(1)}`]({name}/{m.group(1)})"
        if (folder / m.group(1)).is_file() else m.group(0), text)
    out = [f"## {title}", "", f"(From [`{name}/report.md`]({name}/report.md).)", "", text, ""]
    figures = sorted(folder.glob("*.png"))
    if figures:
        out.append(f"### {name.upper()} figures")
        out.append("")
        for fig in figures:
            out += [f"![{fig.stem}]({name}/{fig.name})", "", f"*{name}/{fig.name}*", ""]
    return out


#: Which simulated robot the stored results come from (until every experiment is re-run).
ROBOT_NOTE = (
    "**Which robot.** Every experiment was re-run on 2026-12-23 with today's robot: B "
    "and C folded away while probing, every fingertip watched, the whole hand colliding "
    "and swept by the geometric probe (README, \"The simulated robot\"). E1 on the "
    "held-out seeds 200-229; E2's test set and E3's pool with the realistic profile, "
    "placed over the workspace and given the localisation's measured errors; E3, E4 and "
    "E5 from that pool and test set, with the two-scale kernel of the classifier "
    "(docs/method.md section 3); E4 and E5 localise every layout first. Each folder's "
    "README or report says what it used; E1's touching variant (docs/results/e1/touching) "
    "is still the robot of 2026-12-14.")


def combine(notes: list[str], results: Path = RESULTS) -> Path:
    """Write ``results``/REPORT.md (docs/results/REPORT.md) from the reports as they are."""
    lines = ["# tactgp: every experiment in one document", "",
             "Kaboli, Yao, Feng & Cheng (Autonomous Robots 2018) reproduced in simulation. "
             "Made by `python -m tactgp.experiments.report` from `docs/results/e1` .. `e5`; each "
             "section is that experiment's own report, whose text explains where and why "
             "the numbers differ from the paper.", ""]
    lines += [ROBOT_NOTE, ""]
    if notes:
        lines += ["This build:", "", *[f"- {n}" for n in notes], ""]
    lines += ["## Overview: tactgp beside the paper", "", *overview(results), ""]
    lines += ["Contents: " + ", ".join(
        f"[{EXPERIMENTS[n][0]}](#{_anchor(EXPERIMENTS[n][0])})" for n in EXPERIMENTS), ""]
    for name in EXPERIMENTS:
        lines += section(name, results)
    out = results / OUT.name
    out.write_text("\n".join(lines).rstrip() + "\n")
    return out


def _anchor(title: str) -> str:
    return re.sub(r"[^a-z0-9 -]", "", title.lower()).replace(" ", "-")


def main(argv: list[str] | None = None) -> None:
    p = OneLineArgumentParser(
        prog="tactgp-report", description=__doc__.splitlines()[0])
    p.add_argument("--combine-only", action="store_true",
                   help="do not regenerate the reports, only combine them")
    args = p.parse_args(argv)
    notes = [] if args.combine_only else [regenerate(n) for n in EXPERIMENTS]
    for n in notes:
        print(n)
    path = combine(notes)
    print(f"wrote {path.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
