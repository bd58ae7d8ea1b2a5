"""The static fits: the spring's Ks, the servo's holding stiffness (effective P gain) and its
torque cap, each with a 95 % interval.

- **Ks** (paper 4.1): at every hold that held within the design deflection the spring carries the
  hung torque, :math:`\\theta_s = \\tau/K_s + \\theta_0` (``θ0`` the encoder's zero). Least squares
  of the hold means; the interval from a bootstrap over torque levels (one level, one
  measurement: the samples of a hold, and the holds at one torque, share their quantisation
  error, so resampling samples would pretend a precision the encoder does not have).
- **servo holding stiffness**: at the same holds the servo's position error carries it too,
  :math:`\\theta_m - g = \\tau / k_{servo}`; protocol 1.0's :math:`K_p = P/8` duty units per tick
  over 1023 times the stall torque gives :math:`P = 8\\cdot1023\\,k_{servo} /
  (\\tau_{stall}\\,4096/2\\pi)` (the effective P gain: the register that reproduces the holding
  stiffness with the datasheet's stall torque).
- **torque cap** (paper 3.1, the load test): the largest torque that held and the smallest that
  yielded bracket it; the bracket is the interval (it holds the truth whenever the verdicts are
  right, so the verdicts are cautious: a hold that neither clearly held nor clearly crept is
  left out).
- **damping**: :mod:`sea_arm.identify.ringdown`.

All randomness comes from the ``numpy.random.Generator`` handed in (seeded by the caller).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..catalogue.dynamixel import DYNAMIXEL, REGISTER_FULL_SCALE, TICKS_PER_REV
from ..errors import SeaArmError
from .windows import Hold

CONFIDENCE = 0.95
MIN_STIFFNESS_HOLDS = 4
TICKS_PER_RAD = TICKS_PER_REV / (2.0 * math.pi)


@dataclass(frozen=True)
class Estimate:
    """A fitted value with its interval (same unit), how it was got and from how much."""

    value: float
    low: float
    high: float
    unit: str
    method: str
    n: int

    def contains(self, truth: float) -> bool:
        return self.low <= truth <= self.high

    def to_dict(self) -> dict:
        return asdict(self)


class MissingDataError(SeaArmError):
    """The recording does not hold what a fit needs; the message says what to record."""


def _percentiles(samples: np.ndarray) -> tuple[float, float]:
    tail = 100.0 * (1.0 - CONFIDENCE) / 2.0
    low, high = np.percentile(samples, [tail, 100.0 - tail])
    return float(low), float(high)


def _line_bootstrap(
    x: np.ndarray, y: np.ndarray, rng: np.random.Generator, replicates: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least squares ``y = a x + b``; (a, b), bootstrap slopes, residuals. The bootstrap
    resamples the distinct ``x`` levels whole (holds at one torque, loading and unloading, share
    their deflection and so their quantisation error: they are one measurement, not several)."""
    design = np.column_stack([x, np.ones_like(x)])
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    residual = y - design @ coef
    levels = np.unique(np.round(x, 6), return_inverse=True)[1]
    groups = [np.flatnonzero(levels == g) for g in range(levels.max() + 1)]
    slopes = np.empty(replicates)
    for b in range(replicates):
        rows = np.concatenate([groups[g] for g in rng.integers(0, len(groups), len(groups))])
        xb, yb = x[rows], y[rows]
        xc = xb - xb.mean()
        sxx = float(xc @ xc)
        slopes[b] = float(xc @ (yb - yb.mean())) / sxx if sxx > 0 else np.nan
    return coef, slopes[np.isfinite(slopes)], residual


@dataclass(frozen=True)
class StiffnessFit:
    ks: Estimate  # [N m/rad]
    offset_rad: float  # the spring encoder's zero
    samples: np.ndarray  # bootstrap replicates of Ks [N m/rad]
    torque_nm: np.ndarray  # the holds used
    deflection_rad: np.ndarray
    r2: float


def _hold_stiffness(
    use: list[Hold],
    response: np.ndarray,
    too_few: str,
    falling: str,
    rng: np.random.Generator,
    replicates: int,
) -> tuple[Estimate, float, np.ndarray, np.ndarray, np.ndarray]:
    """A stiffness [N m/rad] from holds at known torques: the inverse slope of ``response``
    [rad] against the torque, least squares of the hold means, its interval a bootstrap over the
    torque levels. Returns the estimate, the line's offset [rad], the bootstrap samples, the
    torques and the residuals. ``too_few``/``falling``: the error when fewer than
    MIN_STIFFNESS_HOLDS torque levels held, or the response falls as the torque grows."""
    if len({round(h.torque_nm, 6) for h in use}) < MIN_STIFFNESS_HOLDS:
        raise MissingDataError(too_few)
    torque = np.array([h.torque_nm for h in use])
    (slope, offset), slopes, residual = _line_bootstrap(torque, response, rng, replicates)
    if slope <= 0:
        raise MissingDataError(falling.format(slope=slope))
    samples = 1.0 / slopes[slopes > 0]
    low, high = _percentiles(samples)
    estimate = Estimate(
        1.0 / slope,
        low,
        high,
        "N m/rad",
        "least squares of hold means, bootstrap over torque levels",
        len(use),
    )
    return estimate, float(offset), samples, torque, residual


def fit_stiffness(
    found: list[Hold], design_deflection_rad: float, rng: np.random.Generator, replicates: int
) -> StiffnessFit:
    use = [
        h for h in found if h.verdict == "held" and abs(h.spring_mean_rad) <= design_deflection_rad
    ]
    deflection = np.array([h.spring_mean_rad for h in use])
    estimate, offset, samples, torque, residual = _hold_stiffness(
        use,
        deflection,
        f"Ks: {len(use)} holds with a known torque inside the design deflection (at least "
        f"{MIN_STIFFNESS_HOLDS} different torques are needed: hang masses one at a time)",
        "Ks: the deflection falls as the torque grows (slope {slope:.3g} rad/N m): check the "
        "torque's sign convention",
        rng,
        replicates,
    )
    r2 = 1.0 - float(residual @ residual) / float(((deflection - deflection.mean()) ** 2).sum())
    return StiffnessFit(estimate, offset, samples, torque, deflection, r2)


@dataclass(frozen=True)
class ServoFit:
    holding_stiffness: Estimate  # [N m/rad]
    p_gain: Estimate  # the protocol 1.0 register, continuous
    torque_nm: np.ndarray
    error_rad: np.ndarray  # servo reading minus goal at each hold


def p_gain_of(holding_stiffness_nm_per_rad: float, model: str, supply_v: float) -> float:
    """The protocol 1.0 P Gain register whose holding stiffness is this [N m/rad]."""
    stall, _ = DYNAMIXEL[model].at_supply(supply_v)
    return 8.0 * REGISTER_FULL_SCALE * holding_stiffness_nm_per_rad / (stall * TICKS_PER_RAD)


def fit_servo(
    found: list[Hold], model: str, supply_v: float, rng: np.random.Generator, replicates: int
) -> ServoFit:
    use = [h for h in found if h.verdict == "held"]
    error = np.array([h.servo_error_mean_rad for h in use])
    k, _, _, torque, _ = _hold_stiffness(
        use,
        error,
        f"servo holding stiffness: {len(use)} holds that held (at least "
        f"{MIN_STIFFNESS_HOLDS} different torques are needed)",
        "servo holding stiffness: the servo's error does not follow the load",
        rng,
        replicates,
    )
    k = _friction_free(k, use, error, found)
    p = Estimate(
        p_gain_of(k.value, model, supply_v),
        p_gain_of(k.low, model, supply_v),
        p_gain_of(k.high, model, supply_v),
        "register",
        f"holding stiffness with the {model}'s datasheet stall torque at {supply_v:g} V",
        len(use),
    )
    return ServoFit(k, p, torque, error)


def _friction_free(k: Estimate, use: list[Hold], error: np.ndarray, found: list[Hold]) -> Estimate:
    r"""The holding stiffness without the gear train's friction: a servo whose load grew stops
    short of its static error by the friction, one whose load shrank overshoots it, so holds
    reached both ways are fitted with an offset per direction, :math:`e = \tau / k + c\,s`
    (``s`` the sign of the last load change), and ``k``'s interval moves with its value."""
    index = {id(h): n for n, h in enumerate(found)}
    torque = np.array([h.torque_nm for h in use])
    side = []
    for h in use:
        n = index[id(h)]
        before = found[n - 1].torque_nm if n > 0 else 0.0
        side.append(float(np.sign(h.torque_nm - before)))
    side = np.array(side)
    if min(np.sum(side > 0), np.sum(side < 0)) < 3:
        return k  # one direction only: nothing to tell friction from compliance
    design = np.column_stack([torque, side, np.ones_like(torque)])
    slope = float(np.linalg.lstsq(design, error, rcond=None)[0][0])
    if slope == 0.0:
        return k
    scale = (1.0 / abs(slope)) / k.value
    method = k.method + "; an offset per loading direction (friction) fitted out"
    return Estimate(k.value * scale, k.low * scale, k.high * scale, k.unit, method, k.n)


def fit_cap(found: list[Hold]) -> tuple[Estimate, list[str]]:
    """The torque cap bracketed by the loads that held and the smallest that yielded; and
    warnings (a yield below a load that held: a dynamic yield, left out)."""
    held = [abs(h.torque_nm) for h in found if h.verdict == "held"]
    yielded = [abs(h.torque_nm) for h in found if h.verdict == "yielded"]
    if not held or not yielded:
        raise MissingDataError(
            "torque cap: the recording needs loads that held and a load that made "
            "the servo yield (the load test: add masses until it gives)"
        )
    low = max(held)
    above = [y for y in yielded if y > low]
    warnings = []
    below = [y for y in yielded if y <= low]
    if below:
        warnings.append(
            f"torque cap: {len(below)} yield(s) at or below {low:.4f} N m, which "
            "held elsewhere, left out (loads added too fast?)"
        )
    if not above:
        raise MissingDataError(f"torque cap: no yield above the largest load held ({low:.4f} N m)")
    high = min(above)
    estimate = Estimate(
        0.5 * (low + high),
        low,
        high,
        "N m",
        "load test: the largest load held and the smallest that yielded bracket it",
        len(held) + len(yielded),
    )
    return estimate, warnings
