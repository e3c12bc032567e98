"""Target trajectory prediction (paper 5.2.1), and the adaptive choice of our own.

x(t) and y(t) are fitted separately by polynomial regression on standardised
data, as the paper does. Instead of the paper's gradient descent we solve the
least-squares problem directly (`numpy.linalg.lstsq`: the same minimiser,
no learning rate, no convergence worry), and instead of "raise the degree
until the error stops falling" on the training data (which always falls) we
pick the degree -- and the window length -- by *held-out extrapolation*
error: fit on older samples, score on the most recent ones (rolling origin,
a few splits pooled). Prediction is extrapolation, so that is the error that
matters; a shorter window lets the fit follow a target that changed course.

The paper's degree search is one setting away: `degree_search =
"raise_while_falling"` raises the degree from `min_degree` while the held-out
error falls and stops at the first degree that does not lower it, with
`degree_tolerance = 0` (any fall counts) and `max_degree = DEGREE_GUARD` (no
cap of ours; the guard only stops the search short of degrees that the
standardised least squares cannot fit sensibly). Our defaults instead take
the lowest error over degrees 1..2, a higher degree only if 50 % better.

Guard against wild extrapolation (our choice, `guard_extrapolation`; the
paper has none). A fitted polynomial is trusted beyond the last sample only
  - for at most `trust_factor` times the fitted time span, and
  - only while its speed stays below the target's plausible maximum speed
    (`max_speed` if the caller knows it, else `max_speed_factor` times the
    largest speed the fit shows over the observed span).
Past that point the track continues in a straight line with the polynomial's
velocity there (speed clamped to the plausible maximum): a constant-velocity
tail. High-degree terms can therefore bend the near future but never fling
the far future away. Before the first sample the same linear rule applies.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as npoly
from numpy.typing import ArrayLike, NDArray

from world.params import param

Array = NDArray[np.float64]

_EPS = 1e-9

# Highest degree a fit may have at all: the paper raises the degree while the error falls,
# with no bound; this one keeps a runaway search from fitting degree-20 wiggles (and a
# fit also needs degree + 2 samples). Set max_degree to it for the paper's search.
DEGREE_GUARD = 10


@dataclass(frozen=True)
class PredictionConfig:
    """Parameters of the target-track fit (paper 5.2.1 leaves all of them open)."""

    window_s: float = param(
        60.0,
        min=1.0,
        unit="s",
        help="Longest fit window; the held-out splits need history_s (a little more) of "
        "observations (our choice).",
    )
    min_degree: int = param(
        1, min=0, max=8, help="Lowest polynomial degree tried (1 = straight line; our choice)."
    )
    max_degree: int = param(
        2,
        min=0,
        max=DEGREE_GUARD,
        help="Highest polynomial degree tried; the paper raises the degree until the error "
        "stops falling, we cap it (our choice: 2; a cubic chases a target's swerve round a "
        "rock and throws the base point about). Paper: no cap, i.e. 10, the largest allowed, "
        "a guard against a runaway search (a fit also needs degree + 2 samples).",
    )
    degree_search: str = param(
        "lowest",
        choices=("lowest", "raise_while_falling"),
        help="'lowest': the candidate with the lowest held-out error over all degrees up to "
        "max_degree (our choice); 'raise_while_falling': the paper's, raise the degree while "
        "the held-out error falls and stop at the first degree that does not lower it. Both "
        "honour degree_tolerance. Paper: 'raise_while_falling'.",
    )
    window_fractions: tuple[float, ...] = param(
        (1.0, 0.5, 0.25),
        help="Candidate fit windows as fractions of window_s, chosen by held-out error "
        "like the degree: a short window follows a target that changed course (our choice). "
        "Paper: (1.0,), one window.",
    )
    holdout_fraction: float = param(
        0.25,
        min=0.05,
        max=1.0,
        help="Held-out span H = holdout_fraction * window_s: candidates are scored on how "
        "well they extrapolate H seconds past a cut (our choice).",
    )
    holdout_folds: int = param(
        3,
        min=1,
        max=10,
        help="Number of rolling held-out splits pooled when choosing window and degree "
        "(our choice).",
    )
    fold_step_fraction: float = param(
        0.5,
        min=0.05,
        max=2.0,
        help="Spacing of the held-out splits as a fraction of the held-out span (our choice).",
    )
    degree_tolerance: float = param(
        0.5,
        min=0.0,
        max=1.0,
        help="A higher degree is chosen only if it lowers the held-out RMSE by more than "
        "this fraction of the best lower degree's (prefer simple models; our choice: a target "
        "heading for a goal moves straight between swerves). Paper: 0 (any fall counts).",
    )
    min_samples: int = param(
        6,
        min=2,
        help="Fewer samples in the window than this: fall back to a constant-velocity fit "
        "(our choice).",
    )
    max_speed_factor: float = param(
        1.5,
        min=1.0,
        help="Plausible target max speed = this times the fastest speed the fit shows on the "
        "observed span, unless the caller gives the max speed (our choice).",
    )
    trust_factor: float = param(
        0.25,
        min=0.0,
        help="The polynomial is trusted beyond the last sample for at most this times the "
        "fitted span, then continues at constant velocity (our choice: 0.25, some 15 s ahead "
        "of a 60 s fit; no effect when guard_extrapolation is false).",
    )
    guard_extrapolation: bool = param(
        True,
        help="Trust the fitted polynomial ahead only for trust_factor times the fitted span "
        "and while its speed stays below the plausible maximum (max_speed_factor, or the "
        "target's known max speed), then continue at constant velocity (our addition). "
        "Paper: false (the polynomial over the whole horizon; the hunt planner still cuts "
        "the track where it leaves the mission area).",
    )
    cv_window_s: float = param(
        10.0,
        min=0.5,
        unit="s",
        help="The constant-velocity predictor fits its velocity on the last cv_window_s "
        "seconds (our choice).",
    )
    predictor: str = param(
        "polynomial",
        choices=("polynomial", "adaptive"),
        help="What the leader predicts the target's track with: 'polynomial' (paper 5.2.1, "
        "with the choices above); 'adaptive' (our addition): fit both the polynomial and the "
        "constant-velocity line on all but the last holdout_fraction * window_s seconds and "
        "use the one that extrapolated those seconds better.",
    )

    @property
    def history_s(self) -> float:
        """How much history a fit uses: the longest window plus the held-out splits after it."""
        hold = self.holdout_fraction * self.window_s
        return self.window_s + hold * (1.0 + self.fold_step_fraction * (self.holdout_folds - 1))


@dataclass(frozen=True, eq=False)
class TrackModel:
    """A fitted target track: polynomial in standardised time, linear tails outside [t_lo, t_hi].

    Coefficients act on u = (t - t_mu) / t_sd and give standardised coordinates
    (x - x_mu) / x_sd; between t_lo and t_hi the polynomial is used, outside
    it the track is extended linearly with the (speed-clamped) velocity at the
    nearer end.
    """

    t_mu: float
    t_sd: float
    x_mu: float
    x_sd: float
    y_mu: float
    y_sd: float
    cx: Array  # increasing-power coefficients for x
    cy: Array  # increasing-power coefficients for y
    t_lo: float  # first fitted sample time
    t_last: float  # last fitted sample time
    t_hi: float  # end of the trusted polynomial span (>= t_last; inf = no guard)
    v_cap: float  # plausible max speed (m/s); inf = no clamp
    fallback_heading: float  # heading used when the fitted velocity vanishes

    @property
    def degree(self) -> tuple[int, int]:
        """Polynomial degrees of x(t) and y(t)."""
        return len(self.cx) - 1, len(self.cy) - 1

    def _poly(self, t: Array) -> tuple[Array, Array]:
        u = (t - self.t_mu) / self.t_sd
        return (
            self.x_mu + self.x_sd * npoly.polyval(u, self.cx),
            self.y_mu + self.y_sd * npoly.polyval(u, self.cy),
        )

    def _poly_velocity(self, t: Array) -> tuple[Array, Array]:
        u = (t - self.t_mu) / self.t_sd
        dx = npoly.polyval(u, npoly.polyder(self.cx)) if len(self.cx) > 1 else 0.0 * u
        dy = npoly.polyval(u, npoly.polyder(self.cy)) if len(self.cy) > 1 else 0.0 * u
        return self.x_sd * dx / self.t_sd, self.y_sd * dy / self.t_sd

    def _clamped_velocity(self, t: Array) -> tuple[Array, Array]:
        vx, vy = self._poly_velocity(t)
        speed = np.hypot(vx, vy)
        scale = np.where(speed > self.v_cap, self.v_cap / np.maximum(speed, _EPS), 1.0)
        return vx * scale, vy * scale

    def velocity_at(self, t: ArrayLike) -> tuple[Array, Array]:
        """Velocity (vx, vy) of the guarded track at times t."""
        tc = np.clip(np.asarray(t, float), self.t_lo, self.t_hi)
        return self._clamped_velocity(tc)

    def predict(self, t: ArrayLike) -> tuple[Array, Array]:
        """Predicted positions (xs, ys) at times t (any shape)."""
        t = np.asarray(t, float)
        tc = np.clip(t, self.t_lo, self.t_hi)
        xs, ys = self._poly(tc)
        # No tail after an unbounded trusted span (`after` is 0): any finite end will do.
        ends = np.array([self.t_lo, self.t_hi if np.isfinite(self.t_hi) else self.t_last])
        vxe, vye = self._clamped_velocity(ends)
        after = np.maximum(t - self.t_hi, 0.0)
        before = np.minimum(t - self.t_lo, 0.0)
        xs = xs + after * vxe[1] + before * vxe[0]
        ys = ys + after * vye[1] + before * vye[0]
        return xs, ys

    def heading_at(self, t: float) -> float:
        """Heading of the predicted motion at time t (rad, CCW from +x)."""
        vx, vy = self.velocity_at(np.array([t]))
        if np.hypot(vx[0], vy[0]) < 1e-6:
            return self.fallback_heading
        return float(np.arctan2(vy[0], vx[0]))


def _prepare(ts: ArrayLike, xs: ArrayLike, ys: ArrayLike) -> tuple[Array, Array, Array]:
    """Sorted samples with duplicate times averaged (repeated fused observations)."""
    t = np.asarray(ts, float).ravel()
    x = np.asarray(xs, float).ravel()
    y = np.asarray(ys, float).ravel()
    if not (t.size == x.size == y.size):
        raise ValueError("ts, xs and ys must have the same length")
    if t.size == 0:
        raise ValueError("cannot fit a track to no samples")
    ok = np.isfinite(t) & np.isfinite(x) & np.isfinite(y)
    t, x, y = t[ok], x[ok], y[ok]
    if t.size == 0:
        raise ValueError("no finite samples to fit")
    tu, inv = np.unique(t, return_inverse=True)
    counts = np.bincount(inv).astype(float)
    return tu, np.bincount(inv, x) / counts, np.bincount(inv, y) / counts


def _scale(z: Array) -> tuple[float, float]:
    mu = float(np.mean(z))
    sd = float(np.std(z))
    return mu, (sd if sd > _EPS else 1.0)


def _lstsq_poly(u: Array, z: Array, degree: int, a: Array | None = None) -> Array:
    """Least-squares polynomial coefficients; `a` is the design matrix if already built."""
    if a is None:
        a = np.vander(u, degree + 1, increasing=True)
    return np.linalg.lstsq(a, z, rcond=None)[0]


def select_fit(t: Array, x: Array, y: Array, cfg: PredictionConfig) -> tuple[float, int]:
    """(window, degree) with the lowest held-out extrapolation RMSE.

    Rolling-origin validation: for each of `holdout_folds` cut times (the
    latest at t_last - H, H = holdout_fraction * window_s, earlier ones
    `fold_step_fraction * H` apart) a candidate is fitted on the samples in
    its window just before the cut and scored on how well its guarded track
    extrapolates into the next H seconds (position error, both axes, pooled
    over folds; `holdout_errors`). Candidates are a window length from
    `window_fractions` and a degree from `min_degree..max_degree`, tried from
    simple to complex (low degree first, long window first); a more complex
    one wins only if it lowers the error by more than `degree_tolerance`.
    With `degree_search = "raise_while_falling"` (the paper's search) the
    degrees are tried only while that happens: the first degree none of whose
    windows wins ends the search. A candidate needs degree + 2 training
    samples in every fold (it must not merely interpolate). Short windows
    follow a target that changed course; low degrees keep the noise down;
    several folds keep one lucky split from deciding.
    """
    raising = cfg.degree_search == "raise_while_falling"
    lo = min(cfg.min_degree, cfg.max_degree)
    windows = _windows(cfg)
    best, best_err = (windows[0], lo), np.inf
    errors = holdout_errors(t, x, y, cfg)
    for deg in range(lo, cfg.max_degree + 1):
        fell = False
        for win in windows:
            err = errors.get((win, deg))
            if err is not None and err < best_err * (1.0 - cfg.degree_tolerance):
                best, best_err = (win, deg), err
                fell = True
        if raising and not fell and deg > lo:
            break
    return best


def _windows(cfg: PredictionConfig) -> list[float]:
    """Candidate window lengths, longest first."""
    return sorted(
        {min(max(f, 0.05), 1.0) * cfg.window_s for f in cfg.window_fractions}, reverse=True
    )


def holdout_errors(
    t: Array, x: Array, y: Array, cfg: PredictionConfig
) -> dict[tuple[float, int], float]:
    """Held-out RMSE (m) of every candidate (window, degree) that can be scored (`select_fit`).

    Keys in the order `select_fit` tries them: degree ascending, then window longest
    first. A candidate without degree + 2 training samples in every fold is left out.
    """
    hold_s = cfg.holdout_fraction * cfg.window_s
    lo = min(cfg.min_degree, cfg.max_degree)
    windows = _windows(cfg)
    ends = t[-1] - cfg.fold_step_fraction * hold_s * np.arange(cfg.holdout_folds)
    out: dict[tuple[float, int], float] = {}
    # A (window, fold) split is the same for every degree: its samples and their
    # standardisation are worked out once (the same values each degree would compute).
    splits: dict[tuple[float, int], _Split] = {}
    for deg in range(lo, cfg.max_degree + 1):
        for win in windows:
            sq, n = 0.0, 0
            for f, t_end in enumerate(ends):
                sp = splits.get((win, f))
                if sp is None:
                    sp = splits[(win, f)] = _split(t, x, y, t_end, hold_s, win)
                if sp.n_train < deg + 2 or sp.n_test == 0:
                    n = 0
                    break
                tt = sp.t
                model = _build_model(
                    tt,
                    sp.x,
                    sp.y,
                    deg,
                    deg,
                    None,
                    cfg.max_speed_factor,
                    cfg.trust_factor * float(tt[-1] - tt[0]),
                    sp.std,
                    cfg.guard_extrapolation,
                )
                px, py = model.predict(sp.test_t)
                sq += float(np.sum((px - sp.test_x) ** 2 + (py - sp.test_y) ** 2))
                n += sp.n_test
            if n:
                out[(win, deg)] = float(np.sqrt(sq / n))
    return out


@dataclass(frozen=True, eq=False)
class _Standardised:
    """Samples in standardised units: means, spreads, u = (t - t_mu) / t_sd, zx, zy."""

    t_mu: float
    t_sd: float
    x_mu: float
    x_sd: float
    y_mu: float
    y_sd: float
    u: Array
    zx: Array
    zy: Array


def _standardise(t: Array, x: Array, y: Array) -> _Standardised:
    t_mu, t_sd = _scale(t)
    x_mu, x_sd = _scale(x)
    y_mu, y_sd = _scale(y)
    return _Standardised(
        t_mu, t_sd, x_mu, x_sd, y_mu, y_sd, (t - t_mu) / t_sd, (x - x_mu) / x_sd, (y - y_mu) / y_sd
    )


@dataclass(frozen=True, eq=False)
class _Split:
    """One validation split of `select_fit`: training samples, held-out samples."""

    t: Array
    x: Array
    y: Array
    test_t: Array
    test_x: Array
    test_y: Array
    std: _Standardised | None  # of the training samples (None when there are none)

    @property
    def n_train(self) -> int:
        return int(self.t.size)

    @property
    def n_test(self) -> int:
        return int(self.test_t.size)


def _split(t: Array, x: Array, y: Array, t_end: float, hold_s: float, win: float) -> _Split:
    t_cut = t_end - hold_s
    test = (t > t_cut) & (t <= t_end)
    train = (t <= t_cut) & (t >= t_cut - win)
    tt, tx, ty = t[train], x[train], y[train]
    std = _standardise(tt, tx, ty) if tt.size else None
    return _Split(tt, tx, ty, t[test], x[test], y[test], std)


def _build_model(
    t: Array,
    x: Array,
    y: Array,
    deg_x: int,
    deg_y: int,
    v_cap: float | None,
    max_speed_factor: float,
    trust_s: float,
    std: _Standardised | None = None,
    guard: bool = True,
) -> TrackModel:
    """The guarded polynomial track through (t, x, y); `std` is their standardisation if known.

    Without `guard` the polynomial is the track over all times ahead (t_hi = inf, no
    speed clamp): the paper's prediction.
    """
    if std is None:
        std = _standardise(t, x, y)
    t_mu, t_sd, x_mu, x_sd, y_mu, y_sd = std.t_mu, std.t_sd, std.x_mu, std.x_sd, std.y_mu, std.y_sd
    u = std.u
    if t.size > 1:
        # One design matrix when both axes have the same degree (it depends on u only).
        a = np.vander(u, deg_x + 1, increasing=True)
        cx = _lstsq_poly(u, std.zx, deg_x, a)
        cy = _lstsq_poly(u, std.zy, deg_y, a if deg_y == deg_x else None)
    else:
        cx, cy = np.zeros(1), np.zeros(1)
    chord = float(np.arctan2(y[-1] - y[0], x[-1] - x[0])) if t.size > 1 else 0.0
    model = TrackModel(
        t_mu=t_mu,
        t_sd=t_sd,
        x_mu=x_mu,
        x_sd=x_sd,
        y_mu=y_mu,
        y_sd=y_sd,
        cx=cx,
        cy=cy,
        t_lo=float(t[0]),
        t_last=float(t[-1]),
        t_hi=float(t[-1]),
        v_cap=np.inf,
        fallback_heading=chord,
    )
    if max(deg_x, deg_y) <= 1:
        return model  # a line extrapolates itself; nothing to guard
    if not guard:
        return dataclasses.replace(model, t_hi=np.inf)
    grid = np.linspace(t[0], t[-1], 128)
    vx, vy = model._poly_velocity(grid)
    cap = float(v_cap) if v_cap is not None else max_speed_factor * float(np.max(np.hypot(vx, vy)))
    # Trust the polynomial ahead only while its speed stays plausible.
    ahead = np.linspace(t[-1], t[-1] + trust_s, 128)
    ax, ay = model._poly_velocity(ahead)
    over = np.nonzero(np.hypot(ax, ay) > cap)[0]
    t_hi = float(ahead[-1]) if over.size == 0 else float(ahead[max(over[0] - 1, 0)])
    return dataclasses.replace(model, t_hi=t_hi, v_cap=cap)


def _window(t: Array, x: Array, y: Array, span_s: float) -> tuple[Array, Array, Array]:
    keep = t >= t[-1] - span_s
    if np.count_nonzero(keep) < 2 and t.size >= 2:
        keep = np.arange(t.size) >= t.size - 2
    return t[keep], x[keep], y[keep]


@dataclass(frozen=True)
class ConstantVelocityPredictor:
    """Straight-line prediction with the velocity fitted on the most recent samples."""

    config: PredictionConfig = PredictionConfig()

    def fit(self, ts: ArrayLike, xs: ArrayLike, ys: ArrayLike) -> TrackModel:
        """Least-squares line through the last `cv_window_s` seconds (one sample: stationary)."""
        t, x, y = _window(*_prepare(ts, xs, ys), self.config.cv_window_s)
        return _build_model(t, x, y, 1, 1, None, 1.0, 0.0)


@dataclass(frozen=True)
class PolynomialPredictor:
    """Polynomial regression of x(t) and y(t), degree by held-out error, guarded tails."""

    config: PredictionConfig = PredictionConfig()

    def fit(
        self, ts: ArrayLike, xs: ArrayLike, ys: ArrayLike, max_speed: float | None = None
    ) -> TrackModel:
        """Fit the recent observations (window and degree by `select_fit`).

        `max_speed` (m/s), if known, bounds the extrapolated speed; otherwise
        it is `max_speed_factor` times the fit's fastest speed on the data.
        With fewer than `min_samples` samples this is the constant-velocity fit.
        """
        cfg = self.config
        t, x, y = _window(*_prepare(ts, xs, ys), cfg.history_s)
        if t.size < cfg.min_samples:
            return ConstantVelocityPredictor(cfg).fit(t, x, y)
        win, deg = select_fit(t, x, y, cfg)
        t, x, y = _window(t, x, y, win)
        deg = min(deg, max(t.size - 2, 0))
        trust_s = cfg.trust_factor * float(t[-1] - t[0])
        guard = cfg.guard_extrapolation
        return _build_model(
            t, x, y, deg, deg, max_speed, cfg.max_speed_factor, trust_s, None, guard
        )


@dataclass(frozen=True)
class AdaptivePredictor:
    """The polynomial or the constant-velocity fit, whichever extrapolated the recent past better.

    The polynomial loses to a straight line on a target that turns away at
    random (the offline "evasive" paths, the live zig-zag and evasive targets):
    its curvature, fitted on the last minute, is not the next one's. This is
    fit quality deciding: both are fitted on the observations up to the last
    holdout span H = holdout_fraction * window_s, scored on how well they
    predict the H seconds after, and the better one is refitted on all of them
    (ties, and too few samples to tell, keep the polynomial).
    """

    config: PredictionConfig = PredictionConfig()

    def choose(
        self, ts: ArrayLike, xs: ArrayLike, ys: ArrayLike, max_speed: float | None = None
    ) -> str:
        """'polynomial' or 'constant_velocity' for these observations."""
        cfg = self.config
        t, x, y = _prepare(ts, xs, ys)
        if t.size < 2:
            return "polynomial"
        train = t <= t[-1] - cfg.holdout_fraction * cfg.window_s
        if np.count_nonzero(train) < cfg.min_samples or np.count_nonzero(~train) < 2:
            return "polynomial"
        poly = PolynomialPredictor(cfg).fit(t[train], x[train], y[train], max_speed)
        line = ConstantVelocityPredictor(cfg).fit(t[train], x[train], y[train])
        err = {}
        for name, model in (("polynomial", poly), ("constant_velocity", line)):
            px, py = model.predict(t[~train])
            err[name] = float(np.mean((px - x[~train]) ** 2 + (py - y[~train]) ** 2))
        return "constant_velocity" if err["constant_velocity"] < err["polynomial"] else "polynomial"

    def fit(
        self, ts: ArrayLike, xs: ArrayLike, ys: ArrayLike, max_speed: float | None = None
    ) -> TrackModel:
        if self.choose(ts, xs, ys, max_speed) == "constant_velocity":
            return ConstantVelocityPredictor(self.config).fit(ts, xs, ys)
        return PolynomialPredictor(self.config).fit(ts, xs, ys, max_speed)


def make_predictor(config: PredictionConfig) -> PolynomialPredictor | AdaptivePredictor:
    """The leader's predictor as `config.predictor` names it."""
    if config.predictor == "adaptive":
        return AdaptivePredictor(config)
    return PolynomialPredictor(config)
