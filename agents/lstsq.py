"""`numpy.linalg.lstsq(a, b, rcond=None)[0]` for the small real systems the agents solve.

The track fits solve thousands of tiny least-squares problems per run, where the
public wrapper's generic checks and result coercions cost more than LAPACK's
solve. This calls the same gufunc (`gelsd`) with the same default cut-off and
the same error handling, so the solution is the same, bit for bit; anything
but a non-empty float64 system goes through `numpy.linalg.lstsq` itself.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

try:  # numpy's private LAPACK gufuncs: fall back to the public function without them
    from numpy.linalg import _umath_linalg
except ImportError:  # pragma: no cover - other numpy layouts
    _umath_linalg = None

_EPS = float(np.finfo(np.float64).eps)


def _raise_lstsq(err: object, flag: object) -> None:
    raise np.linalg.LinAlgError("SVD did not converge in Linear Least Squares")


def lstsq_solution(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """The minimum-norm least-squares solution x of a @ x = b (b of shape (M,) or (M, K))."""
    if (
        _umath_linalg is None
        or type(a) is not np.ndarray
        or type(b) is not np.ndarray
        or a.dtype != np.float64
        or b.dtype != np.float64
        or a.ndim != 2
        or b.ndim not in (1, 2)
        or a.shape[0] == 0
        or a.shape[0] != b.shape[0]
        or (b.ndim == 2 and b.shape[1] == 0)
    ):
        return np.linalg.lstsq(a, b, rcond=None)[0]
    m, n = a.shape
    bb = b[:, None] if b.ndim == 1 else b
    with np.errstate(
        call=_raise_lstsq, invalid="call", over="ignore", divide="ignore", under="ignore"
    ):
        x = _umath_linalg.lstsq(a, bb, _EPS * max(n, m), signature="ddd->ddid")[0]
    return x[:, 0] if b.ndim == 1 else x
