"""The pool calibration (tactgp/tasks/pool_calibration.py): its protocol on synthetic
tables whose answer is known, the stored exponents against the pool they came from, and
the settings it refuses."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from tactgp.config import compose_config
from tactgp.errors import ConfigError, InvalidInputError
from tactgp.tasks.calibration import tempered
from tactgp.tasks.chain import check_chain_config, pool_exponents_of
from tactgp.tasks.pool_calibration import (
    POOL_EXPONENTS_FILE,
    fit_pool_exponents,
    pool_exponents,
)
from tactgp.tasks.recognise import ObservationModel

ROOT = Path(__file__).resolve().parents[2]
POOL = ROOT / "docs" / "results" / "e3" / "pool" / "features.npz"
OVA = {"_target_": "tactgp.models.OneVsAllGPC", "_partial_": True}


def _table(n_objects: int = 8, reps: int = 6, seed: int = 0) -> dict[str, np.ndarray]:
    """Synthetic features: 'stiffness' separates the objects (1.0 apart, 1 % spread);
    'eta_gamma' is the same noise for every object."""
    rng = np.random.default_rng(seed)
    label = np.repeat(np.arange(n_objects), reps)
    return {"label": label,
            "stiffness": label + 0.01 * rng.standard_normal(len(label)),
            "eta_gamma": rng.uniform(0.0, 1.0, len(label)),
            "lift_failed": np.zeros(len(label), dtype=bool)}


def test_a_feature_that_holds_between_poses_sharpens_and_noise_flattens():
    out = fit_pool_exponents(_table(), OVA, ["stiffness", "eta_gamma"], draws=30)
    s, eta = out["stiffness"], out["eta_gamma"]
    assert s["accuracy"] == 1.0 and s["n"] == 30 * 5 * 3
    assert s["beta_corrected"] > 3.0  # every other pose right: trust it more than raw
    # noise: the other poses' top class is right about one time in five, and the fit
    # flattens the likelihood (beta 1 would keep the classifier's spurious preferences;
    # the log-normal prior around 1 keeps it from the lower bound at 450 predictions)
    assert eta["accuracy"] < 0.4
    assert eta["beta_corrected"] < 0.6
    # with the uniform training shares of the protocol the two updates agree
    # the two updates' exponents, each with its own held-out fit
    assert s["beta_paper"] > 3.0 and s["nll_paper"] < 0.1


def test_the_protocol_is_seeded_and_leaves_failed_rows_out():
    table = _table()
    a = fit_pool_exponents(table, OVA, ["eta_gamma"], draws=4, seed=3)
    assert a == fit_pool_exponents(table, OVA, ["eta_gamma"], draws=4, seed=3)
    # objects left with one usable repetition cannot give another pose
    table["lift_failed"] = table["label"] >= 4
    table["lift_failed"][table["label"] == 4] = [False] + [True] * 5
    with pytest.raises(InvalidInputError, match="4 objects have two repetitions or more; "
                                                "the protocol draws 5"):
        fit_pool_exponents(table, OVA, ["eta_gamma"], draws=1)


def test_target_search_protocol_predicts_unknown_objects_as_non_targets():
    out = fit_pool_exponents(_table(), OVA, ["stiffness"], draws=6, task="target_search",
                             n_unknown=2)
    # 5 learned objects x 3 other poses + 2 unknown objects x 3 poses, per draw
    assert out["stiffness"]["n"] == 6 * (5 * 3 + 2 * 3)


@pytest.mark.parametrize("kwargs, message", [
    ({"draws": 0}, "draws must be a positive integer, got 0"),
    ({"n_objects": 1}, "n_objects must be at least 2, got 1"),
    ({"n_train": 2.5}, "n_train must be a positive integer, got 2.5"),
    ({"n_train": (4, 2)}, r"n_train's range must be \(lo, hi\) with lo <= hi"),
    ({"task": "find"}, "task must be discriminate or target_search, got 'find'"),
    ({"n_unknown": -1, "task": "target_search"}, "n_unknown must be a non-negative"),
    ({"features": ["weight"]}, "feature 'weight' is not one of"),
])
def test_bad_protocol_values_are_refused_by_name(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        fit_pool_exponents(_table(), OVA, **{"features": ["stiffness"], **kwargs})


@pytest.mark.skipif(not POOL.is_file(), reason="the E3 pool is not in this checkout")
def test_stored_exponents_are_what_the_pool_gives():
    stored = yaml.safe_load(POOL_EXPONENTS_FILE.read_text())
    import hashlib

    assert stored["pool_sha256"] == hashlib.sha256(POOL.read_bytes()).hexdigest()
    with np.load(POOL) as data:
        table = {k: data[k] for k in data.files}
    p = stored["protocol"]
    out = fit_pool_exponents(table, stored["classifier"], ["stiffness", "eta_gamma"],
                             draws=p["draws"], n_objects=p["n_objects"],
                             n_train=p["n_train"], n_test=p["n_test"], seed=p["seed"])
    for key in ("stiffness", "eta_gamma"):
        want = stored["exponents"]["discriminate"][key]
        # the GP fits may differ in the last digits between BLAS builds and threads
        for b in ("beta_corrected", "beta_paper"):
            assert out[key][b] == pytest.approx(want[b], rel=0.05)
        assert out[key]["accuracy"] == pytest.approx(want["accuracy"], abs=0.01)
    # what the pool says: S holds between poses, eta much less
    assert want["accuracy"] < 0.7 < out["stiffness"]["accuracy"]


def test_the_chain_reads_the_stored_exponents_for_its_settings():
    stored = yaml.safe_load(POOL_EXPONENTS_FILE.read_text())["exponents"]
    cfg = compose_config([])
    assert cfg.recognise.calibration == "pool" and not cfg.recognise.prior_correction
    d = stored["discriminate"]
    assert pool_exponents_of(cfg) == {"stiffness": d["stiffness"]["beta_paper"],
                                      "texture": d["texture_extended"]["beta_paper"],
                                      "com": d["eta_gamma"]["beta_paper"]}
    corrected = pool_exponents_of(compose_config(["learn.texture_descriptor=paper",
                                                  "recognise.prior_correction=true"]))
    assert corrected["texture"] == d["texture_paper"]["beta_corrected"]
    t = stored["target_search"]
    search = pool_exponents_of(compose_config(["recognise.task=target_search"]))
    assert search["com"] == t["eta_gamma"]["beta_paper"]
    # the default update is the one that predicts the pool's other poses better
    for task in ("discriminate", "target_search"):
        for key, row in stored[task].items():
            assert row["nll_paper"] < row["nll_corrected"], (task, key)


@pytest.mark.parametrize("overrides, message", [
    (["model/classification=dirichlet"], "was fitted for the classifier"),
    (["model.classification.fine_outputscales=[0.0]"], "was fitted for the classifier"),
    (["learn.com_gamma=0.8"], "fitted on eta at com_gamma 0.9, got learn.com_gamma 0.8"),
    (["recognise.task=target_search", "recognise.prior_correction=true"],
     "choose recognise.calibration=tempering or recognise.prior_correction=false"),
])
def test_settings_the_exponents_were_not_fitted_for_are_refused(overrides, message):
    with pytest.raises(ConfigError, match=message):
        check_chain_config(compose_config(overrides))


def test_a_missing_file_names_how_to_make_it(tmp_path):
    with pytest.raises(ConfigError, match=r"python -m tactgp\.tasks\.pool_calibration"):
        pool_exponents(OVA, "extended", 0.9, True, path=tmp_path / "none.yaml")


def test_the_observation_model_tempers_by_the_given_exponents():
    X = np.array([[0.0], [0.05], [1.0], [1.05], [2.0], [2.05]])
    y = np.array([0, 0, 1, 1, 2, 2])
    model = ObservationModel.fit(OVA, {"stiffness": X}, {"stiffness": y},
                                 calibration="pool", exponents={"stiffness": 4.0})
    assert model.exponent(0, True) == 4.0 and model.exponent(0, False) == 4.0
    p = model.proba(0, np.array([1.0]))
    expect = tempered(p, 4.0, model.train_prior[0])
    assert torch.allclose(model.likelihood_probs(0, np.array([1.0]), True), expect)
    assert float(expect.max()) > float(p.max())  # sharper than the raw output
    with pytest.raises(InvalidInputError, match=r"none given for \['stiffness'\]"):
        ObservationModel.fit(OVA, {"stiffness": X}, {"stiffness": y}, calibration="pool",
                             exponents={"texture": 2.0})


def test_e4_and_e5_refuse_the_pool_calibration():
    from tactgp.experiments import e4

    with pytest.raises(ConfigError, match="calibration must be one of none, temperature, "
                                          "tempering, got 'pool'"):
        e4.make_settings(["e4.calibration=pool"])
