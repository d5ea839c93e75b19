"""Simulated sensors: a 2D range scanner and an RGB-D style object detector.

Both measure from the robot's *true* pose on the *true* map (the simulator alone knows
them); the agent sees the outputs only through an
:class:`~semsearch.types.Observation`.

Object detector (Qian, Fu, Xiao, Sections "Semantic SLAM" and "Virtual-World Study"):
an object is detected when

1. its class is one of the detector's ``classes`` (others are never detected);
2. its centre lies within the horizontal field of view (|bearing| <= fov / 2, default
   90 degrees) and within [min_range, max_range] (default 0.1-5 m) of the sensor;
3. it is in line of sight: the segment from the sensor to the object's centre crosses
   no occupied or unknown cell of the true map before it reaches the footprint of the
   object or of the furniture it stands on (its ``parent``). The footprint is the
   object's ``size`` rectangle (cells whose centre lies in it, half sizes at least 0.75
   cell so the centre cell always counts), the same cells the world's loaders mark
   occupied (:meth:`~semsearch.sim.World.footprint_labels`). So furniture does not hide
   its own centre, a television on a stand is seen over the stand, and a wall hides
   everything behind it.

A detection is z = (range, bearing) of the object's centre plus N(0, diag(range_var,
bearing_var)) noise (defaults 8e-4 m^2 and 0.01 rad^2, the authors' code), with
``meas_cov`` carrying that covariance, and a confidence vector over ``classes`` drawn
from :class:`~semsearch.mapping.DirichletDetectorModel` for the true class.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._geometry import wrap_angles
from semsearch._validation import (
    _short,
    as_float_array,
    check_finite_scalar,
    check_positive,
    check_probability,
)
from semsearch.mapping.detector import DirichletDetectorModel
from semsearch.mapping.grid import OccupancyGrid
from semsearch.mapping.raycast import _rects_uv, cast_rays, lines_of_sight_from
from semsearch.types import Detection

__all__ = [
    "DEFAULT_TRUE_CLASS_ALPHA",
    "DetectorConfig",
    "ObjectDetector",
    "RangeSensorConfig",
    "beam_angles",
    "object_see_through",
    "scan",
]

DEFAULT_TRUE_CLASS_ALPHA: float = 5.0
"""Dirichlet parameter of the true class in the simulated detector (others 1).

A detector of middling quality. Over the 40-50 classes of a ProcTHOR house its top-1
accuracy (the true class has the largest confidence) is about 0.56 (0.81 over 10 classes,
0.36 over the 172 of the shipped knowledge base), and one frame gives the true class a
posterior of 0.41 on average (50 classes): no object is confirmed from a single glimpse,
and a visible object's class passes posterior 0.99 after a median of 2 / 3 / 3 frames (95th
percentile 3 / 4 / 5) for 10 / 50 / 172 classes (Monte Carlo, 200 objects per setting,
uniform class prior, Bayes updates under the same model; ``tests/sim/test_sensors.py``
checks it). Weaker settings break data association, not just slow it: with 2.0 (top-1
accuracy 0.10 over 45 classes) a detection carries about one nat of class information,
the class gate cannot keep a toilet's detections from being fused into the paper-towel
roll standing on it, and the toilet never becomes an object of the map. The authors' 1.1
never confirms an object within 100 frames.
"""


# ----------------------------------------------------------------------------- range sensor


@dataclass(frozen=True, slots=True, kw_only=True)
class RangeSensorConfig:
    """A planar range scanner.

    Parameters
    ----------
    n_beams : int
        Number of beams (default 360).
    fov : float
        Field of view [rad], in (0, 2 pi] (default 2 pi, a 360-degree lidar).
    max_range : float
        Maximum range [m] (default 8); beams without a return within it report NaN.
    range_noise_std : float
        Standard deviation of the Gaussian noise on each return [m] (default 0.01).

    Examples
    --------
    >>> RangeSensorConfig().n_beams
    360
    """

    n_beams: int = 360
    fov: float = 2.0 * math.pi
    max_range: float = 8.0
    range_noise_std: float = 0.01

    def __post_init__(self) -> None:
        n = self.n_beams
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n_beams must be an int >= 1, got {_short(self.n_beams)}")
        fov = check_positive("fov", self.fov, "rad")
        if fov > 2.0 * math.pi + 1e-12:
            raise ValueError(f"fov must be <= 2 pi [rad], got {fov!r}")
        check_positive("max_range", self.max_range, "m")
        if check_finite_scalar("range_noise_std", self.range_noise_std) < 0.0:
            raise ValueError(f"range_noise_std must be >= 0 [m], got {self.range_noise_std!r}")


def beam_angles(config: RangeSensorConfig) -> NDArray[np.float64]:
    """Beam angles in the sensor frame [rad]: evenly spread over the field of view.

    A full circle puts ``n_beams`` beams at -pi + k 2 pi / n; a smaller field of view
    spans [-fov/2, fov/2] with both ends included.

    Examples
    --------
    >>> beam_angles(RangeSensorConfig(n_beams=4)).round(4).tolist()
    [-3.1416, -1.5708, 0.0, 1.5708]
    >>> beam_angles(RangeSensorConfig(n_beams=3, fov=np.pi)).round(4).tolist()
    [-1.5708, 0.0, 1.5708]
    """
    n = int(config.n_beams)
    if config.fov >= 2.0 * math.pi - 1e-12:
        return np.linspace(-math.pi, math.pi, n, endpoint=False)
    if n == 1:
        return np.zeros(1)
    return np.linspace(-0.5 * config.fov, 0.5 * config.fov, n)


def scan(
    occupancy: OccupancyGrid, pose: ArrayLike, config: RangeSensorConfig, *, rng: np.random.Generator
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One range scan from ``pose`` on the true map.

    Parameters
    ----------
    occupancy : OccupancyGrid
        The true map; occupied and unknown cells and the grid's edge return the beam.
    pose : (3,) array_like
        Sensor pose (x [m], y [m], yaw [rad]).
    config : RangeSensorConfig
    rng : numpy.random.Generator
        Source of the range noise.

    Returns
    -------
    angles : (N,) ndarray of float64
        Beam angles in the sensor frame [rad].
    ranges : (N,) ndarray of float64
        Measured ranges [m], >= 0 and < max_range; NaN where no return.

    Examples
    --------
    >>> data = np.zeros((10, 10), np.int8); data[:, 9] = 1
    >>> g = OccupancyGrid(data=data, resolution=0.1)
    >>> cfg = RangeSensorConfig(n_beams=4, range_noise_std=0.0, max_range=0.5)
    >>> scan(g, [0.45, 0.45, 0.0], cfg, rng=np.random.default_rng(0))[1].round(3).tolist()
    [0.45, 0.45, 0.45, nan]
    """
    p = as_float_array("pose", pose, (3,))
    angles = beam_angles(config)
    true = cast_rays(occupancy, p[:2], angles + p[2], config.max_range, stop_at_unknown=True)
    noise = rng.standard_normal(angles.shape[0]) * config.range_noise_std
    hit = true < config.max_range
    ranges = np.where(hit, np.clip(true + noise, 0.0, np.nextafter(config.max_range, 0.0)), np.nan)
    return angles, ranges


# ----------------------------------------------------------------------------- object detector


@dataclass(frozen=True, slots=True, kw_only=True)
class DetectorConfig:
    """The simulated RGB-D object detector.

    Parameters
    ----------
    fov : float
        Horizontal field of view [rad] (default pi / 2, 90 degrees).
    min_range, max_range : float
        Detection range [m] (defaults 0.1 and 5).
    range_var : float
        Variance of the range noise [m^2] (default 8e-4, the authors' code).
    bearing_var : float
        Variance of the bearing noise [rad^2] (default 0.01, the authors' code).
    true_class_alpha : float
        Dirichlet parameter of the true class when no ``model`` is given to the
        detector (default :data:`DEFAULT_TRUE_CLASS_ALPHA`).
    miss_probability : float
        Probability that a visible object goes undetected in a frame (default 0).
    false_positive_rate : float
        Expected number of false detections per frame (Poisson; default 0): uniform in
        range and bearing over the field of view, confidences drawn for a uniformly
        chosen class.

    Examples
    --------
    >>> round(DetectorConfig().fov, 4), DetectorConfig().range_var
    (1.5708, 0.0008)
    """

    fov: float = 0.5 * math.pi
    min_range: float = 0.1
    max_range: float = 5.0
    range_var: float = 8e-4
    bearing_var: float = 0.01
    true_class_alpha: float = DEFAULT_TRUE_CLASS_ALPHA
    miss_probability: float = 0.0
    false_positive_rate: float = 0.0

    def __post_init__(self) -> None:
        fov = check_positive("fov", self.fov, "rad")
        if fov > 2.0 * math.pi + 1e-12:
            raise ValueError(f"fov must be <= 2 pi [rad], got {fov!r}")
        lo = check_finite_scalar("min_range", self.min_range)
        hi = check_positive("max_range", self.max_range, "m")
        if not 0.0 <= lo < hi:
            raise ValueError(f"min_range must lie in [0, max_range={hi!r}) [m], got {lo!r}")
        check_positive("range_var", self.range_var, "m^2")
        check_positive("bearing_var", self.bearing_var, "rad^2")
        check_positive("true_class_alpha", self.true_class_alpha)
        check_probability("miss_probability", self.miss_probability)
        if check_finite_scalar("false_positive_rate", self.false_positive_rate) < 0.0:
            raise ValueError(f"false_positive_rate must be >= 0 [1/frame], got {self.false_positive_rate!r}")

    @property
    def meas_cov(self) -> NDArray[np.float64]:
        """diag(range_var, bearing_var) [m^2, rad^2]."""
        return np.diag([self.range_var, self.bearing_var])


def object_see_through(obj: Any, parent: Any | None, resolution: float) -> NDArray[np.float64]:
    """The see-through rectangles ``(M, 5)`` of an object for :func:`lines_of_sight`.

    Its own footprint and, when it stands on one, its parent's: ``(x, y, half_x,
    half_y, yaw)`` [m, m, m, m, rad], half sizes at least 0.75 ``resolution`` so that
    the cell of the centre always belongs to it.

    Examples
    --------
    >>> from semsearch.sim import WorldObject
    >>> o = WorldObject(id=1, cls="Bed", xy=(1.0, 2.0), size=(2.0, 0.02))
    >>> object_see_through(o, None, 0.05).tolist()
    [[1.0, 2.0, 1.0, 0.0375, 0.0]]
    """
    rows = []
    for o in (obj, parent):
        if o is None:
            continue
        half = np.maximum(0.5 * np.asarray(o.size, dtype=np.float64), 0.75 * resolution)
        rows.append([float(o.xy[0]), float(o.xy[1]), float(half[0]), float(half[1]), float(o.yaw)])
    return np.array(rows, dtype=np.float64)


class ObjectDetector:
    """The simulated object detector over a world's true objects (module docstring).

    Parameters
    ----------
    world : World
        The true world (occupancy and objects).
    classes : sequence of str
        The classes it recognises, in the order of the confidence vector; objects of
        other classes are never detected.
    config : DetectorConfig, optional
    model : DirichletDetectorModel, optional
        The detector's class-confidence model over ``classes``; default
        ``DirichletDetectorModel.symmetric(len(classes), config.true_class_alpha)``.

    Examples
    --------
    >>> from semsearch.sim import World, WorldObject
    >>> occ = OccupancyGrid(data=np.zeros((40, 40), np.int8), resolution=0.05)
    >>> tv = WorldObject(id=1, cls="Television", xy=(1.5, 1.0))
    >>> world = World(occupancy=occ, rooms=np.zeros((40, 40), np.int32), room_types={},
    ...               objects=(tv,), doors=np.zeros((0, 2, 2)), name="box")
    >>> det = ObjectDetector(world, ["Television", "Sofa"])
    >>> dets, ids = det.detect([0.5, 1.0, 0.0], rng=np.random.default_rng(0))
    >>> ids, dets[0].confidences.shape
    ([1], (2,))
    >>> det.detect([0.5, 1.0, np.pi], rng=np.random.default_rng(0))[1]  # behind the camera
    []
    """

    def __init__(
        self,
        world: Any,
        classes: Sequence[str],
        config: DetectorConfig | None = None,
        model: DirichletDetectorModel | None = None,
    ):
        self.config = DetectorConfig() if config is None else config
        if not isinstance(self.config, DetectorConfig):
            raise TypeError(f"config must be a DetectorConfig, got {_short(config)}")
        names = list(classes)
        if not names or not all(isinstance(c, str) for c in names) or len(set(names)) != len(names):
            raise ValueError(f"classes must be a non-empty sequence of distinct str, got {_short(classes)}")
        self.classes = tuple(names)
        if model is None:
            model = DirichletDetectorModel.symmetric(len(names), self.config.true_class_alpha)
        if not isinstance(model, DirichletDetectorModel) or model.n_classes != len(names):
            raise ValueError(
                f"model must be a DirichletDetectorModel over {len(names)} classes, got {_short(model)}"
            )
        self.model = model
        self.occupancy: OccupancyGrid = world.occupancy
        index = {c: i for i, c in enumerate(names)}
        by_id = {o.id: o for o in world.objects}
        objs = [o for o in world.objects if o.cls in index]
        self.object_ids = np.array([o.id for o in objs], dtype=np.int64)
        self.class_index = np.array([index[o.cls] for o in objs], dtype=np.intp)
        self.xy = np.array([o.xy for o in objs], dtype=np.float64).reshape(-1, 2)
        res = self.occupancy.resolution
        self.see_through = [object_see_through(o, by_id.get(o.parent), res) for o in objs]
        # In the map's grid frame once (the map is fixed): visible() runs every frame.
        self._see_through_uv = [_rects_uv(self.occupancy, st) for st in self.see_through]

    def visible(self, pose: ArrayLike) -> NDArray[np.bool_]:
        """(K,) bool over the recognised objects: in range, in the field of view, in sight."""
        p = as_float_array("pose", pose, (3,))
        cfg = self.config
        if self.xy.shape[0] == 0:
            return np.zeros(0, dtype=bool)
        d = self.xy - p[:2]
        r = np.hypot(d[:, 0], d[:, 1])
        bearing = wrap_angles(np.arctan2(d[:, 1], d[:, 0]) - p[2])
        cand = (r >= cfg.min_range) & (r <= cfg.max_range) & (np.abs(bearing) <= 0.5 * cfg.fov)
        idx = np.flatnonzero(cand)
        if idx.size:
            seen = lines_of_sight_from(
                self.occupancy, p[:2], self.xy[idx], [self._see_through_uv[i] for i in idx],
                block_unknown=True,
            )
            cand[idx] = seen
        return cand

    def detect(self, pose: ArrayLike, *, rng: np.random.Generator) -> tuple[tuple[Detection, ...], list[int]]:
        """The detections of one frame from the true ``pose``.

        Returns
        -------
        detections : tuple of Detection
            Noisy range-bearing detections with confidences over ``classes``.
        object_ids : list of int
            The true object id of each detection (-1 for a false positive), for
            evaluation only.
        """
        p = as_float_array("pose", pose, (3,))
        cfg = self.config
        cov = cfg.meas_cov
        std = np.sqrt(np.diag(cov))
        dets: list[Detection] = []
        ids: list[int] = []
        for i in np.flatnonzero(self.visible(p)):
            if cfg.miss_probability > 0.0 and rng.random() < cfg.miss_probability:
                continue
            d = self.xy[i] - p[:2]
            z = np.array([math.hypot(d[0], d[1]), math.atan2(d[1], d[0]) - p[2]])
            z = z + std * rng.standard_normal(2)
            conf = self.model.sample(int(self.class_index[i]), rng=rng)
            dets.append(Detection(range=max(float(z[0]), 1e-3), bearing=float(wrap_angles(z[1])),
                                  meas_cov=cov, confidences=conf))
            ids.append(int(self.object_ids[i]))
        if cfg.false_positive_rate > 0.0:
            for _ in range(int(rng.poisson(cfg.false_positive_rate))):
                r = rng.uniform(cfg.min_range, cfg.max_range)
                b = rng.uniform(-0.5 * cfg.fov, 0.5 * cfg.fov)
                conf = self.model.sample(int(rng.integers(len(self.classes))), rng=rng)
                dets.append(Detection(range=float(r), bearing=float(b), meas_cov=cov, confidences=conf))
                ids.append(-1)
        return tuple(dets), ids
