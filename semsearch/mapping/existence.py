"""Object existence: a Bernoulli (track-existence) filter over the objects of the object map.

Each object of :class:`~semsearch.mapping.ObjectMap` carries a probability that it exists,
r = P(exists), besides its position Gaussian and class distribution. A confused or false
detection starts an object as readily as a real one does; what tells them apart is what
happens next, frame after frame: a real object is detected whenever it is in view, at the
detector's recall; a phantom only when the detector errs again. This is the existence
update of integrated probabilistic data association (Musicki, Evans, Stankovic 1994) and
of the Bernoulli filter (Ristic et al. 2013), on the association the object map has done
already (one detection or none per object and frame).

Per frame and object, with p_D the probability that the detector reports the object if it
exists (:meth:`ExistenceModel.detection_probability`) and p_F the probability that a
detection lands on it although it does not exist (:meth:`ExistenceModel.false_probability`),
the odds r / (1 - r) are multiplied by the likelihood ratio

- detected: (p_D + (1 - p_D) p_F) / p_F,
- not detected: 1 - p_D

(exact Bayes for the binary event "a detection was associated with the object";
:func:`existence_update`). Log-odds are clamped to +-:data:`LOG_ODDS_LIMIT`, as occupancy
grids clamp theirs (OctoMap), so that a belief stays revisable: an object hidden behind an
edge the map does not show comes back after two detections from elsewhere.

p_D = recall x P(in the field of view and range) x [line of sight], where

- the field-of-view and range factors are Gaussian probabilities from the object's position
  covariance and the robot's pose covariance (soft edges, not a hard cut);
- the line of sight is the map's to the object; when the object's cell is occupied (it
  stands on or in furniture), the cells of that obstacle within :data:`SUPPORT_DEPTH` of
  it do not block, and the ray must leave them into the free space the object is exposed
  to (the free space nearest to it; not the far side of a wall the furniture stands
  against: :func:`semsearch.mapping.visibility.visibility_region` does the same); or known from
  the detections: the robot stands within one bearing standard deviation (times range) of
  a position from which it detected the object before, or this frame detected another
  object inside the object's validation gate (the place was in view). A detection itself
  proves its ray clear: for a detected object the line-of-sight factor is 1.

p_F = 1 - (1 - clutter) x (1 - c_i): false detections spread over the field of view
(``false_positive_rate`` per frame, the clutter spatial density of the validation gate's
area), and c_i, the rate at which detections of other objects land at the object's place
in a way the class-aware association could route to it: the mean, over the frames the
object was in view, of the largest phi(c_j, c_i) among that frame's detections that were
associated with another object j and lie inside i's validation gate, phi(c_j, c_i) being
the probability that the detector's output for an object of class c_j looks more like c_i
than like c_j (:func:`confusion_probability`, from the Dirichlet detector model). This is
what makes duplicates die: a confused detection of a sofa starts a "television" at the
sofa, which the sofa's detections then feed at the confusion rate, not at the recall; a
real television alone at its place has c_i = 0 and is confirmed by two detections. The
rate is measured from the detections, not from the other objects' existence, because the
detections of one real object split among several tracks (one per confused class) starve
each of them.

Equations and the decisions taken where the literature leaves a choice: ``docs/method.md``
section "Object existence".
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from semsearch._geometry import wrap_angles
from semsearch._lazy import lazy_module
from semsearch._validation import _short, check_positive, check_probability, check_range
from semsearch.mapping.detector import DirichletDetectorModel
from semsearch.mapping.grid import OccupancyGrid
from semsearch.mapping.objects import _chi2_2dof
from semsearch.mapping.raycast import line_of_sight
from semsearch.mapping.visibility import _object_support

if TYPE_CHECKING:
    from scipy import special
else:  # loaded at the first use (import semsearch.agent stays light)
    special = lazy_module("scipy.special")

__all__ = [
    "BIRTH_EXISTENCE",
    "LOG_ODDS_LIMIT",
    "SUPPORT_DEPTH",
    "ExistenceFilter",
    "ExistenceModel",
    "confusion_probability",
    "existence_update",
]

LOG_ODDS_LIMIT: float = math.log(1e4)
"""|log-odds| of existence is clamped to this (odds between 1e-4 and 1e4)."""

BIRTH_EXISTENCE: float = 0.5
"""Existence of an object right after the detection that started it (measurement-driven
birth: the first detection starts the hypothesis, the following frames test it)."""

SUPPORT_DEPTH: float = 0.35
"""[m] Within this distance of an object whose cell the map shows occupied (it stands on
or in furniture), the cells of that obstacle do not hide it from the existence filter."""

_F = NDArray[np.float64]


def _logit(p: float) -> float:
    p = min(max(p, 1e-300), 1.0 - 1e-16)
    return math.log(p) - math.log1p(-p)


def existence_update(log_odds: Any, p_detect: Any, p_false: Any, detected: Any) -> _F:
    """One frame's Bayes update of existence log-odds (module docstring), clamped.

    Parameters
    ----------
    log_odds, p_detect, p_false : array_like of float
        Prior log-odds of existence; probability of a detection if the object exists, in
        [0, 1]; probability of a (false) detection on it if it does not, in (0, 1].
    detected : array_like of bool
        Whether a detection was associated with the object this frame.

    Returns
    -------
    ndarray of float64
        Posterior log-odds, in [-LOG_ODDS_LIMIT, LOG_ODDS_LIMIT].

    Examples
    --------
    >>> round(float(existence_update(0.0, 0.9, 0.01, True)), 4)  # log((0.9 + 0.1 * 0.01) / 0.01)
    4.5009
    >>> round(float(existence_update(0.0, 0.9, 0.01, False)), 4)  # odds x (1 - 0.9)
    -2.3026
    >>> float(existence_update(1.5, 0.0, 0.01, False))  # not in view: no information
    1.5
    """
    lo = np.asarray(log_odds, dtype=np.float64)
    pd = np.clip(np.asarray(p_detect, dtype=np.float64), 0.0, 1.0)
    pf = np.clip(np.asarray(p_false, dtype=np.float64), 1e-300, 1.0)
    hit = np.asarray(detected, dtype=bool)
    with np.errstate(divide="ignore"):
        up = np.log(pd + (1.0 - pd) * pf) - np.log(pf)
        down = np.log1p(-pd)
    out = lo + np.where(hit, up, down)
    return np.asarray(np.clip(out, -LOG_ODDS_LIMIT, LOG_ODDS_LIMIT), dtype=np.float64)


def confusion_probability(model: DirichletDetectorModel, true_class: int, other_class: int) -> float:
    """P(L[other] > L[true]) for a detector output L ~ Dirichlet(alphas[true]).

    The pair (L[other], L[true]) normalised is Beta(alphas[true, other], alphas[true, true]),
    so this is the regularised incomplete beta function I_{1/2}(alphas[true, true],
    alphas[true, other]): the chance that an object of class ``true_class`` is detected
    looking more like ``other_class`` (0 for the same class).

    Examples
    --------
    >>> m = DirichletDetectorModel.symmetric(4, true_class_alpha=2.0)
    >>> confusion_probability(m, 0, 1)  # Beta(1, 2): P(X > 1/2) = 1/4
    0.25
    """
    if true_class == other_class:
        return 0.0
    a = model.alphas[true_class]
    return float(special.betainc(a[true_class], a[other_class], 0.5))


@dataclass(frozen=True, slots=True)
class ExistenceModel:
    """What the existence filter knows of the detector: datasheet figures.

    Parameters
    ----------
    recall : float
        P(the detector reports an object in its field of view and range, in sight), in (0, 1].
    false_positive_rate : float
        Expected false detections per frame over the whole field of view, >= 0.
    fov : float
        Horizontal field of view [rad], in (0, 2 pi].
    detection_range : (float, float)
        ``(d_min, d_max)`` [m] within which objects are detected.
    gate_probability : float
        Probability mass of the object map's validation gate (chi-square, 2 dof), in (0, 1).
    """

    recall: float = 0.9
    false_positive_rate: float = 0.1
    fov: float = 0.5 * math.pi
    detection_range: tuple[float, float] = (0.1, 4.5)
    gate_probability: float = 0.99

    def __post_init__(self) -> None:
        check_probability("recall", self.recall, open_low=True)
        fpr = self.false_positive_rate
        if isinstance(fpr, bool) or not isinstance(fpr, (int, float)) or not (0.0 <= fpr < math.inf):
            raise ValueError(f"false_positive_rate must be a finite number >= 0 [1/frame], got {fpr!r}")
        check_positive("fov", self.fov, "rad")
        if self.fov > 2.0 * math.pi + 1e-12:
            raise ValueError(f"fov must be <= 2 pi [rad], got {self.fov!r}")
        check_range("detection_range", self.detection_range)
        check_probability("gate_probability", self.gate_probability, open_low=True, open_high=True)

    @property
    def gate(self) -> float:
        """chi-square (2 dof) quantile of ``gate_probability`` (as the object map computes its gate)."""
        return _chi2_2dof(self.gate_probability)

    @property
    def fov_area(self) -> float:
        """[m^2] Area of the field of view between the two ranges."""
        lo, hi = self.detection_range
        return 0.5 * min(self.fov, 2.0 * math.pi) * (hi * hi - lo * lo)

    def clutter_probability(self, gate_cov: _F) -> _F:
        """P(at least one false detection falls in each gate): ``(N, 2, 2)`` covariances of
        the innovation, gate area pi chi2 sqrt(det S), Poisson clutter of density
        ``false_positive_rate / fov_area``."""
        s = np.asarray(gate_cov, dtype=np.float64).reshape(-1, 2, 2)
        det = np.maximum(s[:, 0, 0] * s[:, 1, 1] - s[:, 0, 1] * s[:, 1, 0], 0.0)
        area = math.pi * self.gate * np.sqrt(det)
        return np.asarray(-np.expm1(-self.false_positive_rate * area / self.fov_area), dtype=np.float64)

    def view_probability(self, means: _F, covs: _F, pose: _F, pose_cov: _F) -> _F:
        """P(in the field of view and range) of each object (N,), from the Gaussians of its
        position and of the robot's pose: normal probabilities of the bearing and range
        margins, with the variances projected onto bearing and range."""
        m = np.asarray(means, dtype=np.float64).reshape(-1, 2)
        c = np.asarray(covs, dtype=np.float64).reshape(-1, 2, 2)
        p = np.asarray(pose, dtype=np.float64)
        pc = np.asarray(pose_cov, dtype=np.float64)
        d = m - p[:2]
        dist = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-6)
        u = d / dist[:, None]  # radial unit vectors
        v = np.stack([-u[:, 1], u[:, 0]], axis=1)  # tangential
        s = c + pc[:2, :2]
        var_r = np.einsum("ni,nij,nj->n", u, s, u)
        var_t = np.einsum("ni,nij,nj->n", v, s, v)
        var_b = var_t / dist**2 + (float(pc[2, 2]) if pc.shape[0] > 2 else 0.0)
        bearing = np.abs(wrap_angles(np.arctan2(d[:, 1], d[:, 0]) - p[2]))
        lo, hi = self.detection_range
        sr = np.sqrt(np.maximum(var_r, 1e-12))
        sb = np.sqrt(np.maximum(var_b, 1e-12))
        p_range = special.ndtr((hi - dist) / sr) * special.ndtr((dist - lo) / sr)
        if self.fov < 2.0 * math.pi:
            p_fov = special.ndtr((0.5 * self.fov - bearing) / sb)
        else:
            p_fov = np.ones_like(dist)
        return np.asarray(p_range * p_fov, dtype=np.float64)


@dataclass(frozen=True, slots=True)
class _Seen:
    xy: tuple[float, float]  # where the robot stood
    tolerance: float  # [m] range x bearing standard deviation of that detection


class ExistenceFilter:
    """Existence log-odds of the objects of one mission (module docstring).

    Parameters
    ----------
    model : ExistenceModel
    detector_model : DirichletDetectorModel
        The detector's class model, for the confusion probabilities of co-located objects.

    Examples
    --------
    >>> from semsearch.mapping import DirichletDetectorModel
    >>> f = ExistenceFilter(ExistenceModel(), DirichletDetectorModel.symmetric(2, 2.0))
    >>> f.birth(3)
    >>> f.probability(3)
    0.5
    """

    def __init__(self, model: ExistenceModel, detector_model: DirichletDetectorModel) -> None:
        if not isinstance(model, ExistenceModel):
            raise TypeError(f"model must be an ExistenceModel, got {_short(model)}")
        if not isinstance(detector_model, DirichletDetectorModel):
            raise TypeError(f"detector_model must be a DirichletDetectorModel, got {_short(detector_model)}")
        self.model = model
        self.detector_model = detector_model
        self._lo: dict[int, float] = {}
        self._seen: dict[int, list[_Seen]] = {}
        self._confusion: dict[tuple[int, int], float] = {}
        # Per object: (sum of per-frame confusion exposure, frames in view).
        self._exposure: dict[int, tuple[float, int]] = {}

    # -- state ------------------------------------------------------------------------------
    def birth(self, object_id: int, existence: float = BIRTH_EXISTENCE) -> None:
        """Start (or restart) the belief of ``object_id`` at ``existence``."""
        self._lo[int(object_id)] = float(np.clip(_logit(float(existence)), -LOG_ODDS_LIMIT, LOG_ODDS_LIMIT))

    def probability(self, object_id: int) -> float:
        """P(exists) of ``object_id``; 1 for an object the filter never saw born."""
        lo = self._lo.get(int(object_id))
        return 1.0 if lo is None else float(special.expit(lo))

    def probabilities(self) -> dict[int, float]:
        """P(exists) of every object the filter tracks."""
        return {k: float(special.expit(v)) for k, v in self._lo.items()}

    def merge(self, kept: int, removed: int) -> None:
        """Two objects were found to be one: the kept one exists if either does (the larger
        belief), and keeps the places either was detected from."""
        a, b = self._lo.get(kept), self._lo.pop(removed, None)
        if b is not None:
            self._lo[kept] = b if a is None else max(a, b)
        seen = self._seen.pop(removed, [])
        if seen:
            self._seen.setdefault(kept, []).extend(seen)
        ea, eb = self._exposure.get(kept, (0.0, 0)), self._exposure.pop(removed, (0.0, 0))
        if eb[1]:
            self._exposure[kept] = (ea[0] + eb[0], ea[1] + eb[1])

    def forget(self, keep: Iterable[int]) -> None:
        """Drop the beliefs of objects no longer in the map."""
        keep = set(keep)
        for k in [k for k in self._lo if k not in keep]:
            del self._lo[k]
        for k in [k for k in self._seen if k not in keep]:
            del self._seen[k]
        for k in [k for k in self._exposure if k not in keep]:
            del self._exposure[k]

    def _confused(self, true_class: int, other_class: int) -> float:
        key = (true_class, other_class)
        if key not in self._confusion:
            self._confusion[key] = confusion_probability(self.detector_model, true_class, other_class)
        return self._confusion[key]

    # -- the frame --------------------------------------------------------------------------
    def update(
        self,
        objects: Sequence[Any],
        detected: Mapping[int, tuple[_F, _F]],
        pose: _F,
        pose_cov: _F,
        grid: OccupancyGrid,
        *,
        in_view: Any = None,
    ) -> dict[int, float]:
        """Update the objects near the robot with one frame; return their new P(exists).

        Parameters
        ----------
        objects : sequence of MapObject
            The object map after this frame's association (ids born by the filter or not).
        detected : mapping of int to (xy (2,), cov (2, 2))
            Object id -> world position and covariance of the detection associated with it
            this frame.
        pose, pose_cov : arrays
            The pose belief (x, y, yaw) and its (3, 3) covariance.
        grid : OccupancyGrid
            The map whose line of sight decides, where no detection does.
        in_view : callable or None
            ``in_view(obj) -> bool``: an extra line-of-sight test (the agent passes the
            visibility region the planner sends the robot to, for its object of interest).
        """
        model = self.model
        pose = np.asarray(pose, dtype=np.float64)
        pose_cov = np.asarray(pose_cov, dtype=np.float64)
        reach = model.detection_range[1] + 1.0
        near = [o for o in objects
                if o.id in detected or math.hypot(o.mean[0] - pose[0], o.mean[1] - pose[1]) <= reach]
        self._remember(detected, pose)
        if not near:
            return {}
        n = len(near)
        means = np.array([o.mean for o in near]).reshape(n, 2)
        covs = np.array([o.cov for o in near]).reshape(n, 2, 2)
        hit = np.array([o.id in detected for o in near])
        p_view = model.view_probability(means, covs, pose, pose_cov)
        dets = list(detected.values())
        det_xy = np.array([d[0] for d in dets]).reshape(-1, 2)
        det_cov = np.array([d[1] for d in dets]).reshape(-1, 2, 2)
        # in_gate[k, j]: this frame's detection j lies inside object k's validation gate.
        in_gate = np.zeros((n, len(dets)), dtype=bool)
        if dets:
            diff = det_xy[None, :, :] - means[:, None, :]
            in_gate = _mahalanobis2(diff, det_cov[None, :, :] + covs[:, None, :, :]) <= model.gate
        # The line of sight, where no detection of the object proves it.
        sight = np.ones(n, dtype=bool)
        for k, o in enumerate(near):
            if not hit[k] and p_view[k] >= 1e-6:
                sight[k] = bool(in_gate[k].any()) or self._sighted(o, pose, grid) or bool(
                    in_view is not None and in_view(o))
        p_d = model.recall * p_view * sight
        # False detections: clutter in the gate, and the confusions of the detections that
        # land in the gate for other objects (the running rate of this place's exposure).
        meas = [detected[o.id][1] if o.id in detected else o.cov for o in near]
        inno = covs + np.array(meas).reshape(n, 2, 2)
        p_clutter = model.clutter_probability(inno)
        cls = [int(np.argmax(o.class_probs)) for o in near]
        index = {o.id: k for k, o in enumerate(near)}
        exposure = np.zeros(n)
        owners = [index[oid] for oid in detected]
        for i, j in zip(*(a.tolist() for a in np.nonzero(in_gate))):
            k = owners[j]
            if k != i:
                exposure[i] = max(exposure[i], self._confused(cls[k], cls[i]))
        p_conf = np.zeros(n)
        for k, o in enumerate(near):
            total, frames = self._exposure.get(o.id, (0.0, 0))
            if hit[k] or p_view[k] * sight[k] >= 0.5:
                total, frames = total + float(exposure[k]), frames + 1
                self._exposure[o.id] = (total, frames)
            p_conf[k] = total / frames if frames else 0.0
        p_false = 1.0 - (1.0 - p_clutter) * (1.0 - p_conf)
        born = np.array([o.id in self._lo for o in near])
        prior = np.array([self._lo.get(o.id, 0.0) for o in near])
        post = existence_update(prior, p_d, p_false, hit)
        out: dict[int, float] = {}
        for k in np.flatnonzero(born).tolist():
            oid = int(near[k].id)
            self._lo[oid] = float(post[k])
            out[oid] = float(special.expit(post[k]))
        return out

    def _remember(self, detected: Mapping[int, tuple[_F, _F]], pose: _F) -> None:
        """Where the robot stood when it detected each object: the ray from there was clear,
        and within one bearing standard deviation times the range (the detection's
        tangential standard deviation) of there it is the same ray."""
        x, y = float(pose[0]), float(pose[1])
        for oid, (_xy, cov) in detected.items():
            tol = math.sqrt(max(float(np.linalg.eigvalsh(np.asarray(cov, dtype=np.float64))[-1]), 0.0))
            places = self._seen.setdefault(oid, [])
            if any(math.hypot(p.xy[0] - x, p.xy[1] - y) <= 0.5 * p.tolerance for p in places):
                continue
            places.append(_Seen((x, y), tol))
            if len(places) > _MAX_PLACES:
                del places[0]

    def _sighted(self, obj: Any, pose: _F, grid: OccupancyGrid) -> bool:
        """Line of sight to ``obj`` from where the robot detected it before, or on the map
        (module docstring; another object's detection in its gate is tested by the caller)."""
        x, y = float(pose[0]), float(pose[1])
        for p in self._seen.get(obj.id, ()):
            if math.hypot(p.xy[0] - x, p.xy[1] - y) <= p.tolerance:
                return True
        mean = np.asarray(obj.mean, dtype=np.float64)
        support = _object_support(grid, mean, SUPPORT_DEPTH, True)
        if support is None:  # the object's cell is free: the whole ray must be
            return bool(line_of_sight(grid, (x, y), mean, block_unknown=True))
        end = support.exit_point(grid, mean, np.array([x, y]))
        return end is not None and bool(line_of_sight(grid, (x, y), end, block_unknown=True))


_MAX_PLACES = 16
"""Places remembered per object (the latest)."""


def _mahalanobis2(diff: _F, cov: _F) -> _F:
    """d^T S^-1 d over the leading axes of ``diff`` (..., 2) and ``cov`` (..., 2, 2)."""
    a, b, c = cov[..., 0, 0], 0.5 * (cov[..., 0, 1] + cov[..., 1, 0]), cov[..., 1, 1]
    det = np.maximum(a * c - b * b, 1e-300)
    u, v = diff[..., 0], diff[..., 1]
    return np.asarray((c * u * u - 2.0 * b * u * v + a * v * v) / det, dtype=np.float64)
