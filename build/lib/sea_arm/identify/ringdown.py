"""The spring's damping from free ring-downs after releases.

After a release the output rings on the spring against the servo, whose measured angle
:math:`\\theta_m` drives it (the output's equation alone: nothing about the servo is assumed):

.. math::

    \\ddot\\theta_a = -\\omega_n^2(\\theta_a - \\theta_m)
                     - 2\\zeta\\omega_n(\\dot\\theta_a - \\dot\\theta_m),
    \\qquad \\omega_n^2 = K_s/J_o, \\quad 2\\zeta\\omega_n = c/J_o

and the spring encoder reads :math:`\\theta_s = \\theta_a - \\theta_m` plus its zero. The rings
are fitted together by variable projection: :math:`(\\omega_n, \\zeta)` by nonlinear least
squares (a coarse grid, then Levenberg-Marquardt), each ring's initial arm angle and rate and the
encoder's zero by linear least squares inside. Then :math:`c = 2\\zeta K_s/\\omega_n` and
:math:`J_o = K_s/\\omega_n^2` with Ks from the static fit.

The plant is discretised exactly as it runs:

- a **real bench** (``Recording.integrator_step_s`` None) is continuous: the exact
  discretisation with the servo reading held first-order between samples
  (:func:`continuous_step`);
- a **sea-arm simulation** integrates by PyBullet's semi-implicit Euler at its physics step,
  the servo's speed being the backward difference of its angle (:func:`simulator_step`). Fitting
  a simulated ring with the continuous model reads the integrator's own +1 % frequency shift
  and +0.5 % damping as the spring's; with this one the true values come back to 1e-9.

Interval: a moving-block residual bootstrap within each ring (blocks of a quarter period), each
replicate paired with a Ks replicate. A quantised encoder biases the fit (the ring's tail rounds
to the rest reading early, which reads as damping; +2 % for the paper's 0.3 deg encoder on a
5 deg ring): the bias is measured by refitting the fitted model's own clean ring, noised as the
residual says and quantised again on the recording's grid (both encoders); the estimate is
corrected by it and, as how much of the correction is right is not known, the interval spans the
corrected and the raw fits' bootstrap intervals (in ``tests/test_identify.py`` and over six
plant draws the corrected fit was within 2 % of the truth, the raw one 2-3 % above it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import lfilter, savgol_filter

from .fits import CONFIDENCE, Estimate, MissingDataError, StiffnessFit
from .recording import Recording
from .windows import Release

SMOOTH_INPUT_S = 0.02  # the servo reading is smoothed over this (cubic Savitzky-Golay) [s]
BIAS_REPLICATES = 20  # refits of requantised rings that measure the quantisers' bias
MIN_RING_SAMPLES = 10
GRID_FREQUENCIES = 36  # the coarse grid: natural frequencies from 0.5 Hz to 0.45 x Nyquist
GRID_RATIOS = 14  # and damping ratios from 0.02 to 3
RESOLVED_SAMPLES_PER_DECAY = 5.0  # fewer samples per 1/(decay rate): not resolved


def continuous_step(w2: float, a1: float, h: float) -> tuple[np.ndarray, ...]:
    """(Phi, Gamma_u, Gamma_s, Gamma_p) over one sample ``h`` [s] of the continuous ring, exact
    for the servo's angle held first-order (``u(t) = u_k + s_k t``; ``Gamma_p`` = 0):

    .. math::

        \\Phi = e^{Ah},\\quad G_1 = A^{-1}(\\Phi - I),\\quad G_2 = A^{-1}(G_1 - hI),\\quad
        \\Gamma_u = G_1 b,\\quad \\Gamma_s = G_2 b + G_1 d

    with :math:`A = [[0, 1], [-\\omega_n^2, -2\\zeta\\omega_n]]`, :math:`b = [0, \\omega_n^2]`,
    :math:`d = [0, 2\\zeta\\omega_n]` and :math:`e^{Ah}` in closed form (Cayley-Hamilton:
    :math:`e^{\\mu h}(\\cosh(\\delta h) I + \\sinh(\\delta h)/\\delta\\,(A - \\mu I))`,
    :math:`\\mu = -\\zeta\\omega_n`, :math:`\\delta^2 = \\mu^2 - \\omega_n^2`)."""
    mu = -0.5 * a1
    delta = complex(mu * mu - w2) ** 0.5
    if abs(delta) * h < 1e-8:
        f1, f2 = 1.0, h
    else:
        f1 = np.cosh(delta * h).real
        f2 = (np.sinh(delta * h) / delta).real
    scale = math.exp(mu * h)
    phi = scale * np.array([[f1 - mu * f2, f2], [-w2 * f2, f1 + (-a1 - mu) * f2]])
    a_inv = np.array([[-a1, -1.0], [w2, 0.0]]) / w2
    g1 = a_inv @ (phi - np.eye(2))
    g2 = a_inv @ (g1 - h * np.eye(2))
    b, d = np.array([0.0, w2]), np.array([0.0, a1])
    return phi, g1 @ b, g2 @ b + g1 @ d, np.zeros(2)


def simulator_step(w2: float, a1: float, h: float, step_s: float) -> tuple[np.ndarray, ...]:
    """(Phi, Gamma_u, Gamma_s, Gamma_p) over one sample ``h`` [s] as the simulator integrates
    the ring: semi-implicit Euler in ``m = h/step_s`` steps (``v += dt a``, then
    ``q += dt v``), the servo's angle linear between samples and its speed the backward
    difference of its angle, so the first step of a sample sees the previous interval's slope
    (``Gamma_p``, on ``s_{k-1}``)."""
    steps = max(1, int(round(h / step_s)))
    dt = h / steps
    step = np.array([[1.0 - dt * dt * w2, dt - dt * dt * a1], [-dt * w2, 1.0 - dt * a1]])
    g_angle = np.array([dt * dt * w2, dt * w2])  # per rad of servo angle
    g_speed = np.array([dt * dt * a1, dt * a1])  # per rad/s of servo speed
    phi, gu, gs, gp = np.eye(2), np.zeros(2), np.zeros(2), np.zeros(2)
    for j in range(steps):  # x <- step x + g_angle (u + s j dt) + g_speed (s or s_prev)
        phi, gu, gs, gp = step @ phi, step @ gu + g_angle, step @ gs + g_angle * (j * dt), step @ gp
        if j == 0:
            gp = gp + g_speed
        else:
            gs = gs + g_speed
    return phi, gu, gs, gp


@dataclass
class _Ring:
    """One ring-down: the servo reading relative to its first value (smoothed), its slopes per
    interval and the previous interval's, and the spring reading [rad, rad/s]."""

    u: np.ndarray
    slope: np.ndarray
    slope_prev: np.ndarray
    y: np.ndarray


def _ring(u: np.ndarray, y: np.ndarray, h: float, slope_before: float, window: int) -> _Ring:
    if window >= 5 and len(u) > window:
        u = savgol_filter(u, window, 3)
    slope = np.append(np.diff(u) / h, 0.0)
    return _Ring(u, slope, np.concatenate([[slope_before], slope[:-1]]), y)


class _Model:
    """The projected least-squares problem of a set of rings."""

    def __init__(self, h: float, step_s: float | None):
        self.h, self.step_s = h, step_s

    def matrices(self, w2: float, a1: float):
        if self.step_s is None:
            return continuous_step(w2, a1, self.h)
        return simulator_step(w2, a1, self.h, self.step_s)

    def basis(self, params: np.ndarray, rings: list[_Ring]) -> tuple[np.ndarray, np.ndarray]:
        """At ``params`` = (log w2, log a1): the target ``y + u - forced`` and the design
        matrix of the linear parameters (each ring's initial arm angle and rate, the zero)."""
        phi, gu, gs, gp = self.matrices(math.exp(params[0]), math.exp(params[1]))
        den = [1.0, -(phi[0, 0] + phi[1, 1]), phi[0, 0] * phi[1, 1] - phi[0, 1] * phi[1, 0]]

        def numerator(g):  # C (zI - Phi)^-1 g in powers of 1/z, C = [1, 0]
            return [0.0, g[0], phi[0, 1] * g[1] - phi[1, 1] * g[0]]

        nu, ns, npv = numerator(gu), numerator(gs), numerator(gp)
        n_total = sum(len(r.y) for r in rings)
        design = np.zeros((n_total, 2 * len(rings) + 1))
        target = np.empty(n_total)
        row = 0
        for i, ring in enumerate(rings):
            n = len(ring.y)
            forced = lfilter(nu, den, ring.u) + lfilter(ns, den, ring.slope)
            if self.step_s is not None:
                forced += lfilter(npv, den, ring.slope_prev)
            for j, (y0, y1) in enumerate(((1.0, phi[0, 0]), (0.0, phi[0, 1]))):
                seed = np.zeros(n)  # the free response C Phi^k e_j by the same recursion
                seed[0] = y0
                if n > 1:
                    seed[1] = y1 + den[1] * y0
                design[row : row + n, 2 * i + j] = lfilter([1.0], den, seed)
            target[row : row + n] = ring.y + ring.u - forced
            row += n
        design[:, -1] = 1.0
        return target, design

    def residual(self, params: np.ndarray, rings: list[_Ring]) -> np.ndarray:
        target, design = self.basis(params, rings)
        if not (np.all(np.isfinite(design)) and np.all(np.isfinite(target))):
            return np.full(len(target), 1e3)  # an unstable integration: as bad as it gets
        coef, *_ = np.linalg.lstsq(design, target, rcond=None)
        return target - design @ coef

    def fit(self, rings: list[_Ring], start: np.ndarray) -> np.ndarray:
        return least_squares(self.residual, start, args=(rings,), method="lm").x

    def grid_start(self, rings: list[_Ring]) -> np.ndarray:
        best, best_cost = None, math.inf
        top_hz = 0.45 * (math.pi / self.h) / (2 * math.pi)
        for fn in np.geomspace(0.5, top_hz, GRID_FREQUENCIES):
            for zeta in np.geomspace(0.02, 3.0, GRID_RATIOS):
                w = 2 * math.pi * fn
                if self.step_s is not None and (
                    w * self.step_s > 1.0 or 2 * zeta * w * self.step_s > 1.0
                ):
                    continue  # the simulator itself does not run there
                p = np.array([math.log(w * w), math.log(2 * zeta * w)])
                cost = float(np.sum(self.residual(p, rings) ** 2))
                if cost < best_cost:
                    best, best_cost = p, cost
        return best


def encoder_resolution(readings: np.ndarray) -> tuple[float, float]:
    """The step of a quantised encoder's readings and a reading on its grid [same unit]; (0, 0)
    for a continuous encoder: the smallest spacing of distinct values, if (nearly) every
    reading sits on that grid."""
    values = np.unique(readings)
    if len(values) < 3:
        return 0.0, 0.0
    step = float(np.min(np.diff(values)))
    if step <= 0.0 or step < 1e-6 * float(np.ptp(values)):
        return 0.0, 0.0
    phase = float(values[0])
    on_grid = np.abs((readings - phase) / step - np.round((readings - phase) / step)) < 0.02
    return (step, phase) if np.mean(on_grid) > 0.99 else (0.0, 0.0)


def _requantised(
    clean: np.ndarray, resolution: float, grid: float, noise: float, rng: np.random.Generator
) -> np.ndarray:
    noisy = clean + (rng.normal(0.0, noise, len(clean)) if noise > 0 else 0.0)
    return grid + resolution * np.round((noisy - grid) / resolution) if resolution > 0 else noisy


@dataclass(frozen=True)
class DampingFit:
    damping: Estimate  # [N m s/rad]
    natural_frequency_hz: Estimate
    damping_ratio: Estimate
    output_inertia_kg_m2: float
    rings: int
    samples_per_decay: float  # samples per 1/(decay rate)
    residual_rms_rad: float
    plant_model: str
    quantisation_bias: float  # relative bias of c the encoders' quantisation gave the raw fit


def fit_damping(
    rec: Recording,
    found: list[Release],
    stiffness: StiffnessFit,
    design_deflection_rad: float,
    rng: np.random.Generator,
    replicates: int,
) -> DampingFit:
    t = rec.time_s
    dt = np.diff(t)
    h = float(np.median(dt))
    window = 2 * int(SMOOTH_INPUT_S / h / 2) + 1
    spans, rings = [], []
    for r in found:
        y = rec.spring_rad[r.start : r.stop]
        if len(y) < MIN_RING_SAMPLES or r.start < 1:
            continue
        if np.max(np.abs(y - stiffness.offset_rad)) > design_deflection_rad:
            continue  # past the linear range: the hard stop is not this model
        if np.max(np.abs(dt[r.start - 1 : r.stop - 1] - h)) > 0.1 * h:
            raise MissingDataError(
                f"damping: the ring-down at {t[r.start]:.2f} s is not sampled "
                "evenly (within 10 %); record at a steady rate"
            )
        u_raw = rec.servo_rad[r.start : r.stop] - rec.servo_rad[r.start]
        before = (rec.servo_rad[r.start] - rec.servo_rad[r.start - 1]) / h
        spans.append((u_raw, before))
        rings.append(_ring(u_raw, y, h, before, window))
    if not rings:
        raise MissingDataError(
            "damping: no release of a held torque inside the design deflection "
            "(push the output, hold still, let go at once: a string cut)"
        )
    model = _Model(h, rec.integrator_step_s)
    params = model.fit(rings, model.grid_start(rings))
    residual = model.residual(params, rings)
    w2, a1 = math.exp(params[0]), math.exp(params[1])
    omega = math.sqrt(w2)
    ks = stiffness.ks.value
    values = np.array([ks * a1 / w2, omega, a1 / (2 * omega)])
    bounds = np.cumsum([0] + [len(r.y) for r in rings])

    def draw(star: list[_Ring], b: int, ks_b: float) -> tuple[float, float, float]:
        p = model.fit(star, params)
        w2_b, a1_b = math.exp(p[0]), math.exp(p[1])
        return ks_b * a1_b / w2_b, math.sqrt(w2_b), a1_b / (2 * math.sqrt(w2_b))

    # two-stage bootstrap: rings resampled whole (their quantisation patterns differ: the spread
    # between rings is the honest one), then moving blocks of a quarter period within each
    block = max(3, int(round(2 * math.pi / omega / h / 4)))
    draws = []
    for b in range(replicates):
        star = []
        for i in rng.integers(0, len(rings), size=len(rings)):
            ring = rings[i]
            res = residual[bounds[i] : bounds[i + 1]]
            n = len(res)
            starts = rng.integers(0, n, size=n // block + 1)
            picked = np.concatenate(
                [np.take(res, np.arange(s, s + block), mode="wrap") for s in starts]
            )[:n]
            # target = y + u - forced = fitted + r, so y* = y - r + r*
            star.append(_Ring(ring.u, ring.slope, ring.slope_prev, ring.y - res + picked))
        draws.append(draw(star, b, stiffness.samples[b % len(stiffness.samples)]))
    draws = np.array(draws)

    readings = np.concatenate([r.y for r in rings])
    spring_q, spring_grid = encoder_resolution(readings)
    servo_raw = np.concatenate([u for u, _ in spans])
    servo_q, servo_grid = encoder_resolution(servo_raw)
    bias = np.zeros(3)
    if spring_q > 0 or servo_q > 0:
        clean_y = readings - residual
        clean_u = np.concatenate([r.u for r in rings])
        y_noise = math.sqrt(max(0.0, float(np.var(residual)) - spring_q**2 / 12.0))
        u_noise = math.sqrt(max(0.0, float(np.var(servo_raw - clean_u)) - servo_q**2 / 12.0))
        shifted = []
        for _ in range(BIAS_REPLICATES):
            y_star = _requantised(clean_y, spring_q, spring_grid, y_noise, rng)
            u_star = _requantised(clean_u, servo_q, servo_grid, u_noise, rng)
            star = [
                _ring(
                    u_star[bounds[i] : bounds[i + 1]],
                    y_star[bounds[i] : bounds[i + 1]],
                    h,
                    spans[i][1],
                    window,
                )
                for i in range(len(rings))
            ]
            shifted.append(draw(star, 0, ks))
            if y_noise == 0.0 and u_noise == 0.0:
                break  # deterministic: one refit is the bias
        bias = np.mean(shifted, axis=0) - values
    corrected = values - bias
    tail = 100.0 * (1.0 - CONFIDENCE) / 2.0
    raw_low, raw_high = np.percentile(draws, [tail, 100.0 - tail], axis=0)
    # how much of the correction is right is not known: the interval spans the corrected fit's
    # and the raw fit's bootstrap intervals
    lows = np.minimum(raw_low - bias, raw_low)
    highs = np.maximum(raw_high - bias, raw_high)
    c, omega_c, zeta = corrected
    plant = (
        "continuous (a real bench)"
        if rec.integrator_step_s is None
        else f"the simulator's semi-implicit Euler at {1.0 / rec.integrator_step_s:g} Hz"
    )
    method = (
        f"ring-downs driven by the servo reading, variable projection, plant {plant}; "
        "moving-block bootstrap"
    )
    if spring_q > 0 or servo_q > 0:
        method += (
            f"; corrected for the encoders' quantisation (spring "
            f"{math.degrees(spring_q):.3g} deg, servo {math.degrees(servo_q):.3g} deg)"
        )
    n = int(bounds[-1])
    decay = zeta * omega_c if zeta < 1 else omega_c * (zeta - math.sqrt(zeta * zeta - 1))
    return DampingFit(
        Estimate(float(c), float(lows[0]), float(highs[0]), "N m s/rad", method, n),
        Estimate(
            omega_c / (2 * math.pi),
            lows[1] / (2 * math.pi),
            highs[1] / (2 * math.pi),
            "Hz",
            method,
            n,
        ),
        Estimate(float(zeta), float(lows[2]), float(highs[2]), "-", method, n),
        ks / omega_c**2,
        len(rings),
        float(1.0 / (decay * h)),
        float(np.sqrt(np.mean(residual**2))),
        plant,
        float(bias[0] / values[0]),
    )
