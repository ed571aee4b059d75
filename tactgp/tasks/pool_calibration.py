r"""The ``pool`` calibration: likelihood exponents measured across poses on E3's pool.

Why. The chain (the demo) learns every object where it lies, in one pose, and the
simulated robot repeats an action on one pose almost exactly (stiffness S to 0.1 %, a
CoM search to the same eta). Leave-one-out predictions of such training samples
(:mod:`tactgp.tasks.calibration`) measure that repeatability, not what recognition meets:
the same objects moved to new poses. On the chain's data they cannot tell a property
that holds between poses (S) from one that does not (eta: rubber_mat 1.0 in all five of
its learning samples, 0.73, 0.73 and 0.51 after it was moved). So ``tempering`` caps
the exponent at 1, and where the classifier is under-confident it stays so: a press that
matched rubber_mat's S within 0.1 % gave it only 0.55 against 0.12 for each other
object, one CoM observation as much to another, and the demo decided glass_ribbed
(tuning seed 119).

What. E3's training pool (``docs/results/e3/pool``: every catalogue object x 30
repetitions, each placed anew over the workspace and acted on from the localisation's
measured errors, by the same robot and profile as the chain) holds what one pose's
training says about another pose. :func:`fit_pool_exponents` replays the chain's
situation on it, ``draws`` times:

1. draw ``n_objects`` catalogue objects (the demo's 5);
2. per object, one repetition (one pose) is its training data, repeated ``n_train``
   times (the chain's samples of one pose are repeats), a count drawn per object from
   2 to 4: the chain's active learning gives its objects unequal shares, and 2-4
   samples of a property per object are four in five of them (the demo's tuning seeds
   110-129: stiffness 96 of 99 object-properties, texture 86 of 99, CoM 79 of 99);
3. fit the classifier (the run's ``model/classification`` config, hyperparameters
   estimated as the chain's learning does) and predict ``n_test`` other repetitions
   (other poses) of each drawn object.

Per feature, one exponent ``beta`` is fitted on all those held-out predictions by
:func:`~tactgp.tasks.calibration.fit_exponent` (the same objective, prior and bounds as
the ``temperature`` calibration), for the corrected update (each draw's own training
shares) and for the paper's. The
result is stored in :data:`POOL_EXPONENTS_FILE` with its provenance (the pool file's
SHA-256, the protocol, the classifier config); ``python -m tactgp.tasks.pool_calibration``
recomputes it. The chain's ``recognise.calibration: pool`` reads it
(:func:`pool_exponents`) and refuses a run whose classifier, texture descriptor or CoM
feature it was not fitted for.

The pool is not the data the demo or E2-E5 report on: its seed (1) is E3's training
seed, and its exponents are fitted from its features alone, never from a demo result.
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from omegaconf import DictConfig, OmegaConf

from tactgp.errors import ConfigError, InvalidInputError

#: Where the stored exponents live (shipped with the package).
POOL_EXPONENTS_FILE = Path(__file__).resolve().parent.parent / "data" / "pool_exponents.yaml"
#: The pool they are fitted on, relative to the repository root.
DEFAULT_POOL = Path("docs/results/e3/pool/features.npz")
#: The features table's key per chain setting: S, the texture descriptors, CoM eta at
#: the paper's torque condition (gamma 0.9, the features table's ``eta_gamma``).
#: The chain's property of each feature key.
_PROPERTY = {"stiffness": "stiffness", "texture_paper": "texture",
             "texture_extended": "texture", "eta_gamma": "com"}
FEATURE_KEYS: tuple[str, ...] = tuple(_PROPERTY)
#: Which failure flag of the table leaves a row out, per feature key.
_FAILED = {"stiffness": "press_failed", "texture_paper": "slide_failed",
           "texture_extended": "slide_failed", "eta_gamma": "lift_failed"}
#: The CoM feature's torque condition the pool's ``eta_gamma`` was taken at.
POOL_COM_GAMMA = 0.9


def _positive_int(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ConfigError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def fit_pool_exponents(
    table: Mapping[str, np.ndarray],
    classifier: DictConfig | dict,
    features: Sequence[str] = FEATURE_KEYS,
    draws: int = 200,
    n_objects: int = 5,
    n_train: int | tuple[int, int] = (2, 4),
    n_test: int = 3,
    seed: int = 0,
    task: str = "discriminate",
    n_unknown: int = 2,
) -> dict[str, dict[str, float]]:
    """Exponents of one pose's training against other poses (module docstring).

    Args:
        table: a features table (``features.npz`` of tactgp-e2: ``label`` and the
            feature keys, optionally the ``*_failed`` flags), as a mapping of arrays.
        classifier: a ``model/classification`` config node.
        features: the table keys to fit (of :data:`FEATURE_KEYS`).
        draws, n_objects, n_test: the protocol; n_train: each learned object's training
            count, fixed or a range ``(lo, hi)`` (inclusive) drawn from per object;
            seed: the random draws.
        task: ``"discriminate"`` (classes: the drawn objects) or ``"target_search"``
            (target search's binary model: the first drawn object the target, class
            :data:`~tactgp.tasks.recognise.TARGET`, the others non-targets; ``n_unknown``
            more objects, never trained on, are predicted as non-targets, as the demo's
            target search replaces learned objects by unknown ones).

    Returns:
        Per feature key: ``beta_corrected`` and ``beta_paper`` (the exponents of the two
        updates), ``nll_corrected`` and ``nll_paper``
        (:func:`~tactgp.tasks.calibration.mean_one_step_nll` at them: which update
        predicts the other poses better), ``accuracy`` (how often the held-out
        pose's top class was right), ``mean_top`` (its mean top probability) and ``n``
        (held-out predictions).

    Raises:
        ConfigError: a bad protocol value or feature key, naming it.
        InvalidInputError: a table without enough objects or repetitions.
    """
    from tactgp.tasks.calibration import fit_exponent, mean_one_step_nll
    from tactgp.tasks.recognise import NON_TARGET, TARGET, ObservationModel

    draws, n_objects, n_test = (
        _positive_int(v, n) for v, n in ((draws, "draws"), (n_objects, "n_objects"),
                                         (n_test, "n_test")))
    lo, hi = (n_train, n_train) if not isinstance(n_train, (tuple, list)) else (
        tuple(n_train) if len(n_train) == 2 else (None, None))
    lo, hi = _positive_int(lo, "n_train"), _positive_int(hi, "n_train")
    if lo > hi:
        raise ConfigError(f"n_train's range must be (lo, hi) with lo <= hi, got {n_train!r}")
    if n_objects < 2:
        raise ConfigError(f"n_objects must be at least 2, got {n_objects}")
    if task not in ("discriminate", "target_search"):
        raise ConfigError(f"task must be discriminate or target_search, got {task!r}")
    if isinstance(n_unknown, bool) or not isinstance(n_unknown, (int, np.integer)) or (
            n_unknown < 0):
        raise ConfigError(f"n_unknown must be a non-negative integer, got {n_unknown!r}")
    binary = task == "target_search"
    extra = int(n_unknown) if binary else 0
    for key in features:
        if key not in FEATURE_KEYS:
            raise ConfigError(f"feature {key!r} is not one of {list(FEATURE_KEYS)}")
        if key not in table:
            raise InvalidInputError(f"the features table has no column {key!r}")
    labels = np.asarray(table["label"])
    objects = np.unique(labels)
    if len(objects) < n_objects + extra:
        raise InvalidInputError(f"the table holds {len(objects)} objects; the protocol "
                                f"draws {n_objects + extra}")
    out: dict[str, dict[str, float]] = {}
    for key in features:
        rng = np.random.default_rng(seed)  # every feature on the same draws
        X = np.asarray(table[key], dtype=np.float64).reshape(len(labels), -1)
        ok = np.all(np.isfinite(X), axis=1)
        if _FAILED[key] in table:
            ok &= ~np.asarray(table[_FAILED[key]], dtype=bool)
        rows_of = {o: np.flatnonzero((labels == o) & ok) for o in objects}
        usable = [o for o in objects if len(rows_of[o]) >= 2]
        if len(usable) < n_objects + extra:
            raise InvalidInputError(f"{key}: {len(usable)} objects have two repetitions "
                                    f"or more; the protocol draws {n_objects + extra}")
        probs, truth, shares = [], [], []
        for _ in range(draws):
            chosen = rng.choice(usable, n_objects + extra, replace=False)
            F, L, T, TL = [], [], [], []
            for c, o in enumerate(chosen):
                label = (TARGET if c == 0 else NON_TARGET) if binary else c
                rows = rows_of[o]
                a = int(rng.choice(rows))
                if c < n_objects:  # learned: one pose trained on, others predicted
                    k = int(rng.integers(lo, hi + 1))
                    F += [X[a]] * k
                    L += [label] * k
                    rows = rows[rows != a]
                for b in rng.choice(rows, min(n_test, len(rows)), replace=False):
                    T.append(X[b])
                    TL.append(label)
            prop = _PROPERTY[key]
            model = ObservationModel.fit(classifier, {prop: np.asarray(F)},
                                         {prop: np.asarray(L)})
            probs += [model.proba(0, t) for t in T]
            truth += TL
            shares += [model.train_prior[0]] * len(T)
        P = torch.stack(probs)
        Y = torch.as_tensor(truth, dtype=torch.long)
        # the corrected update's likelihood p / p_train with each draw's own shares; as a
        # row-normalised output it gives fit_exponent the same log-ratios up to a
        # constant per row, which the one-step softmax ignores
        ratio = P / torch.stack(shares)
        ratio = ratio / ratio.sum(dim=1, keepdim=True)
        b_corr, b_paper = fit_exponent(ratio, Y, None), fit_exponent(P, Y, None)
        out[key] = {
            "beta_corrected": round(b_corr, 4),
            "beta_paper": round(b_paper, 4),
            "nll_corrected": round(mean_one_step_nll(ratio, Y, None, b_corr), 4),
            "nll_paper": round(mean_one_step_nll(P, Y, None, b_paper), 4),
            "accuracy": round(float((P.argmax(dim=1) == Y).double().mean()), 4),
            "mean_top": round(float(P.max(dim=1).values.mean()), 4),
            "n": len(Y),
        }
    return out


def _plain(cfg: DictConfig | dict) -> dict[str, Any]:
    return (OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig)
            else dict(cfg))


def pool_exponents(
    classifier: DictConfig | dict,
    texture_descriptor: str,
    com_gamma: float,
    prior_correction: bool,
    task: str = "discriminate",
    path: Path | str = POOL_EXPONENTS_FILE,
) -> dict[str, float]:
    """The stored exponent of each property for one chain's settings and task
    (``"discriminate"`` or ``"target_search"``).

    Returns:
        ``{"stiffness": beta, "texture": beta, "com": beta}`` for the corrected update
        (``prior_correction``) or the paper's.

    Raises:
        ConfigError: the file is missing or was fitted for another classifier, texture
            descriptor or CoM torque condition, naming what differs.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"recognise.calibration 'pool' needs {path}; recompute it with "
                          "python -m tactgp.tasks.pool_calibration")
    stored = yaml.safe_load(path.read_text())
    if _plain(classifier) != stored["classifier"]:
        raise ConfigError(
            f"recognise.calibration 'pool': {path.name} was fitted for the classifier "
            f"{stored['classifier']}, this run's model.classification is "
            f"{_plain(classifier)}; recompute it (python -m tactgp.tasks.pool_calibration) "
            "or choose recognise.calibration=tempering")
    if abs(float(com_gamma) - POOL_COM_GAMMA) > 1e-12:
        raise ConfigError(f"recognise.calibration 'pool' was fitted on eta at com_gamma "
                          f"{POOL_COM_GAMMA}, got learn.com_gamma {com_gamma!r}")
    if task == "target_search" and prior_correction:
        raise ConfigError(
            "recognise.calibration 'pool' with target search's corrected update: the pool "
            "measured that binary likelihood as uninformative across poses (every exponent "
            "at or near its lower bound, tactgp/data/pool_exponents.yaml); choose "
            "recognise.calibration=tempering or recognise.prior_correction=false")
    if task not in stored["exponents"]:
        raise ConfigError(f"recognise.calibration 'pool' has no exponents for the task "
                          f"{task!r}")
    ex = stored["exponents"][task]
    texture = f"texture_{texture_descriptor}"
    if texture not in ex:
        raise ConfigError(f"recognise.calibration 'pool' has no exponent for "
                          f"learn.texture_descriptor {texture_descriptor!r}")
    which = "beta_corrected" if prior_correction else "beta_paper"
    return {"stiffness": float(ex["stiffness"][which]), "texture": float(ex[texture][which]),
            "com": float(ex["eta_gamma"][which])}


def main(argv: Sequence[str] | None = None) -> None:
    """Recompute :data:`POOL_EXPONENTS_FILE` from the pool (about 10 minutes on 2 cores)."""
    from tactgp.config import config_dir

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--pool", type=Path, default=DEFAULT_POOL)
    parser.add_argument("--out", type=Path, default=POOL_EXPONENTS_FILE)
    parser.add_argument("--draws", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if not args.pool.is_file():
        raise SystemExit(f"no pool at {args.pool} (run from the repository root, or give "
                         "--pool)")
    classifier = OmegaConf.load(Path(config_dir()) / "model" / "classification" / "ova.yaml")
    with np.load(args.pool, allow_pickle=False) as data:
        table = {k: data[k] for k in data.files}
    protocol = {"draws": args.draws, "n_objects": 5, "n_train": [2, 4], "n_test": 3,
                "seed": args.seed, "n_unknown": 2}
    exponents: dict[str, dict[str, Any]] = {}
    for task in ("discriminate", "target_search"):
        exponents[task] = {}
        for key in FEATURE_KEYS:
            print(f"fitting {task} {key} ({args.draws} draws) ...", flush=True)
            exponents[task].update(fit_pool_exponents(table, classifier, [key], task=task,
                                                      **protocol))
            print(f"  {exponents[task][key]}", flush=True)
    doc = {
        "what": "likelihood exponents of one pose's training against other poses "
                "(tactgp/tasks/pool_calibration.py)",
        "pool": str(args.pool),
        "pool_sha256": hashlib.sha256(args.pool.read_bytes()).hexdigest(),
        "computed": datetime.date.today().isoformat(),
        "protocol": protocol, "classifier": _plain(classifier), "exponents": exponents,
    }
    tmp = args.out.with_suffix(".tmp")
    tmp.write_text(yaml.safe_dump(doc, sort_keys=False))
    tmp.replace(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
