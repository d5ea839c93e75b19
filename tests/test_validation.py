"""The shared checks: the (2, 2) fast path of check_covariance against the general one."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from semsearch._validation import as_float_array, check_covariance

entries = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


def reference(arr: np.ndarray, allow_singular: bool):
    """check_covariance as it was before the fast path: numpy throughout, eigvalsh."""
    scale = max(float(np.max(np.abs(arr))), 1e-300)
    if not np.all(np.abs(arr - arr.T) <= 1e-9 * scale + 1e-6 * np.abs(arr.T)):
        return "symmetric"
    sym = 0.5 * (arr + arr.T)
    a, b, d = float(sym[0, 0]), float(sym[0, 1]), float(sym[1, 1])
    low = 0.5 * (a + d) - math.hypot(0.5 * (a - d), b)
    tol = 1e-12 * scale
    if low < -tol or (not allow_singular and low <= tol):
        return "definite"
    return sym


def outcome(arr: np.ndarray, allow_singular: bool):
    try:
        return check_covariance("cov", arr, 2, allow_singular=allow_singular)
    except ValueError as exc:
        return "symmetric" if "symmetric" in str(exc) else "definite"


@given(st.lists(entries, min_size=4, max_size=4), st.booleans(), st.booleans())
def test_2x2_fast_path_matches_the_numpy_reference_bit_for_bit(values, symmetric, allow_singular):
    arr = np.array(values).reshape(2, 2)
    if symmetric:
        arr[1, 0] = arr[0, 1]
    got, want = outcome(arr, allow_singular), reference(arr, allow_singular)
    if isinstance(want, str):
        assert got == want
    else:
        assert isinstance(got, np.ndarray) and got.dtype == np.float64 and got.shape == (2, 2)
        assert got.tobytes() == want.tobytes()


@given(st.floats(1e-6, 1e3), st.floats(1e-6, 1e3), st.floats(-1.0, 1.0), st.floats(-1e-7, 1e-7))
def test_2x2_near_symmetric_spd_is_accepted_and_symmetrised(sx, sy, rho, skew):
    off = rho * 0.999 * math.sqrt(sx * sy)
    arr = np.array([[sx, off], [off * (1.0 + skew), sy]])
    got = check_covariance("cov", arr, 2, allow_singular=False)
    assert got[0, 1] == got[1, 0] == 0.5 * (arr[0, 1] + arr[1, 0])
    assert np.all(np.linalg.eigvalsh(got) > 0.0)


def test_2x2_messages_name_the_field_and_the_values():
    with pytest.raises(ValueError, match=r"meas_cov must be symmetric, got \[\[1.0, 0.5\], \[0.0, 1.0\]\]"):
        check_covariance("meas_cov", [[1.0, 0.5], [0.0, 1.0]], 2)
    with pytest.raises(ValueError, match=r"cov must be positive definite, got eigenvalues \[0.0, 2.0\]"):
        check_covariance("cov", [[1.0, 1.0], [1.0, 1.0]], 2, allow_singular=False)
    with pytest.raises(ValueError, match=r"cov must be positive semi-definite, got eigenvalues \[-1.0"):
        check_covariance("cov", [[-1.0, 0.0], [0.0, 1.0]], 2)
    with pytest.raises(ValueError, match=r"cov must have shape \(2, 2\), got shape \(3,\)"):
        check_covariance("cov", [1.0, 0.0, 1.0], 2)
    with pytest.raises(ValueError, match="cov must be finite"):
        check_covariance("cov", [[1.0, np.nan], [np.nan, 1.0]], 2)


def test_as_float_array_rejects_non_finite_and_keeps_float64_arrays():
    x = np.arange(3.0)
    assert as_float_array("x", x) is x  # no copy on the hot path
    with pytest.raises(ValueError, match=r"x must be finite, got \[0.0, inf\]"):
        as_float_array("x", [0.0, np.inf])
