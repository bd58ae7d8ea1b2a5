r"""The gear train and the bus from a bench recording: latency, friction and backlash.

- **latency**: how late the readings follow the goals. The identified actuator is replayed
  (:func:`~sea_arm.identify.procedure.replay`) over each goal step's onset and the logged servo
  reading is matched to the replay delayed by ``d``; ``d`` is the least-squares shift (a grid of
  0.25 ms, then a parabola through the best three), averaged over the steps. What this
  measures is the age of the readings when they are logged (the bus's read time, the adapter's
  latency timer, anything the host adds), ``plant.latency_ms`` in a configuration.
- **friction**: at a steady speed :math:`\omega` on a ramp under a hung load, the servo's
  motor torque :math:`k_h e - (\tau_{stall}/\omega_0)\,\omega` (holding stiffness
  :math:`k_h` from the holds, the datasheet's torque-speed line, :math:`e` the goal a latency
  earlier minus the reading, the goal being the staircase of written goals the servo follows,
  half a hold behind the line through them as the servo's loop samples it) balances the gear
  train's friction and the load through the spring (at a steady speed, the hung torque
  :math:`\tau_L`),
  :math:`F(\omega) = k_h e - (\tau_{stall}/\omega_0)\omega + \tau_L`. Each ramp's mean
  gives one :math:`(\omega, F)`; Coulomb and viscous friction are the least-squares line
  :math:`F = T_c\,\mathrm{sign}\,\omega + b\,\omega` (scipy.optimize.least_squares), with
  95 % intervals from resampling the ramps. The viscous term is what is left beyond the
  datasheet's back-EMF slope, so it is only as good as that slope and :math:`k_h`: on an MX-28
  it is 7 % of :math:`c`, and 1 % on :math:`k_h` is 15 % on it. Ramps under two hung loads
  give :math:`k_h` at speed, where no stiction biases it (the error shifts by the load over
  :math:`k_h`): the three are then fitted together. A load also keeps the horn pressed on one
  side of the backlash; on unloaded ramps it floats in it, and the error with it.
- **backlash**: at each slow zero crossing of a push with the goal held, the horn crosses the
  gear train's dead band and the servo's encoder (on the horn) moves by about its width, then
  the position loop takes it back. Each crossing is replayed with the identified actuator
  (friction included) for a backlash ``b`` and fitted by least squares on the servo reading,
  with a compliance term :math:`\alpha\tau` solved alongside (the holding stiffness's own
  error is not backlash); the estimate is the crossings' mean, its interval Student's t.

Static holds cannot show backlash: the servo's encoder is on the horn, so its loop closes
around the gear train and holds the horn where the goal says whatever side the load is on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .fits import Estimate, MissingDataError
from .recording import Recording

RAMP_MIN_SPEED_RAD_S = math.radians(1.0)  # slower is a hold, not a ramp
RAMP_SETTLE_S = 0.25  # after a ramp starts: the loop (3 time constants) and the arm settle [s]
RAMP_MIN_S = 0.3  # a ramp read over at least this long [s]
RAMP_STRAIGHT_RAD = 3 * 2 * math.pi / 4096  # a quantised goal within 3 ticks of its line
LOADED_RAMPS_NM = 0.05  # ramps this far apart in load fit the holding stiffness too [N m]
STEP_MIN_RAD = math.radians(2.0)  # a goal step, not a ramp's sample
STEP_WINDOW_S = (0.05, 0.5)  # before and after a goal step [s]
LATENCY_MAX_S = 0.06
LATENCY_GRID_S = 2.5e-4
ONSET_SHARE = 0.2  # a goal step's onset: up to this share of the step (slow: friction's speed
# terms, which the latency trades off against, matter little there)
ROTOR_SIDES = tuple(np.linspace(-1.0, 1.0, 9))  # where in its backlash a step's rotor starts
CROSSING_WINDOW_S = (0.25, 0.45)  # before and after a push's zero crossing [s]
BACKLASH_MAX_RAD = math.radians(5.0)
T95 = {1: 12.71, 2: 4.30, 3: 3.18, 4: 2.78, 5: 2.57, 6: 2.45, 7: 2.36, 8: 2.31, 9: 2.26}


@dataclass
class GearFit:
    latency: Estimate | None = None
    coulomb: Estimate | None = None
    viscous: Estimate | None = None
    backlash: Estimate | None = None
    ramps: list[tuple[float, float]] = field(default_factory=list)  # (speed, friction) points
    missing: list[str] = field(default_factory=list)


def _t95(n: int) -> float:
    return T95.get(n - 1, 1.96)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(int), [0]))))
    return list(zip(edges[::2], edges[1::2], strict=True))


def ramps(rec: Recording, torque_tol_nm: float) -> list[tuple[int, int, float]]:
    """The steady parts ``[a, b)`` of the goal's constant-speed ramps under a constant load (none
    or a hung mass), and each ramp's speed [rad/s]."""
    t, goal = rec.time_s, rec.goal_rad
    n = max(2, int(round(0.02 * rec.rate_hz)))
    speed = np.zeros_like(goal)
    speed[n:-n] = (goal[2 * n :] - goal[: -2 * n]) / (t[2 * n :] - t[: -2 * n])
    torque = rec.applied_torque_nm
    out = []
    for sign in (1.0, -1.0):
        for a, b in _runs(sign * speed > RAMP_MIN_SPEED_RAD_S):
            # as long off both ends: the out and back windows then span the same angles, so
            # that a load that depends on the angle (the output's own weight) is the same in
            # both directions and cannot read as friction
            a = int(np.searchsorted(t, t[a] + RAMP_SETTLE_S))
            b = int(np.searchsorted(t, t[b - 1] - RAMP_SETTLE_S))
            if b <= a or t[b - 1] - t[a] < RAMP_MIN_S:
                continue
            if np.ptp(torque[a:b]) > torque_tol_nm:
                continue  # the load changed on the way
            line = np.polyfit(t[a:b], goal[a:b], 1)
            if np.max(np.abs(goal[a:b] - np.polyval(line, t[a:b]))) > RAMP_STRAIGHT_RAD:
                continue  # not one steady speed
            slope = float(line[0])
            out.append((a, b, slope))
    return sorted(out)


def fit_friction(rec: Recording, runs, holding_stiffness: float, back_emf_nm_s: float,
                 latency_s: float,
                 rng: np.random.Generator, replicates: int,
                 latency_sd_s: float = 0.0):  # fmt: skip
    """Coulomb and viscous friction from the ramps (see the module's text), and the holding
    stiffness at speed where ramps were run under two loads (else ``holding_stiffness``, from
    the holds): e = (T_c sign w + (b + c) w - tau_L) / k_h, linear in T_c/k_h, (b + c)/k_h and
    1/k_h."""
    from scipy.optimize import least_squares

    if len(runs) < 3 or len({math.copysign(1, s) for _, _, s in runs}) < 2:
        raise MissingDataError(
            "friction: needs goal ramps at steady speeds in both directions, nobody touching "
            "(bench-identify's ramp_speeds_deg_s)"
        )
    t = rec.time_s

    def errors(latency: float) -> np.ndarray:
        """Each ramp's mean error: the goal a latency earlier minus the reading [rad]."""
        return np.array([float(np.mean(np.interp(t[a:b] - latency, t, rec.goal_rad)
                                       - rec.servo_rad[a:b])) for a, b, _ in runs])  # fmt: skip

    w = np.array([speed for _, _, speed in runs])
    # a goal written is held until the next: on a ramp the servo's loop sees a staircase behind
    # the line through the written goals by half the hold, as its loop samples it (continuously
    # on hardware; a simulated plant's at the start of each integrator step)
    period = float(np.median(np.diff(t)))
    hold_s = 0.5 * max(period - (rec.integrator_step_s or 0.0), 0.0)
    e = errors(latency_s + hold_s)
    # the load through the spring at a steady speed: the hung torque itself (the masses are
    # known; Ks times the spring encoder's reading is off by up to half a count, 0.6 % of the
    # bench's 0.3 N m, which is 10 % on the viscous term)
    load = np.array([float(np.mean(rec.applied_torque_nm[a:b])) for a, b, _ in runs])
    loaded = np.ptp(load) > LOADED_RAMPS_NM
    # (where the horn sits in the backlash, pressed by a load or floating without one, is left
    # out: correcting the loaded ramps by half the band either way made every fit worse)

    def solve(pick, e=e):
        ws, es, ls = w[pick], e[pick], load[pick]
        if loaded and np.ptp(ls) > LOADED_RAMPS_NM:
            x = least_squares(lambda x: x[0] * np.sign(ws) + x[1] * ws - x[2] * ls - es,
                              x0=[0.005, 0.1, 0.15]).x  # fmt: skip
            k = 1.0 / x[2]
            return x[0] * k, x[1] * k - back_emf_nm_s, k
        fs = holding_stiffness * es - back_emf_nm_s * ws + ls
        x = least_squares(lambda x: x[0] * np.sign(ws) + x[1] * ws - fs, x0=[0.01, 0.001]).x
        return x[0], x[1], holding_stiffness

    coulomb, viscous, k = solve(np.arange(len(w)))
    draws = []
    # resampled by speed: a speed's ramps (both ways, both loads) are drawn together, so that
    # what the straight line misses between speeds widens the interval, not only the scatter
    speeds = np.round(np.abs(w), 6)
    groups = [np.flatnonzero(speeds == v) for v in np.unique(speeds)]
    for _ in range(replicates):  # speeds resampled, and the latency drawn from its interval
        pick = np.concatenate([groups[g] for g in rng.integers(0, len(groups), len(groups))])
        if len(set(np.sign(w[pick]))) < 2 or len(set(speeds[pick])) < 2:
            continue
        # a ramp's goal is a line: a latency d later shifts its error by -w d
        shifted = e - w * rng.normal(0.0, latency_sd_s) if latency_sd_s else e
        draws.append(solve(pick, shifted))
    low, high = np.percentile(np.array(draws), [2.5, 97.5], axis=0)
    method = ("steady ramps under two loads: e = (T_c sign w + (b + c) w - tau_L) / k_h, least "
              "squares" if loaded else "steady ramps: k_h e - back-EMF + tau_L, least squares "
              "(k_h from the holds)")  # fmt: skip
    method += "; speeds resampled, the latency drawn from its interval"
    points = list(zip(w.tolist(), (k * e - back_emf_nm_s * w + load).tolist(), strict=True))
    return (
        Estimate(float(coulomb), float(low[0]), float(high[0]), "N m", method, len(w)),
        Estimate(float(viscous), float(low[1]), float(high[1]), "N m s/rad", method, len(w)),
        points,
    )


def goal_steps(rec: Recording, torque_tol_nm: float) -> list[tuple[int, int, int]]:
    """``(start, step, stop)`` windows around each goal step with nobody touching."""
    t, goal = rec.time_s, rec.goal_rad
    out = []
    for k in np.flatnonzero(np.abs(np.diff(goal)) > STEP_MIN_RAD) + 1:
        a = int(np.searchsorted(t, t[k] - STEP_WINDOW_S[0]))
        b = int(np.searchsorted(t, t[k] + STEP_WINDOW_S[1]))
        if b >= len(t) or np.any(np.abs(rec.applied_torque_nm[a:b]) > torque_tol_nm):
            continue
        if np.ptp(goal[a:k]) > STEP_MIN_RAD / 4 or np.ptp(goal[k:b]) > STEP_MIN_RAD / 4:
            continue
        out.append((a, int(k), b))
    return out


def _shift_sse(t, measured, sim_t, sim, delay_s) -> float:
    return float(np.sum((measured - np.interp(t - delay_s, sim_t, sim)) ** 2))


def _best_shift(t, measured, sim_t, sim) -> tuple[float, float]:
    """The least-squares delay of ``measured`` behind ``sim`` on the grid, refined by a
    parabola through the best three; and its sum of squares."""
    grid = np.arange(0.0, LATENCY_MAX_S + 1e-12, LATENCY_GRID_S)
    sse = np.array([_shift_sse(t, measured, sim_t, sim, d) for d in grid])
    k = int(np.argmin(sse))
    best = float(grid[k])
    if 0 < k < len(grid) - 1:
        y0, y1, y2 = sse[k - 1], sse[k], sse[k + 1]
        curve = y0 - 2 * y1 + y2
        if curve > 0:
            best += 0.5 * LATENCY_GRID_S * (y0 - y2) / curve
    return best, float(sse[k])


def fit_latency(rec: Recording, windows, replay_window) -> Estimate:
    """The readings' age: each goal step's onset (up to half the step: the saturated start from
    rest, whose timing hangs on the cap and the rotor's inertia) replayed and matched to the
    servo readings. Where the rotor sat in its backlash no reading shows (the unloaded horn
    stays where the arm's momentum left it), so each step is replayed with the rotor at nine
    places across the dead band, and the best kept."""
    if not windows:
        raise MissingDataError(
            "latency: needs goal steps with nobody touching (bench-identify's goal steps)"
        )
    found = []
    for a, k, b in windows:
        moved = np.abs(rec.servo_rad[k:b] - rec.servo_rad[a])
        half = np.flatnonzero(moved > ONSET_SHARE * abs(rec.goal_rad[k] - rec.goal_rad[a]))
        end = k + int(half[0]) if len(half) else b
        t, measured = rec.time_s[a:end], rec.servo_rad[a:end]
        fits = []
        for side in ROTOR_SIDES:
            sim = replay_window(a, b, side)
            fits.append(_best_shift(t, measured, sim["time_s"], sim["servo_rad"]))
        found.append(min(fits, key=lambda f: f[1])[0])
    found = np.array(found)
    value = float(np.mean(found))
    sample = 1.0 / rec.rate_hz
    half = (_t95(len(found)) * float(np.std(found, ddof=1)) / math.sqrt(len(found))
            if len(found) > 1 else sample)  # fmt: skip
    half = max(half, 0.5 * sample)  # never finer than half a sample of the log
    return Estimate(value, max(0.0, value - half), value + half, "s",
                    "goal steps' onsets replayed (the rotor at either end of its backlash or in "
                    "its middle, the best kept), least-squares shift of the servo readings; the "
                    "steps' mean, Student's t, at least half a sample", len(found))  # fmt: skip


def crossings(rec: Recording, torque_tol_nm: float) -> list[tuple[int, int]]:
    """Windows around each slow zero crossing of a push with the goal held."""
    t, torque, goal = rec.time_s, rec.applied_torque_nm, rec.goal_rad
    out = []
    sign = np.sign(torque)
    for k in np.flatnonzero((sign[:-1] * sign[1:]) < 0) + 1:
        a = int(np.searchsorted(t, t[k] - CROSSING_WINDOW_S[0]))
        b = int(np.searchsorted(t, t[k] + CROSSING_WINDOW_S[1]))
        if a == 0 or b >= len(t) or np.ptp(goal[a:b]) > 1e-9:
            continue
        part = np.abs(torque[a:b])
        if np.min(part[:3]) < torque_tol_nm or np.max(np.abs(np.diff(torque[a:b]))) > 0.05 * np.max(
            part
        ):
            continue  # not a slow crossing (a release, a pluck)
        out.append((a, b))
    return out


def fit_backlash(rec: Recording, windows, replay_window, latency_s: float,
                 encoder_count_rad: float = 2 * math.pi / 4096) -> Estimate:  # fmt: skip
    """The gear train's dead band from the push's zero crossings (see the module's text)."""
    from scipy.optimize import least_squares

    if len(windows) < 2:
        raise MissingDataError(
            "backlash: needs slow zero crossings of a push with the goal held "
            "(bench-identify's reversals)"
        )
    found = []
    for a, b in windows:
        t = rec.time_s[a:b]
        measured = rec.servo_rad[a:b]
        torque = rec.applied_torque_nm[a:b]

        def residual(x, a=a, b=b, t=t, measured=measured, torque=torque):
            sim = replay_window(a, b, float(x[0]))
            model = np.interp(t - latency_s, sim["time_s"], sim["servo_rad"])
            rest = measured - model
            alpha = float(np.dot(rest, torque) / max(np.dot(torque, torque), 1e-12))
            return rest - alpha * torque

        grid = np.radians([0.0, 0.25, 0.5, 1.0, 2.0])
        start = grid[int(np.argmin([np.sum(residual([g]) ** 2) for g in grid]))]
        fit = least_squares(residual, x0=[start], bounds=([0.0], [BACKLASH_MAX_RAD]),
                            diff_step=0.05, x_scale=[math.radians(0.3)])  # fmt: skip
        found.append(float(fit.x[0]))
    found = np.array(found)
    value = float(np.mean(found))
    half = _t95(len(found)) * float(np.std(found, ddof=1)) / math.sqrt(len(found))
    half = max(half, encoder_count_rad)  # never finer than the reading it comes from
    return Estimate(value, max(0.0, value - half), value + half, "rad",
                    "zero crossings of a slow push replayed with a dead band, least squares; "
                    "the crossings' mean, Student's t, at least one servo encoder count",
                    len(found))  # fmt: skip
