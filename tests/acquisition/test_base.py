"""Tests of tactgp.acquisition.base: the one argmax path and the input checks."""

from __future__ import annotations

import pytest
import torch

from tactgp.acquisition.base import (
    DiscreteAcquisitionFunction,
    as_exclude_mask,
    discrete_t_batch_mode,
    seeded_generator,
    select_discrete,
)
from tactgp.errors import InvalidInputError


class FixedValues(DiscreteAcquisitionFunction):
    """A mock acquisition function: a fixed value per choice."""

    def __init__(self, choices: torch.Tensor, values: list[float]) -> None:
        super().__init__(model=None)
        self.register_buffer("choices", choices)
        self.register_buffer("values", torch.tensor(values, dtype=torch.float64))

    @discrete_t_batch_mode
    def forward(self, X: torch.Tensor) -> torch.Tensor:
        return self.values[self._match_choices(X)]


CHOICES = torch.tensor([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]], dtype=torch.float64)


def test_forward_shapes():
    acqf = FixedValues(CHOICES, [1.0, 2.0, 3.0, 4.0])
    assert acqf(CHOICES.unsqueeze(-2)).tolist() == [1.0, 2.0, 3.0, 4.0]
    # a `q x d` input gets its t-batch dimension from botorch's t_batch_mode_transform
    assert acqf(CHOICES[2:3]).tolist() == [3.0]


def test_argmax_and_ties_to_lowest_index():
    assert select_discrete(FixedValues(CHOICES, [1.0, 5.0, 2.0, 5.0])) == 1
    assert select_discrete(FixedValues(CHOICES, [7.0, 7.0, 7.0, 7.0]), CHOICES) == 0
    assert select_discrete(FixedValues(CHOICES, [-1.0, -3.0, -2.0, -1.0])) == 0


def test_exclude_forms():
    acqf = FixedValues(CHOICES, [1.0, 5.0, 2.0, 5.0])
    assert select_discrete(acqf, CHOICES, exclude=[1]) == 3
    assert select_discrete(acqf, CHOICES, exclude=torch.tensor([1, 3])) == 2
    mask = torch.tensor([False, True, True, True])
    assert select_discrete(acqf, CHOICES, exclude=mask) == 0
    assert select_discrete(acqf, CHOICES, exclude=CHOICES[[1, 3]]) == 2
    assert select_discrete(acqf, CHOICES, exclude=[]) == 1
    assert as_exclude_mask(None, CHOICES).tolist() == [False] * 4


def test_nothing_left_and_empty_choices():
    acqf = FixedValues(CHOICES, [1.0, 5.0, 2.0, 5.0])
    with pytest.raises(InvalidInputError, match="all 4 choices are excluded"):
        select_discrete(acqf, CHOICES, exclude=[0, 1, 2, 3])
    with pytest.raises(InvalidInputError, match="empty"):
        select_discrete(acqf, torch.zeros(0, 2, dtype=torch.float64))


def test_bad_exclude():
    with pytest.raises(InvalidInputError, match="outside"):
        as_exclude_mask([4], CHOICES)
    with pytest.raises(InvalidInputError, match="boolean mask"):
        as_exclude_mask(torch.tensor([True, False]), CHOICES)
    with pytest.raises(InvalidInputError, match="rows"):
        as_exclude_mask(torch.zeros(2, 3, dtype=torch.float64), CHOICES)


def test_bad_X():
    acqf = FixedValues(CHOICES, [1.0, 2.0, 3.0, 4.0])
    with pytest.raises(InvalidInputError, match=r"b x 1 x 2"):
        acqf(CHOICES.reshape(2, 2, 2))  # q = 2
    with pytest.raises(InvalidInputError, match=r"b x 1 x 2"):
        acqf(torch.zeros(4, 1, 3, dtype=torch.float64))
    with pytest.raises(InvalidInputError, match="dimensions"):
        acqf(torch.zeros(2, dtype=torch.float64))
    with pytest.raises(InvalidInputError, match="finite"):
        acqf(torch.tensor([[[float("nan"), 0.0]]], dtype=torch.float64))
    with pytest.raises(InvalidInputError, match="not one of the 4 choices"):
        acqf(torch.tensor([[[0.5, 0.5]]], dtype=torch.float64))
    with pytest.raises(InvalidInputError, match=r"torch\.Tensor"):
        acqf([[[0.0, 0.0]]])


def test_nan_values_are_reported():
    acqf = FixedValues(CHOICES, [1.0, float("nan"), 2.0, 0.0])
    with pytest.raises(InvalidInputError, match="NaN for choice 1"):
        select_discrete(acqf)
    assert select_discrete(acqf, exclude=[1]) == 2


def test_seeded_generator():
    a = torch.rand(3, generator=seeded_generator(5, 2), dtype=torch.float64)
    b = torch.rand(3, generator=seeded_generator(5, 2), dtype=torch.float64)
    c = torch.rand(3, generator=seeded_generator(5, 3), dtype=torch.float64)
    assert torch.equal(a, b)
    assert not torch.equal(a, c)
    with pytest.raises(InvalidInputError, match="seed"):
        seeded_generator(-1)
    with pytest.raises(InvalidInputError, match="seed"):
        seeded_generator(1.5)  # type: ignore[arg-type]
