r"""Active touch object recognition (ATOR): discrimination and target search, Algorithms 3
and 4 of Kaboli et al. (Autonomous Robots 2018, §7), restated in docs/method.md section 4.

Both loops examine one object at a time with the same three steps: select a property k
with the configured action acquisition (:class:`~tactgp.acquisition.CMUM` by default;
``ExpectedEntropyReduction``, ``RandomAction``), execute its action through ``sample``,
and update the belief with Bayes' rule (:func:`~tactgp.acquisition.update_belief`).

- :func:`discriminate` (Algorithm 3): a belief over the N learned objects, uniform at
  first; stop when its largest entry exceeds ``threshold`` (0.9) or after
  ``max_actions`` (7); the decision is the most probable object.
- :func:`search_target` (Algorithm 4): for every object in the workspace, known or
  never learned, a belief over (non-target, target), ``p(target) = 1/2`` at first;
  the object is the target once ``p(target) > target_threshold`` (0.9) and is left as
  a non-target once ``p(target) < non_target_threshold`` (0.1); after ``max_actions``
  (7) it is the target iff ``p(target) > p(non-target)``. The loop runs while the
  object is undecided (the paper's box prints the condition inverted).

The observation model (:class:`ObservationModel`) holds, per property, a fitted
classifier ``p(o | z)`` and its predictions on its own training data, from which the
confusion matrices ``c^k`` of CMUM (resubstitution: the classifier's outputs on the
samples it was fitted on, as the paper's "from the training data") and the class
shares ``p_train(o)`` of the likelihood correction ``p(z | o) ∝ p(o | z) / p_train(o)``
are computed once. ``prior_correction=False`` gives the paper's uncorrected update.

A note on the correction and objects unlike anything learned: far from its training
data a zero-mean GP classifier's binary outputs fall back to 1/2 each, so ``p(o | z)``
is uniform, not ``p_train``. The uncorrected update then leaves the belief unchanged,
while the corrected one multiplies the odds of each class by ``1 / p_train(o)``, i.e.
drives the belief towards the classes with the fewest training samples: in target
search, towards the target. An unknown object is left as a non-target on evidence only
where its features resemble the non-targets'.

The loops know nothing of the robot: ``sample(object, property)`` returns one feature
vector for the object the caller names (a workspace index, an estimate, ...).

Reference: M. Kaboli, K. Yao, D. Feng, G. Cheng, "Tactile-based active object
discrimination and target object search in an unknown workspace", Autonomous Robots
(2018), DOI 10.1007/s10514-018-9707-8.

Example:
    >>> model = ObservationModel.from_learning(learn_objects(...))
    >>> out = discriminate(robot_sample, 3, model, cfg.acquisition.action)
    >>> out.decision, out.steps
    >>> features, labels = learn_result.training_data()
    >>> binary = target_observation_model(cfg.model.classification, features, labels, 2)
    >>> decisions = search_target(robot_sample, [0, 1, 2, 3, 4], binary,
    ...                           cfg.acquisition.action)
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig

from tactgp.acquisition import RecognitionState, confusion_matrices, select_discrete
from tactgp.acquisition.action import update_belief
from tactgp.config import factory
from tactgp.errors import ActionFailedError, ConfigError, InvalidInputError
from tactgp.tasks.calibration import (
    EXPONENT_BOUNDS,
    TEMPERING_MAX,
    check_calibration,
    fit_exponent,
    held_out_probabilities,
    tempered,
)
from tactgp.tasks.learn import (
    Classifier,
    ClassifierFactory,
    LearnResult,
    class_probabilities,
    class_shares,
    fit_classifier,
    resolve_properties,
)

#: One action on one object: (object, property name) -> its feature vector.
SampleFn = Callable[[Hashable, str], np.ndarray]

#: Class indices of target search's binary observation model.
NON_TARGET, TARGET = 0, 1


@dataclass
class ObservationModel:
    """Per property k: a fitted classifier ``p(o | z)`` and its training data's outputs.

    Build with :meth:`from_learning` (ATOL's result), :meth:`from_classifiers` (already
    fitted) or :meth:`fit`.

    Attributes:
        property_names: The K properties, in property-index order.
        classifiers: Per property, the fitted classifier; columns = classes 0..N-1.
        train_probs: Per property, `M_k x N` outputs on its own training samples.
        train_labels: Per property, `M_k` class labels of those samples.
        confusion: `K x N x N` confusion matrices ``c_ij^k`` (rows sum to 1).
        train_prior: `K x N` class shares ``p_train(o)`` of each training set.
        class_names: Optional names of the N classes.
        held_out: Per property, the leave-one-out ``(probs, labels)`` of its training
            samples (:func:`~tactgp.tasks.calibration.held_out_probabilities`), from which
            the ``"temperature"`` calibration fits its exponents; ``None`` without it.
        calibration: ``"none"`` (the classifier's output as it is), ``"temperature"``
            (:mod:`tactgp.tasks.calibration`: the likelihood tempered by a per-property
            exponent fitted on ``held_out``), ``"tempering"`` (the same exponent, at
            most 1) or ``"pool"`` (the exponents given in ``exponents``).
        exponents: Per property name, the exponent of the ``"pool"`` calibration
            (:func:`~tactgp.tasks.pool_calibration.pool_exponents`: fitted across poses,
            for the update the run uses); ``None`` without it.
    """

    property_names: tuple[str, ...]
    classifiers: list[Classifier]
    train_probs: list[torch.Tensor]
    train_labels: list[torch.Tensor]
    confusion: torch.Tensor = field(init=False)
    train_prior: torch.Tensor = field(init=False)
    class_names: tuple[str, ...] | None = None
    held_out: list[tuple[torch.Tensor, torch.Tensor]] | None = None
    calibration: str = "none"
    exponents: Mapping[str, float] | None = None
    _exponents: dict[tuple[int, bool], float] = field(init=False, default_factory=dict,
                                                       repr=False)

    def __post_init__(self) -> None:
        n = self.n_classes
        self.confusion = confusion_matrices(self.train_probs, self.train_labels, n)
        self.train_prior = torch.stack([class_shares(y, n) for y in self.train_labels])
        if bool((self.train_prior == 0).any()):
            k, o = (int(v) for v in torch.nonzero(self.train_prior == 0)[0])
            raise InvalidInputError(
                f"property {self.property_names[k]!r} has no training sample of class {o}"
            )
        if self.class_names is not None and len(self.class_names) != n:
            raise InvalidInputError(
                f"class_names must name the {n} classes, got {self.class_names!r}"
            )
        check_calibration(self.calibration)
        if self.calibration == "pool":
            missing = [p for p in self.property_names
                       if self.exponents is None or p not in self.exponents]
            if missing:
                raise InvalidInputError(f"calibration 'pool' needs an exponent for every "
                                        f"property; none given for {missing}")
        elif self.calibration != "none" and self.held_out is None:
            raise InvalidInputError(f"calibration {self.calibration!r} needs held_out "
                                    "predictions (build with from_classifiers or fit)")

    @property
    def n_classes(self) -> int:
        """N (2 in target search)."""
        return int(self.train_probs[0].shape[-1])

    @classmethod
    def from_classifiers(
        cls,
        classifiers: Mapping[str, Classifier],
        features: Mapping[str, np.ndarray],
        labels: Mapping[str, np.ndarray],
        class_names: Sequence[str] | None = None,
        calibration: str = "none",
        exponents: Mapping[str, float] | None = None,
    ) -> ObservationModel:
        """Wrap fitted classifiers and compute their outputs on their training data.

        Args:
            classifiers: Per property name, a classifier fitted on ``features[name]``
                and ``labels[name]`` with classes 0..N-1.
            features: Per property name, its `M_k x d_k` training features.
            labels: Per property name, its `M_k` training labels.
            class_names: Optional names of the classes.
            calibration: ``"none"``, ``"temperature"`` or ``"tempering"`` (then the
                leave-one-out predictions are computed here: one refit per training
                sample), or ``"pool"`` (with ``exponents``).
            exponents: The ``"pool"`` calibration's exponent per property name.
        """
        check_calibration(calibration)
        probs, ys = [], []
        for key, clf in classifiers.items():
            X = torch.as_tensor(np.asarray(features[key], dtype=np.float64))
            probs.append(class_probabilities(clf, X.reshape(X.shape[0], -1)))
            ys.append(torch.as_tensor(np.asarray(labels[key]), dtype=torch.long))
            if probs[-1].shape[-1] != probs[0].shape[-1] or not np.array_equal(
                    np.asarray(clf.classes_), np.arange(probs[-1].shape[-1])):
                raise InvalidInputError(
                    f"every classifier's classes_ must be 0..N-1 with one N; {key!r} has "
                    f"{np.asarray(clf.classes_).tolist()}"
                )
        names = resolve_properties(list(classifiers))
        held_out = None
        if calibration not in ("none", "pool"):
            n = int(probs[0].shape[-1])
            held_out = [held_out_probabilities(clf, np.asarray(features[key]),
                                               np.asarray(labels[key]), n)
                        for key, clf in classifiers.items()]
        return cls(names, list(classifiers.values()), probs, ys,
                   None if class_names is None else tuple(class_names), held_out=held_out,
                   calibration=calibration,
                   exponents=None if exponents is None else dict(exponents))

    @classmethod
    def from_learning(
        cls, result: LearnResult, class_names: Sequence[str] | None = None,
        calibration: str = "none", exponents: Mapping[str, float] | None = None,
    ) -> ObservationModel:
        """The observation model ATOL learned: its final classifiers and training data."""
        features, labels = result.training_data()
        return cls.from_classifiers(result.classifiers, features, labels, class_names,
                                    calibration, exponents)

    @classmethod
    def fit(
        cls,
        classifier: DictConfig | dict | ClassifierFactory,
        features: Mapping[str, np.ndarray],
        labels: Mapping[str, np.ndarray],
        class_names: Sequence[str] | None = None,
        calibration: str = "none",
        exponents: Mapping[str, float] | None = None,
    ) -> ObservationModel:
        """Fit one classifier per property (hyperparameters estimated) and wrap them.

        Args:
            classifier: A ``model/classification`` config node, or a factory.
            features, labels, class_names, calibration, exponents: As
                :meth:`from_classifiers`; the
                labels are the classes 0..N-1, every class present in every property.
        """
        make = factory(classifier)
        n = 1 + max(int(np.max(labels[name])) for name in features)
        fitted = {name: fit_classifier(make, np.asarray(features[name], dtype=np.float64),
                                       np.asarray(labels[name]), n)
                  for name in features}
        return cls.from_classifiers(fitted, features, labels, class_names, calibration,
                                    exponents)

    def proba(self, k: int, features: np.ndarray) -> torch.Tensor:
        """``p(o | z)`` of property k's classifier for one feature vector, `N`."""
        z = torch.as_tensor(np.atleast_1d(np.asarray(features, dtype=np.float64)))
        return class_probabilities(self.classifiers[k], z.reshape(1, -1))[0]

    def exponent(self, k: int, prior_correction: bool) -> float:
        """Property k's likelihood exponent ``beta_k`` for the given update (1 without
        calibration; :func:`~tactgp.tasks.calibration.fit_exponent`, cached)."""
        if self.calibration == "none":
            return 1.0
        if self.calibration == "pool":
            assert self.exponents is not None
            return float(self.exponents[self.property_names[k]])
        key = (int(k), bool(prior_correction))
        if key not in self._exponents:
            assert self.held_out is not None
            probs, labels = self.held_out[k]
            lo, hi = EXPONENT_BOUNDS
            if self.calibration == "tempering":
                hi = TEMPERING_MAX
            self._exponents[key] = fit_exponent(
                probs, labels, self.train_prior[k] if prior_correction else None,
                bounds=(lo, hi))
        return self._exponents[key]

    def likelihood_probs(self, k: int, features: np.ndarray, prior_correction: bool
                         ) -> torch.Tensor:
        """The output Bayes' rule uses for one observation: :meth:`proba`, tempered by
        :meth:`exponent` under the calibration (:func:`~tactgp.tasks.calibration.
        tempered`)."""
        p = self.proba(k, features)
        if self.calibration == "none":
            return p
        return tempered(p, self.exponent(k, prior_correction),
                        self.train_prior[k] if prior_correction else None)


def target_observation_model(
    classifier: DictConfig | dict | ClassifierFactory,
    features: Mapping[str, np.ndarray],
    labels: Mapping[str, np.ndarray],
    target: int | str,
    object_names: Sequence[str] | None = None,
    calibration: str = "none",
    exponents: Mapping[str, float] | None = None,
) -> ObservationModel:
    """Target search's binary observation model (§7.3): target vs non-target per property.

    The learned objects' training data are relabelled (the target's samples
    :data:`TARGET`, all others :data:`NON_TARGET`) and one binary classifier per
    property is fitted anew.

    Args:
        classifier: A ``model/classification`` config node, or a factory.
        features: Per property name, the learned objects' `M_k x d_k` training features.
        labels: Per property name, their `M_k` object indices.
        target: The target, an object index or (with ``object_names``) a name.
        object_names: Names of the learned objects, by index.
        calibration, exponents: As :meth:`ObservationModel.from_classifiers` (the
            ``"pool"`` exponents of target search's binary model).

    Raises:
        ConfigError: the target is not among the learned objects, naming it.
    """
    learned = sorted(set().union(*(np.asarray(y).tolist() for y in labels.values())))
    if isinstance(target, str):
        if object_names is None or target not in object_names:
            raise ConfigError(
                f"target {target!r} is not among the learned objects "
                f"{list(object_names) if object_names is not None else learned}"
            )
        target = list(object_names).index(target)
    if isinstance(target, bool) or not isinstance(target, (int, np.integer)) or (
            target not in learned):
        raise ConfigError(f"target {target!r} is not among the learned objects {learned}")
    binary = {name: np.where(np.asarray(y) == target, TARGET, NON_TARGET)
              for name, y in labels.items()}
    return ObservationModel.fit(classifier, features, binary, ("non-target", "target"),
                                calibration, exponents)


def _check_probability(value: float, name: str) -> float:
    if not isinstance(value, (int, float, np.floating)) or not 0 < value < 1:
        raise ConfigError(f"{name} must be in (0, 1), got {value!r}")
    return float(value)


def _check_max_actions(max_actions: int) -> int:
    if isinstance(max_actions, bool) or not isinstance(max_actions, (int, np.integer)) or (
            max_actions < 1):
        raise ConfigError(f"max_actions must be an integer >= 1, got {max_actions!r}")
    return int(max_actions)


def _act(
    sample: SampleFn, obj: Hashable, model: ObservationModel,
    make_acquisition: Callable[[RecognitionState], Any], belief: torch.Tensor,
    counts: torch.Tensor, step: int, prior_correction: bool,
) -> tuple[int, torch.Tensor]:
    """Select a property, execute its action on ``obj``, update the belief.

    Returns:
        ``(k, the updated belief)``.
    """
    state = RecognitionState(
        belief=belief, train_probs=model.train_probs, train_labels=model.train_labels,
        confusion=model.confusion, action_counts=counts, train_prior=model.train_prior,
        prior_correction=prior_correction, step=step,
    )
    k = int(state.choices()[select_discrete(make_acquisition(state))].item())
    name = model.property_names[k]
    z = np.atleast_1d(np.asarray(sample(obj, name), dtype=np.float64))
    if z.ndim != 1 or not np.all(np.isfinite(z)):
        raise InvalidInputError(
            f"sample({obj!r}, {name!r}) must return one finite feature vector, got {z!r}"
        )
    return k, update_belief(belief, model.likelihood_probs(k, z, prior_correction),
                            state.likelihood_prior(k))


@dataclass
class DiscriminationResult:
    """One object's discrimination (Algorithm 3).

    Attributes:
        decision: The most probable learned object's index (ties: the lowest).
        steps: The actions taken.
        beliefs: `(steps + 1) x N` the belief before the first action and after each.
        actions: The property of each action, in order.
        stopped_by: "threshold", "max_actions" or "action_failed" (``sample`` raised
            :class:`~tactgp.errors.ActionFailedError`: decided on the belief so far).
    """

    decision: int
    steps: int
    beliefs: np.ndarray
    actions: list[str]
    stopped_by: str


def discriminate(
    sample: SampleFn,
    obj: Hashable,
    model: ObservationModel,
    acquisition: DictConfig | dict | Callable[[RecognitionState], Any],
    *,
    threshold: float = 0.9,
    max_actions: int = 7,
    prior_correction: bool = True,
    step: int = 0,
) -> DiscriminationResult:
    r"""Which learned object is ``obj``? (Algorithm 3.)

    Args:
        sample: Executes one action: ``sample(obj, property)`` -> features.
        obj: The object examined, as ``sample`` knows it.
        model: The learned objects' observation model (N classes).
        acquisition: An ``acquisition/action`` config node, called as
            ``factory(state)`` with a :class:`~tactgp.acquisition.RecognitionState`.
        threshold: Stop once ``max_o b(o)`` exceeds it, in (0, 1) (the paper's 0.9).
        max_actions: At most this many actions (the paper's 7).
        prior_correction: ``p(z | o) ∝ p(o | z) / p_train(o)`` (default), or the
            paper's ``p(o | z)``.
        step: Actions already taken in this run, so that random selectors draw anew
            on every object.

    Returns:
        The decision, the steps, the belief trace and the actions taken.

    Raises:
        ConfigError: a threshold outside (0, 1) or max_actions < 1, naming it.
    """
    threshold = _check_probability(threshold, "threshold")
    max_actions = _check_max_actions(max_actions)
    make_acquisition = factory(acquisition)
    belief = torch.full((model.n_classes,), 1.0 / model.n_classes, dtype=torch.float64)
    counts = torch.zeros(len(model.property_names), dtype=torch.float64)
    beliefs, actions = [belief], []
    failed = False
    while belief.max() <= threshold and len(actions) < max_actions:
        try:
            k, belief = _act(sample, obj, model, make_acquisition, belief, counts,
                             step + len(actions), prior_correction)
        except ActionFailedError:
            failed = True
            break
        counts[k] += 1
        beliefs.append(belief)
        actions.append(model.property_names[k])
    return DiscriminationResult(
        decision=int(belief.argmax()), steps=len(actions),
        beliefs=torch.stack(beliefs).numpy(), actions=actions,
        stopped_by=("action_failed" if failed else
                    "threshold" if belief.max() > threshold else "max_actions"),
    )


@dataclass
class TargetDecision:
    """One workspace object's examination in target search (Algorithm 4).

    Attributes:
        object: The object, as ``sample`` knows it.
        is_target: The decision.
        steps: The actions taken.
        p_target: `steps + 1` ``p(target)`` before the first action and after each.
        actions: The property of each action, in order.
        stopped_by: "target_threshold", "non_target_threshold" or "max_actions".
    """

    object: Hashable
    is_target: bool
    steps: int
    p_target: np.ndarray
    actions: list[str]
    stopped_by: str


def search_target(
    sample: SampleFn,
    objects: Sequence[Hashable],
    model: ObservationModel,
    acquisition: DictConfig | dict | Callable[[RecognitionState], Any],
    *,
    target_threshold: float = 0.9,
    non_target_threshold: float = 0.1,
    max_actions: int = 7,
    prior_correction: bool = True,
    step: int = 0,
    prior_target: float = 0.5,
) -> list[TargetDecision]:
    r"""Examine every workspace object: is it the target? (Algorithm 4.)

    Every object is examined (the search does not stop at the first target found), so
    that both kinds of decision are measured.

    Args:
        sample: Executes one action: ``sample(object, property)`` -> features.
        objects: The workspace's objects, known and never learned alike.
        model: The binary observation model of :func:`target_observation_model`.
        acquisition: An ``acquisition/action`` config node (CMUM over the 2 classes).
        target_threshold: Target once ``p(target)`` exceeds it (tau_1, 0.9).
        non_target_threshold: Non-target once ``p(target)`` is below it (tau_2, 0.1);
            both in (0, 1), this one the smaller.
        max_actions: At most this many actions per object (7); then target iff
            ``p(target) > p(non-target)``.
        prior_correction: As :func:`discriminate`.
        step: Actions already taken in this run (random selectors draw from it).
        prior_target: Each object's ``p(target)`` before its first action: the paper's
            1/2, or for example 1 / (the workspace's objects) where exactly one of them
            is the target.

    Returns:
        One :class:`TargetDecision` per object, in order.

    Raises:
        ConfigError: thresholds outside (0, 1) or not ordered, max_actions < 1, a
            model that is not binary, a prior outside (0, 1).
    """
    upper = _check_probability(target_threshold, "target_threshold")
    lower = _check_probability(non_target_threshold, "non_target_threshold")
    if lower >= upper:
        raise ConfigError(
            f"non_target_threshold ({lower}) must be below target_threshold ({upper})"
        )
    max_actions = _check_max_actions(max_actions)
    prior = _check_probability(prior_target, "prior_target")
    if model.n_classes != 2:
        raise ConfigError(
            f"target search needs the binary target-vs-non-target model "
            f"(target_observation_model), got one of {model.n_classes} classes"
        )
    make_acquisition = factory(acquisition)
    decisions = []
    for obj in objects:
        belief = torch.zeros(2, dtype=torch.float64)
        belief[TARGET], belief[NON_TARGET] = prior, 1.0 - prior
        counts = torch.zeros(len(model.property_names), dtype=torch.float64)
        trace, actions = [prior], []
        failed = False
        while lower <= belief[TARGET] <= upper and len(actions) < max_actions:
            try:
                k, belief = _act(sample, obj, model, make_acquisition, belief, counts, step,
                                 prior_correction)
            except ActionFailedError:
                failed = True
                break
            step += 1
            counts[k] += 1
            trace.append(float(belief[TARGET]))
            actions.append(model.property_names[k])
        if failed:
            stopped_by = "action_failed"
        elif belief[TARGET] > upper:
            stopped_by = "target_threshold"
        elif belief[TARGET] < lower:
            stopped_by = "non_target_threshold"
        else:
            stopped_by = "max_actions"
        decisions.append(TargetDecision(
            object=obj, is_target=bool(belief[TARGET] > belief[NON_TARGET]),
            steps=len(actions), p_target=np.array(trace), actions=actions,
            stopped_by=stopped_by,
        ))
    return decisions
