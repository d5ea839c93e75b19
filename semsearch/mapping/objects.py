"""Object-level semantic SLAM: object position beliefs, data association and the object map.

Qian, Fu, Xiao, Section "Semantic SLAM". Each map object holds a Gaussian belief over its
position in the world frame, N(mu, Sigma), and a class distribution p(c). A range-bearing
detection z = h(m, x) + delta, delta ~ N(0, Sigma_delta), from a robot whose pose belief is
N(mu_p, Sigma_p) updates both (:func:`update_object_position` and
:meth:`~semsearch.mapping.detector.DirichletDetectorModel.update`), with

    h(m, x) = ( |m - x_xy| , atan2(m_y - y, m_x - x) - yaw ),

x, y [m] in the world frame and yaw counter-clockwise from +x [rad]. The detections of one
frame are associated with the map objects jointly (:func:`associate`) with two gates: a
detection inside the (narrow) validation gate of an object is fused into it, one outside the
(wide) new-object gate of every class-compatible object starts a new object
(:func:`init_object_position`), and one in between is discarded as ambiguous. After each
frame, :class:`ObjectMap` merges objects that have become statistically indistinguishable.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._geometry import wrap_angles
from semsearch._lazy import lazy_module
from semsearch._validation import (
    _short,
    as_float_array,
    check_covariance,
    check_finite_scalar,
    check_probability,
    readonly,
)
from semsearch.mapping.detector import DirichletDetectorModel
from semsearch.types import Detection

if TYPE_CHECKING:
    from scipy import optimize, special
else:  # scipy.stats alone took a second to import; the package needs one quantile of it
    optimize = lazy_module("scipy.optimize")
    special = lazy_module("scipy.special")

__all__ = [
    "DEFAULT_GATE_PROBABILITY",
    "DEFAULT_MIN_CLASS_OVERLAP",
    "DEFAULT_NEW_OBJECT_GATE_PROBABILITY",
    "MIN_RANGE",
    "MapObject",
    "ObjectMap",
    "ObjectMapUpdate",
    "associate",
    "init_object_position",
    "update_object_position",
]

MIN_RANGE: float = 1e-3
"""Smallest measured or predicted range accepted [m]; below it the bearing is undefined."""

DEFAULT_GATE_PROBABILITY: float = 0.99
"""Probability mass of the chi-square (2 dof) validation gate of data association."""

DEFAULT_NEW_OBJECT_GATE_PROBABILITY: float = 0.99999
"""Probability mass of the chi-square (2 dof) gate outside which a detection starts a new object."""

DEFAULT_MIN_CLASS_OVERLAP: float = 1e-3
"""Smallest class overlap sum_c q(c) p(c) for a detection to match an object (see associate)."""

_F = NDArray[np.float64]

_NEW = -1
"""associate's code for "starts a new object"."""

_DISCARDED = -2
"""associate's code for "ambiguous: discarded"."""


# --------------------------------------------------------------------------- kernels (numpy)


def _predict(mean: _F, pose_mean: _F) -> tuple[_F, _F, _F]:
    """Predicted measurement h(m, x) and the Jacobians K1 = dh/dm (2, 2), K2 = dh/dx (2, 3)."""
    dx = mean[0] - pose_mean[0]
    dy = mean[1] - pose_mean[1]
    q = dx * dx + dy * dy
    r = math.sqrt(q)
    pred = np.array([r, math.atan2(dy, dx) - pose_mean[2]])
    k1 = np.array([[dx / r, dy / r], [-dy / q, dx / q]])
    k2 = np.array([[-dx / r, -dy / r, 0.0], [dy / q, -dx / q, -1.0]])
    return pred, k1, k2


def _update(mean: _F, cov: _F, pose_mean: _F, pose_cov: _F, z: _F, meas_cov: _F) -> tuple[_F, _F]:
    """EKF update with the pose uncertainty folded into the measurement noise (no checks)."""
    pred, k1, k2 = _predict(mean, pose_mean)
    noise = meas_cov + k2 @ pose_cov @ k2.T  # Sd + K2 Sp K2'
    s = k1 @ cov @ k1.T + noise
    s = 0.5 * (s + s.T)
    dz = z - pred
    dz[1] = wrap_angles(dz[1])
    gain = np.linalg.solve(s, k1 @ cov).T  # Sigma K1' S^-1 (S and Sigma symmetric)
    new_mean = mean + gain @ dz
    a = np.eye(2) - gain @ k1
    new_cov = a @ cov @ a.T + gain @ noise @ gain.T  # Joseph form: PD by construction
    return new_mean, 0.5 * (new_cov + new_cov.T)


def _init(pose_mean: _F, pose_cov: _F, z: _F, meas_cov: _F) -> tuple[_F, _F]:
    """Inverse of h at one detection and its linearised covariance (no checks)."""
    r, b = z
    phi = pose_mean[2] + b
    c, s = math.cos(phi), math.sin(phi)
    mean = np.array([pose_mean[0] + r * c, pose_mean[1] + r * s])
    j_z = np.array([[c, -r * s], [s, r * c]])
    j_x = np.array([[1.0, 0.0, -r * s], [0.0, 1.0, r * c]])
    cov = j_z @ meas_cov @ j_z.T + j_x @ pose_cov @ j_x.T
    return mean, 0.5 * (cov + cov.T)


def _fuse(mean_a: _F, cov_a: _F, mean_b: _F, cov_b: _F) -> tuple[_F, _F]:
    """Product of two Gaussians N(mean_a, cov_a) N(mean_b, cov_b), renormalised (no checks).

    cov = (cov_a^-1 + cov_b^-1)^-1 = cov_a (cov_a + cov_b)^-1 cov_b and
    mean = mean_a + cov_a (cov_a + cov_b)^-1 (mean_b - mean_a): no inverse of either input.
    """
    gain = np.linalg.solve(cov_a + cov_b, cov_a).T  # cov_a (cov_a + cov_b)^-1
    mean = mean_a + gain @ (mean_b - mean_a)
    cov = gain @ cov_b
    return mean, 0.5 * (cov + cov.T)


def _fuse_class_probs(p_a: _F, p_b: _F) -> _F:
    """Normalised p_a p_b / uniform (= normalised p_a p_b), in log space (no checks).

    Needs overlapping supports, sum_c p_a(c) p_b(c) > 0 (the merge test requires it).
    """
    with np.errstate(divide="ignore"):
        log_p = np.log(p_a) + np.log(p_b)
    p = np.exp(log_p - np.max(log_p))
    out: _F = p / p.sum()
    return out


# --------------------------------------------------------------------------- validation


def _check_int(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int, got {_short(value)} ({type(value).__name__})")
    if int(value) < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {int(value)!r}")
    return int(value)


def _check_pose(pose_mean: Any, pose_cov: Any) -> tuple[_F, _F]:
    return (
        as_float_array("pose_mean", pose_mean, (3,)),
        check_covariance("pose_cov", pose_cov, 3, allow_singular=True),
    )


def _check_z(z: Any) -> _F:
    zz = as_float_array("z", z, (2,))
    if zz[0] < MIN_RANGE:
        raise ValueError(f"z[0] (range) must be >= MIN_RANGE = {MIN_RANGE} [m], got {float(zz[0])!r}")
    return zz.copy()


def _check_separation(mean: _F, pose_mean: _F) -> None:
    dist = float(np.hypot(mean[0] - pose_mean[0], mean[1] - pose_mean[1]))
    if dist < MIN_RANGE:
        raise ValueError(
            f"mean must be >= MIN_RANGE = {MIN_RANGE} [m] from the robot at pose_mean[:2] = "
            f"{pose_mean[:2].tolist()} (bearing undefined), got mean {mean.tolist()} at "
            f"distance {dist!r}"
        )


# --------------------------------------------------------------------------- public functions


def update_object_position(
    mean: ArrayLike,
    cov: ArrayLike,
    pose_mean: ArrayLike,
    pose_cov: ArrayLike,
    z: ArrayLike,
    meas_cov: ArrayLike,
) -> tuple[_F, _F]:
    """Update an object's position belief with one range-bearing detection.

    Parameters
    ----------
    mean : (2,) array_like
        Prior mean mu_{t-1} of the object position, world frame [m].
    cov : (2, 2) array_like
        Prior covariance Sigma_{t-1} [m^2], symmetric positive definite.
    pose_mean : (3,) array_like
        Robot pose mean (x [m], y [m], yaw [rad]).
    pose_cov : (3, 3) array_like
        Robot pose covariance Sigma_p, symmetric positive semi-definite (it may be
        singular, e.g. zero yaw variance).
    z : (2,) array_like
        Measurement (range [m], bearing [rad]); range >= :data:`MIN_RANGE`.
    meas_cov : (2, 2) array_like
        Measurement noise covariance Sigma_delta [m^2, rad^2], positive definite.

    Returns
    -------
    mean : (2,) ndarray of float64
        Posterior mean mu_t [m].
    cov : (2, 2) ndarray of float64
        Posterior covariance Sigma_t [m^2], symmetric positive definite, never larger
        than the prior in any direction.

    Raises
    ------
    ValueError
        On bad shapes, non-finite values, covariances that are not (semi-)definite, a
        range below :data:`MIN_RANGE` or a prior mean within :data:`MIN_RANGE` of the
        robot.

    Notes
    -----
    Qian, Fu, Xiao, eq. "filter" and the closed form after it. By the Woodbury identity
    the printed form equals an EKF update with the pose uncertainty folded into the
    measurement noise, S = Sigma_delta + K2 Sigma_p K2' + K1 Sigma K1', which needs no
    inverse of Sigma_p. It is computed as gain = Sigma K1' S^-1 (a linear solve),
    mu_t = mu_{t-1} + gain dz with the bearing residual of dz = z - h(mu_{t-1}, mu_p)
    wrapped to (-pi, pi], and the Joseph form
    Sigma_t = (I - gain K1) Sigma (I - gain K1)' + gain (Sigma_delta + K2 Sigma_p K2') gain',
    symmetrised, which stays positive definite in floating point.

    Examples
    --------
    >>> mean, cov = update_object_position([2.0, 0.0], np.diag([0.01, 0.01]),
    ...                                    [0.0, 0.0, 0.0], np.zeros((3, 3)),
    ...                                    [2.1, 0.0], np.diag([0.01, 0.0025]))
    >>> mean.round(6).tolist(), np.diag(cov).round(6).tolist()
    ([2.05, 0.0], [0.005, 0.005])
    """
    mu = as_float_array("mean", mean, (2,))
    sigma = check_covariance("cov", cov, 2, allow_singular=False)
    pm, pc = _check_pose(pose_mean, pose_cov)
    zz = _check_z(z)
    sd = check_covariance("meas_cov", meas_cov, 2, allow_singular=False)
    _check_separation(mu, pm)
    return _update(mu, sigma, pm, pc, zz, sd)


def init_object_position(
    pose_mean: ArrayLike, pose_cov: ArrayLike, z: ArrayLike, meas_cov: ArrayLike
) -> tuple[_F, _F]:
    """Position belief of a new object from its first range-bearing detection.

    Parameters
    ----------
    pose_mean : (3,) array_like
        Robot pose mean (x [m], y [m], yaw [rad]).
    pose_cov : (3, 3) array_like
        Robot pose covariance [m^2, rad^2], positive semi-definite (may be singular).
    z : (2,) array_like
        Measurement (range [m], bearing [rad]); range >= :data:`MIN_RANGE`.
    meas_cov : (2, 2) array_like
        Measurement noise covariance [m^2, rad^2], positive definite.

    Returns
    -------
    mean : (2,) ndarray of float64
        g(x, z) = x_xy + range (cos(yaw + bearing), sin(yaw + bearing)) [m].
    cov : (2, 2) ndarray of float64
        J_z Sigma_delta J_z' + J_x Sigma_p J_x' [m^2] (J_z, J_x the Jacobians of g),
        symmetric positive definite.

    Raises
    ------
    ValueError
        On bad shapes, non-finite values, bad covariances or a range below
        :data:`MIN_RANGE`.

    Notes
    -----
    METHOD.md section 2: the paper does not say how an object is initialised; this
    inverts h at the first detection and propagates both uncertainties linearly.

    Examples
    --------
    >>> mean, cov = init_object_position([0.0, 0.0, np.pi / 2], np.zeros((3, 3)),
    ...                                  [2.0, 0.0], np.diag([0.01, 0.0025]))
    >>> mean.round(6).tolist(), np.diag(cov).round(6).tolist()
    ([0.0, 2.0], [0.01, 0.01])
    """
    pm, pc = _check_pose(pose_mean, pose_cov)
    zz = _check_z(z)
    sd = check_covariance("meas_cov", meas_cov, 2, allow_singular=False)
    return _init(pm, pc, zz, sd)


def _class_update(
    model: DirichletDetectorModel, prior: _F, confidences: _F, loglik: _F | None = None
) -> _F:
    """``model.update(prior, confidences)`` for a belief the map made and a Detection's
    confidences (both checked already): the unchecked path unless a subclass overrides update.
    ``loglik``: the detection's :func:`_frame_logliks` entry, if the frame computed it."""
    if loglik is not None:
        return model._posterior(prior, loglik)
    if type(model).update is DirichletDetectorModel.update:
        return model._update_unchecked(prior, confidences)
    return model.update(prior, confidences)


def _frame_logliks(model: DirichletDetectorModel, dets: Sequence[Detection]) -> list[_F | None]:
    """log p(L | c) of each detection of a frame, computed once for association and update;
    None entries (the model's own ``update`` then runs) for a subclass that overrides it."""
    if type(model).update is not DirichletDetectorModel.update:
        return [None] * len(dets)
    return [model._log_likelihood_unchecked(det.confidences) for det in dets]


# --------------------------------------------------------------------------- data types


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class MapObject:
    """One object of the object map: <mu, Sigma, p, r> of the paper, plus bookkeeping.

    Parameters
    ----------
    id : int
        Identifier, >= 0, unique within an :class:`ObjectMap`.
    mean : (2,) array_like
        Position mean in the world frame [m].
    cov : (2, 2) array_like
        Position covariance [m^2], symmetric positive definite.
    class_probs : (C,) array_like
        Class distribution over the map's vocabulary, >= 0 and summing to one (within
        1e-6; stored renormalised).
    room_id : int
        Room of the object, 0 = no room yet.
    n_observations : int
        Number of detections fused into the object, >= 0.
    last_seen : float
        Time of the last detection [s].
    existence : float
        Probability that the object exists, in [0, 1] (default 1): the belief of the
        existence filter (:mod:`semsearch.mapping.existence`); an object map without one
        takes every object for real.

    Notes
    -----
    Arrays are stored as read-only copies. Two MapObjects compare equal when all fields
    are equal. Qian, Fu, Xiao, Section "Map Fusion".

    Examples
    --------
    >>> o = MapObject(id=3, mean=[1.0, 2.0], cov=np.eye(2) * 0.01, class_probs=[0.2, 0.8])
    >>> o.most_likely_class, o.room_id
    (1, 0)
    >>> MapObject.from_dict(o.to_dict()) == o
    True
    """

    id: int
    mean: _F
    cov: _F
    class_probs: _F
    room_id: int = 0
    n_observations: int = 1
    last_seen: float = 0.0
    existence: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "id", _check_int("id", self.id, 0))
        mean = as_float_array("mean", self.mean, (2,))
        cov = check_covariance("cov", self.cov, 2, allow_singular=False)
        probs = as_float_array("class_probs", self.class_probs, (None,))
        if probs.size == 0:
            raise ValueError("class_probs must not be empty, got shape (0,)")
        if np.any(probs < 0.0) or abs(float(probs.sum()) - 1.0) > 1e-6:
            raise ValueError(f"class_probs must be >= 0 and sum to 1, got {_short(probs.tolist())}")
        object.__setattr__(self, "mean", readonly(mean.copy()))
        object.__setattr__(self, "cov", readonly(cov))
        # Renormalise only what is off by more than rounding, so that a save/load round
        # trip (which hands back the stored values) is exact.
        total = float(probs.sum())
        if abs(total - 1.0) > 1e-12:
            probs = probs / total
        object.__setattr__(self, "class_probs", readonly(probs.copy()))
        object.__setattr__(self, "room_id", _check_int("room_id", self.room_id, 0))
        object.__setattr__(
            self, "n_observations", _check_int("n_observations", self.n_observations, 0)
        )
        object.__setattr__(self, "last_seen", check_finite_scalar("last_seen", self.last_seen))
        object.__setattr__(self, "existence", check_probability("existence", self.existence))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MapObject):
            return NotImplemented
        return (
            self.id == other.id
            and self.room_id == other.room_id
            and self.n_observations == other.n_observations
            and self.last_seen == other.last_seen
            and self.existence == other.existence
            and np.array_equal(self.mean, other.mean)
            and np.array_equal(self.cov, other.cov)
            and np.array_equal(self.class_probs, other.class_probs)
        )

    __hash__ = None  # type: ignore[assignment]

    @property
    def most_likely_class(self) -> int:
        """Index of the most probable class."""
        return int(np.argmax(self.class_probs))

    def with_room(self, room_id: int) -> MapObject:
        """A copy with ``room_id`` replaced (0 = no room); ``self`` when it is already so."""
        room_id = _check_int("room_id", room_id, 0)
        if room_id == self.room_id:
            return self
        # The other fields are valid and read-only already: copy, do not re-validate
        # (the agent re-rooms every object on every frame).
        out = object.__new__(MapObject)
        for name in MapObject.__slots__:
            object.__setattr__(out, name, room_id if name == "room_id" else getattr(self, name))
        return out

    def with_existence(self, existence: float) -> MapObject:
        """A copy with ``existence`` replaced (a probability, checked by the caller)."""
        if existence == self.existence:
            return self
        out = object.__new__(MapObject)
        for name in MapObject.__slots__:
            object.__setattr__(out, name, float(existence) if name == "existence" else getattr(self, name))
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types: ints, floats and nested lists."""
        return {
            "id": self.id,
            "mean": self.mean.tolist(),
            "cov": self.cov.tolist(),
            "class_probs": self.class_probs.tolist(),
            "room_id": self.room_id,
            "n_observations": self.n_observations,
            "last_seen": self.last_seen,
            "existence": self.existence,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> MapObject:
        """Inverse of :meth:`to_dict`; ``room_id``, ``n_observations``, ``last_seen``,
        ``existence`` optional.

        Raises
        ------
        ValueError
            If a required key is missing or an unknown key is present.
        """
        if not isinstance(data, Mapping):
            raise TypeError(f"data must be a mapping, got {_short(data)}")
        required = {"id", "mean", "cov", "class_probs"}
        known = required | {"room_id", "n_observations", "last_seen", "existence"}
        missing = sorted(required - set(data))
        if missing:
            raise ValueError(f"data is missing key(s) {missing}, got keys {sorted(data)}")
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(
                f"data has unknown key(s) {unknown}, expected a subset of {sorted(known)}"
            )
        return cls(**{str(k): v for k, v in data.items()})


def _trusted_object(
    *, id: int, mean: _F, cov: _F, class_probs: _F, room_id: int = 0,
    n_observations: int = 1, last_seen: float = 0.0, existence: float = 1.0,
) -> MapObject:
    """A :class:`MapObject` from values the map computed itself (the validation was done
    at the boundary: detections, poses): what ``__post_init__`` stores, without its checks.

    The stored values are the same bit for bit: the mean copied, the covariance
    symmetrised as ``check_covariance`` does, the class probabilities renormalised only
    when off by more than 1e-12.
    """
    out = object.__new__(MapObject)
    m = np.asarray(mean, dtype=np.float64)
    c = np.asarray(cov, dtype=np.float64)
    probs = np.asarray(class_probs, dtype=np.float64)
    total = float(probs.sum())
    if abs(total - 1.0) > 1e-12:
        probs = probs / total
    object.__setattr__(out, "id", int(id))
    object.__setattr__(out, "mean", readonly(m.copy()))
    object.__setattr__(out, "cov", readonly(0.5 * (c + c.T)))
    object.__setattr__(out, "class_probs", readonly(probs.copy()))
    object.__setattr__(out, "room_id", int(room_id))
    object.__setattr__(out, "n_observations", int(n_observations))
    object.__setattr__(out, "last_seen", float(last_seen))
    object.__setattr__(out, "existence", float(existence))
    return out


@dataclass(frozen=True, slots=True, kw_only=True)
class ObjectMapUpdate:
    """What one frame did to an :class:`ObjectMap`.

    Parameters
    ----------
    created : tuple of int
        Ids of the objects created by this frame, in detection order.
    updated : tuple of int
        Ids of the existing objects updated by this frame, in detection order.
    assignment : tuple of int
        ``assignment[i]`` is the id of the object detection i was fused into (created or
        updated), or -1 if detection i was discarded as ambiguous (see :func:`associate`);
        one entry per detection.
    discarded : tuple of int
        Indices (into the frame's detections, increasing) of the detections discarded as
        ambiguous: inside the new-object gate of some class-compatible object but
        assigned to none.
    merged : tuple of (int, int)
        ``(kept, removed)`` per merge of two objects after the association, in the order
        they were done; ``removed`` is no longer in the map and its belief is fused into
        ``kept`` (the lower id).

    Notes
    -----
    All ids in ``created``, ``updated`` and ``assignment`` are those after the merges, so
    each is in the map when :meth:`ObjectMap.update` returns: an updated object merged
    into an older one is reported under the older (kept) id.

    Examples
    --------
    >>> res = ObjectMapUpdate(created=(4,), updated=(1,), assignment=(1, -1, 4), discarded=(1,))
    >>> dict(enumerate(res.assignment)), res.merged
    ({0: 1, 1: -1, 2: 4}, ())
    """

    created: tuple[int, ...]
    updated: tuple[int, ...]
    assignment: tuple[int, ...]
    discarded: tuple[int, ...] = ()
    merged: tuple[tuple[int, int], ...] = ()


# --------------------------------------------------------------------------- association


def _check_detections(detections: Any, n_classes: int) -> list[Detection]:
    if isinstance(detections, (Detection, str, bytes)) or not isinstance(detections, Iterable):
        raise TypeError(f"detections must be a sequence of Detection, got {_short(detections)}")
    out = []
    for i, d in enumerate(list(detections)):
        if not isinstance(d, Detection):
            raise TypeError(f"detections[{i}] must be a Detection, got {_short(d)}")
        if not (math.isfinite(d.range) and math.isfinite(d.bearing)):
            raise ValueError(
                f"detections[{i}] must be finite, got range={d.range!r}, bearing={d.bearing!r}"
            )
        if d.range < MIN_RANGE:
            raise ValueError(
                f"detections[{i}].range must be >= MIN_RANGE = {MIN_RANGE} [m], got {d.range!r}"
            )
        if d.confidences.shape != (n_classes,):
            raise ValueError(
                f"detections[{i}].confidences must have length {n_classes} (the map's "
                f"vocabulary), got length {d.confidences.shape[0]}"
            )
        # Finite confidences and meas_cov: checked once, by Detection itself (read-only).
        out.append(d)
    return out


def _gate_probabilities(
    gate_probability: float, new_object_gate_probability: float | None
) -> tuple[float, float]:
    """Validated (gate_probability, new_object_gate_probability); None = the default, raised
    to gate_probability if that is wider."""
    p = check_probability("gate_probability", gate_probability, open_low=True, open_high=True)
    if new_object_gate_probability is None:
        return p, max(p, DEFAULT_NEW_OBJECT_GATE_PROBABILITY)
    q = check_probability("new_object_gate_probability", new_object_gate_probability,
                          open_low=True, open_high=True)
    if q < p:
        raise ValueError(
            f"new_object_gate_probability must be >= gate_probability, got "
            f"new_object_gate_probability={q!r} < gate_probability={p!r}"
        )
    return p, q


def _chi2_2dof(probability: float) -> float:
    """chi2.ppf(probability, df=2) = -2 log(1 - probability), for probability in [0, 1].

    Computed as scipy.stats.chi2 does (``2 * gammaincinv(df / 2, p)``, so bit for bit
    the same) without importing scipy.stats.
    """
    return float(2.0 * special.gammaincinv(1.0, probability))


def _associate(
    dets: Sequence[Detection],
    objects: Sequence[MapObject],
    pose_mean: _F,
    pose_cov: _F,
    model: DirichletDetectorModel,
    gate: float,
    new_gate: float,
    min_class_overlap: float,
    logliks: Sequence[_F | None] | None = None,
) -> NDArray[np.intp]:
    """Object index per detection (_NEW = -1, _DISCARDED = -2), validated inputs;
    ``logliks`` as :func:`_frame_logliks` gives them (computed here if None)."""
    n_det, n_obj = len(dets), len(objects)
    out = np.full(n_det, _NEW, dtype=np.intp)
    if n_det == 0 or n_obj == 0:
        return out
    means = np.array([o.mean for o in objects])
    covs = np.array([o.cov for o in objects])
    probs = np.array([o.class_probs for o in objects])
    d = means - pose_mean[:2]
    q = np.einsum("oi,oi->o", d, d)
    valid = q >= MIN_RANGE**2
    q = np.where(valid, q, 1.0)
    r = np.sqrt(q)
    dx, dy = d[:, 0], d[:, 1]
    k1 = np.stack([np.stack([dx / r, dy / r], -1), np.stack([-dy / q, dx / q], -1)], -2)
    zero = np.zeros(n_obj)
    k2 = np.stack(
        [np.stack([-dx / r, -dy / r, zero], -1), np.stack([dy / q, -dx / q, zero - 1.0], -1)], -2
    )
    s0 = k1 @ covs @ np.swapaxes(k1, -1, -2) + k2 @ pose_cov @ np.swapaxes(k2, -1, -2)
    pred = np.stack([r, np.arctan2(dy, dx) - pose_mean[2]], -1)  # (O, 2)
    z = np.array([[det.range, det.bearing] for det in dets])  # (D, 2)
    sd = np.array([det.meas_cov for det in dets])  # (D, 2, 2)
    s = s0[None] + sd[:, None]  # (D, O, 2, 2)
    dz = z[:, None, :] - pred[None]  # (D, O, 2)
    dz[..., 1] = wrap_angles(dz[..., 1])
    a, b, c = s[..., 0, 0], 0.5 * (s[..., 0, 1] + s[..., 1, 0]), s[..., 1, 1]
    det_s = a * c - b * b
    d2 = (c * dz[..., 0] ** 2 - 2.0 * b * dz[..., 0] * dz[..., 1] + a * dz[..., 1] ** 2) / det_s
    uniform = np.full(model.n_classes, 1.0 / model.n_classes)
    if logliks is None:
        logliks = _frame_logliks(model, dets)
    q_det = np.array([_class_update(model, uniform, det.confidences, ll)
                      for det, ll in zip(dets, logliks)])  # (D, C)
    overlap = q_det @ probs.T  # (D, O)
    compatible = valid[None] & (det_s > 0.0) & (overlap >= min_class_overlap)
    feasible = compatible & (d2 <= gate)
    if np.any(feasible):
        # -2 log-likelihood of the pair up to per-detection constants: the spatial term d2
        # plus the class term -2 log(overlap) (overlap <= 1, so both are >= 0).
        floor = max(min_class_overlap, 1e-300)
        class_cost = -2.0 * np.log(np.where(feasible, np.maximum(overlap, floor), 1.0))
        worst = gate - 2.0 * math.log(floor)
        big = worst * (min(n_det, n_obj) + 1) + 1.0
        cost = np.where(feasible, d2 + class_cost, big)
        rows, cols = optimize.linear_sum_assignment(cost)
        keep = feasible[rows, cols]
        out[rows[keep]] = cols[keep]
    ambiguous = (out == _NEW) & np.any(compatible & (d2 <= new_gate), axis=1)
    out[ambiguous] = _DISCARDED
    return out


def associate(
    detections: Sequence[Detection],
    objects: Sequence[MapObject],
    pose_mean: ArrayLike,
    pose_cov: ArrayLike,
    *,
    detector_model: DirichletDetectorModel,
    gate_probability: float = DEFAULT_GATE_PROBABILITY,
    min_class_overlap: float = DEFAULT_MIN_CLASS_OVERLAP,
    new_object_gate_probability: float | None = None,
) -> NDArray[np.intp]:
    """Assign the detections of one frame to map objects jointly, with two gates.

    Parameters
    ----------
    detections : sequence of Detection
        The frame's detections (range >= :data:`MIN_RANGE`, confidences of length C).
    objects : sequence of MapObject
        Candidate objects, with class_probs of length C.
    pose_mean : (3,) array_like
        Robot pose mean (x [m], y [m], yaw [rad]).
    pose_cov : (3, 3) array_like
        Robot pose covariance, positive semi-definite.
    detector_model : DirichletDetectorModel
        Detector model over the same C classes.
    gate_probability : float
        Probability mass of the chi-square (2 dof) validation gate, in (0, 1): a detection
        can be assigned to an object only inside it.
    min_class_overlap : float
        Smallest class overlap for a pair to be compatible, in [0, 1]; 0 disables the
        class gate.
    new_object_gate_probability : float, optional
        Probability mass of the wider chi-square (2 dof) new-object gate, in (0, 1) and
        >= ``gate_probability``: an unassigned detection starts a new object only outside
        it for every compatible object. Default
        :data:`DEFAULT_NEW_OBJECT_GATE_PROBABILITY` (0.99999), or ``gate_probability`` if
        that is larger; equal to ``gate_probability`` empties the ambiguous zone between
        the gates (the single-gate association, except that a detection that lost its
        object to another detection of the frame is still discarded).

    Returns
    -------
    (D,) ndarray of intp
        Per detection: the index into ``objects`` of the object it is assigned to, -1 if
        it starts a new object, -2 if it is discarded as ambiguous.

    Raises
    ------
    ValueError
        On bad detections, objects or pose, a probability outside its range, or
        ``new_object_gate_probability < gate_probability``.

    Notes
    -----
    A pair (detection i, object j) is feasible when

    * its squared Mahalanobis distance d2 = dz' S^-1 dz of the predicted measurement,
      with S = K1 Sigma_j K1' + K2 Sigma_p K2' + Sigma_delta,i (object, pose and
      measurement uncertainty; bearing residual wrapped), is at most the chi-square
      quantile of 2 dof at ``gate_probability`` (9.21 for 0.99);
    * the class overlap sum_c q_i(c) p_j(c) is at least ``min_class_overlap``, where q_i
      is the detector model's posterior from a uniform prior and detection i alone, and
      p_j the object's class distribution: the probability that both name the same class
      if they were independent (C times it is the likelihood ratio of "detection i comes
      from object j" against "from an object of uniformly unknown class"). With the
      authors' nearly uninformative detector model q_i is near uniform and the class gate
      never triggers; with a sharp one it keeps confidently different classes apart;
    * the object is at least :data:`MIN_RANGE` from the robot.

    Both gates reject some true detections: the spatial gate a fraction
    1 - ``gate_probability`` of them (discarded, or duplicates beyond the new-object gate;
    see below), the class gate those whose single-detection posterior gives the object's
    (certain) class less than ``min_class_overlap`` (duplicates, which :class:`ObjectMap`
    may merge back later). The default 1e-3 is deliberately small: a hard class threshold
    is fragile once an object's class belief is nearly certain (for a detector with
    alphas = 1 + 4 I over 3 classes, overlap 0.05 would reject about 0.6 % of true
    detections, 1e-3 about 0.02 %).

    The feasible pairs are then assigned jointly by ``scipy.optimize.linear_sum_assignment``
    on costs d2 - 2 log(sum_c q_i(c) p_j(c)), the pair's -2 log-likelihood up to
    per-detection constants (position and class), infeasible pairs priced so high that the
    solution has the most feasible pairs possible and, among those, the least total cost.
    The class term matters in clutter: five small objects on one side table lie inside
    each other's gates, and d2 alone hands a detection to whichever object is nearest,
    mixing their class evidence until one of them wears a class none of them has.
    METHOD.md section 2 (the paper defers association to the authors' earlier work).

    An unassigned detection starts a new object (-1) only if, for every object it is
    class-compatible with, d2 exceeds the chi-square quantile at
    ``new_object_gate_probability`` (23.03 for 0.99999); otherwise it is ambiguous (-2)
    and should be discarded: neither fused (it failed the validation gate, or lost its
    object to another detection of the frame) nor allowed to start an object (it is most
    likely a tail draw or a second detection of a mapped object). This is the usual
    two-threshold track-initiation rule of tracking. With one gate, every true detection
    beyond it starts a duplicate: a fraction 1 - ``gate_probability`` = 1 % per detection,
    so 1 - 0.99^300 = 95 % of objects seen 300 times get at least one duplicate. With the
    second gate the rate is 1 - ``new_object_gate_probability`` = 1e-5 per detection (0.3 %
    of such objects), and about 1 % of true detections are discarded instead (they carry
    little information: under the model they are 3 to 4.8 standard deviations off). The
    price: a genuinely new object within sqrt(23.03) = 4.8 (instead of sqrt(9.21) = 3.0)
    standard deviations of the innovation of a compatible mapped object is not created
    until the mapped object's covariance shrinks or the robot views the pair from where
    they separate. The class gate's duplicates (above) are not affected: a detection that
    is class-incompatible with its object starts a new object wherever it lies.

    Examples
    --------
    >>> model = DirichletDetectorModel.symmetric(2)
    >>> objs = [MapObject(id=0, mean=[2.0, 0.0], cov=np.eye(2) * 0.01, class_probs=[0.5, 0.5])]
    >>> near = Detection(range=2.05, bearing=0.0, meas_cov=np.diag([0.01, 0.001]),
    ...                  confidences=[0.5, 0.5])
    >>> far = Detection(range=5.0, bearing=1.0, meas_cov=np.diag([0.01, 0.001]),
    ...                 confidences=[0.5, 0.5])
    >>> associate([far, near], objs, [0, 0, 0], np.zeros((3, 3)), detector_model=model).tolist()
    [-1, 0]

    A detection 4 standard deviations off (d2 = 16: outside the 0.99 gate, inside the
    0.99999 one) is discarded; with a single gate it would start a new object:

    >>> off = Detection(range=2.0 + 4 * np.sqrt(0.02), bearing=0.0,
    ...                 meas_cov=np.diag([0.01, 0.001]), confidences=[0.5, 0.5])
    >>> associate([off], objs, [0, 0, 0], np.zeros((3, 3)), detector_model=model).tolist()
    [-2]
    >>> associate([off], objs, [0, 0, 0], np.zeros((3, 3)), detector_model=model,
    ...           new_object_gate_probability=0.99).tolist()
    [-1]
    """
    if not isinstance(detector_model, DirichletDetectorModel):
        raise TypeError(
            f"detector_model must be a DirichletDetectorModel, got {_short(detector_model)}"
        )
    n_cls = detector_model.n_classes
    dets = _check_detections(detections, n_cls)
    objs = list(objects)
    for j, o in enumerate(objs):
        if not isinstance(o, MapObject):
            raise TypeError(f"objects[{j}] must be a MapObject, got {_short(o)}")
        if o.class_probs.shape != (n_cls,):
            raise ValueError(
                f"objects[{j}].class_probs must have length {n_cls}, got {o.class_probs.shape[0]}"
            )
    pm, pc = _check_pose(pose_mean, pose_cov)
    overlap = check_probability("min_class_overlap", min_class_overlap)
    p, q = _gate_probabilities(gate_probability, new_object_gate_probability)
    return _associate(dets, objs, pm, pc, detector_model, _chi2_2dof(p), _chi2_2dof(q), overlap)


# --------------------------------------------------------------------------- the object map


class ObjectMap:
    """The object map O_t: map objects, their class vocabulary and the detector model.

    It takes one frame of detections at a time (:meth:`update`): associates them with
    the objects (:func:`associate`), updates the matched objects' position
    (:func:`update_object_position`) and class beliefs, starts new objects for the
    detections outside the new-object gate of every compatible object
    (:func:`init_object_position`, class belief = detector update of a uniform prior),
    discards the ambiguous rest, and then merges objects that have become statistically
    indistinguishable (see :meth:`update`). Object ids count up from 0 and are never
    reused.

    Parameters
    ----------
    classes : sequence of str
        Class-name vocabulary (unique, non-empty names); C = len(classes).
    detector_model : DirichletDetectorModel, optional
        Over the C classes; default ``DirichletDetectorModel.symmetric(C)`` (the authors').
    gate_probability : float
        Probability of the chi-square (2 dof) association gate, in (0, 1); also the
        level of the merge test.
    min_class_overlap : float
        Class-compatibility threshold of association and merging, in [0, 1] (see
        :func:`associate`).
    new_object_gate_probability : float, optional
        Probability of the wider chi-square (2 dof) new-object gate, in (0, 1) and >=
        ``gate_probability`` (see :func:`associate`); default
        :data:`DEFAULT_NEW_OBJECT_GATE_PROBABILITY`, or ``gate_probability`` if larger.
        Equal to ``gate_probability`` gives the single-gate association, in which about
        1 % of true detections start duplicate objects.
    merge : bool
        Whether :meth:`update` merges indistinguishable objects (default True).

    Raises
    ------
    ValueError
        On bad classes, a detector model of the wrong size, a probability outside its
        range or ``new_object_gate_probability < gate_probability``.

    Examples
    --------
    >>> om = ObjectMap(("chair", "towel"))
    >>> d = Detection(range=2.0, bearing=0.0, meas_cov=np.diag([0.01, 0.0025]),
    ...               confidences=[0.2, 0.8])
    >>> pose_cov = np.diag([0.01, 0.01, 0.0])
    >>> om.update([d], [0.0, 0.0, 0.0], pose_cov, time=1.0).created
    (0,)
    >>> res = om.update([d], [0.1, 0.0, 0.0], pose_cov, time=2.0)
    >>> res.updated, res.assignment
    ((0,), (0,))
    >>> o = om.objects[0]
    >>> o.n_observations, o.last_seen, om.classes[o.most_likely_class]
    (2, 2.0, 'towel')
    >>> round(om.gate, 2), round(om.new_object_gate, 2)
    (9.21, 23.03)
    """

    __slots__ = ("_classes", "_gate", "_gate_probability", "_merge", "_min_class_overlap",
                 "_model", "_new_gate", "_new_gate_probability", "_next_id", "_objects",
                 "_seen_together")

    def __init__(
        self,
        classes: Sequence[str],
        *,
        detector_model: DirichletDetectorModel | None = None,
        gate_probability: float = DEFAULT_GATE_PROBABILITY,
        min_class_overlap: float = DEFAULT_MIN_CLASS_OVERLAP,
        new_object_gate_probability: float | None = None,
        merge: bool = True,
    ) -> None:
        if isinstance(classes, str) or not isinstance(classes, Sequence):
            raise TypeError(f"classes must be a sequence of str, got {_short(classes)}")
        names = tuple(classes)
        if not names:
            raise ValueError("classes must not be empty, got ()")
        for i, name in enumerate(names):
            if not isinstance(name, str) or not name:
                raise ValueError(f"classes[{i}] must be a non-empty str, got {_short(name)}")
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise ValueError(f"classes must be unique, got duplicates {dup}")
        if detector_model is None:
            detector_model = DirichletDetectorModel.symmetric(len(names))
        if not isinstance(detector_model, DirichletDetectorModel):
            raise TypeError(
                f"detector_model must be a DirichletDetectorModel, got {_short(detector_model)}"
            )
        if detector_model.n_classes != len(names):
            raise ValueError(
                f"detector_model must have {len(names)} classes (len(classes)), got "
                f"{detector_model.n_classes}"
            )
        if not isinstance(merge, (bool, np.bool_)):
            raise TypeError(f"merge must be a bool, got {_short(merge)} ({type(merge).__name__})")
        self._classes = names
        self._model = detector_model
        self._gate_probability, self._new_gate_probability = _gate_probabilities(
            gate_probability, new_object_gate_probability
        )
        self._gate = _chi2_2dof(self._gate_probability)
        self._new_gate = _chi2_2dof(self._new_gate_probability)
        self._min_class_overlap = check_probability("min_class_overlap", min_class_overlap)
        self._merge = bool(merge)
        self._objects: dict[int, MapObject] = {}
        self._next_id = 0
        # Pairs (a, b), a < b, of ids that have carried detections of one frame together:
        # the detector saw two objects there, so they are never merged.
        self._seen_together = _CoSeen()

    @classmethod
    def from_objects(
        cls,
        classes: Sequence[str],
        objects: Sequence[MapObject],
        *,
        detector_model: DirichletDetectorModel | None = None,
        gate_probability: float = DEFAULT_GATE_PROBABILITY,
        min_class_overlap: float = DEFAULT_MIN_CLASS_OVERLAP,
        new_object_gate_probability: float | None = None,
        merge: bool = True,
    ) -> ObjectMap:
        """Restore a map from its objects; new ids continue after the largest id.

        The keyword arguments are those of :class:`ObjectMap`. The memory of which
        objects were seen in one frame together (which blocks merging them) is not part
        of the objects, so a restored map starts without it.

        Raises
        ------
        ValueError
            On duplicate ids, class_probs of the wrong length, or bad keyword arguments
            (as :class:`ObjectMap`).

        Examples
        --------
        >>> o = MapObject(id=7, mean=[1.0, 0.0], cov=np.eye(2), class_probs=[1.0, 0.0])
        >>> om = ObjectMap.from_objects(("a", "b"), [o])
        >>> om.next_id, len(om)
        (8, 1)
        """
        om = cls(classes, detector_model=detector_model, gate_probability=gate_probability,
                 min_class_overlap=min_class_overlap,
                 new_object_gate_probability=new_object_gate_probability, merge=merge)
        n_cls = len(om.classes)
        for j, o in enumerate(objects):
            if not isinstance(o, MapObject):
                raise TypeError(f"objects[{j}] must be a MapObject, got {_short(o)}")
            if o.class_probs.shape != (n_cls,):
                raise ValueError(
                    f"objects[{j}].class_probs must have length {n_cls} (len(classes)), got "
                    f"{o.class_probs.shape[0]}"
                )
            if o.id in om._objects:
                raise ValueError(f"objects[{j}].id must be unique, got duplicate id {o.id}")
            om._objects[o.id] = o
        om._objects = dict(sorted(om._objects.items()))
        om._next_id = max(om._objects, default=-1) + 1
        return om

    @property
    def classes(self) -> tuple[str, ...]:
        """The class-name vocabulary."""
        return self._classes

    @property
    def detector_model(self) -> DirichletDetectorModel:
        """The detector uncertainty model."""
        return self._model

    @property
    def gate_probability(self) -> float:
        """Probability of the chi-square association gate (and of the merge test)."""
        return self._gate_probability

    @property
    def gate(self) -> float:
        """Squared-Mahalanobis gate threshold, chi2.ppf(gate_probability, 2)."""
        return self._gate

    @property
    def new_object_gate_probability(self) -> float:
        """Probability of the chi-square new-object gate."""
        return self._new_gate_probability

    @property
    def new_object_gate(self) -> float:
        """Squared-Mahalanobis new-object threshold, chi2.ppf(new_object_gate_probability, 2)."""
        return self._new_gate

    @property
    def min_class_overlap(self) -> float:
        """Class-compatibility threshold of association and merging."""
        return self._min_class_overlap

    @property
    def merge(self) -> bool:
        """Whether :meth:`update` merges indistinguishable objects."""
        return self._merge

    @property
    def objects(self) -> tuple[MapObject, ...]:
        """All objects, in increasing id order."""
        return tuple(self._objects.values())

    @property
    def next_id(self) -> int:
        """The id the next new object gets."""
        return self._next_id

    def __len__(self) -> int:
        return len(self._objects)

    def __contains__(self, object_id: object) -> bool:
        return object_id in self._objects

    def __getitem__(self, object_id: int) -> MapObject:
        try:
            return self._objects[object_id]
        except KeyError:
            raise KeyError(f"object_id {object_id!r} is not in the map") from None

    def __repr__(self) -> str:
        return f"ObjectMap(classes={self._classes!r}, n_objects={len(self._objects)})"

    def update(
        self,
        detections: Sequence[Detection],
        pose_mean: ArrayLike,
        pose_cov: ArrayLike,
        time: float,
    ) -> ObjectMapUpdate:
        """Fuse one frame of detections into the map.

        Parameters
        ----------
        detections : sequence of Detection
            The frame's detections, robot frame; confidences of length len(classes),
            range >= :data:`MIN_RANGE`.
        pose_mean : (3,) array_like
            Robot pose mean at the frame (x [m], y [m], yaw [rad]).
        pose_cov : (3, 3) array_like
            Robot pose covariance, positive semi-definite (may be singular).
        time : float
            Time of the frame [s]; becomes ``last_seen`` of the objects it touches.

        Returns
        -------
        ObjectMapUpdate
            Created, updated and merged object ids, the assignment of each detection and
            the discarded (ambiguous) detections.

        Raises
        ------
        ValueError
            On a detection with a bad range or confidences of the wrong length, a bad pose
            or a non-finite time. Nothing is changed when it raises.

        Notes
        -----
        Association is :func:`associate`: a detection is fused, starts a new object, or
        is discarded as ambiguous (``assignment`` -1, listed in ``discarded``).

        Merging (when :attr:`merge`): an object a updated by this frame and an object b
        that carries no detection of this frame are merged when they are class-compatible
        (class overlap sum_c p_a(c) p_b(c) >= ``min_class_overlap`` and > 0) and their
        means are statistically indistinguishable, i.e. d2 = (mu_a - mu_b)'
        (Sigma_a + Sigma_b)^-1 (mu_a - mu_b) <= chi2.ppf(``gate_probability``, 2), the
        test of "same position" for independent estimates. The most similar pair (least
        d2) is merged first, and the test repeats until no pair passes (a merged object
        may match a third). Only pairs involving an object this frame updated can newly
        pass (the other beliefs did not change), and objects created by this frame are
        not candidates: they lie outside the new-object gate of every compatible object,
        which, linearised, is the same test at the wider level. Two objects that have
        carried detections of the same frame are never merged: the detector reported two
        objects there, and their errors share that frame's pose error.

        The merged belief keeps the lower id and is the posterior given both objects'
        detections: every object starts from a single detection (its initial belief is
        that detection's likelihood; a uniform class prior) and each detection is fused
        into one object only, so the two beliefs are built from disjoint detections,
        independent under the model's own assumption (white per-frame measurement and
        pose noise). Hence the position is the product of the two Gaussians,
        Sigma = (Sigma_a^-1 + Sigma_b^-1)^-1, mu = Sigma (Sigma_a^-1 mu_a + Sigma_b^-1 mu_b)
        (information-form fusion), and the class belief the product of the two divided
        once by the uniform prior both contain, p(c) proportional to p_a(c) p_b(c) C,
        i.e. to p_a(c) p_b(c).
        ``n_observations`` add up, ``last_seen`` is the later one, ``room_id`` is the
        kept object's unless that is 0.

        Merging undoes the duplicates the two gates still let through, once they take
        some of their object's detections: a duplicate from a detection beyond the
        new-object gate then moves towards its object, one started by the class gate
        (a confidently wrong detection) recovers a compatible class belief, and the pair
        becomes indistinguishable. A duplicate that never takes another detection (say,
        from an unmodelled pose jump) is never updated, so never merged: it stays a
        one-observation object. Merging is irreversible, so it is as conservative as the
        validation gate: only two distinct objects of compatible classes that were never
        seen in one frame and are within its 3 standard deviations of each other can be
        merged, and those association cannot tell apart either.
        """
        dets = _check_detections(detections, len(self._classes))
        pm, pc = _check_pose(pose_mean, pose_cov)
        t = check_finite_scalar("time", time)
        objs = list(self._objects.values())
        logliks = _frame_logliks(self._model, dets)
        match = _associate(dets, objs, pm, pc, self._model, self._gate, self._new_gate,
                           self._min_class_overlap, logliks)
        uniform = np.full(len(self._classes), 1.0 / len(self._classes))
        new_objects: dict[int, MapObject] = {}
        created: list[int] = []
        updated: list[int] = []
        assignment: list[int] = []
        discarded: list[int] = []
        next_id = self._next_id
        for i, (det, j, ll) in enumerate(zip(dets, match, logliks)):
            z = np.array([det.range, det.bearing])
            sd = np.asarray(det.meas_cov)
            if j >= 0:
                o = objs[j]
                mean, cov = _update(np.asarray(o.mean), np.asarray(o.cov), pm, pc, z, sd)
                probs = _class_update(self._model, np.asarray(o.class_probs), det.confidences, ll)
                new_objects[o.id] = _trusted_object(
                    id=o.id, mean=mean, cov=cov, class_probs=probs, room_id=o.room_id,
                    n_observations=o.n_observations + 1, last_seen=t, existence=o.existence)
                updated.append(o.id)
                assignment.append(o.id)
            elif j == _NEW:
                mean, cov = _init(pm, pc, z, sd)
                probs = _class_update(self._model, uniform, det.confidences, ll)
                new_objects[next_id] = _trusted_object(id=next_id, mean=mean, cov=cov,
                                                       class_probs=probs, n_observations=1, last_seen=t)
                created.append(next_id)
                assignment.append(next_id)
                next_id += 1
            else:
                discarded.append(i)
                assignment.append(-1)
        self._objects.update(new_objects)
        self._next_id = next_id
        merged = self._merge_after_frame(updated, created) if self._merge else []
        alias = dict((removed, kept) for kept, removed in merged)

        def final(oid: int) -> int:
            while oid in alias:
                oid = alias[oid]
            return oid

        carriers = sorted({final(oid) for oid in created + updated})
        self._seen_together.add_frame(carriers)
        return ObjectMapUpdate(
            created=tuple(created),
            updated=tuple(final(oid) for oid in updated),
            assignment=tuple(final(oid) if oid >= 0 else oid for oid in assignment),
            discarded=tuple(discarded),
            merged=tuple(merged),
        )

    def _merge_after_frame(self, updated: list[int], created: list[int]) -> list[tuple[int, int]]:
        """Merge indistinguishable pairs (updated object, object not in this frame); see update."""
        active = set(updated)
        carriers = active | set(created)
        merged: list[tuple[int, int]] = []
        while active:
            best: tuple[float, int, int] | None = None
            others = [o for o in self._objects.values() if o.id not in carriers]
            for u in sorted(active):
                ou = self._objects[u]
                cands = [o for o in others if not self._seen_together.together(u, o.id)]
                if not cands:
                    continue
                diff = np.array([o.mean for o in cands]) - ou.mean  # (N, 2)
                s = np.array([o.cov for o in cands]) + ou.cov  # (N, 2, 2)
                a, b, c = s[:, 0, 0], 0.5 * (s[:, 0, 1] + s[:, 1, 0]), s[:, 1, 1]
                d2 = (c * diff[:, 0] ** 2 - 2.0 * b * diff[:, 0] * diff[:, 1]
                      + a * diff[:, 1] ** 2) / (a * c - b * b)
                overlap = np.array([o.class_probs for o in cands]) @ ou.class_probs
                ok = (d2 <= self._gate) & (overlap >= self._min_class_overlap) & (overlap > 0.0)
                if not np.any(ok):
                    continue
                k = int(np.argmin(np.where(ok, d2, np.inf)))
                if best is None or d2[k] < best[0]:
                    best = (float(d2[k]), u, cands[k].id)
            if best is None:
                break
            _, u, v = best
            kept, removed = min(u, v), max(u, v)
            self._objects[kept] = self._fused(self._objects[kept], self._objects.pop(removed))
            self._seen_together.relabel(removed, kept)
            active.discard(removed)
            carriers.discard(removed)
            active.add(kept)
            carriers.add(kept)
            merged.append((kept, removed))
        return merged

    @staticmethod
    def _fused(kept: MapObject, removed: MapObject) -> MapObject:
        """The merged belief of two objects (see update); keeps ``kept.id``."""
        mean, cov = _fuse(np.asarray(kept.mean), np.asarray(kept.cov),
                          np.asarray(removed.mean), np.asarray(removed.cov))
        probs = _fuse_class_probs(np.asarray(kept.class_probs), np.asarray(removed.class_probs))
        return _trusted_object(
            id=kept.id, mean=mean, cov=cov, class_probs=probs,
            room_id=kept.room_id if kept.room_id else removed.room_id,
            n_observations=kept.n_observations + removed.n_observations,
            last_seen=max(kept.last_seen, removed.last_seen),
            existence=max(kept.existence, removed.existence),
        )

    def assign_rooms(self, rooms: Mapping[int, int]) -> tuple[MapObject, ...]:
        """Set the room id of some objects (used by the FusedMap after room segmentation).

        Parameters
        ----------
        rooms : mapping of int to int
            Object id -> room id (>= 0, 0 = no room). Objects not named keep their room.

        Returns
        -------
        tuple of MapObject
            All objects after the change, in increasing id order.

        Raises
        ------
        ValueError
            If an id is not in the map or a room id is negative; nothing is changed then.

        Examples
        --------
        >>> o = MapObject(id=0, mean=[1.0, 0.0], cov=np.eye(2), class_probs=[1.0])
        >>> ObjectMap.from_objects(("a",), [o]).assign_rooms({0: 2})[0].room_id
        2
        """
        if not isinstance(rooms, Mapping):
            raise TypeError(f"rooms must be a mapping object id -> room id, got {_short(rooms)}")
        changed = {}
        for oid, room in rooms.items():
            if oid not in self._objects:
                raise ValueError(f"rooms names object id {oid!r}, which is not in the map")
            changed[oid] = self._objects[oid].with_room(_check_int(f"rooms[{oid!r}]", room, 0))
        self._objects.update(changed)
        return self.objects

    def set_existence(self, existence: Mapping[int, float]) -> None:
        """Set the existence probability of some objects (the existence filter's belief,
        :class:`~semsearch.mapping.existence.ExistenceFilter`); others keep theirs.

        Raises
        ------
        ValueError
            If an id is not in the map or a value is not a probability; nothing is changed then.

        Examples
        --------
        >>> o = MapObject(id=0, mean=[1.0, 0.0], cov=np.eye(2), class_probs=[1.0])
        >>> om = ObjectMap.from_objects(("a",), [o])
        >>> om.set_existence({0: 0.25})
        >>> om.objects[0].existence
        0.25
        """
        if not isinstance(existence, Mapping):
            raise TypeError(f"existence must be a mapping object id -> probability, got {_short(existence)}")
        changed = {}
        for oid, r in existence.items():
            if oid not in self._objects:
                raise ValueError(f"existence names object id {oid!r}, which is not in the map")
            changed[oid] = self._objects[oid].with_existence(check_probability(f"existence[{oid!r}]", r))
        self._objects.update(changed)


class _CoSeen:
    """Which objects have carried detections of one frame together (they are never merged).

    A frame of at most ``small_frame`` carriers (every frame of an ordinary episode) adds
    its pairs to a set of pairs, as before. A larger frame is stored as a group instead: it
    gets a serial number, and each of its objects the set of serials of the groups it is
    in, so that it costs n entries, not n (n - 1) / 2 pairs (a frame of 10,000 detections
    was 5e7 pairs). ``together(a, b)`` is true iff a recorded frame held both, exactly what
    the set of all pairs answered. A large frame whose carriers all belong to the last
    group adds nothing.
    """

    __slots__ = ("_frames_of", "_last", "_pairs", "_serial", "_small")

    def __init__(self, small_frame: int = 32) -> None:
        self._small = small_frame
        self._pairs: set[tuple[int, int]] = set()
        self._frames_of: dict[int, set[int]] = {}
        self._last: frozenset[int] = frozenset()
        self._serial = 0

    def add_frame(self, carriers: Sequence[int]) -> None:
        """Record that ``carriers`` (object ids) carried detections of one frame."""
        ids = sorted(set(carriers))
        if len(ids) <= self._small:
            self._pairs.update((a, b) for k, a in enumerate(ids) for b in ids[k + 1:])
            return
        members = frozenset(ids)
        if members <= self._last:
            return
        serial = self._serial
        self._serial += 1
        for oid in ids:
            self._frames_of.setdefault(oid, set()).add(serial)
        self._last = members

    def together(self, a: int, b: int) -> bool:
        """Whether objects ``a`` and ``b`` (a != b) have been in one recorded frame."""
        if (min(a, b), max(a, b)) in self._pairs:
            return True
        fa = self._frames_of.get(a)
        if not fa:
            return False
        fb = self._frames_of.get(b)
        return fb is not None and not fa.isdisjoint(fb)

    def relabel(self, removed: int, kept: int) -> None:
        """Object ``removed`` was merged into ``kept``: its pairs and groups become ``kept``'s."""
        self._pairs = {
            (min(p, q), max(p, q))
            for p, q in ((kept if p == removed else p, kept if q == removed else q) for p, q in self._pairs)
            if p != q
        }
        frames = self._frames_of.pop(removed, None)
        if frames:
            self._frames_of.setdefault(kept, set()).update(frames)
        if removed in self._last:
            self._last = (self._last - {removed}) | {kept}

    def __len__(self) -> int:
        """Stored entries: pairs, plus (object, group) memberships."""
        return len(self._pairs) + sum(len(f) for f in self._frames_of.values())
