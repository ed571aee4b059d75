r"""Active touch object learning (ATOL), Algorithm 2 of Kaboli et al. (Autonomous Robots
2018, §6), restated in docs/method.md section 3.

N objects (classes) are learned through K properties: stiffness (pressing), texture
(sliding) and centre of mass (lifting), or a subset of them (K = 1: learning a single
property, the paper's Fig. 13). Each property k has its own one-vs-all GP classifier
``p(o | s)`` built from the ``model/classification`` config. The loop:

1. One-shot start: every property once on every object (KN samples), objects in index
   order, each with the properties in the order given (by default stiffness, texture,
   com); one classifier fitted per property.
2. Repeat until the budget is spent (the budget counts the KN start samples: the paper's
   45 actions are 15 start samples and 30 chosen ones), or, optionally, until the mean
   entropy stops falling:
   the configured learning acquisition (:class:`~tactgp.acquisition.PairEntropy` with
   exploration rate eps_Phi by default; ``RandomPair``, ``RoundRobinPair``) picks the
   pair (o_i, k); the action is executed through ``sample``; the sample is added and
   property k's classifier refitted.

Every record (after the start, then after every chosen sample) holds the pair entropies
``H(o_i, k)`` and, with a test set, the accuracy per property and with all properties
combined (:func:`combine_properties`). The x-axis of every curve is the total number of
samples, start included (:attr:`LearnResult.n_samples`).

The loop knows nothing of the robot: ``sample(object_index, property)`` returns one
feature vector, from the robot (:mod:`tactgp.tasks.perceive`) or replayed from a
recorded pool.

Features are passed to the classifiers raw: :class:`~tactgp.models.OneVsAllGPC` and
:class:`~tactgp.models.DirichletGPC` standardise every feature on their own training
data in ``fit`` (docs/method.md section 2's "standardise each feature on the training
data"), so a refit re-standardises on the grown training set.

Refitting (ATOL's experiments refit some 20,000 times): with ``retune_every = 1`` every
refit re-estimates the hyperparameters (the classifier's own marginal-likelihood
choice); with ``retune_every = r > 1`` only every r-th refit of a property's classifier
does, and the refits in between are warm starts that keep that classifier's last
estimated lengthscales and signal variances fixed (``hyperparameters="fixed"``, about
4x cheaper for :class:`~tactgp.models.OneVsAllGPC`). The start fits are always tuned.

Reference: M. Kaboli, K. Yao, D. Feng, G. Cheng, "Tactile-based active object
discrimination and target object search in an unknown workspace", Autonomous Robots
(2018), DOI 10.1007/s10514-018-9707-8.

Example:
    >>> cfg = compose_config()
    >>> result = learn_objects(pool.sample, 5, cfg.model.classification,
    ...                        cfg.acquisition.learning, budget=45, test_set=test)
    >>> result.accuracy[-1]
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import torch
from omegaconf import DictConfig

from tactgp.acquisition import LearningState, pair_entropy, select_discrete
from tactgp.acquisition.learning import ACTION_ALIASES, DEFAULT_PROPERTY_NAMES
from tactgp.config import factory
from tactgp.errors import ActionFailedError, ConfigError, InvalidInputError

#: One action on one object: (object index, property name) -> its feature vector.
SampleFn = Callable[[int, str], np.ndarray]


class Classifier(Protocol):
    """What the loops need of a classifier: scikit-learn's face (``fit``, ``classes_``,
    ``predict_proba`` returning an array). tactgp's classifiers also have
    ``predict_proba_tensor``, which :func:`class_probabilities` prefers."""

    classes_: np.ndarray

    def fit(self, X: Any, y: Any) -> Classifier: ...

    def predict_proba(self, X: Any) -> np.ndarray: ...


def class_probabilities(clf: Classifier, X: Any) -> torch.Tensor:
    """``clf``'s class probabilities at ``X`` (`m x d`) as an `m x N` float64 tensor:
    its ``predict_proba_tensor`` where it has one (tactgp's classifiers), else its
    ``predict_proba`` (any scikit-learn classifier) converted."""
    tensor_method = getattr(clf, "predict_proba_tensor", None)
    if tensor_method is not None:
        return tensor_method(X)
    return torch.as_tensor(np.asarray(clf.predict_proba(np.asarray(X, dtype=np.float64)),
                                      dtype=np.float64))


#: Builds an unfitted classifier, with keyword overrides for the warm start.
ClassifierFactory = Callable[..., Classifier]
#: Sees every record: the result so far.
Observer = Callable[["LearnResult"], None]


@dataclass(frozen=True)
class Sample:
    """One executed action: object index i, property name, feature vector `d_k`."""

    object_index: int
    property: str
    features: np.ndarray


@dataclass
class EvaluationSet:
    """A separate test set (docs/experiments.md E2) of the same N objects (not named
    ``TestSet``, which pytest would try to collect).

    Row r is one test instance: ``features[k][r]`` is its sample of property k and
    ``labels[r]`` its object index, the same rows for every property (repetition r's
    press, slide and lift of one object).

    Attributes:
        features: Per property name, the `M x d_k` feature vectors.
        labels: `M` object indices in ``[0, N)``.
    """

    features: Mapping[str, np.ndarray]
    labels: np.ndarray


@dataclass
class LearnResult:
    """What ATOL produced.

    Attributes:
        property_names: The K learned properties, in property-index order.
        n_objects: N.
        n_start: The KN one-shot start samples (the first ``n_start`` of ``samples``).
        samples: Every executed action in order, start first.
        classifiers: Per property name, the classifier fitted on all its samples.
        n_samples: Per record, the total number of samples taken (start included).
        pair_entropy: Per record, the `N x K` entropies ``H(o_i, k)`` (nats).
        accuracy: Per record, the test accuracy with all properties combined (empty
            without a test set).
        property_accuracy: Per property name, per record, its classifier's test
            accuracy (empty without a test set).
        stopped_by: "budget", "entropy" or "action_failed" (``sample`` raised
            :class:`~tactgp.errors.ActionFailedError` on a chosen sample; ``failure``
            says why).
        failure: the message of that error, else None.
    """

    property_names: tuple[str, ...]
    n_objects: int
    n_start: int
    samples: list[Sample] = field(default_factory=list)
    classifiers: dict[str, Classifier] = field(default_factory=dict)
    n_samples: list[int] = field(default_factory=list)
    pair_entropy: list[np.ndarray] = field(default_factory=list)
    accuracy: list[float] = field(default_factory=list)
    property_accuracy: dict[str, list[float]] = field(default_factory=dict)
    stopped_by: str = "budget"
    failure: str | None = None

    @property
    def mean_entropy(self) -> list[float]:
        """Per record, the mean of ``H(o_i, k)`` over all NK pairs (nats)."""
        return [float(h.mean()) for h in self.pair_entropy]

    def training_set(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Property ``name``'s training data: `M_k x d_k` features and `M_k` labels."""
        if name not in self.property_names:
            raise InvalidInputError(
                f"unknown property {name!r}; this result learned {self.property_names}"
            )
        rows = [s for s in self.samples if s.property == name]
        return (np.stack([s.features for s in rows]),
                np.array([s.object_index for s in rows], dtype=np.int64))

    def training_data(self) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Every property's :meth:`training_set`: ``({name: X}, {name: y})``."""
        sets = {name: self.training_set(name) for name in self.property_names}
        return {n: X for n, (X, _) in sets.items()}, {n: y for n, (_, y) in sets.items()}


def resolve_properties(properties: Sequence[str]) -> tuple[str, ...]:
    """Property names (or the action names press/slide/lift) as property names.

    Raises:
        ConfigError: an unknown or repeated property, naming it.
    """
    if isinstance(properties, str) or len(properties) == 0:
        raise ConfigError(
            f"properties must be a non-empty list of {DEFAULT_PROPERTY_NAMES}, got "
            f"{properties!r}"
        )
    names = []
    for p in properties:
        name = ACTION_ALIASES.get(str(p).lower(), str(p).lower())
        if name not in DEFAULT_PROPERTY_NAMES:
            raise ConfigError(
                f"unknown property {p!r}; valid: {', '.join(DEFAULT_PROPERTY_NAMES)} "
                f"(or the actions {', '.join(ACTION_ALIASES)})"
            )
        if name in names:
            raise ConfigError(f"property {p!r} is listed twice in {list(properties)!r}")
        names.append(name)
    return tuple(names)


def fit_classifier(
    factory: ClassifierFactory, X: np.ndarray, y: np.ndarray, n_objects: int,
    warm_from: Classifier | None = None,
) -> Classifier:
    """Fit a new classifier on ``X``, ``y`` (labels ``0..N-1``, all present).

    Args:
        factory: Builds the unfitted classifier.
        X: `M x d` features, or `M` (one feature per sample); y: `M` object indices.
        n_objects: N; the classifier's columns must be the objects 0..N-1 in order.
        warm_from: A fitted :class:`~tactgp.models.OneVsAllGPC` whose hyperparameters
            are kept fixed (the warm start), or ``None`` to estimate them.

    Returns:
        The fitted classifier.
    """
    if warm_from is None:
        clf = factory()
    else:
        clf = factory(**warm_from.warm_start_params())
    X = np.asarray(X, dtype=np.float64)
    # scikit-learn classifiers take 2-d X only; a 1-d X is one feature per sample.
    clf.fit(X.reshape(len(X), -1) if X.ndim == 1 else X, np.asarray(y))
    if not np.array_equal(np.asarray(clf.classes_), np.arange(n_objects)):
        raise InvalidInputError(
            f"the classifier's classes_ must be the object indices 0..{n_objects - 1}, got "
            f"{np.asarray(clf.classes_).tolist()}"
        )
    return clf


def class_shares(labels: np.ndarray | torch.Tensor, n_classes: int) -> torch.Tensor:
    """``p_train(o)``: each class's share of a training set's labels, `N`."""
    counts = torch.bincount(torch.as_tensor(labels, dtype=torch.long), minlength=n_classes)
    return counts.to(torch.float64) / counts.sum()


def combine_properties(
    probs: Sequence[torch.Tensor], train_priors: Sequence[torch.Tensor], prior: torch.Tensor,
) -> torch.Tensor:
    r"""``p(o | s_1..s_K)`` from the K classifiers' outputs (docs/method.md section 3).

    ``p(o | s_1..s_K) ∝ p(o) prod_k p(o | s_k) / p_train^k(o)``: each property's output
    turned into a likelihood ``p(s_k | o) ∝ p(o | s_k) / p_train^k(o)`` (the
    correction of docs/method.md section 4), combined as independent evidence under the
    prior ``p(o)``. With ``p(o) = p_train^k(o)`` for every k this is docs/method.md's rule
    ``prod_k p(o | s_k) / p_train(o)^(K-1)``; since ATOL's properties have different
    class shares, tactgp takes ``p(o)`` = the pooled share of o over all K training
    sets (as :func:`evaluate` does). With K = 1 it is the classifier's own output.

    Args:
        probs: Per property, `M x N` outputs ``p(o | s_k)`` (the same M instances).
        train_priors: Per property, `N` positive class shares ``p_train^k(o)``.
        prior: `N` positive ``p(o)``.

    Returns:
        `M x N` probabilities, rows summing to 1.
    """
    # Sum of logs: a product of K small probabilities can underflow.
    log_p = torch.log(prior).expand_as(probs[0]).clone()
    for p, q in zip(probs, train_priors):
        log_p = log_p + torch.log(p) - torch.log(q)
    return torch.softmax(log_p, dim=-1)


def check_test_set(
    test_set: EvaluationSet, names: Sequence[str], n_objects: int
) -> EvaluationSet:
    """Validate a test set against the learned properties and N; return it as arrays."""
    labels = np.asarray(test_set.labels)
    if labels.ndim != 1 or labels.size == 0 or not np.issubdtype(labels.dtype, np.integer):
        raise InvalidInputError(f"test_set.labels must be M >= 1 object indices, got {labels!r}")
    if labels.min() < 0 or labels.max() >= n_objects:
        raise InvalidInputError(
            f"test_set.labels must be in [0, {n_objects - 1}], got "
            f"{sorted(set(labels.tolist()))}"
        )
    features = {}
    for name in names:
        if name not in test_set.features:
            raise InvalidInputError(
                f"test_set has no features of property {name!r} (has "
                f"{sorted(test_set.features)})"
            )
        X = np.asarray(test_set.features[name], dtype=np.float64)
        if X.ndim == 1:
            X = X[:, None]
        if X.ndim != 2 or X.shape[0] != labels.size or not np.all(np.isfinite(X)):
            raise InvalidInputError(
                f"test_set.features[{name!r}] must be {labels.size} finite rows (one per "
                f"label), got shape {X.shape}"
            )
        features[name] = X
    return EvaluationSet(features, labels)


def score(
    probs: Mapping[str, torch.Tensor], train_labels: Mapping[str, np.ndarray],
    labels: np.ndarray, n_objects: int,
) -> tuple[float, dict[str, float]]:
    """Test accuracy with all properties combined and per property, from the outputs.

    Args:
        probs: Per property name, its classifier's `M x N` outputs on the test set.
        train_labels: Per property name, its training labels (for ``p_train^k``).
        labels: `M` true object indices.
        n_objects: N.

    Returns:
        ``(combined accuracy, {property: accuracy})``; a tie goes to the lower index.
    """
    y = torch.as_tensor(labels)
    per_property = {name: float((p.argmax(-1) == y).to(torch.float64).mean())
                    for name, p in probs.items()}
    pooled = class_shares(np.concatenate([train_labels[n] for n in probs]), n_objects)
    combined = combine_properties(
        list(probs.values()), [class_shares(train_labels[n], n_objects) for n in probs], pooled)
    return float((combined.argmax(-1) == y).to(torch.float64).mean()), per_property


def evaluate(
    classifiers: Mapping[str, Classifier], train_labels: Mapping[str, np.ndarray],
    test_set: EvaluationSet, n_objects: int,
) -> tuple[float, dict[str, float]]:
    """Test accuracy of fitted classifiers, combined and per property (see :func:`score`).

    Args:
        classifiers: Per property name, its fitted classifier.
        train_labels: Per property name, its training labels.
        test_set: A checked :class:`EvaluationSet` with every property of ``classifiers``.
        n_objects: N.
    """
    probs = {name: class_probabilities(clf, test_set.features[name])
             for name, clf in classifiers.items()}
    return score(probs, train_labels, test_set.labels, n_objects)


def _check_settings(
    n_objects: int, n_properties: int, budget: int, retune_every: int,
    entropy_patience: int | None, entropy_tol: float,
) -> None:
    def is_int(v: object) -> bool:
        return isinstance(v, (int, np.integer)) and not isinstance(v, bool)

    if not is_int(n_objects) or n_objects < 2:
        raise ConfigError(f"n_objects must be an integer >= 2 (N classes), got {n_objects!r}")
    start = n_properties * n_objects
    if not is_int(budget) or budget < start:
        raise ConfigError(
            f"budget must be an integer >= the {start} one-shot start samples "
            f"({n_properties} properties x {n_objects} objects; the budget counts them), "
            f"got {budget!r}"
        )
    if not is_int(retune_every) or retune_every < 1:
        raise ConfigError(f"retune_every must be an integer >= 1, got {retune_every!r}")
    if entropy_patience is not None and (not is_int(entropy_patience) or entropy_patience < 1):
        raise ConfigError(
            f"entropy_patience must be None or an integer >= 1, got {entropy_patience!r}"
        )
    if not np.isfinite(entropy_tol) or entropy_tol < 0:
        raise ConfigError(f"entropy_tol must be >= 0 (nats), got {entropy_tol!r}")


def _observe(sample: SampleFn, i: int, name: str, dims: dict[str, int]) -> np.ndarray:
    """Execute property ``name``'s action on object i; check the feature vector."""
    x = np.atleast_1d(np.asarray(sample(i, name), dtype=np.float64))
    if x.ndim != 1 or not np.all(np.isfinite(x)):
        raise InvalidInputError(
            f"sample({i}, {name!r}) must return one finite feature vector, got {x!r}"
        )
    if dims.setdefault(name, x.size) != x.size:
        raise InvalidInputError(
            f"sample({i}, {name!r}) returned {x.size} features, earlier {name} samples "
            f"had {dims[name]}"
        )
    return x


def learn_objects(
    sample: SampleFn,
    n_objects: int,
    classifier: DictConfig | dict | ClassifierFactory,
    acquisition: DictConfig | dict,
    *,
    properties: Sequence[str] = DEFAULT_PROPERTY_NAMES,
    budget: int = 45,
    retune_every: int = 1,
    entropy_patience: int | None = None,
    entropy_tol: float = 0.0,
    test_set: EvaluationSet | None = None,
    observer: Observer | None = None,
) -> LearnResult:
    r"""Learn N objects actively (Algorithm 2).

    Args:
        sample: Executes one action: ``sample(object_index, property)`` -> `d_k`
            features (e.g. a recorded pool's next repetition, or the robot).
        n_objects: N >= 2, the objects (classes) 0..N-1.
        classifier: A ``model/classification`` config node (a ``_partial_`` factory
            called with no arguments, or with the warm start's fixed hyperparameters),
            or such a factory.
        acquisition: An ``acquisition/learning`` config node, called as
            ``factory(state)`` with a :class:`~tactgp.acquisition.LearningState`.
        properties: The K properties learned, in property-index order: names
            (stiffness, texture, com) or actions (press, slide, lift).
        budget: Total samples, the KN start samples included (the paper's 45).
        retune_every: Re-estimate a property's hyperparameters at every r-th refit of
            its classifier; the refits in between keep them fixed (warm start; needs a
            classifier with ``warm_start_params``). 1: always re-estimate.
        entropy_patience: Stop early once the mean pair entropy has not fallen below
            its lowest earlier value by more than ``entropy_tol`` for this many chosen
            samples in a row; ``None`` (default): spend the whole budget.
        entropy_tol: Nats, for ``entropy_patience``.
        test_set: Evaluate after the start and after every chosen sample.
        observer: Called with the result after every record (e.g. to log it).

    Returns:
        The samples, classifiers and per-record entropies and accuracies.

    Raises:
        ConfigError: N < 2, a budget below KN, an unknown property, bad stopping or
            refit options, each naming the value.
        InvalidInputError: ``sample`` returns no finite vector, or a bad test set.
    """
    names = resolve_properties(properties)
    K = len(names)
    _check_settings(n_objects, K, budget, retune_every, entropy_patience, entropy_tol)
    if test_set is not None:
        test_set = check_test_set(test_set, names, n_objects)
    make_classifier = factory(classifier)
    make_acquisition = factory(acquisition)
    result = LearnResult(names, int(n_objects), K * n_objects)
    result.property_accuracy = {name: [] for name in names}
    dims: dict[str, int] = {}

    def add(i: int, k: int) -> None:
        result.samples.append(Sample(i, names[k], _observe(sample, i, names[k], dims)))

    # 1. One-shot start: every action once on every object.
    for i in range(n_objects):
        for k in range(K):
            add(i, k)

    # One classifier per property, and what is read of it: its outputs on its own
    # training samples (the entropies) and on the test set (kept until it is refitted).
    classifiers: list[Classifier] = [None] * K
    train_probs: list[torch.Tensor] = [None] * K
    train_labels: list[torch.Tensor] = [None] * K
    test_probs: dict[str, torch.Tensor] = {}

    def refit(k: int, warm_from: Classifier | None = None) -> None:
        X, y = result.training_set(names[k])
        classifiers[k] = fit_classifier(make_classifier, X, y, n_objects, warm_from)
        train_probs[k] = class_probabilities(classifiers[k], X)
        train_labels[k] = torch.as_tensor(y)
        if test_set is not None:
            test_probs[names[k]] = class_probabilities(classifiers[k],
                                                       test_set.features[names[k]])

    for k in range(K):
        refit(k)
    if retune_every > 1 and not hasattr(classifiers[0], "warm_start_params"):
        raise ConfigError(
            f"retune_every = {retune_every} warm-starts with the fitted hyperparameters "
            f"(warm_start_params), which {type(classifiers[0]).__name__} does not have; "
            f"use retune_every = 1 or OneVsAllGPC"
        )
    # tuned[k]: property k's last fit that estimated the hyperparameters, the warm
    # start of its refits until the next re-estimate; refits[k] counts its refits.
    tuned, refits = list(classifiers), [0] * K

    def state() -> LearningState:
        return LearningState(n_objects, K, train_probs, train_labels,
                             step=len(result.samples), property_names=names)

    def record() -> None:
        result.classifiers = dict(zip(names, classifiers))
        result.n_samples.append(len(result.samples))
        result.pair_entropy.append(pair_entropy(state()).numpy())
        if test_set is not None:
            combined, per_property = score(
                test_probs, {n: y.numpy() for n, y in zip(names, train_labels)},
                test_set.labels, n_objects)
            result.accuracy.append(combined)
            for name, acc in per_property.items():
                result.property_accuracy[name].append(acc)
        if observer is not None:
            observer(result)

    record()
    lowest, since_lowest = result.mean_entropy[-1], 0

    # 2. Select a pair, execute, add the sample, refit that property's classifier.
    while len(result.samples) < budget:
        s = state()
        acqf = make_acquisition(s)
        i, k = (int(v) for v in s.choices()[select_discrete(acqf)].long().tolist())
        try:
            add(i, k)
        except ActionFailedError as exc:
            result.stopped_by, result.failure = "action_failed", str(exc)
            break
        refits[k] += 1
        retune = refits[k] % retune_every == 0
        refit(k, warm_from=None if retune else tuned[k])
        if retune:
            tuned[k] = classifiers[k]
        record()

        # Optional early stop: no new lowest mean entropy for entropy_patience samples.
        if result.mean_entropy[-1] < lowest - entropy_tol:
            lowest, since_lowest = result.mean_entropy[-1], 0
        else:
            since_lowest += 1
        if entropy_patience is not None and since_lowest >= entropy_patience:
            result.stopped_by = "entropy"
            break
    return result
