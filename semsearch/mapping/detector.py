"""The object detector's uncertainty model: a Dirichlet per true class.

Qian, Fu, Xiao, Section "Semantic SLAM", eq. "Bayes theorem object class": the detector
output L (a confidence per class) given the true class c is Dirichlet(alpha_c), and an
object's class belief is updated by Bayes' rule, p_t(c) proportional to
p(L_t | c) p_{t-1}(c).

Detector outputs are first scaled to sum to one, clipped to :data:`CONFIDENCE_FLOOR` and
renormalised (the Dirichlet density lives on the open simplex; a detector reports exact
zeros and scores that need not sum to one).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semsearch._lazy import lazy_module
from semsearch._validation import _short, as_float_array, check_finite_scalar, readonly

if TYPE_CHECKING:
    from scipy import special
else:
    special = lazy_module("scipy.special")

__all__ = ["CONFIDENCE_FLOOR", "DirichletDetectorModel", "normalise_confidences"]

CONFIDENCE_FLOOR: float = 1e-6
"""Smallest confidence (after scaling to sum one) a detector output is clipped to [1]."""


def normalise_confidences(
    confidences: ArrayLike, n_classes: int | None = None
) -> NDArray[np.float64]:
    """Normalise detector confidences, clip them to :data:`CONFIDENCE_FLOOR`, renormalise.

    Scaling all confidences by a positive factor does not change the result.

    Parameters
    ----------
    confidences : (C,) or (N, C) array_like
        Detector confidences per class, finite and >= 0; they need not sum to one, and
        all zeros is allowed (it becomes the uniform distribution).
    n_classes : int, optional
        Expected length C of the last axis.

    Returns
    -------
    (C,) or (N, C) ndarray of float64
        Each row >= about ``CONFIDENCE_FLOOR`` and summing to one.

    Raises
    ------
    ValueError
        If the confidences are not finite, are negative or have the wrong length.

    Examples
    --------
    >>> L = normalise_confidences([2.0, 0.0, 2.0])
    >>> L.round(3).tolist(), bool(L[1] > 0), float(L.sum())
    ([0.5, 0.0, 0.5], True, 1.0)
    """
    arr = as_float_array("confidences", confidences)
    if arr.ndim not in (1, 2) or arr.shape[-1] == 0:
        raise ValueError(f"confidences must have shape (C,) or (N, C), got shape {arr.shape}")
    if n_classes is not None and arr.shape[-1] != n_classes:
        raise ValueError(
            f"confidences must have length {n_classes} (one per class), got length {arr.shape[-1]}"
        )
    if np.any(arr < 0.0):
        raise ValueError(f"confidences must be >= 0, got {_short(arr.tolist())}")
    return _normalise(arr)


def _normalise(arr: NDArray[np.float64]) -> NDArray[np.float64]:
    """normalise_confidences without its checks: ``arr`` is finite float64, >= 0, (C,) or (N, C)."""
    total = arr.sum(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        scaled = np.where(total > 0.0, arr / total, 1.0 / arr.shape[-1])
    clipped = np.maximum(scaled, CONFIDENCE_FLOOR)
    return clipped / clipped.sum(axis=-1, keepdims=True)


def _dirichlet_log_norm(alphas: NDArray[np.float64]) -> NDArray[np.float64]:
    """log B(alphas[c])^-1 for every row c: the Dirichlet densities' normalisers, (C,)."""
    out: NDArray[np.float64] = special.gammaln(alphas.sum(axis=1)) - special.gammaln(alphas).sum(axis=1)
    return out


def _inverse_digamma(y: NDArray[np.float64], n_newton: int = 6) -> NDArray[np.float64]:
    """x with digamma(x) = y (Minka 2000, Appendix C: an initial guess and Newton steps)."""
    x = np.where(y >= -2.22, np.exp(y) + 0.5, -1.0 / (y - special.digamma(1.0)))
    for _ in range(n_newton):
        x = x - (special.digamma(x) - y) / special.polygamma(1, x)
    return np.asarray(x, dtype=np.float64)


def _dirichlet_mean_loglik(alpha: NDArray[np.float64], logp_mean: NDArray[np.float64]) -> float:
    """Mean log-likelihood of Dir(alpha) given the mean log-proportions."""
    return float(special.gammaln(alpha.sum()) - special.gammaln(alpha).sum() + (alpha - 1.0) @ logp_mean)


def _fit_dirichlet(
    logp_mean: NDArray[np.float64], alpha0: NDArray[np.float64], max_iter: int, tol: float
) -> tuple[NDArray[np.float64], bool]:
    """Dirichlet MLE from mean log-proportions; returns (alpha, converged).

    Newton steps on the (concave) log-likelihood, whose Hessian is diagonal plus rank one
    (Minka 2000, section 1); whenever a step would leave alpha > 0 or lower the
    likelihood, Minka's fixed point psi(a_k) = psi(sum a) + mean log p_k, which never
    lowers it, is taken instead.
    """
    alpha = alpha0
    f = _dirichlet_mean_loglik(alpha, logp_mean)
    for _ in range(max_iter):
        total = alpha.sum()
        grad = special.digamma(total) - special.digamma(alpha) + logp_mean
        q = -special.polygamma(1, alpha)
        b = np.sum(grad / q) / (1.0 / special.polygamma(1, total) + np.sum(1.0 / q))
        new = alpha - (grad - b) / q
        f_new = _dirichlet_mean_loglik(new, logp_mean) if np.all(new > 0.0) else -np.inf
        if not f_new >= f:
            new = _inverse_digamma(special.digamma(total) + logp_mean)
            f_new = _dirichlet_mean_loglik(new, logp_mean)
        if np.max(np.abs(new - alpha) / alpha) < tol:
            return new, True
        alpha, f = new, f_new
    return alpha, False


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class DirichletDetectorModel:
    """p(L | c) = Dirichlet(L; alphas[c]): the detector output L given the true class c.

    Parameters
    ----------
    alphas : (C, C) array_like
        Row c holds the Dirichlet parameters (all finite and > 0) of the detector output
        when the true class is c.

    Notes
    -----
    Qian, Fu, Xiao, eq. "Bayes theorem object class". The authors' own code uses
    alpha_c = 1 everywhere except alpha_c[c] = 1.1 (:meth:`symmetric`); :meth:`fit`
    calibrates alphas from labelled detector outputs instead. Detector outputs are
    clipped to :data:`CONFIDENCE_FLOOR` and renormalised before the density is evaluated
    (:func:`normalise_confidences`).

    Examples
    --------
    >>> model = DirichletDetectorModel.symmetric(3)
    >>> model.alphas[0].tolist()
    [1.1, 1.0, 1.0]
    >>> post = model.update([1/3, 1/3, 1/3], [0.9, 0.05, 0.05])
    >>> int(post.argmax()), round(float(post.sum()), 12)
    (0, 1.0)
    """

    alphas: NDArray[np.float64]
    #: :func:`_dirichlet_log_norm` of ``alphas`` and ``alphas - 1`` transposed, kept: the
    #: C x C gammaln would otherwise run for every detection.
    _log_norm: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _alphas_m1_t: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        arr = as_float_array("alphas", self.alphas, (None, None))
        if arr.shape[0] != arr.shape[1] or arr.shape[0] == 0:
            raise ValueError(f"alphas must have shape (C, C) with C >= 1, got shape {arr.shape}")
        if np.any(arr <= 0.0):
            raise ValueError(f"alphas must be > 0, got {_short(arr.tolist())}")
        object.__setattr__(self, "alphas", readonly(arr.copy()))
        object.__setattr__(self, "_log_norm", readonly(_dirichlet_log_norm(self.alphas)))
        object.__setattr__(self, "_alphas_m1_t", readonly((self.alphas - 1.0).T))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, DirichletDetectorModel):
            return NotImplemented
        return bool(np.array_equal(self.alphas, other.alphas))

    __hash__ = None  # type: ignore[assignment]

    @property
    def n_classes(self) -> int:
        """Number of classes C."""
        return int(self.alphas.shape[0])

    @classmethod
    def symmetric(cls, n_classes: int, true_class_alpha: float = 1.1) -> DirichletDetectorModel:
        """The authors' model: alpha = 1 everywhere and ``true_class_alpha`` on the diagonal.

        Parameters
        ----------
        n_classes : int
            Number of classes C >= 1.
        true_class_alpha : float
            Dirichlet parameter of the true class (> 0; > 1 makes the detector informative).

        Returns
        -------
        DirichletDetectorModel

        Examples
        --------
        >>> DirichletDetectorModel.symmetric(2, true_class_alpha=2.0).alphas.tolist()
        [[2.0, 1.0], [1.0, 2.0]]
        """
        if isinstance(n_classes, bool) or not isinstance(n_classes, (int, np.integer)):
            raise TypeError(f"n_classes must be an int, got {_short(n_classes)}")
        if n_classes < 1:
            raise ValueError(f"n_classes must be >= 1, got {n_classes!r}")
        a = check_finite_scalar("true_class_alpha", true_class_alpha)
        if a <= 0.0:
            raise ValueError(f"true_class_alpha must be > 0, got {a!r}")
        alphas = np.ones((int(n_classes), int(n_classes)))
        np.fill_diagonal(alphas, a)
        return cls(alphas=alphas)

    def log_likelihood(self, confidences: ArrayLike) -> NDArray[np.float64]:
        """log p(L | c) for every class c.

        Parameters
        ----------
        confidences : (C,) array_like
            One detector output L (>= 0; floored and renormalised first).

        Returns
        -------
        (C,) ndarray of float64
            Entry c is log Dirichlet(L; alphas[c]).

        Examples
        --------
        >>> model = DirichletDetectorModel.symmetric(2, true_class_alpha=2.0)
        >>> model.log_likelihood([0.75, 0.25]).round(4).tolist()
        [0.4055, -0.6931]
        """
        L = normalise_confidences(confidences, self.n_classes)
        if L.ndim != 1:
            raise ValueError(
                f"confidences must have shape ({self.n_classes},), got shape {L.shape}"
            )
        return self._log_dirichlet(L)

    def update(self, prior: ArrayLike, confidences: ArrayLike) -> NDArray[np.float64]:
        """Bayes' rule for the class belief: posterior(c) proportional to p(L | c) prior(c).

        Parameters
        ----------
        prior : (C,) array_like
            Prior class probabilities, >= 0 with a positive sum (renormalised).
        confidences : (C,) array_like
            One detector output L (>= 0; floored and renormalised first).

        Returns
        -------
        (C,) ndarray of float64
            Posterior class probabilities, summing to one.

        Notes
        -----
        Computed in log space (the maximum subtracted before ``exp``), so long runs of confident detections do
        not underflow. Qian, Fu, Xiao, eq. "Bayes theorem object class".

        Examples
        --------
        >>> model = DirichletDetectorModel.symmetric(2, true_class_alpha=2.0)
        >>> model.update([0.5, 0.5], [0.75, 0.25]).tolist()
        [0.75, 0.25]
        """
        p = as_float_array("prior", prior, (self.n_classes,))
        if np.any(p < 0.0) or p.sum() <= 0.0:
            raise ValueError(f"prior must be >= 0 with a positive sum, got {_short(p.tolist())}")
        return self._posterior(p, self.log_likelihood(confidences))

    def _update_unchecked(
        self, p: NDArray[np.float64], confidences: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """:meth:`update` without its checks, for callers that validated at their boundary
        (the object map: a belief it made, a :class:`~semsearch.types.Detection`'s confidences).

        ``p``: (C,) float64 >= 0 with a positive sum; ``confidences``: (C,) float64, finite, >= 0.
        """
        return self._posterior(p, self._log_likelihood_unchecked(confidences))

    def _log_likelihood_unchecked(self, confidences: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`log_likelihood` of a checked (C,) or (N, C) confidences array: (C,) or (N, C)."""
        return self._log_dirichlet(_normalise(confidences))

    def _log_dirichlet(self, L: NDArray[np.float64]) -> NDArray[np.float64]:
        """log Dir(L; alphas[c]) for every class c of normalised (..., C) outputs L."""
        out: NDArray[np.float64] = self._log_norm + np.log(L) @ self._alphas_m1_t
        return out

    def _posterior(self, p: NDArray[np.float64], loglik: NDArray[np.float64]) -> NDArray[np.float64]:
        with np.errstate(divide="ignore"):
            log_post = np.log(p / p.sum()) + loglik
        # logsumexp by hand: scipy's costs tens of microseconds on a 50-vector, and this
        # runs once per detection.
        post: NDArray[np.float64] = np.exp(log_post - np.max(log_post))
        return post / post.sum()

    def sample(self, true_class: int, *, rng: np.random.Generator,
               size: int | None = None) -> NDArray[np.float64]:
        """Draw detector outputs for an object of class ``true_class`` (for simulators).

        Parameters
        ----------
        true_class : int
            The true class c in [0, C).
        rng : numpy.random.Generator
            Source of randomness.
        size : int, optional
            Number of draws; None draws one.

        Returns
        -------
        (C,) or (size, C) ndarray of float64
            Draws from Dirichlet(alphas[true_class]), each summing to one.

        Examples
        --------
        >>> model = DirichletDetectorModel.symmetric(3)
        >>> L = model.sample(1, rng=np.random.default_rng(0))
        >>> L.shape, bool(np.isclose(L.sum(), 1.0))
        ((3,), True)
        """
        c = self._check_class("true_class", true_class)
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {_short(rng)}")
        out: NDArray[np.float64] = rng.dirichlet(self.alphas[c], size=size)
        return out

    def _check_class(self, name: str, value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise TypeError(f"{name} must be an int class index, got {_short(value)}")
        if not 0 <= int(value) < self.n_classes:
            raise ValueError(f"{name} must lie in [0, {self.n_classes}), got {int(value)!r}")
        return int(value)

    @classmethod
    def fit(cls, confidences: ArrayLike, labels: ArrayLike, *, max_iter: int = 10_000,
            tol: float = 1e-9) -> DirichletDetectorModel:
        """Maximum-likelihood alphas from labelled detector outputs (calibrate a detector).

        Parameters
        ----------
        confidences : (N, C) array_like
            Detector outputs (>= 0; each row floored and renormalised first).
        labels : (N,) array_like of int
            True class of each row, in [0, C). Every class needs at least two rows that
            are not all equal.
        max_iter : int
            Maximum iterations per class.
        tol : float
            Stop when no alpha changes by more than this relative amount.

        Returns
        -------
        DirichletDetectorModel

        Raises
        ------
        ValueError
            On bad shapes or labels, a class with fewer than two distinct outputs, or when
            the iteration does not converge (the data do not determine a finite MLE).

        Notes
        -----
        Per class, the maximum of the Dirichlet log-likelihood (T. Minka, "Estimating a
        Dirichlet distribution", 2000) from a moment-matching start: Newton steps (the
        Hessian is diagonal plus rank one), falling back to Minka's fixed point
        psi(alpha_k) = psi(sum_j alpha_j) + mean_n log L_nk whenever a Newton step would
        not increase the likelihood.

        Examples
        --------
        >>> truth = DirichletDetectorModel(alphas=[[8.0, 2.0], [1.0, 5.0]])
        >>> rng = np.random.default_rng(0)
        >>> L = np.vstack([truth.sample(c, rng=rng, size=4000) for c in (0, 1)])
        >>> fitted = DirichletDetectorModel.fit(L, np.repeat([0, 1], 4000))
        >>> bool(np.allclose(fitted.alphas, truth.alphas, rtol=0.1))
        True
        """
        arr = as_float_array("confidences", confidences, (None, None))
        if arr.shape[1] == 0 or arr.shape[0] == 0:
            raise ValueError(f"confidences must have shape (N, C) with N, C >= 1, got {arr.shape}")
        n, n_cls = arr.shape
        lab = np.asarray(labels)
        if lab.shape != (n,):
            raise ValueError(f"labels must have shape ({n},), got shape {lab.shape}")
        if lab.dtype == bool or not np.issubdtype(lab.dtype, np.integer):
            raise TypeError(f"labels must be integers, got dtype {lab.dtype}")
        bad = (lab < 0) | (lab >= n_cls)
        if np.any(bad):
            raise ValueError(f"labels must lie in [0, {n_cls}), got {int(lab[bad][0])!r}")
        L = normalise_confidences(arr, n_cls)
        alphas = np.empty((n_cls, n_cls))
        for c in range(n_cls):
            rows = L[lab == c]
            if n_cls == 1 and rows.shape[0] >= 1:
                alphas[c] = 1.0  # one class: the likelihood does not depend on alpha
                continue
            if rows.shape[0] < 2 or np.all(rows == rows[0]):
                raise ValueError(
                    f"labels must give class {c} at least two distinct detector outputs, "
                    f"got {rows.shape[0]} rows"
                )
            mean = rows.mean(axis=0)
            second = (rows**2).mean(axis=0)
            var = second - mean**2
            with np.errstate(divide="ignore", invalid="ignore"):
                precision = (mean - second) / var
            precision = precision[np.isfinite(precision) & (precision > 0)]
            s = float(np.median(precision)) if precision.size else 1.0
            alpha, ok = _fit_dirichlet(np.log(rows).mean(axis=0), s * mean, max_iter, tol)
            if not ok or not np.all(np.isfinite(alpha)):
                raise ValueError(
                    f"Dirichlet fit for class {c} did not converge in max_iter={max_iter} "
                    f"iterations (last alphas {_short(alpha.tolist())})"
                )
            alphas[c] = alpha
        return cls(alphas=alphas)
