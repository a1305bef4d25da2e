"""Event times and extremes from the continuous solution, not from the integrator's steps.

The loggers sample every integrator step (up to ``max_step_size`` apart). Between two
samples the true features follow the simulated motion; their time derivative at every
sample is known in closed form from the camera's realised twist (App. A:
d/dt m̄ = −v_c + [m̄]ₓ ω_c, then p = A m̄/z, eq. 8), so a cubic Hermite interpolant through
the samples matches the solution to third order in the step — the order of the RK3
integrator. The convergence time, the field-of-view exit time and the largest retreat are
found on that interpolant by bisection / by the cubic's extremum.
"""

from __future__ import annotations

import numpy as np

from ..core.camera_model import feature_rates, point_rates


class CubicHermite:
    """Piecewise cubic Hermite interpolant of samples ``y`` (N, n) with slopes ``dy`` at
    strictly increasing times ``t`` (N,)."""

    def __init__(self, t, y, dy):
        self.t = np.asarray(t, dtype=float)
        self.y = np.asarray(y, dtype=float).reshape(len(self.t), -1)
        self.dy = np.asarray(dy, dtype=float).reshape(len(self.t), -1)

    def __call__(self, time: float, k: int | None = None) -> np.ndarray:
        """Value at ``time`` (in interval ``k`` = [t_k, t_{k+1}] if given)."""
        if k is None:
            k = int(np.clip(np.searchsorted(self.t, time) - 1, 0, len(self.t) - 2))
        h = self.t[k + 1] - self.t[k]
        s = (time - self.t[k]) / h
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        return h00 * self.y[k] + h10 * h * self.dy[k] + h01 * self.y[k + 1] + h11 * h * self.dy[k + 1]

    def interval_max(self, k: int, column: int = 0) -> tuple[float, float]:
        """(time, value) of the maximum of one column over [t_k, t_{k+1}]."""
        h = self.t[k + 1] - self.t[k]
        p0, p1 = self.y[k, column], self.y[k + 1, column]
        m0, m1 = h * self.dy[k, column], h * self.dy[k + 1, column]
        # c(s) = a s³ + b s² + c s + d; c'(s) = 3a s² + 2b s + c
        a = 2 * p0 + m0 - 2 * p1 + m1
        b = -3 * p0 - 2 * m0 + 3 * p1 - m1
        roots = [r.real for r in np.roots([3 * a, 2 * b, m0]) if abs(r.imag) < 1e-12 and 0 < r.real < 1] \
            if abs(a) + abs(b) > 0 else []
        candidates = [0.0, 1.0, *roots]
        values = [a * s**3 + b * s**2 + m0 * s + p0 for s in candidates]
        i = int(np.argmax(values))
        return float(self.t[k] + candidates[i] * h), float(values[i])


def bisect(f, a: float, b: float, tol_s: float = 1e-7) -> float:
    """A root of ``f`` in [a, b] where f(a) ≥ 0 > f(b) (or the reverse), to ``tol_s``."""
    fa = f(a)
    while b - a > tol_s:
        mid = 0.5 * (a + b)
        if (f(mid) >= 0) == (fa >= 0):
            a, fa = mid, f(mid)
        else:
            b = mid
    return 0.5 * (a + b)


def _points_and_twists(A, logs: dict, twist_key: str):
    """(m̄_i per logged sample (S, 4, 3) in the camera frame, m — rebuilt from the features
    and point depths; NaN rows where a point is not in front — and the realised twists
    (S, 6)); None when the logs lack the twist or the depths."""
    if twist_key not in logs or "point_depths" not in logs or len(logs["t"]) < 2:
        return None
    p = np.asarray(logs["features"], dtype=float).reshape(-1, 4, 2)
    z = np.asarray(logs["point_depths"], dtype=float)
    ok = np.all(np.isfinite(p.reshape(len(p), -1)), axis=1) & np.all(z > 0, axis=1)
    m = np.concatenate([p, np.ones(p.shape[:2] + (1,))], axis=2) @ np.linalg.inv(np.asarray(A, dtype=float)).T
    P = m * z[:, :, None]
    P[~ok] = np.nan
    return P, np.asarray(logs[twist_key], dtype=float)


def feature_interpolant(A, logs: dict, twist_key: str) -> CubicHermite | None:
    """Hermite interpolant of the true features (``logs['features']``) with slopes from the
    point depths and the realised camera twist ``logs[twist_key]``; None if not logged."""
    samples = _points_and_twists(A, logs, twist_key)
    if samples is None:
        return None
    P, twists = samples
    with np.errstate(invalid="ignore"):
        rates = feature_rates(A, P, twists)  # NaN where a point was not in front
    return CubicHermite(logs["t"], logs["features"], rates)


def depth_interpolant(A, logs: dict, twist_key: str) -> CubicHermite | None:
    """Hermite interpolant of the mean point depth (m) with its rate from the twist."""
    samples = _points_and_twists(A, logs, twist_key)
    if samples is None:
        return None
    P, twists = samples
    return CubicHermite(logs["t"], P[:, :, 2].mean(axis=1), point_rates(P, twists)[:, :, 2].mean(axis=1))


def refined_time_to_converge(interp: CubicHermite, goal, threshold_px: float, error_px) -> float | None:
    """First time after which max_j |p_j − p_j*| stays below the threshold, located on the
    interpolant inside the step where the logged error last crosses it."""
    above = np.flatnonzero(np.asarray(error_px) >= threshold_px)
    if len(above) == 0:
        return float(interp.t[0])
    k = int(above[-1])
    if k == len(interp.t) - 1:
        return None
    if not (np.all(np.isfinite(interp.dy[k])) and np.all(np.isfinite(interp.dy[k + 1]))):
        return float(interp.t[k + 1])
    goal = np.asarray(goal, dtype=float)
    return bisect(lambda t: float(np.max(np.abs(interp(t, k) - goal))) - threshold_px, interp.t[k], interp.t[k + 1])


def refined_fov_exit_time(interp: CubicHermite, bounds, t_detected: float) -> float:
    """When the border margin first reached 0, inside the step that ended at ``t_detected``."""
    k = int(np.searchsorted(interp.t, t_detected)) - 1
    if k < 0 or k + 1 >= len(interp.t) or not np.all(np.isfinite(interp.dy[k:k + 2])):
        return float(t_detected)
    margin = lambda t: bounds.border_margin(interp(t, k))  # noqa: E731
    if margin(interp.t[k]) <= 0:
        return float(interp.t[k])
    return bisect(margin, interp.t[k], interp.t[k + 1])


def refined_max(interp: CubicHermite) -> float:
    """The largest value of a one-column interpolant: the cubic's maximum in the intervals
    next to the largest sample."""
    y = interp.y[:, 0]
    ok = np.isfinite(y) & np.isfinite(interp.dy[:, 0])
    if not ok.any():
        return float(np.nanmax(y))
    k = int(np.nanargmax(np.where(ok, y, -np.inf)))
    best = float(y[k])
    for j in (k - 1, k):
        if 0 <= j < len(y) - 1 and ok[j] and ok[j + 1]:
            best = max(best, interp.interval_max(j)[1])
    return best


__all__ = ["CubicHermite", "bisect", "depth_interpolant", "feature_interpolant", "refined_fov_exit_time",
           "refined_max", "refined_time_to_converge"]
