"""Parametric planar torsional spring: a hub rim, a ring rim and ``spires`` identical arms.

The spring is a flat annulus between the inner diameter (clamped to the servo horn) and the
outer diameter (bolted to the output), extruded by ``thickness_m``. Between a hub rim and a ring
rim run ``spires`` arms of in-plane width ``coil_thickness_m`` (the paper's "coil thickness",
Table 3), equally spaced, with circular fillets of ``fillet_radius_m`` where they meet the rims.

The paper (section 3.2, Fig. 2) shows two candidate shapes but does not publish their curves: one
("Model 1") concentrated stress at the roots of its coils, the other ("Model 2") did not. We assume
two families along an arm centreline from the hub rim radius r1 to the ring rim radius r2,
r(s) = r1 + (r2 - r1) s, s in [0, 1], each with one shape angle Phi (``sweep_angle_rad``):

- ``spiral`` (our Model 1): an Archimedean spiral, phi(s) = Phi s. Its roots meet the rims
  obliquely, which is where stress concentrates.
- ``s-curve`` (our Model 2): phi(s) = Phi (s - sin(2 pi s) / 2 pi), an S-shaped arm that leaves the
  hub and enters the ring radially (perpendicular roots) and is inclined in between.

Phi = 0 is a straight radial spoke (the stiffest arm); a larger Phi is a longer, softer arm, up to
the angle at which neighbouring arms come closer than the printable gap. The hub and ring rim
widths are modelling choices.

Mounting. A geometry may carry bolt holes: ``hub_holes`` clearance holes of
``hub_hole_diameter_m`` on a ``hub_hole_pcd_m`` circle (the servo horn's pattern) and
``ring_holes`` on ``ring_hole_pcd_m`` (the output's). :func:`sea_arm.design.mounting.mounted`
takes both from the catalogue of a servo model (:mod:`sea_arm.catalogue.horns`) and sizes the
rims around them. With holes, the FEA holds the spring where the screws do: the hub's hole edges
are clamped and the ring's hole edges turned rigidly, so the torque passes through the screws
and the stress check covers the hole edges. Without holes (all counts 0, as older spring.toml
files are read), the bore is clamped and the outer edge turned: the spring mounts only through
an adapter of the user's.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..errors import DesignError

FAMILIES = ("s-curve", "spiral")
NOZZLE_DIAMETER_M = 0.4e-3  # paper, Table 4: nothing thinner than one extrusion line
MIN_GAP_M = 0.8e-3  # two extrusion lines between neighbouring arms: modelling choice
MIN_HOLE_EDGE_M = 1.2e-3  # three extrusion lines of wall around a bolt hole: modelling choice
HOLE_KEYS = ("hub_holes", "hub_hole_pcd_mm", "hub_hole_diameter_mm", "ring_holes",
             "ring_hole_pcd_mm", "ring_hole_diameter_mm")  # fmt: skip
CENTRELINE_SAMPLES = 161  # points along an arm for the clearance and curvature checks
# Largest shape angle per family: past it the roots meet the rims so obliquely that the root
# corners degenerate (modelling choice).
MAX_SWEEP_RAD = {
    "s-curve": math.radians(90.0),
    "spiral": math.radians(150.0),
}  # points along an arm for the clearance and curvature checks


@dataclass(frozen=True)
class SpringGeometry:
    """A planar torsional spring, SI units. Defaults: the paper's Table 2 envelope."""

    family: str = "s-curve"
    outer_diameter_m: float = 0.070  # paper, Table 2
    inner_diameter_m: float = 0.025  # paper, Table 2
    spires: int = 8  # number of arms; paper Table 3 sweeps 6-10
    coil_thickness_m: float = 0.003  # in-plane arm width; paper Table 3 sweeps 2-4 mm
    thickness_m: float = 0.008  # axial (print height): not published, modelling choice
    sweep_angle_rad: float = math.radians(40.0)  # shape angle Phi (module docstring)
    hub_rim_m: float = 0.003  # radial width of the hub ring: modelling choice
    ring_rim_m: float = 0.004  # radial width of the outer ring: modelling choice
    fillet_radius_m: float = 0.001  # at the arm roots: modelling choice
    hub_holes: int = 0  # the servo horn's screws through the hub (0: no holes)
    hub_hole_pcd_m: float = 0.0  # their pitch-circle diameter [m]
    hub_hole_diameter_m: float = 0.0  # clearance-hole diameter [m]
    ring_holes: int = 0  # the output's screws through the ring rim (0: no holes)
    ring_hole_pcd_m: float = 0.0
    ring_hole_diameter_m: float = 0.0
    mount: str = ""  # the servo model whose horn pattern the hub carries ("" = none)

    def __post_init__(self):
        if self.family not in FAMILIES:
            raise DesignError(f"family={self.family!r}: one of {', '.join(FAMILIES)}")
        if not (isinstance(self.spires, int) and self.spires >= 2):
            raise DesignError(f"spires={self.spires!r}: an integer >= 2")
        for key in ("outer_diameter_m", "inner_diameter_m", "coil_thickness_m", "thickness_m",
                    "hub_rim_m", "ring_rim_m"):  # fmt: skip
            value = getattr(self, key)
            if not (value > 0 and math.isfinite(value)):
                raise DesignError(f"{key}={value!r}: must be a finite number > 0")
        for key in ("hub_holes", "ring_holes"):
            count = getattr(self, key)
            if not (isinstance(count, int) and not isinstance(count, bool) and 0 <= count <= 64):
                raise DesignError(f"{key}={count!r}: an integer 0-64")
        for key in ("hub_hole_pcd_m", "hub_hole_diameter_m", "ring_hole_pcd_m",
                    "ring_hole_diameter_m"):  # fmt: skip
            value = getattr(self, key)
            if not (value >= 0 and math.isfinite(value)):
                raise DesignError(f"{key}={value!r}: must be a finite number >= 0")
        if not (self.fillet_radius_m >= 0 and self.sweep_angle_rad >= 0):
            raise DesignError(
                f"fillet_radius_m={self.fillet_radius_m!r}, sweep_angle_rad="
                f"{self.sweep_angle_rad!r}: must be >= 0"
            )

    # -- radii -------------------------------------------------------------------------------

    @property
    def inner_radius_m(self) -> float:
        return self.inner_diameter_m / 2.0

    @property
    def outer_radius_m(self) -> float:
        return self.outer_diameter_m / 2.0

    @property
    def arm_radii_m(self) -> tuple[float, float]:
        """(r1, r2): where the arms leave the hub rim and enter the ring rim [m]."""
        return self.inner_radius_m + self.hub_rim_m, self.outer_radius_m - self.ring_rim_m

    # -- mounting ----------------------------------------------------------------------------

    def holes(self, where: str) -> list[tuple[float, float, float]]:
        """(x, y, radius) [m] of the ``"hub"`` or ``"ring"`` bolt holes. The hub's first hole
        lies on the x axis; the ring's sit midway between the hub's (half a pitch turned)."""
        count = getattr(self, f"{where}_holes")
        pcd = getattr(self, f"{where}_hole_pcd_m")
        radius = getattr(self, f"{where}_hole_diameter_m") / 2.0
        if not count or radius <= 0:
            return []
        offset = 0.0 if where == "hub" else math.pi / count
        return [(pcd / 2.0 * math.cos(offset + 2.0 * math.pi * k / count),
                 pcd / 2.0 * math.sin(offset + 2.0 * math.pi * k / count), radius)
                for k in range(count)]  # fmt: skip

    def supports(self) -> tuple[list[tuple[float, float, float]], list[tuple[float, float, float]]]:
        """(clamped, turned) circles (x, y, radius) [m] of the FEA: the hub's bolt holes, or the
        bore; the ring's bolt holes, or the outer edge."""
        clamped = self.holes("hub") or [(0.0, 0.0, self.inner_radius_m)]
        turned = self.holes("ring") or [(0.0, 0.0, self.outer_radius_m)]
        return clamped, turned

    def _check_holes(self, where: str, inner_m: float, outer_m: float) -> None:
        holes = self.holes(where)
        if not holes:
            return
        pcd_r, hole_r, n = math.hypot(*holes[0][:2]), holes[0][2], len(holes)
        inside, outside = pcd_r - hole_r - inner_m, outer_m - pcd_r - hole_r
        pitch = 2.0 * pcd_r * math.sin(math.pi / n) - 2.0 * hole_r if n > 1 else math.inf
        wall = min(inside, outside, pitch)
        if wall < MIN_HOLE_EDGE_M - 1e-9:
            raise DesignError(
                f"no room for the {where} bolts: {n} holes of {2e3 * hole_r:.2f} mm on a "
                f"{2e3 * pcd_r:.2f} mm circle leave {wall * 1e3:.2f} mm of wall in the "
                f"{where} rim ({2e3 * inner_m:.2f}-{2e3 * outer_m:.2f} mm), need "
                f">= {MIN_HOLE_EDGE_M * 1e3:.1f} mm"
            )

    # -- arm shape ---------------------------------------------------------------------------

    def centreline_angle(self, s: np.ndarray) -> np.ndarray:
        """Polar angle phi(s) of arm 0's centreline [rad] at parameter ``s`` in [0, 1]."""
        if self.family == "spiral":
            return self.sweep_angle_rad * s
        return self.sweep_angle_rad * (s - np.sin(2.0 * np.pi * s) / (2.0 * np.pi))

    def centreline(
        self, samples: int = CENTRELINE_SAMPLES, arm: int = 0, s_range=(0.0, 1.0)
    ) -> np.ndarray:
        """(samples, 2) points of arm ``arm``'s centreline, hub to ring [m]; an ``s_range``
        beyond [0, 1] continues the same curve into the rims."""
        s = np.linspace(s_range[0], s_range[1], samples)
        r1, r2 = self.arm_radii_m
        r = r1 + (r2 - r1) * s
        phi = self.centreline_angle(s) + 2.0 * np.pi * arm / self.spires
        return np.column_stack([r * np.cos(phi), r * np.sin(phi)])

    def root_depths_m(self) -> tuple[float, float]:
        """How far (radially) the arm ends continue into the hub and ring rims [m], so that
        both sides of an oblique root cross the rim's edge; the hole and the outer edge trim the
        rest."""
        return self.hub_rim_m + self.coil_thickness_m, self.ring_rim_m + self.coil_thickness_m

    def arm_sides(self, samples: int = CENTRELINE_SAMPLES, into_rims: bool = False):
        """Arm 0's two side curves, offset +-w/2 along the centreline normal [m], each (samples, 2).

        ``into_rims`` continues them by :meth:`root_depths_m` into the rims, so that a side is one
        smooth curve across its root.
        """
        r1, r2 = self.arm_radii_m
        s_range = (0.0, 1.0)
        if into_rims:
            depth_hub, depth_ring = self.root_depths_m()
            s_range = (-depth_hub / (r2 - r1), 1.0 + depth_ring / (r2 - r1))
        c = self.centreline(samples, s_range=s_range)
        tangent = np.gradient(c, axis=0)
        tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
        normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
        half = self.coil_thickness_m / 2.0
        return c + half * normal, c - half * normal

    def arm_gap_m(self) -> float:
        """Smallest distance between arm 0's edge and any other arm's edge [m]."""
        c0 = self.centreline()
        gap = math.inf
        for arm in range(1, self.spires):
            ck = self.centreline(arm=arm)
            d = np.linalg.norm(c0[:, None, :] - ck[None, :, :], axis=2)
            gap = min(gap, float(d.min()))
        return gap - self.coil_thickness_m

    def min_curvature_radius_m(self) -> float:
        """Smallest radius of curvature of the centreline [m] (inf for a straight spoke)."""
        c = self.centreline()
        d1 = np.gradient(c, axis=0)
        d2 = np.gradient(d1, axis=0)
        cross = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
        speed = np.linalg.norm(d1, axis=1)
        with np.errstate(divide="ignore"):
            radius = speed**3 / cross
        return float(radius[1:-1].min())

    # -- validity ----------------------------------------------------------------------------

    def check(self, min_gap_m: float = MIN_GAP_M) -> None:
        """Raise :class:`DesignError` (one line) if the spring cannot be built or printed."""
        w = self.coil_thickness_m
        r1, r2 = self.arm_radii_m
        if self.inner_diameter_m >= self.outer_diameter_m:
            raise DesignError(
                f"inner diameter {self.inner_diameter_m * 1e3:.1f} mm must be smaller than the "
                f"outer diameter {self.outer_diameter_m * 1e3:.1f} mm"
            )
        if r2 - r1 < 2.0 * w:
            raise DesignError(
                f"no clearance: the rims leave {(r2 - r1) * 1e3:.2f} mm for the arms, need at "
                f"least twice the coil thickness ({2 * w * 1e3:.2f} mm)"
            )
        if w < NOZZLE_DIAMETER_M:
            raise DesignError(
                f"coil thickness {w * 1e3:.2f} mm is thinner than the "
                f"{NOZZLE_DIAMETER_M * 1e3:.1f} mm nozzle"
            )
        radius = self.min_curvature_radius_m()
        if radius < w / 2.0:
            raise DesignError(
                f"self-intersection: the arm bends with a {radius * 1e3:.2f} mm radius, less than "
                f"half the coil thickness ({w / 2 * 1e3:.2f} mm)"
            )
        gap = self.arm_gap_m()
        if gap < min_gap_m:
            raise DesignError(
                f"no clearance: neighbouring arms are {gap * 1e3:.2f} mm apart, need "
                f">= {min_gap_m * 1e3:.2f} mm ({self.spires} spires of "
                f"{w * 1e3:.2f} mm, shape angle {math.degrees(self.sweep_angle_rad):.1f} deg)"
            )
        self._check_holes("hub", self.inner_radius_m, r1)
        self._check_holes("ring", r2, self.outer_radius_m)
        root_room = 2.0 * math.pi * r1 / self.spires - w - 2.0 * self.fillet_radius_m
        if root_room < min_gap_m:
            raise DesignError(
                f"no clearance: the {self.fillet_radius_m * 1e3:.2f} mm root fillets of "
                f"neighbouring arms leave {root_room * 1e3:.2f} mm on the hub rim, need "
                f">= {min_gap_m * 1e3:.2f} mm"
            )

    def with_max_sweep(self, gap_m: float) -> SpringGeometry:
        """This geometry with the largest shape angle that keeps ``gap_m`` [m] between arms
        (at most the family's ``MAX_SWEEP_RAD``)."""
        limit_rad = MAX_SWEEP_RAD[self.family]
        straight = dataclasses.replace(self, sweep_angle_rad=0.0)
        if straight.arm_gap_m() < gap_m:
            raise DesignError(
                f"no clearance: {self.spires} radial arms of {self.coil_thickness_m * 1e3:.2f} mm "
                f"are {straight.arm_gap_m() * 1e3:.2f} mm apart, need >= {gap_m * 1e3:.2f} mm"
            )
        lo, hi = 0.0, limit_rad
        if dataclasses.replace(self, sweep_angle_rad=hi).arm_gap_m() >= gap_m:
            return dataclasses.replace(self, sweep_angle_rad=hi)
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if dataclasses.replace(self, sweep_angle_rad=mid).arm_gap_m() >= gap_m:
                lo = mid
            else:
                hi = mid
        return dataclasses.replace(self, sweep_angle_rad=lo)

    # -- files -------------------------------------------------------------------------------

    def to_file_dict(self) -> dict:
        """The geometry in file units (mm, deg; the unit in each key), rounded to 1e-9 of the
        unit (no float noise such as 19.400000000000002 in a spring.toml)."""
        return {
            "family": self.family,
            "outer_diameter_mm": round(self.outer_diameter_m * 1e3, 9),
            "inner_diameter_mm": round(self.inner_diameter_m * 1e3, 9),
            "spires": self.spires,
            "coil_thickness_mm": round(self.coil_thickness_m * 1e3, 9),
            "thickness_mm": round(self.thickness_m * 1e3, 9),
            "sweep_angle_deg": round(math.degrees(self.sweep_angle_rad), 9),
            "hub_rim_mm": round(self.hub_rim_m * 1e3, 9),
            "ring_rim_mm": round(self.ring_rim_m * 1e3, 9),
            "fillet_radius_mm": round(self.fillet_radius_m * 1e3, 9),
            "hub_holes": self.hub_holes,
            "hub_hole_pcd_mm": round(self.hub_hole_pcd_m * 1e3, 9),
            "hub_hole_diameter_mm": round(self.hub_hole_diameter_m * 1e3, 9),
            "ring_holes": self.ring_holes,
            "ring_hole_pcd_mm": round(self.ring_hole_pcd_m * 1e3, 9),
            "ring_hole_diameter_mm": round(self.ring_hole_diameter_m * 1e3, 9),
            "mount": self.mount,
        }

    @classmethod
    def from_file_dict(cls, data: dict, where: str = "geometry") -> SpringGeometry:
        """Read :meth:`to_file_dict`'s table; unknown or missing keys are one-line errors."""
        keys = cls().to_file_dict()
        for key, value in data.items():
            if key not in keys:
                raise DesignError(f"{where}.{key}={value!r}: unknown key; expected one of "
                                  f"{', '.join(keys)}")  # fmt: skip
            if key in ("family", "mount"):
                if not isinstance(value, str):
                    raise DesignError(f"{where}.{key}={value!r}: a string")
                continue
            if key in ("spires", "hub_holes", "ring_holes"):
                if not isinstance(value, int) or isinstance(value, bool):
                    raise DesignError(f"{where}.{key}={value!r}: an integer")
            elif not isinstance(value, (int, float)) or isinstance(value, bool):
                raise DesignError(f"{where}.{key}={value!r}: a number")
            elif not math.isfinite(value) or (value < 0 if key in HOLE_KEYS else (
                    value <= 0 and key != "sweep_angle_deg")):  # fmt: skip
                need = ">= 0" if key in HOLE_KEYS else "> 0"
                raise DesignError(f"{where}.{key}={value!r}: a finite number {need}")
        missing = [key for key in keys if key not in data and key not in (*HOLE_KEYS, "mount")]
        if missing:
            raise DesignError(f"{where}: missing {', '.join(missing)} (every key of the table, "
                              "as a spring.toml's [geometry] has them)")  # fmt: skip
        merged = data
        return cls(
            family=merged["family"],
            outer_diameter_m=merged["outer_diameter_mm"] / 1e3,
            inner_diameter_m=merged["inner_diameter_mm"] / 1e3,
            spires=merged["spires"],
            coil_thickness_m=merged["coil_thickness_mm"] / 1e3,
            thickness_m=merged["thickness_mm"] / 1e3,
            sweep_angle_rad=math.radians(merged["sweep_angle_deg"]),
            hub_rim_m=merged["hub_rim_mm"] / 1e3,
            ring_rim_m=merged["ring_rim_mm"] / 1e3,
            fillet_radius_m=merged["fillet_radius_mm"] / 1e3,
            hub_holes=merged.get("hub_holes", 0),
            hub_hole_pcd_m=merged.get("hub_hole_pcd_mm", 0.0) / 1e3,
            hub_hole_diameter_m=merged.get("hub_hole_diameter_mm", 0.0) / 1e3,
            ring_holes=merged.get("ring_holes", 0),
            ring_hole_pcd_m=merged.get("ring_hole_pcd_mm", 0.0) / 1e3,
            ring_hole_diameter_m=merged.get("ring_hole_diameter_mm", 0.0) / 1e3,
            mount=merged.get("mount", ""),
        )
