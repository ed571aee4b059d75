"""Which data tuned tactgp's settings, and which data a report reports on (issue 13).

Every setting of tactgp that was chosen by looking at results was chosen on the *tuning
data* below, and only there; the experiments' reports are made on other data. Each
generated report states both with :func:`data_note`, and says so plainly when a run was
made on tuning data (then it is not a held-out result).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

#: E1's scenario seeds the localisation was tuned on (bandwidth, "a peak", tolerances).
E1_TUNING_SEEDS = range(0, 30)
#: E2 recording seeds that are tuning data: seed 1 is E3's training pool, on which the
#: classifier's lengthscale grid and two-scale kernel and the recognition's update and
#: tempering were chosen.
E2_TUNING_SEEDS = (1,)
#: The demo's tuning seeds (its learning budget and the chain's action settings).
DEMO_TUNING_SEEDS = range(100, 130)

def seed_span(seeds: Iterable[int]) -> str:
    """``0-29`` for a contiguous run of seeds, else the seeds listed."""
    s = sorted(int(x) for x in seeds)
    if not s:
        return "none"
    if s == list(range(s[0], s[-1] + 1)) and len(s) > 2:
        return f"{s[0]}-{s[-1]}"
    return ", ".join(map(str, s))


def _tuning_data() -> str:
    """The tuning data in words, from the constants above."""
    return (f"E1's scenario seeds {seed_span(E1_TUNING_SEEDS)} (the localisation's bandwidth "
            f"and tolerances), E3's pool (E2 recorded with seed "
            f"{seed_span(E2_TUNING_SEEDS)}: the classifier's lengthscale grid and two-scale "
            "kernel, the recognition's update and tempering) and the demo's seeds "
            f"{seed_span(DEMO_TUNING_SEEDS)} (its learning budget and the chain's action "
            "settings)")


def data_note(reported: str, overlap: Iterable[str] = ()) -> str:
    """One paragraph: the project's tuning data, this report's data, and whether they are
    disjoint. ``overlap`` names the tuning data this report uses (empty: none)."""
    overlap = list(overlap)
    verdict = ("the data it scores are disjoint from the tuning data." if not overlap else
               "**the data it scores are tuning data** (" + "; ".join(overlap) + "), so it "
               "is not a held-out result.")
    return ("**Tuning and reported data.** Every setting chosen by looking at results was "
            f"chosen on tuning data only: {_tuning_data()}. This report: {reported}; "
            f"{verdict}")


def e1_overlap(seeds: Iterable[int]) -> list[str]:
    """The tuning data among E1 scenario seeds."""
    both = sorted(set(int(s) for s in seeds) & set(E1_TUNING_SEEDS))
    return [f"E1 scenario seeds {seed_span(both)}"] if both else []


def e2_overlap(seed: int, what: str = "the recording") -> list[str]:
    """The tuning data among E2 recordings (``what`` names the recording's role)."""
    return [f"{what} is E2 with seed {int(seed)}, E3's pool"] if int(seed) in E2_TUNING_SEEDS \
        else []


def recorded_seed(folder: str | Path) -> int | None:
    """The seed an E2 results folder was recorded with (its ``config.yaml``), or None."""
    from tactgp.experiments.pool import read_settings

    s = read_settings(folder)
    return None if s is None or s.get("seed") is None else int(s["seed"])


def replay_note(test_set: str | Path, pool: str | Path, *, observations: str,
                layout_seeds: Iterable[int] = (), groups_seed: int | None = None) -> str:
    """:func:`data_note` for E3, E4 and E5: models trained on ``pool``, observations (E3:
    the test accuracy) from ``test_set`` or, where ``observations`` is ``pool``, from the
    pool; layouts drawn from ``layout_seeds``."""
    t_seed, p_seed = recorded_seed(test_set), recorded_seed(pool)

    def name(seed: int | None) -> str:
        return "seed unknown (no config.yaml)" if seed is None else f"seed {seed}"

    from_test = observations == "test_set"
    parts = [f"trained on `{pool}` (E2 recorded with {name(p_seed)}, the training pool)",
             f"scored on `{test_set if from_test else pool}` (E2 recorded with "
             f"{name(t_seed if from_test else p_seed)})"]
    if groups_seed is not None:
        parts.append(f"groups and trial orders of seed {int(groups_seed)}")
    layout_seeds = sorted(set(int(s) for s in layout_seeds))
    if layout_seeds:
        parts.append(f"{len(layout_seeds)} layouts with derived seeds "
                     f"({min(layout_seeds)}..{max(layout_seeds)})")
    overlap = []
    scored = t_seed if from_test else p_seed
    if not from_test:
        overlap.append("the observations are the training pool itself")
    elif scored is not None:
        overlap += e2_overlap(scored, "the scoring set")
        if p_seed is not None and scored == p_seed:
            overlap.append("the scoring set was recorded with the pool's seed")
    clash = set(layout_seeds) & (set(E1_TUNING_SEEDS) | set(DEMO_TUNING_SEEDS))
    if clash:
        overlap.append(f"layout seeds {seed_span(clash)} are E1's or the demo's tuning seeds")
    return data_note(", ".join(parts), overlap)
