"""ROS 2 messages <-> semsearch types: pure functions, no ROS installation needed.

Every function here is duck typed over the message *fields*, so the same code serves
rclpy messages on a robot (``geometry_msgs.msg.Twist``) and the pure-Python messages of
the `rosbags <https://pypi.org/project/rosbags/>`_ typestore (the ``ros`` extra), which
carry the real ROS 2 Humble definitions and serialise to CDR. Functions that *build*
messages take ``types``, a mapping from the full type name (``"geometry_msgs/msg/Twist"``)
to the message class: ``humble_typestore().types`` for rosbags, :func:`rclpy_types` on a
robot. They construct every message with all its fields as keywords, which both kinds
accept, and give primitive sequences (``OccupancyGrid.data``) the array type that kind of
message uses (``numpy.ndarray`` for rosbags, ``array.array`` for rclpy).

- ``nav_msgs/msg/OccupancyGrid`` <-> :class:`~semsearch.mapping.OccupancyGrid`
  (:func:`grid_from_ros`, :func:`grid_to_ros`);
- ``geometry_msgs/msg/PoseWithCovarianceStamped`` (or ``PoseWithCovariance``) <-> the pose
  mean ``(x, y, yaw)`` and its (3, 3) covariance (:func:`pose_from_ros`, :func:`pose_to_ros`);
- ``vision_msgs/msg/Detection3DArray`` <-> a tuple of :class:`~semsearch.types.Detection`
  (:func:`detections_from_ros`, :func:`detections_to_ros`);
- :class:`~semsearch.types.Command` -> ``geometry_msgs/msg/Twist`` (:func:`command_to_twist`;
  back: :func:`twist_to_velocity`);
- the plan ``Command.path`` <-> ``nav_msgs/msg/Path`` (:func:`path_to_ros`,
  :func:`path_from_ros`);
- the mission status and the declared object <-> ``std_msgs/msg/String`` holding JSON
  (:func:`status_to_ros`, :func:`status_from_ros`);
- the pose -> ``tf2_msgs/msg/TFMessage`` ``map -> base_link`` (:func:`tf_to_ros`).

Conventions (``docs/ros2.md``): the map, poses and plans are in the map frame; detections
are in the frame of their header, which is the robot's base frame unless ``sensor_pose``
says where that frame sits on the base. A detection's position is ``bbox.center.position``
(x forward, y left [m]); its covariance is the (x, y) block of the best hypothesis'
``pose.covariance`` when that block is positive definite, else ``meas_cov``; class names
(``results[].hypothesis.class_id``) resolve to the agent's classes through the prior's
alias table (:mod:`semsearch.prior.aliases`: ``"tv"``, ``"tv_monitor"`` -> ``Television``).
``vision_msgs`` is not in the rosbags typestores: :func:`humble_typestore` registers it
from :data:`VISION_MSGS_HUMBLE`, the message text of vision_msgs 4.1 (ROS 2 Humble,
Apache-2.0).

``Detection2DArray`` is not converted: it needs a depth image and the camera's intrinsics
to give a range, which is the user's detector pipeline, not semsearch's.

Examples
--------
>>> import numpy as np
>>> from types import SimpleNamespace as NS
>>> msg = NS(pose=NS(pose=NS(position=NS(x=1.0, y=2.0, z=0.0),
...                          orientation=NS(x=0.0, y=0.0, z=np.sin(0.25), w=np.cos(0.25))),
...                  covariance=np.diag([0.1, 0.2, 0, 0, 0, 0.3]).ravel()))
>>> mean, cov = pose_from_ros(msg)
>>> np.round(mean, 6).tolist(), np.diag(cov).tolist()
([1.0, 2.0, 0.5], [0.1, 0.2, 0.3])
"""

from __future__ import annotations

import functools
import importlib
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._validation import _short, as_float_array, check_covariance
from semsearch.mapping.grid import OccupancyGrid, _sequence_like, quaternion_to_yaw, yaw_to_quaternion
from semsearch.prior.aliases import DEFAULT_ALIASES, normalise_name
from semsearch.types import Command, Detection

__all__ = [
    "DEFAULT_MEAS_COV",
    "VISION_MSGS_HUMBLE",
    "ClassResolver",
    "command_to_twist",
    "detections_from_ros",
    "detections_to_ros",
    "grid_from_ros",
    "grid_to_ros",
    "humble_typestore",
    "path_from_ros",
    "path_to_ros",
    "pose_from_ros",
    "pose_to_ros",
    "rclpy_types",
    "stamp_from_ros",
    "stamp_to_ros",
    "status_from_ros",
    "status_to_ros",
    "tf_to_ros",
    "twist_to_velocity",
]

#: Default (range, bearing) covariance of a detection [m^2, rad^2] when the message carries
#: none: a depth camera's few centimetres and a tenth of a radian of box-centre jitter.
DEFAULT_MEAS_COV = np.diag([8e-4, 0.01])

#: The vision_msgs 4.1 message definitions (ROS 2 Humble) that the detections use, as
#: ``.msg`` text (comments left out), from ros-perception/vision_msgs (Apache-2.0).
VISION_MSGS_HUMBLE: dict[str, str] = {
    "vision_msgs/msg/ObjectHypothesis": "string class_id\nfloat64 score\n",
    "vision_msgs/msg/ObjectHypothesisWithPose": (
        "vision_msgs/ObjectHypothesis hypothesis\ngeometry_msgs/PoseWithCovariance pose\n"
    ),
    "vision_msgs/msg/BoundingBox3D": "geometry_msgs/Pose center\ngeometry_msgs/Vector3 size\n",
    "vision_msgs/msg/Detection3D": (
        "std_msgs/Header header\nvision_msgs/ObjectHypothesisWithPose[] results\n"
        "vision_msgs/BoundingBox3D bbox\nstring id\n"
    ),
    "vision_msgs/msg/Detection3DArray": "std_msgs/Header header\nvision_msgs/Detection3D[] detections\n",
}


# -- message types ------------------------------------------------------------------------------
@functools.lru_cache(maxsize=1)
def humble_typestore() -> Any:
    """The rosbags typestore of ROS 2 Humble with :data:`VISION_MSGS_HUMBLE` registered.

    Needs the ``ros`` extra (``pip install 'semsearch[ros]'``); built once.

    Raises
    ------
    ImportError
        If rosbags is not installed.
    """
    try:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ImportError(
            "semsearch.ros.humble_typestore needs rosbags: pip install 'semsearch[ros]'"
        ) from exc
    store = get_typestore(Stores.ROS2_HUMBLE)
    extra: dict[str, Any] = {}
    for name, text in VISION_MSGS_HUMBLE.items():
        extra.update(get_types_from_msg(text, name))
    store.register(extra)
    return store


class _RclpyTypes(Mapping[str, Any]):
    """``"pkg/msg/Name"`` -> the rclpy class ``pkg.msg.Name``, imported on first use."""

    def __getitem__(self, name: str) -> Any:
        pkg, kind, cls = _split_type(name)
        try:
            return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)
        except (ImportError, AttributeError) as exc:
            raise KeyError(f"no ROS 2 message type {name!r} importable here: {exc}") from exc

    def __iter__(self) -> Iterator[str]:
        return iter(())

    def __len__(self) -> int:
        return 0


def rclpy_types() -> Mapping[str, Any]:
    """The ``types`` argument for rclpy messages (a sourced ROS 2 installation)."""
    return _RclpyTypes()


def _split_type(name: str) -> tuple[str, str, str]:
    parts = name.split("/") if isinstance(name, str) else []
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"message type must look like 'pkg/msg/Name', got {_short(name)}")
    return parts[0], parts[1], parts[2]


def _cls(types: Mapping[str, Any], name: str) -> Any:
    try:
        return types[name]
    except KeyError:
        raise ValueError(
            f"types has no message type {name!r} (for vision_msgs: humble_typestore())"
        ) from None


def _new(types: Mapping[str, Any], name: str, **fields: Any) -> Any:
    return _cls(types, name)(**fields)


def _sequence_for(cls: Any, field: str, values: NDArray[Any]) -> Any:
    """``values`` as the primitive sequence field ``field`` of message class ``cls`` wants.

    rclpy classes build with defaults and show their type (array.array); rosbags classes
    need every field and use numpy arrays."""
    try:
        proto = getattr(cls(), field)
    except TypeError:
        return values
    return _sequence_like(proto, values)


def stamp_to_ros(t: float, types: Mapping[str, Any]) -> Any:
    """``builtin_interfaces/msg/Time`` of ``t`` [s] >= 0 (rounded to the nanosecond)."""
    t = float(t)
    if not math.isfinite(t) or t < 0.0:
        raise ValueError(f"t must be a finite time >= 0 [s], got {t!r}")
    sec, nanosec = divmod(round(t * 1e9), 10**9)
    return _new(types, "builtin_interfaces/msg/Time", sec=int(sec), nanosec=int(nanosec))


def stamp_from_ros(stamp: Any) -> float:
    """Seconds [s] of a ``builtin_interfaces/msg/Time``-shaped ``stamp`` (``sec``, ``nanosec``)."""
    try:
        return int(stamp.sec) + 1e-9 * int(stamp.nanosec)
    except AttributeError as exc:
        raise ValueError(f"stamp must have sec and nanosec, got {_short(stamp)}") from exc


def _header(types: Mapping[str, Any], t: float, frame_id: str) -> Any:
    if not isinstance(frame_id, str):
        raise TypeError(f"frame_id must be a str, got {_short(frame_id)}")
    return _new(types, "std_msgs/msg/Header", stamp=stamp_to_ros(t, types), frame_id=frame_id)


def _pose_msg(types: Mapping[str, Any], x: float, y: float, yaw: float) -> Any:
    qx, qy, qz, qw = yaw_to_quaternion(float(yaw))
    return _new(
        types,
        "geometry_msgs/msg/Pose",
        position=_new(types, "geometry_msgs/msg/Point", x=float(x), y=float(y), z=0.0),
        orientation=_new(types, "geometry_msgs/msg/Quaternion", x=qx, y=qy, z=qz, w=qw),
    )


def _yaw_of(q: Any, what: str) -> float:
    try:
        qx, qy, qz, qw = float(q.x), float(q.y), float(q.z), float(q.w)
    except AttributeError as exc:
        raise ValueError(f"{what} must have x, y, z, w, got {_short(q)}") from exc
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if not math.isfinite(norm) or norm < 1e-9:
        raise ValueError(f"{what} must be a unit quaternion, got {(qx, qy, qz, qw)}")
    return quaternion_to_yaw(qx / norm, qy / norm, qz / norm, qw / norm)


# -- map ----------------------------------------------------------------------------------------
def grid_from_ros(msg: Any, *, occupied_thresh: float = 0.65, free_thresh: float = 0.25) -> OccupancyGrid:
    """The :class:`~semsearch.mapping.OccupancyGrid` of a ``nav_msgs/msg/OccupancyGrid``
    (:meth:`OccupancyGrid.from_ros <semsearch.mapping.OccupancyGrid.from_ros>`)."""
    return OccupancyGrid.from_ros(msg, occupied_thresh=occupied_thresh, free_thresh=free_thresh)


def grid_to_ros(grid: OccupancyGrid, types: Mapping[str, Any], *, stamp: float = 0.0,
                frame_id: str = "map") -> Any:
    """A new ``nav_msgs/msg/OccupancyGrid`` of ``grid`` (values -1, 0, 100; ``data`` in the
    message kind's array type; ``map_load_time`` = ``stamp`` [s])."""
    if not isinstance(grid, OccupancyGrid):
        raise TypeError(f"grid must be an OccupancyGrid, got {_short(grid)}")
    plain = grid.to_ros()
    info = _new(
        types,
        "nav_msgs/msg/MapMetaData",
        map_load_time=stamp_to_ros(stamp, types),
        resolution=float(grid.resolution),
        width=int(grid.width),
        height=int(grid.height),
        origin=_pose_msg(types, grid.origin[0], grid.origin[1], grid.origin[2]),
    )
    cls = _cls(types, "nav_msgs/msg/OccupancyGrid")
    return cls(header=_header(types, stamp, frame_id), info=info,
               data=_sequence_for(cls, "data", np.asarray(plain.data, dtype=np.int8)))


# -- pose ---------------------------------------------------------------------------------------
def pose_from_ros(msg: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pose mean ``(x [m], y [m], yaw [rad])`` and its (3, 3) covariance from a
    ``geometry_msgs/msg/PoseWithCovarianceStamped`` (or ``PoseWithCovariance``).

    The covariance is the row-major 6x6 ``covariance`` at indices (x, y, yaw) = (0, 1, 5),
    symmetrised. The yaw is the heading of the orientation (its rotation about +z).

    Raises
    ------
    ValueError
        If a field is missing or not finite, or the covariance is not positive
        semi-definite.
    """
    pwc = msg.pose if hasattr(getattr(msg, "pose", None), "covariance") else msg
    try:
        p, q, c = pwc.pose.position, pwc.pose.orientation, pwc.covariance
        x, y = float(p.x), float(p.y)
    except AttributeError as exc:
        raise ValueError(
            f"msg must look like geometry_msgs/PoseWithCovariance[Stamped], got {_short(msg)}: {exc}"
        ) from exc
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"msg pose position must be finite, got {(x, y)}")
    yaw = _yaw_of(q, "msg pose orientation")
    full = np.asarray(c, dtype=np.float64).reshape(-1)
    if full.size != 36:
        raise ValueError(f"msg pose covariance must have 36 entries, got {full.size}")
    sub = full.reshape(6, 6)[np.ix_([0, 1, 5], [0, 1, 5])]
    cov = check_covariance("msg pose covariance (x, y, yaw)", 0.5 * (sub + sub.T), 3, allow_singular=True)
    return np.array([x, y, yaw]), np.array(cov)


def pose_to_ros(mean: ArrayLike, cov: ArrayLike, types: Mapping[str, Any], *, stamp: float = 0.0,
                frame_id: str = "map") -> Any:
    """A ``geometry_msgs/msg/PoseWithCovarianceStamped`` of a pose mean ``(x, y, yaw)``
    [m, m, rad] and (3, 3) covariance (the other entries of the 6x6 are 0)."""
    m = as_float_array("mean", mean, (3,))
    c = check_covariance("cov", cov, 3, allow_singular=True)
    full = np.zeros((6, 6))
    full[np.ix_([0, 1, 5], [0, 1, 5])] = c
    pwc = _new(types, "geometry_msgs/msg/PoseWithCovariance", pose=_pose_msg(types, *m),
               covariance=full.reshape(-1))
    return _new(types, "geometry_msgs/msg/PoseWithCovarianceStamped",
                header=_header(types, stamp, frame_id), pose=pwc)


def tf_to_ros(mean: ArrayLike, types: Mapping[str, Any], *, stamp: float = 0.0, parent: str = "map",
              child: str = "base_link") -> Any:
    """A ``tf2_msgs/msg/TFMessage`` with one transform ``parent -> child`` at pose ``mean``."""
    m = as_float_array("mean", mean, (3,))
    qx, qy, qz, qw = yaw_to_quaternion(float(m[2]))
    tr = _new(
        types,
        "geometry_msgs/msg/Transform",
        translation=_new(types, "geometry_msgs/msg/Vector3", x=float(m[0]), y=float(m[1]), z=0.0),
        rotation=_new(types, "geometry_msgs/msg/Quaternion", x=qx, y=qy, z=qz, w=qw),
    )
    ts = _new(types, "geometry_msgs/msg/TransformStamped", header=_header(types, stamp, parent),
              child_frame_id=child, transform=tr)
    return _new(types, "tf2_msgs/msg/TFMessage", transforms=[ts])


# -- detections ---------------------------------------------------------------------------------
class ClassResolver:
    """Detector class names -> index in the agent's ``classes``, through an alias table.

    A name resolves, in order, to itself when it is one of ``classes``; to the alias
    table's entry for its normalised name (:func:`~semsearch.prior.aliases.normalise_name`)
    when that is one of ``classes``; to the class of ``classes`` with the same normalised
    name. ``labels`` first maps numeric ids (``vision_msgs/LabelInfo``, ``"62"`` ->
    ``"tv"``). Anything else is unknown (None).

    Parameters
    ----------
    classes : sequence of str
        The agent's class vocabulary.
    aliases : mapping str -> str, optional
        Detector name -> class; default the prior's (``prior.aliases``) or
        :data:`~semsearch.prior.aliases.DEFAULT_ALIASES`.
    labels : mapping str -> str, optional
        ``class_id`` -> detector name.

    Examples
    --------
    >>> r = ClassResolver(["Television", "Sofa", "DiningTable"])
    >>> r("tv"), r("TV_Monitor"), r("couch"), r("dining table"), r("zebra")
    (0, 0, 1, 2, None)
    """

    def __init__(self, classes: Sequence[str], aliases: Mapping[str, str] | None = None,
                 labels: Mapping[str, str] | None = None) -> None:
        names = (classes,) if isinstance(classes, str) else tuple(classes)
        if not names or not all(isinstance(c, str) and c for c in names):
            raise ValueError(f"classes must be a non-empty sequence of str, got {_short(classes)}")
        table = DEFAULT_ALIASES if aliases is None else aliases
        if not isinstance(table, Mapping):
            raise TypeError(f"aliases must be a mapping str -> str, got {_short(aliases)}")
        if labels is not None and not isinstance(labels, Mapping):
            raise TypeError(f"labels must be a mapping str -> str, got {_short(labels)}")
        self.classes = names
        self._index = {c: i for i, c in enumerate(names)}
        self._aliases = {normalise_name(str(k)): str(v) for k, v in table.items()}
        self._norm = {normalise_name(c): i for i, c in reversed(list(enumerate(names)))}
        self._labels = {} if labels is None else {str(k): str(v) for k, v in labels.items()}
        self._cache: dict[str, int | None] = {}

    def __call__(self, name: str) -> int | None:
        """The index of ``name`` in ``classes``, or None."""
        try:
            return self._cache[name]
        except KeyError:
            pass
        label = self._labels.get(name, name)
        out = self._index.get(label)
        if out is None:
            key = normalise_name(label)
            alias = self._aliases.get(key)
            out = self._index.get(alias) if alias is not None else None
            if out is None:
                out = self._norm.get(key)
        self._cache[name] = out
        return out


def _xy_to_rb_cov(x: float, y: float, cov_xy: NDArray[np.float64]) -> NDArray[np.float64] | None:
    r = math.hypot(x, y)
    if r < 1e-6:
        return None
    # (x, y) = r (cos b, sin b): J = d(x, y)/d(r, b); cov_rb = J^-1 cov_xy J^-T.
    jinv = np.array([[x / r, y / r], [-y / (r * r), x / (r * r)]])
    out = jinv @ cov_xy @ jinv.T
    return 0.5 * (out + out.T)


def detections_from_ros(
    msg: Any,
    classes: Sequence[str] | ClassResolver,
    *,
    prior: Any = None,
    aliases: Mapping[str, str] | None = None,
    meas_cov: ArrayLike = DEFAULT_MEAS_COV,
    sensor_pose: ArrayLike | None = None,
) -> tuple[Detection, ...]:
    """The :class:`~semsearch.Detection` s of a ``vision_msgs/msg/Detection3DArray``.

    Parameters
    ----------
    msg : Detection3DArray-shaped
        ``detections[].bbox.center.position`` (x forward, y left [m], in the header's
        frame) and ``detections[].results[].hypothesis.{class_id, score}``.
    classes : sequence of str or ClassResolver
        The agent's classes (the order of ``Detection.confidences``).
    prior : SemanticPrior, optional
        Its alias table resolves class names (``prior.aliases``); ``aliases`` overrides.
    meas_cov : (2, 2) array_like
        (range, bearing) covariance [m^2, rad^2] of a detection without a usable one.
    sensor_pose : (3,) array_like, optional
        ``(x [m], y [m], yaw [rad])`` of the detections' frame in the robot's base frame
        (a camera mounted ahead of the base); default: they are in the base frame.

    Returns
    -------
    tuple of Detection
        One per detection with at least one hypothesis of a known class: confidence per
        class = the highest score among its hypotheses of that class (0 for the others),
        range and bearing of the centre from the base origin. Detections of no known
        class are left out.

    Raises
    ------
    ValueError
        If a field is missing, not finite, or a score is negative.
    """
    if isinstance(classes, ClassResolver):
        resolver = classes
    else:
        table = aliases
        if table is None and prior is not None:
            table = prior.aliases
        resolver = ClassResolver(classes, table)
    default_cov = check_covariance("meas_cov", meas_cov, 2, allow_singular=False)
    if sensor_pose is not None:
        sp = as_float_array("sensor_pose", sensor_pose, (3,))
        c, s = math.cos(sp[2]), math.sin(sp[2])
        rot = np.array([[c, -s], [s, c]])
        shift = sp[:2]
    else:
        rot, shift = np.eye(2), np.zeros(2)
    try:
        dets = list(msg.detections)
    except (AttributeError, TypeError) as exc:
        raise ValueError(
            f"msg must look like vision_msgs/Detection3DArray (detections), got {_short(msg)}"
        ) from exc
    out = []
    n = len(resolver.classes)
    for i, det in enumerate(dets):
        conf = np.zeros(n)
        known = False
        best_cov: NDArray[np.float64] | None = None
        best_score = -1.0
        try:
            centre = det.bbox.center.position
            local = np.array([float(centre.x), float(centre.y)])
            results = list(det.results)
        except (AttributeError, TypeError) as exc:
            raise ValueError(
                f"msg.detections[{i}] must have bbox.center.position and results: {exc}"
            ) from exc
        if not np.all(np.isfinite(local)):
            raise ValueError(f"msg.detections[{i}].bbox.center.position must be finite, got {local.tolist()}")
        for hyp in results:
            try:
                name, score = str(hyp.hypothesis.class_id), float(hyp.hypothesis.score)
            except AttributeError as exc:
                raise ValueError(
                    f"msg.detections[{i}].results must hold hypothesis.class_id and .score: {exc}"
                ) from exc
            if not math.isfinite(score) or score < 0.0:
                raise ValueError(
                    f"msg.detections[{i}] score of {name!r} must be finite and >= 0, got {score!r}"
                )
            k = resolver(name)
            if k is None:
                continue
            known = True
            conf[k] = max(conf[k], score)
            pose_cov = getattr(getattr(hyp, "pose", None), "covariance", None)
            if score > best_score and pose_cov is not None:
                full = np.asarray(pose_cov, dtype=np.float64).reshape(-1)
                if full.size == 36:
                    best_score, best_cov = score, full.reshape(6, 6)[:2, :2]
        if not known:
            continue
        xy = rot @ local + shift
        cov_rb = None
        if best_cov is not None and np.all(np.isfinite(best_cov)):
            sym = 0.5 * (best_cov + best_cov.T)
            if np.linalg.eigvalsh(sym)[0] > 0.0:
                cov_rb = _xy_to_rb_cov(xy[0], xy[1], rot @ sym @ rot.T)
        if cov_rb is None or np.linalg.eigvalsh(cov_rb)[0] <= 0.0:
            cov_rb = default_cov
        out.append(Detection(range=math.hypot(xy[0], xy[1]), bearing=math.atan2(xy[1], xy[0]),
                             meas_cov=cov_rb, confidences=conf))
    return tuple(out)


def detections_to_ros(
    detections: Sequence[Detection],
    classes: Sequence[str],
    types: Mapping[str, Any],
    *,
    stamp: float = 0.0,
    frame_id: str = "base_link",
) -> Any:
    """A ``vision_msgs/msg/Detection3DArray`` of range-bearing detections (robot frame).

    Per detection: ``bbox.center`` at ``range * (cos bearing, sin bearing)`` [m] (size 0:
    unknown), one hypothesis per class of ``classes`` with its confidence as ``score``,
    and the (x, y) covariance of the centre (the range-bearing covariance through the
    Jacobian of the polar map) in each hypothesis' ``pose.covariance``, so that
    :func:`detections_from_ros` gives the detections back.
    """
    names = tuple(classes)
    header = _header(types, stamp, frame_id)
    out = []
    for i, d in enumerate(detections):
        if not isinstance(d, Detection):
            raise TypeError(f"detections[{i}] must be a Detection, got {_short(d)}")
        if d.confidences.shape != (len(names),):
            raise ValueError(
                f"detections[{i}].confidences must have one entry per class ({len(names)}), "
                f"got shape {d.confidences.shape}"
            )
        c, s = math.cos(d.bearing), math.sin(d.bearing)
        x, y = d.range * c, d.range * s
        jac = np.array([[c, -d.range * s], [s, d.range * c]])
        full = np.zeros((6, 6))
        full[:2, :2] = jac @ d.meas_cov @ jac.T
        pwc = _new(types, "geometry_msgs/msg/PoseWithCovariance", pose=_pose_msg(types, x, y, 0.0),
                   covariance=full.reshape(-1))
        results = [
            _new(types, "vision_msgs/msg/ObjectHypothesisWithPose",
                 hypothesis=_new(types, "vision_msgs/msg/ObjectHypothesis", class_id=name, score=float(p)),
                 pose=pwc)
            for name, p in zip(names, d.confidences)
        ]
        bbox = _new(types, "vision_msgs/msg/BoundingBox3D", center=_pose_msg(types, x, y, 0.0),
                    size=_new(types, "geometry_msgs/msg/Vector3", x=0.0, y=0.0, z=0.0))
        out.append(_new(types, "vision_msgs/msg/Detection3D", header=header, results=results, bbox=bbox,
                        id=""))
    return _new(types, "vision_msgs/msg/Detection3DArray", header=header, detections=out)


# -- commands, plans, status --------------------------------------------------------------------
def command_to_twist(command: Command, types: Mapping[str, Any]) -> Any:
    """``geometry_msgs/msg/Twist`` of a command: ``linear.x = v`` [m/s], ``angular.z = omega``
    [rad/s], the rest 0."""
    if not isinstance(command, Command):
        raise TypeError(f"command must be a Command, got {_short(command)}")
    v3 = "geometry_msgs/msg/Vector3"
    return _new(types, "geometry_msgs/msg/Twist",
                linear=_new(types, v3, x=float(command.v), y=0.0, z=0.0),
                angular=_new(types, v3, x=0.0, y=0.0, z=float(command.omega)))


def twist_to_velocity(msg: Any) -> tuple[float, float]:
    """``(v [m/s], omega [rad/s])`` of a ``geometry_msgs/msg/Twist`` (``linear.x``, ``angular.z``)."""
    try:
        return float(msg.linear.x), float(msg.angular.z)
    except AttributeError as exc:
        raise ValueError(f"msg must look like geometry_msgs/Twist, got {_short(msg)}") from exc


def path_to_ros(path: ArrayLike, types: Mapping[str, Any], *, stamp: float = 0.0,
                frame_id: str = "map") -> Any:
    """``nav_msgs/msg/Path`` of a plan ``(N, 2)`` [m]; each pose faces the next point (the
    last keeps the heading of the segment before it; a single point faces +x)."""
    xy = as_float_array("path", path)
    if xy.size == 0:
        xy = np.zeros((0, 2))
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ValueError(f"path must have shape (N, 2) [m], got shape {xy.shape}")
    header = _header(types, stamp, frame_id)
    yaws = np.zeros(len(xy))
    if len(xy) > 1:
        d = np.diff(xy, axis=0)
        yaws[:-1] = np.arctan2(d[:, 1], d[:, 0])
        yaws[-1] = yaws[-2]
    poses = [_new(types, "geometry_msgs/msg/PoseStamped", header=header, pose=_pose_msg(types, x, y, a))
             for (x, y), a in zip(xy, yaws)]
    return _new(types, "nav_msgs/msg/Path", header=header, poses=poses)


def path_from_ros(msg: Any) -> NDArray[np.float64]:
    """The ``(N, 2)`` points [m] of a ``nav_msgs/msg/Path``."""
    try:
        pts = [(float(p.pose.position.x), float(p.pose.position.y)) for p in msg.poses]
    except AttributeError as exc:
        raise ValueError(f"msg must look like nav_msgs/Path, got {_short(msg)}") from exc
    return np.array(pts, dtype=np.float64).reshape(-1, 2)


def status_to_ros(command: Command, types: Mapping[str, Any]) -> Any:
    """``std_msgs/msg/String`` with the mission status as JSON: ``{"status": ...}`` and, once
    the agent declares, ``"declared"`` (:meth:`Declaration.to_dict
    <semsearch.types.Declaration.to_dict>`: id, class, probability, mean and covariance in
    the map frame)."""
    if not isinstance(command, Command):
        raise TypeError(f"command must be a Command, got {_short(command)}")
    doc: dict[str, Any] = {"status": command.status}
    if command.declared is not None:
        doc["declared"] = command.declared.to_dict()
    return _new(types, "std_msgs/msg/String", data=json.dumps(doc))


def status_from_ros(msg: Any) -> dict[str, Any]:
    """``{"status": str, "declared": dict or None}`` of a ``/search_status`` string (JSON as
    :func:`status_to_ros` writes it, or a plain status word)."""
    text = str(getattr(msg, "data", msg))
    try:
        doc = json.loads(text)
    except json.JSONDecodeError:
        doc = None
    if isinstance(doc, dict) and isinstance(doc.get("status"), str):
        return {"status": doc["status"], "declared": doc.get("declared")}
    return {"status": text.split(" ", 1)[0] if text else "", "declared": None}
