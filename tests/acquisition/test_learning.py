"""Tests of tactgp.acquisition.learning on a hand-computed example (3 objects, 2 properties)."""

from __future__ import annotations

from math import log

import numpy as np
import pytest
import torch

from tactgp.acquisition.base import select_discrete
from tactgp.acquisition.learning import (
    LearningState,
    PairEntropy,
    RandomPair,
    RoundRobinPair,
    pair_entropy,
)
from tactgp.errors import InvalidInputError

T = lambda rows: torch.tensor(rows, dtype=torch.float64)  # noqa: E731

# property 0: two samples of o0, one of o1, one of o2; property 1: one sample each
PROBS = [
    T([[0.8, 0.1, 0.1], [0.6, 0.3, 0.1], [0.2, 0.7, 0.1], [0.1, 0.1, 0.8]]),
    T([[0.5, 0.5, 0.0], [0.5, 0.5, 0.0], [0.0, 0.0, 1.0]]),
]
LABELS = [torch.tensor([0, 0, 1, 2]), torch.tensor([0, 1, 2])]

# Hand computation, natural log:
H_811 = -(0.8 * log(0.8) + 2 * 0.1 * log(0.1))  # 0.639032
H_631 = -(0.6 * log(0.6) + 0.3 * log(0.3) + 0.1 * log(0.1))  # 0.897946
H_271 = -(0.2 * log(0.2) + 0.7 * log(0.7) + 0.1 * log(0.1))  # 0.801819
H_55 = log(2.0)  # 0.693147 (0 log 0 = 0)
EXPECTED = [
    [(H_811 + H_631) / 2, H_55],  # o0: 0.768489, 0.693147
    [H_271, H_55],  # o1: 0.801819, 0.693147
    [H_811, 0.0],  # o2: 0.639032, 0
]


def state(step: int = 0, **kw) -> LearningState:
    return LearningState(3, 2, [p.clone() for p in PROBS], list(LABELS), step=step, **kw)


def test_hand_computed_values():
    assert np.allclose(EXPECTED, [[0.768489, 0.693147], [0.801819, 0.693147],
                                  [0.639032, 0.0]], atol=1e-6)
    torch.testing.assert_close(pair_entropy(state()), T(EXPECTED), rtol=0, atol=1e-12)


def test_pair_entropy_picks_highest_pair():
    s = state()
    acqf = PairEntropy(s, epsilon=0.0, seed=3)
    assert not acqf.exploring
    choices = s.choices()
    assert choices.tolist() == [[0, 0], [0, 1], [1, 0], [1, 1], [2, 0], [2, 1]]
    values = acqf(choices.unsqueeze(-2))
    torch.testing.assert_close(values, T(EXPECTED).reshape(-1), rtol=0, atol=1e-12)
    assert choices[select_discrete(acqf, choices)].tolist() == [1.0, 0.0]
    assert select_discrete(acqf, choices, exclude=[2]) == 0  # then (o0, property 0)
    assert select_discrete(acqf) == 2  # choices default to acqf.choices


def test_missing_pair_counts_as_unknown():
    s = LearningState(3, 1, [T([[0.9, 0.05, 0.05], [0.1, 0.8, 0.1]])], [torch.tensor([0, 1])])
    h = pair_entropy(s)
    assert h[2, 0].item() == pytest.approx(log(3.0))
    assert select_discrete(PairEntropy(s, epsilon=0.0)) == 2  # K = 1: the object only


def test_exploration_rate_and_reproducibility():
    s = state()
    flags = []
    for step in range(2000):
        s.step = step
        flags.append(PairEntropy(s, epsilon=0.25, seed=9).exploring)
    assert 0.21 < np.mean(flags) < 0.29  # 2000 draws: sd 0.01
    s.step = 17
    a, b = PairEntropy(s, epsilon=1.0, seed=9), PairEntropy(s, epsilon=1.0, seed=9)
    assert a.exploring and torch.equal(a.pair_values, b.pair_values)
    # exploring: uniform over all pairs, through the same argmax
    picks = []
    for step in range(1200):
        s.step = step
        picks.append(select_discrete(PairEntropy(s, epsilon=1.0, seed=2)))
    counts = np.bincount(picks, minlength=6)
    assert all(150 <= c <= 250 for c in counts), counts


def test_random_pair_uniform_and_reproducible():
    s = state(step=4)
    assert torch.equal(RandomPair(s, seed=1).pair_values, RandomPair(s, seed=1).pair_values)
    picks = []
    for step in range(1200):
        s.step = step
        picks.append(select_discrete(RandomPair(s, seed=5)))
    counts = np.bincount(picks, minlength=6)
    assert all(150 <= c <= 250 for c in counts), counts


def test_round_robin_paper_order():
    probs = [T([[1 / 3] * 3] * 3)] * 3
    labels = [torch.tensor([0, 1, 2])] * 3
    s = LearningState(3, 3, probs, labels)  # indices: 0 stiffness, 1 texture, 2 com
    seq = []
    for step in range(10):
        s.step = step
        i = select_discrete(RoundRobinPair(s))
        seq.append(tuple(int(v) for v in s.choices()[i]))
    # each object slid (texture), pressed (stiffness), lifted (com), then the next object
    assert seq == [(0, 1), (0, 0), (0, 2), (1, 1), (1, 0), (1, 2), (2, 1), (2, 0), (2, 2), (0, 1)]
    s.step = 0
    custom = RoundRobinPair(s, property_order=["press", "lift", "texture"])
    assert custom.property_order == [0, 2, 1]
    assert RoundRobinPair(s, property_order=[2, 1, 0]).property_order == [2, 1, 0]


def test_round_robin_single_property_and_skips_excluded():
    s = LearningState(3, 1, [PROBS[0]], [LABELS[0]])
    seq = []
    for step in range(4):
        s.step = step
        seq.append(select_discrete(RoundRobinPair(s)))
    assert seq == [0, 1, 2, 0]
    s.step = 1
    assert select_discrete(RoundRobinPair(s), exclude=[1]) == 2


def test_bad_input():
    with pytest.raises(InvalidInputError, match="epsilon"):
        PairEntropy(state(), epsilon=1.5)
    with pytest.raises(InvalidInputError, match="epsilon"):
        PairEntropy(state(), epsilon=float("nan"))
    bad = [p.clone() for p in PROBS]
    bad[0][1, 0] = 0.7
    with pytest.raises(InvalidInputError, match=r"row 1 sums to"):
        LearningState(3, 2, bad, LABELS)
    bad[0][1, 0] = float("nan")
    with pytest.raises(InvalidInputError, match="finite"):
        LearningState(3, 2, bad, LABELS)
    with pytest.raises(InvalidInputError, match="3 columns"):
        LearningState(3, 2, [PROBS[0][:, :2], PROBS[1]], LABELS)
    with pytest.raises(InvalidInputError, match=r"train_labels\[1\] must be in \[0, 2\]"):
        LearningState(3, 2, PROBS, [LABELS[0], torch.tensor([0, 1, 3])])
    with pytest.raises(InvalidInputError, match="n_properties = 3"):
        LearningState(3, 3, PROBS, LABELS)
    with pytest.raises(InvalidInputError, match="n_objects"):
        LearningState(0, 2, PROBS, LABELS)
    with pytest.raises(InvalidInputError, match="each of the 2 properties once"):
        RoundRobinPair(state(), property_order=[0, 0])
    with pytest.raises(InvalidInputError, match="not one of the state's properties"):
        RoundRobinPair(state(), property_order=["texture", "stiffness"])
    with pytest.raises(InvalidInputError, match="object index"):
        PairEntropy(state(), epsilon=0.0)(T([[[3.0, 0.0]]]))
    with pytest.raises(InvalidInputError, match="integer"):
        PairEntropy(state(), epsilon=0.0)(T([[[0.5, 0.0]]]))
    with pytest.raises(InvalidInputError, match="LearningState"):
        RandomPair({"n_objects": 3})  # type: ignore[arg-type]
