"""Tests of tactgp.acquisition.action on a hand-computed example (3 objects, 2 properties)."""

from __future__ import annotations

from math import log

import numpy as np
import pytest
import torch

from tactgp.acquisition.action import (
    CMUM,
    ExpectedEntropyReduction,
    RandomAction,
    RecognitionState,
    confusion_matrices,
    expected_confusion,
    update_belief,
)
from tactgp.acquisition.base import select_discrete
from tactgp.errors import InvalidInputError

T = lambda rows: torch.tensor(rows, dtype=torch.float64)  # noqa: E731


def H(*p: float) -> float:
    """Entropy in nats written out by hand (0 log 0 = 0)."""
    return -sum(x * log(x) for x in p if x > 0)


# training samples: property 0 has two of o0 and one each of o1, o2; property 1 one each
PROBS = [
    T([[0.8, 0.1, 0.1], [0.6, 0.3, 0.1], [0.2, 0.7, 0.1], [0.1, 0.2, 0.7]]),
    T([[0.5, 0.5, 0.0], [0.5, 0.5, 0.0], [0.0, 0.0, 1.0]]),
]
LABELS = [torch.tensor([0, 0, 1, 2]), torch.tensor([0, 1, 2])]
# c^0: row 0 = mean of the two o0 samples
C0 = [[0.7, 0.2, 0.1], [0.2, 0.7, 0.1], [0.1, 0.2, 0.7]]
C1 = [[0.5, 0.5, 0.0], [0.5, 0.5, 0.0], [0.0, 0.0, 1.0]]
BELIEF = T([0.5, 0.25, 0.25])

# CMUM by hand, b = (1/2, 1/4, 1/4):
# k = 0: b_j c_0j = (.35, .05, .025) -> u_0 = .075/.425 = 3/17
#        b_j c_1j = (.1, .175, .025) -> u_1 = .125/.3 = 5/12
#        b_j c_2j = (.05, .05, .175) -> u_2 = .1/.275 = 4/11
U0 = 0.5 * 3 / 17 + 0.25 * 5 / 12 + 0.25 * 4 / 11  # 0.283311
# k = 1: b_j c_0j = (.25, .125, 0) -> 1/3; b_j c_1j = same -> 2/3; b_j c_2j = (0, 0, .25) -> 0
U1 = 0.5 * 1 / 3 + 0.25 * 2 / 3 + 0.25 * 0  # 1/3

# EER by hand, uncorrected (paper): posterior ∝ p(.|s) b
#   k = 0: o0's samples -> (8/9, 1/18, 1/18), (3/4, 3/16, 1/16); o1's -> (1/3, 7/12, 1/12);
#          o2's -> (2/11, 2/11, 7/11)
EH0_PAPER = (
    0.5 * (H(8 / 9, 1 / 18, 1 / 18) + H(0.75, 0.1875, 0.0625)) / 2
    + 0.25 * H(1 / 3, 7 / 12, 1 / 12)
    + 0.25 * H(2 / 11, 2 / 11, 7 / 11)
)  # 0.730999
#   k = 1: o0's and o1's sample -> (2/3, 1/3, 0); o2's -> (0, 0, 1)
EH1 = 0.5 * H(2 / 3, 1 / 3) + 0.25 * H(2 / 3, 1 / 3) + 0.25 * 0.0  # 0.477386
# corrected: p_train of property 0 is (1/2, 1/4, 1/4) = b, so the posterior is p(.|s) itself;
# property 1's p_train is uniform and changes nothing
EH0_CORRECTED = (
    0.5 * (H(0.8, 0.1, 0.1) + H(0.6, 0.3, 0.1)) / 2
    + 0.25 * H(0.2, 0.7, 0.1)
    + 0.25 * H(0.1, 0.2, 0.7)
)  # 0.785154


def state(**kw) -> RecognitionState:
    return RecognitionState(belief=BELIEF.clone(), train_probs=PROBS, train_labels=LABELS, **kw)


def test_hand_numbers():
    np.testing.assert_allclose(
        [U0, U1, EH0_PAPER, EH1, EH0_CORRECTED],
        [0.283311, 1 / 3, 0.730999, 0.477386, 0.785154], atol=1e-6,
    )


def test_confusion_matrices():
    c = confusion_matrices(PROBS, LABELS, 3)
    torch.testing.assert_close(c, T([C0, C1]), rtol=0, atol=1e-15)
    # an object without training samples gets a uniform row
    c = confusion_matrices([PROBS[0][:3]], [LABELS[0][:3]], 3)
    torch.testing.assert_close(c[0, 2], T([1 / 3] * 3), rtol=0, atol=1e-15)


def test_update_belief_bayes():
    # (1/2, 1/4, 1/4) * (.2, .7, .1) = (.1, .175, .025) / .3
    torch.testing.assert_close(
        update_belief(BELIEF, T([0.2, 0.7, 0.1])), T([1 / 3, 7 / 12, 1 / 12]), rtol=0, atol=1e-15
    )
    # with p_train = (1/2, 1/4, 1/4): (.2/.5, .7/.25, .1/.25) * b = (.2, .7, .1) * 1/2
    torch.testing.assert_close(
        update_belief(BELIEF, T([0.2, 0.7, 0.1]), prior=T([0.5, 0.25, 0.25])),
        T([0.2, 0.7, 0.1]), rtol=0, atol=1e-15,
    )
    # batched: one updated belief per observation
    out = update_belief(BELIEF, PROBS[1])
    torch.testing.assert_close(out[2], T([0.0, 0.0, 1.0]), rtol=0, atol=1e-15)
    assert out.shape == (3, 3)
    # two-class target search
    torch.testing.assert_close(
        update_belief(T([0.5, 0.5]), T([0.9, 0.1])), T([0.9, 0.1]), rtol=0, atol=1e-15
    )


def test_cmum_hand_computed():
    s = state()
    torch.testing.assert_close(s.confusion, T([C0, C1]), rtol=0, atol=1e-15)
    acqf = CMUM(s)
    torch.testing.assert_close(acqf.expected_confusion, T([U0, U1]), rtol=0, atol=1e-12)
    torch.testing.assert_close(acqf(s.choices().unsqueeze(-2)), T([-U0, -U1]), rtol=0, atol=1e-12)
    assert select_discrete(acqf) == 0
    # action 0 already taken twice on this object: beta_0 = 1/3
    s = state(action_counts=T([2, 0]))
    acqf = CMUM(s)
    torch.testing.assert_close(acqf.beta, T([1 / 3, 1.0]), rtol=0, atol=1e-15)
    torch.testing.assert_close(
        acqf.action_values, T([-(U0 ** (1 / 3)), -U1]), rtol=0, atol=1e-12
    )
    assert select_discrete(acqf) == 1
    # confusion given directly, without training data
    direct = RecognitionState(belief=BELIEF, confusion=T([C0, C1]))
    torch.testing.assert_close(CMUM(direct).expected_confusion, T([U0, U1]), atol=1e-12, rtol=0)


def test_expected_confusion_zero_denominator():
    # o2 is never predicted as o0 or o1 and the belief excludes o2 -> u_2 = 1, weight 0
    c = T([[[0.5, 0.5, 0.0], [0.5, 0.5, 0.0], [0.0, 0.0, 1.0]]])
    assert expected_confusion(T([0.5, 0.5, 0.0]), c).tolist() == [0.5]


def test_eer_hand_computed():
    paper = ExpectedEntropyReduction(state(prior_correction=False))
    torch.testing.assert_close(paper.expected_entropy, T([EH0_PAPER, EH1]), rtol=0, atol=1e-12)
    assert select_discrete(paper) == 1
    corrected = ExpectedEntropyReduction(state())
    torch.testing.assert_close(
        corrected.expected_entropy, T([EH0_CORRECTED, EH1]), rtol=0, atol=1e-12
    )
    torch.testing.assert_close(
        corrected(T([[[0.0]], [[1.0]]])), T([-EH0_CORRECTED, -EH1]), rtol=0, atol=1e-12
    )
    # an explicit p_train overrides the labels' shares: uniform = the paper's version here
    uniform = ExpectedEntropyReduction(state(train_prior=torch.ones(2, 3, dtype=torch.float64)))
    torch.testing.assert_close(uniform.expected_entropy, T([EH0_PAPER, EH1]), rtol=0, atol=1e-12)


def test_likelihood_prior():
    s = state()
    torch.testing.assert_close(s.likelihood_prior(0), T([0.5, 0.25, 0.25]), rtol=0, atol=0)
    assert state(prior_correction=False).likelihood_prior(0) is None
    unbalanced = RecognitionState(belief=BELIEF, train_probs=[PROBS[0][:3]],
                                  train_labels=[LABELS[0][:3]])
    with pytest.raises(InvalidInputError, match="no training sample of class"):
        unbalanced.likelihood_prior(0)


def test_random_action():
    s = state(step=3)
    assert torch.equal(RandomAction(s, seed=1).action_values, RandomAction(s, seed=1).action_values)
    picks = []
    for step in range(1000):
        s.step = step
        picks.append(select_discrete(RandomAction(s, seed=8)))
    assert 440 <= np.bincount(picks, minlength=2)[0] <= 560


def test_bad_input():
    with pytest.raises(InvalidInputError, match="must sum to 1"):
        state().__class__(belief=T([0.5, 0.4, 0.2]), train_probs=PROBS, train_labels=LABELS)
    with pytest.raises(InvalidInputError, match=r"belief must be >= 0, but belief\[1\]"):
        RecognitionState(belief=T([1.2, -0.2, 0.0]), confusion=T([C0, C1]))
    with pytest.raises(InvalidInputError, match="finite"):
        update_belief(T([float("nan"), 0.5, 0.5]), T([0.2, 0.7, 0.1]))
    bad_c = T([C0, C1])
    bad_c[1, 2, 2] = 0.9
    with pytest.raises(InvalidInputError, match="row 2 of property 1 sums to"):
        RecognitionState(belief=BELIEF, confusion=bad_c)
    with pytest.raises(InvalidInputError, match=r"`K x 3 x 3`"):
        RecognitionState(belief=BELIEF, confusion=torch.eye(2, dtype=torch.float64)[None])
    with pytest.raises(InvalidInputError, match="action_counts"):
        state(action_counts=T([1.5, 0]))
    with pytest.raises(InvalidInputError, match="zero probability"):
        update_belief(T([1.0, 0.0]), T([0.0, 1.0]))
    with pytest.raises(InvalidInputError, match="prior"):
        update_belief(BELIEF, T([0.2, 0.7, 0.1]), prior=T([0.5, 0.5, 0.0]))
    with pytest.raises(InvalidInputError, match=r"probs must be `... x 3`"):
        update_belief(BELIEF, T([0.5, 0.5]))
    with pytest.raises(InvalidInputError, match="needs confusion or train_probs"):
        RecognitionState(belief=BELIEF)
    with pytest.raises(InvalidInputError, match="needs train_probs"):
        ExpectedEntropyReduction(RecognitionState(belief=BELIEF, confusion=T([C0, C1])))
    with pytest.raises(InvalidInputError, match=r"action must be in \[0, 1\]"):
        CMUM(state())(T([[[2.0]]]))
    with pytest.raises(InvalidInputError, match="empty"):
        select_discrete(CMUM(state()), torch.zeros(0, 1, dtype=torch.float64))
