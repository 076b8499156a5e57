"""Time laws: the time t(s) a phase profile implies, its duration, and sampling at given times.

:class:`ConstantAccelerationTimeLaw` is the law of a :class:`toppbench.methods.solution.PhaseProfile`
(constant s̈ between knots), :class:`HermiteTimeLaw` that of a
:class:`toppbench.methods.solution.SmoothPhaseProfile` (cubic Hermite ṡ², integrated by
quadrature in compiled code).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from toppbench.methods.phase_plane.kernels import hermite


class Knots(Protocol):
    """What a time law reads of a phase profile: knots s (K,) and path speeds ṡ (K,)."""

    @property
    def s(self) -> np.ndarray: ...

    @property
    def path_velocity(self) -> np.ndarray: ...


class SmoothKnots(Knots, Protocol):
    """A smooth profile's knots, with the one-sided s̈ of every interval (K-1,) at its ends."""

    @property
    def path_acceleration_start(self) -> np.ndarray: ...

    @property
    def path_acceleration_end(self) -> np.ndarray: ...


class TimeLaw:
    """What every time law offers: knot times, the duration, sampling at given times.

    Attributes
    ----------
    s, path_velocity
        The profile's knots and path speeds, shape (K,).
    knot_times
        Time at each knot, shape (K,), from 0 to the duration.
    """

    s: np.ndarray
    path_velocity: np.ndarray
    knot_times: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.knot_times[-1])

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """s, ṡ, s̈ at the given times (clipped to [0, duration]), each of shape (M,).

        At a sample time on a knot, s̈ is the one of the interval starting there (the last
        interval's at the final time).
        """
        raise NotImplementedError

    def uniform_times(self, dt: float | None = None, count: int | None = None) -> np.ndarray:
        """Times from 0 to the duration, both included: step ``dt``, or ``count`` samples."""
        if count is None:
            if dt is None or dt <= 0.0:
                raise ValueError("give dt > 0 or count >= 2")
            count = int(np.ceil(self.duration / dt)) + 1
        return np.linspace(0.0, self.duration, max(int(count), 2))

    def _interval_of(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Times clipped to [0, duration] and the index of the interval each falls in."""
        t = np.clip(np.asarray(times, dtype=float), 0.0, self.duration)
        k = np.searchsorted(self.knot_times, t, side="right") - 1
        return t, np.clip(k, 0, self.s.size - 2)


class ConstantAccelerationTimeLaw(TimeLaw):
    """The time law of a :class:`~toppbench.methods.solution.PhaseProfile`, exact for ṡ² linear in s between samples.

    On each interval [s_k, s_k+1] the path acceleration is the constant
    ``s̈_k = (ṡ_k+1² − ṡ_k²) / (2 (s_k+1 − s_k))`` and the interval takes
    ``2 (s_k+1 − s_k) / (ṡ_k + ṡ_k+1)`` seconds.

    Raises
    ------
    ValueError
        If two consecutive samples are both at rest (the motion would never leave).
    """

    def __init__(self, profile: Knots) -> None:
        s, sd = profile.s, profile.path_velocity
        ds = np.diff(s)
        speed_sum = sd[:-1] + sd[1:]
        if np.any(speed_sum <= 0.0):
            k = int(np.argmax(speed_sum <= 0.0))
            raise ValueError(f"profile is at rest on the whole interval s=[{s[k]:.6g}, {s[k + 1]:.6g}]")
        self.s = s
        self.path_velocity = sd
        self.path_acceleration = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
        """Constant s̈ on each interval. Shape (K-1,)."""
        self.knot_times = np.concatenate(([0.0], np.cumsum(2.0 * ds / speed_sum)))

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t, k = self._interval_of(times)
        tau = t - self.knot_times[k]
        sdd = self.path_acceleration[k]
        sd = self.path_velocity[k] + sdd * tau
        s = self.s[k] + self.path_velocity[k] * tau + 0.5 * sdd * tau**2
        # Round-off may step a hair past the next knot; keep s monotone and in range.
        s = np.minimum(s, self.s[k + 1])
        sd = np.maximum(sd, 0.0)
        return s, sd, sdd


# Gauss–Legendre nodes and weights on [0, 1]; 8 nodes integrate a degree-15 polynomial exactly.
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(8)
_GAUSS_X = 0.5 * (_GAUSS_X + 1.0)
_GAUSS_W = 0.5 * _GAUSS_W


class HermiteTimeLaw(TimeLaw):
    """The time law of a :class:`~toppbench.methods.solution.SmoothPhaseProfile`.

    On interval k, with x = (s − s_k)/h_k ∈ [0, 1], ``b(x) = c0 + c1 x + c2 x² + c3 x³`` is the
    cubic Hermite interpolant of ṡ², and the interval takes ``h ∫ dx / sqrt(b(x))``. Each interval
    is integrated as two halves, each from its end: with ξ ∈ [0, 1/2] the distance from that end,
    b_e the end's ṡ² and μ the slope of b away from it, a half on which b more than doubles
    (μ/2 > b_e: near rest) is integrated in v = sqrt(b_e + μ ξ) − sqrt(b_e), where the
    integrand stays finite and smooth even at rest (b_e = 0: the inverse-square-root singularity
    is integrated analytically by the substitution); any other half directly in ξ. 8-point
    Gauss–Legendre quadrature on each half; sampling at given times inverts the monotone t(v) by
    safeguarded Newton iterations.

    Raises
    ------
    ValueError
        If the motion would never leave (or reach) a rest point (ṡ = 0 with s̈ <= 0 at an
        interval's start, or s̈ >= 0 at its end), or if ṡ² of the interpolant is not positive
        inside an interval.
    """

    def __init__(self, profile: SmoothKnots) -> None:
        s, sd = profile.s, profile.path_velocity
        # The set-up below (_setup_numpy, the test oracle), compiled in one pass.
        h, coefficients, alpha, beta, extent, left, right, stuck = hermite.hermite_time_law_setup(
            s, sd, profile.path_acceleration_start, profile.path_acceleration_end, _GAUSS_X, _GAUSS_W)
        if stuck >= 0:
            raise ValueError(f"profile at rest with no path acceleration to leave or reach it on "
                             f"s=[{s[stuck]:.6g}, {s[stuck + 1]:.6g}]")
        self.s = s
        self.path_velocity = sd
        self.interval_length = h
        """h_k = s_k+1 − s_k. Shape (K-1,)."""
        self.coefficients = coefficients
        """c0..c3 of b(x) on each interval. Shape (K-1, 4)."""
        # Per half (0: from the start, 1: from the end): ξ(v) = α v² + β v on v ∈ [0, V].
        self._alpha, self._beta, self._extent = alpha, beta, extent
        if not (np.all(np.isfinite(left)) and np.all(np.isfinite(right))):
            k = int(np.argmax(~(np.isfinite(left) & np.isfinite(right))))
            raise ValueError(f"profile speed squared is not positive inside s=[{s[k]:.6g}, {s[k + 1]:.6g}]")
        self.midpoint_times = np.concatenate(([0.0], np.cumsum(left + right)[:-1])) + left
        """Time at each interval's midpoint. Shape (K-1,)."""
        self.knot_times = np.concatenate(([0.0], np.cumsum(left + right)))

    @staticmethod
    def _setup_numpy(profile: SmoothKnots) -> tuple:
        """The set-up of ``__init__`` in NumPy (the half times by their kernel), the test oracle
        of the compiled one: (h, coefficients, α, β, V, the half times from the start and from
        the end), or ValueError."""
        s, sd = profile.s, profile.path_velocity
        h = np.diff(s)
        b0, b1 = sd[:-1] ** 2, sd[1:] ** 2
        # Slopes of b in the local coordinate x: db/dx = h db/ds = 2 h s̈.
        m0 = 2.0 * h * profile.path_acceleration_start
        m1 = 2.0 * h * profile.path_acceleration_end
        stuck = ((b0 == 0.0) & (m0 <= 0.0)) | ((b1 == 0.0) & (m1 >= 0.0))
        if np.any(stuck):
            k = int(np.argmax(stuck))
            raise ValueError(f"profile at rest with no path acceleration to leave or reach it "
                             f"on s=[{s[k]:.6g}, {s[k + 1]:.6g}]")
        coefficients = np.stack((b0, m0, 3.0 * (b1 - b0) - 2.0 * m0 - m1, 2.0 * (b0 - b1) + m0 + m1), axis=1)
        alpha, beta, extent = np.zeros((2, h.size)), np.ones((2, h.size)), np.full((2, h.size), 0.5)
        for half, (b_end, slope) in enumerate(((b0, m0), (b1, -m1))):
            graded = 0.5 * slope > b_end
            root = np.sqrt(b_end[graded])
            mu = slope[graded]
            alpha[half, graded] = 1.0 / mu
            beta[half, graded] = 2.0 * root / mu
            extent[half, graded] = 0.5 * mu / (np.sqrt(b_end[graded] + 0.5 * mu) + root)
        intervals = np.arange(h.size)
        halves = [hermite.hermite_half_times(coefficients, h, alpha[half], beta[half], intervals, extent[half],
                                             half == 1, _GAUSS_X, _GAUSS_W) for half in range(2)]
        return h, coefficients, alpha, beta, extent, halves[0], halves[1]

    def _position(self, half: int, k: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x ∈ [0, 1] and dx/dv at v on the given half of intervals k (v of shape (M,) or (M, G))."""
        alpha, beta = self._alpha[half, k], self._beta[half, k]
        if v.ndim == 2:
            alpha, beta = alpha[:, None], beta[:, None]
        xi = np.minimum(v * (alpha * v + beta), 0.5)
        rate = 2.0 * alpha * v + beta
        return (1.0 - xi, -rate) if half == 1 else (xi, rate)

    def _b(self, k: np.ndarray, x: np.ndarray) -> np.ndarray:
        c = self.coefficients[k]
        if x.ndim == 2:
            c = c[:, None, :]
        return c[..., 0] + x * (c[..., 1] + x * (c[..., 2] + x * c[..., 3]))

    def _integrand(self, half: int, k: np.ndarray, v: np.ndarray) -> np.ndarray:
        """dt/dv = h |dx/dv| / sqrt(b); inf where b <= 0. Same shape as v."""
        x, rate = self._position(half, k, v)
        b = self._b(k, x)
        h = self.interval_length[k]
        if v.ndim == 2:
            h = h[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            value = h * np.abs(rate) / np.sqrt(np.where(b > 0.0, b, 1.0))
        # At a rest end (b = 0 at v = 0) the integrand has a finite limit that b/rate hides.
        return np.where(b > 0.0, value, np.inf)

    def _half_time(self, half: int, k: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Time from the half's end to v, by Gauss–Legendre in v (compiled). Shape of k."""
        return hermite.hermite_half_times(self.coefficients, self.interval_length, self._alpha[half], self._beta[half],
                                  np.ascontiguousarray(k, dtype=np.int64), np.ascontiguousarray(v, dtype=float),
                                  half == 1, _GAUSS_X, _GAUSS_W)

    def _half_time_numpy(self, half: int, k: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:meth:`_half_time` in NumPy, the test oracle of the compiled one."""
        nodes = v[:, None] * _GAUSS_X[None, :]
        with np.errstate(invalid="ignore"):
            return np.where(v > 0.0, v * (self._integrand(half, k, nodes) @ _GAUSS_W), 0.0)

    def _solve_half(self, half: int, k: np.ndarray, target: np.ndarray, total: np.ndarray) -> np.ndarray:
        """v ∈ [0, V] with half-time(v) = target, by Newton steps kept inside a bracket."""
        low = np.zeros_like(target)
        high = self._extent[half, k].copy()
        # The integrand in v varies little on a half, so the time fraction is a close first guess.
        v = high * np.clip(target / np.where(total > 0.0, total, 1.0), 0.0, 1.0)
        for _ in range(60):
            error = self._half_time(half, k, v) - target
            low = np.where(error <= 0.0, v, low)
            high = np.where(error >= 0.0, v, high)
            slope = self._integrand(half, k, v[:, None])[:, 0]
            with np.errstate(divide="ignore", invalid="ignore"):
                step = v - error / slope
            bisect = ~np.isfinite(step) | (step < low) | (step > high)
            new_v = np.where(bisect, 0.5 * (low + high), step)
            # Converged when the time is right to the round-off of the sample times themselves
            # (they are of the order of the duration), or v stopped moving.
            eps = 4.0 * np.finfo(float).eps
            done = ((np.abs(error) <= eps * self.duration)
                    | (np.abs(new_v - v) <= eps * np.maximum(v, self._extent[half, k])))
            v = new_v
            if np.all(done):
                return v
        return v

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t, k = self._interval_of(times)
        in_left = t <= self.midpoint_times[k]
        x = np.empty_like(t)
        for half, chosen in ((0, in_left), (1, ~in_left)):
            if not np.any(chosen):
                continue
            kk = k[chosen]
            if half == 1:
                target = self.knot_times[kk + 1] - t[chosen]
                total = self.knot_times[kk + 1] - self.midpoint_times[kk]
            else:
                target = t[chosen] - self.knot_times[kk]
                total = self.midpoint_times[kk] - self.knot_times[kk]
            v = self._solve_half(half, kk, np.maximum(target, 0.0), total)
            x[chosen] = self._position(half, kk, v)[0]
        h = self.interval_length[k]
        c = self.coefficients[k]
        s = np.minimum(self.s[k] + x * h, self.s[k + 1])
        b = self._b(k, x)
        sd = np.sqrt(np.maximum(b, 0.0))
        sdd = (c[:, 1] + x * (2.0 * c[:, 2] + 3.0 * x * c[:, 3])) / (2.0 * h)
        return s, sd, sdd
