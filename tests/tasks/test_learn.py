"""Algorithm 2 (tactgp.tasks.learn): ATOL's loop on constructed cases.

Most cases use :class:`ProbaStub`, a "classifier" that reads each feature vector as its
own class probabilities, so that the entropies ``H(o_i, k)`` are set by hand; the others
fit the real :class:`~tactgp.models.OneVsAllGPC` on tiny synthetic features.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from tactgp.config import compose_config
from tactgp.errors import ConfigError, InvalidInputError
from tactgp.tasks.learn import (
    EvaluationSet,
    combine_properties,
    evaluate,
    learn_objects,
)
from tests.tasks.stubs import ProbaStub

OVA = {"_target_": "tactgp.models.OneVsAllGPC", "_partial_": True}
PROPS = ("stiffness", "texture", "com")


def learning(option: str, *overrides: str):
    cfg = compose_config([f"acquisition/learning={option}", *overrides])
    return cfg.acquisition.learning


def confident(i: int, n: int = 3) -> np.ndarray:
    """p = 0.9 for object i, the rest shared: H = 0.39439 nats for n = 3."""
    p = np.full(n, 0.1 / (n - 1))
    p[i] = 0.9
    return p


def entropy(p) -> float:
    return -sum(x * math.log(x) for x in p)


def test_one_shot_start_takes_every_property_once_on_every_object_in_order() -> None:
    calls = []

    def sample(i: int, prop: str) -> np.ndarray:
        calls.append((i, prop))
        return confident(i)

    r = learn_objects(sample, 3, ProbaStub, learning("entropy"), budget=9)
    assert calls == [(i, p) for i in range(3) for p in PROPS]  # 3N = 9, objects in turn
    assert r.n_start == 9 and len(r.samples) == 9
    assert r.n_samples == [9]  # one record, after the start
    assert r.stopped_by == "budget"


def test_atol_picks_the_highest_entropy_pair() -> None:
    # After the start every pair is confident (H = 0.3944) except (2, texture) with
    # p = (0.3, 0.3, 0.4), H = 1.0889, and (1, com) with (0.1, 0.7, 0.2), H = 0.8018.
    # ATOL (epsilon = 0) picks (2, texture); its second texture sample is confident, so
    # H(2, texture) = (1.0889 + 0.3944) / 2 = 0.7417 < 0.8018 and the next pick is (1, com);
    # then H(1, com) = (0.8018 + 0.3944) / 2 = 0.5981 and (2, texture) is the largest again.
    seen: dict[tuple[int, str], int] = {}
    special = {(2, "texture"): [0.3, 0.3, 0.4], (1, "com"): [0.1, 0.7, 0.2]}

    def sample(i: int, prop: str) -> np.ndarray:
        seen[(i, prop)] = seen.get((i, prop), 0) + 1
        if seen[(i, prop)] == 1 and (i, prop) in special:
            return np.array(special[(i, prop)])
        return confident(i)

    r = learn_objects(sample, 3, ProbaStub, learning("entropy", "acquisition.learning.epsilon=0"),
                      budget=12)
    chosen = [(s.object_index, s.property) for s in r.samples[r.n_start:]]
    assert chosen == [(2, "texture"), (1, "com"), (2, "texture")]
    h0 = r.pair_entropy[0]  # N x K, columns in PROPS order
    assert h0[2, 1] == pytest.approx(1.0889, abs=1e-4)
    assert h0[1, 2] == pytest.approx(0.8018, abs=1e-4)
    assert h0[0, 0] == pytest.approx(0.3944, abs=1e-4)
    assert r.pair_entropy[1][2, 1] == pytest.approx(0.7417, abs=1e-4)
    assert r.pair_entropy[2][1, 2] == pytest.approx(0.5981, abs=1e-4)
    assert r.mean_entropy[0] == pytest.approx((7 * 0.39439 + 1.0889 + 0.80182) / 9, abs=1e-4)


def test_budget_counts_the_start_samples_and_round_robin_follows_the_paper() -> None:
    r = learn_objects(lambda i, p: confident(i, 2), 2, ProbaStub, learning("round_robin"),
                      budget=9)
    assert len(r.samples) == 9 and r.n_samples == [6, 7, 8, 9]
    # Uniform baseline: object 0 slid, pressed, lifted, then object 1 ...
    assert [(s.object_index, s.property) for s in r.samples[6:]] == [
        (0, "texture"), (0, "stiffness"), (0, "com")]


def test_single_property_selects_only_the_object() -> None:
    r = learn_objects(lambda i, p: confident(i), 3, ProbaStub, learning("random"),
                      properties=["slide"], budget=5)
    assert r.property_names == ("texture",) and r.n_start == 3
    assert {s.property for s in r.samples} == {"texture"} and len(r.samples) == 5


def test_combined_property_rule_by_hand() -> None:
    # N = 2, K = 2, both properties trained on shares p_train = (0.25, 0.75) (so is the
    # pooled prior). p(o | s_1) = (0.6, 0.4), p(o | s_2) = (0.3, 0.7):
    # p(o | s_1, s_2) ∝ prod_k p(o | s_k) / p_train(o)^(K-1) = (0.18 / 0.25, 0.28 / 0.75)
    # = (0.72, 0.37333) -> (0.65854, 0.34146). The plain product (0.18, 0.28) would pick o_2.
    prior = torch.tensor([0.25, 0.75], dtype=torch.float64)
    p1 = torch.tensor([[0.6, 0.4]], dtype=torch.float64)
    p2 = torch.tensor([[0.3, 0.7]], dtype=torch.float64)
    out = combine_properties([p1, p2], [prior, prior], prior)
    assert out[0].tolist() == pytest.approx([0.72 / 1.093333, 0.373333 / 1.093333], abs=1e-5)
    # K = 1: the classifier's own output.
    assert combine_properties([p1], [prior], prior)[0].tolist() == pytest.approx([0.6, 0.4])

    # The same through evaluate: instance 0 (object 0) has the outputs above, instance 1
    # (object 1) (0.2, 0.8) twice. Combined: both right; stiffness both; texture 1 of 2.
    labels = np.array([0, 1, 1, 1])
    clfs = {n: ProbaStub().fit(None, labels) for n in ("stiffness", "texture")}
    test = EvaluationSet({"stiffness": np.array([[0.6, 0.4], [0.2, 0.8]]),
                    "texture": np.array([[0.3, 0.7], [0.2, 0.8]])}, np.array([0, 1]))
    combined, per = evaluate(clfs, {"stiffness": labels, "texture": labels}, test, 2)
    assert combined == 1.0 and per == {"stiffness": 1.0, "texture": 0.5}


def test_entropy_stopping_rule() -> None:
    # Constant outputs: the mean entropy never falls, so 2 chosen samples without a new
    # lowest value stop the loop before the budget.
    r = learn_objects(lambda i, p: confident(i), 3, ProbaStub, learning("entropy"),
                      budget=45, entropy_patience=2)
    assert r.stopped_by == "entropy" and len(r.samples) == 9 + 2


def synthetic(i: int, prop: str, rng: np.random.Generator) -> np.ndarray:
    """Object i's features: separable clusters, 1-d for stiffness/com, 3-d for texture."""
    d = 3 if prop == "texture" else 1
    return 2.0 * i + 0.2 * rng.standard_normal(d)


def test_atol_with_gp_classifiers_learns_separable_objects() -> None:
    rng = np.random.default_rng(0)
    test_rng = np.random.default_rng(1)
    labels = np.repeat(np.arange(3), 4)
    test = EvaluationSet({p: np.stack([synthetic(i, p, test_rng) for i in labels]) for p in PROPS},
                   labels)
    r = learn_objects(lambda i, p: synthetic(i, p, rng), 3, OVA, learning("entropy"),
                      budget=12, test_set=test)
    assert r.n_samples == [9, 10, 11, 12]
    assert len(r.accuracy) == 4 and all(len(v) == 4 for v in r.property_accuracy.values())
    assert r.accuracy[-1] == 1.0
    X, y = r.training_set("texture")
    assert X.shape[1] == 3 and len(y) == sum(s.property == "texture" for s in r.samples)


def test_warm_start_keeps_hyperparameters_between_retunes() -> None:
    rng = np.random.default_rng(2)
    scales = []
    r = learn_objects(
        lambda i, p: synthetic(i, p, rng), 3, OVA, learning("entropy"), properties=["com"],
        budget=5, retune_every=3,
        observer=lambda res: scales.append(res.classifiers["com"].lengthscale_.clone()))
    assert len(scales) == 3  # after the start and two warm refits
    assert torch.equal(scales[1], scales[0]) and torch.equal(scales[2], scales[0])
    assert r.classifiers["com"].hyperparameters == "fixed"


@pytest.mark.parametrize(("kwargs", "named"), [
    ({"budget": 14}, "14"),                      # below the 3N = 15 start samples
    ({"properties": ["colour"]}, "colour"),
    ({"properties": ["texture", "slide"]}, "slide"),
    ({"retune_every": 0}, "0"),
    ({"entropy_patience": -1}, "-1"),
    ({"acquisition": {"_target_": "tactgp.acquisition.PairEntropy", "_partial_": True,
                      "epsilonn": 0.1}}, "epsilonn"),
])
def test_bad_settings_name_the_value(kwargs, named) -> None:
    kwargs = {"acquisition": learning("entropy"), **kwargs}
    with pytest.raises(ConfigError, match=named):
        learn_objects(lambda i, p: confident(i, 5), 5, ProbaStub, **kwargs)


def test_bad_inputs_name_the_value() -> None:
    with pytest.raises(ConfigError, match="got 1"):
        learn_objects(lambda i, p: np.ones(1), 1, ProbaStub, learning("entropy"), budget=3)
    with pytest.raises(InvalidInputError, match="stiffness"):
        learn_objects(lambda i, p: np.array([np.nan]), 2, ProbaStub, learning("entropy"),
                      budget=6)
    missing_texture = EvaluationSet({"stiffness": np.ones((1, 2))}, np.array([0]))
    with pytest.raises(InvalidInputError, match="'texture'"):
        learn_objects(lambda i, p: confident(i, 2), 2, ProbaStub, learning("entropy"),
                      budget=6, test_set=missing_texture)


def test_a_failed_chosen_action_ends_learning_early() -> None:
    """ActionFailedError from ``sample`` after the start: the loop stops, keeping what it
    has, with stopped_by "action_failed" and the message."""
    from tactgp.errors import ActionFailedError

    rng = np.random.default_rng(0)
    calls = []

    def sample(i: int, prop: str) -> np.ndarray:
        calls.append((i, prop))
        if len(calls) > 8:
            raise ActionFailedError(f"{prop} on object {i}: slipped")
        return np.array([i + 0.1 * rng.normal()])

    cfg = compose_config()
    result = learn_objects(sample, 3, cfg.model.classification, cfg.acquisition.learning,
                           properties=["stiffness", "com"], budget=12)
    assert result.stopped_by == "action_failed" and "slipped" in result.failure
    assert len(result.samples) == 8 and len(calls) == 9
    assert result.n_samples[-1] == 8
