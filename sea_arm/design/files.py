"""A design's files: ``spring.toml`` (geometry, material, FEA results, torque-deflection curve),
``curve.csv``, ``spring.stl`` (watertight, mm) and ``sweep.csv``; and the readers the simulation
uses (``springs.NAME.design``, ``springs.NAME.curve_csv``), which need neither gmsh nor scikit-fem.

``curve.csv`` columns: ``deflection_deg`` (spring deflection, output minus motor, degrees) and
``torque_nm`` (the torque the spring transmits at that deflection, N m, same sign as the
deflection). A measured curve in the same two columns can be used instead. Rows are sorted by
deflection; a curve given for deflections >= 0 only is mirrored (T(-theta) = -T(theta): the
paper's spring is bidirectionally symmetric, section 3.2).
"""

from __future__ import annotations

import csv
import math
import struct
from pathlib import Path

import numpy as np
import tomllib

from ..errors import DesignError

CURVE_COLUMNS = ("deflection_deg", "torque_nm")


def write_toml(path: Path, data: dict) -> None:
    import tomli_w

    path.write_text(tomli_w.dumps(data))


def read_design(path: str | Path, key: str = "design") -> dict:
    """Read a ``spring.toml``; problems are one-line :class:`DesignError` naming ``key``."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise DesignError(f"{key}={str(path)!r}: no such file; expected a spring.toml") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise DesignError(f"{key}={str(path)!r}: not a readable TOML file ({err})") from None
    result = data.get("result")
    if not isinstance(result, dict) or "geometry" not in data:
        raise DesignError(f"{key}={str(path)!r}: expected [geometry] and [result] tables, as "
                          "`sea-arm spring design` writes")  # fmt: skip
    # a spring's own numbers: a hand-sized part (bounds far past any printed spring)
    for field, high in (("ks_nm_per_deg", 100.0), ("inertia_kg_m2", 0.1), ("mass_kg", 10.0)):
        value = result.get(field)
        if (not isinstance(value, (int, float)) or isinstance(value, bool)
                or not 0 < value <= high):  # fmt: skip
            raise DesignError(
                f"{key}={str(path)!r}: result.{field}={value!r}, expected a number in (0, {high:g}]"
            )
    from .geometry import SpringGeometry

    geometry = data["geometry"]
    if not isinstance(geometry, dict):
        raise DesignError(f"{key}={str(path)!r}: [geometry] must be a table")
    try:
        SpringGeometry.from_file_dict(geometry, "geometry")
    except DesignError as err:
        raise DesignError(f"{key}={str(path)!r}: {err}") from None
    if result.get("stress_ok") is False:
        import warnings

        from ..errors import SizingWarning

        stress = result.get("peak_von_mises_mpa")
        warnings.warn(
            f"{key}={str(path)}: this design's stress is over its material's allowable "
            + (f"({stress:g} MPa) " if isinstance(stress, (int, float)) else "")
            + "(result.stress_ok = false): the simulated spring may break before it deflects "
            "this far",
            SizingWarning,
            stacklevel=2,
        )
    return data


def write_curve_csv(path: Path, deflection_deg, torque_nm) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(CURVE_COLUMNS)
        for d, t in zip(deflection_deg, torque_nm, strict=True):
            writer.writerow([f"{d:.6g}", f"{t:.6g}"])


def read_curve_csv(path: str | Path, key: str = "curve_csv") -> tuple[list[float], list[float]]:
    """(deflection [rad], torque [N m]) of a torque-deflection CSV, sorted, mirrored if it holds
    deflections >= 0 only; problems are one-line :class:`DesignError` naming ``key``."""
    path = Path(path)
    expected = f"a CSV with columns {', '.join(CURVE_COLUMNS)}"
    try:
        with path.open(newline="") as handle:
            rows = list(csv.DictReader(handle))
    except FileNotFoundError:
        raise DesignError(f"{key}={str(path)!r}: no such file; expected {expected}") from None
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise DesignError(f"{key}={str(path)!r}: unreadable ({err}); expected {expected}") from None
    if not rows or any(c not in rows[0] for c in CURVE_COLUMNS):
        raise DesignError(f"{key}={str(path)!r}: expected {expected}")
    try:
        pairs = sorted((float(r["deflection_deg"]), float(r["torque_nm"])) for r in rows)
    except (TypeError, ValueError):
        raise DesignError(f"{key}={str(path)!r}: a value is not a number; expected "
                          f"{expected}") from None  # fmt: skip
    if len(pairs) < 2 or not all(math.isfinite(v) for p in pairs for v in p):
        raise DesignError(f"{key}={str(path)!r}: needs at least two rows of finite numbers")
    x = [math.radians(d) for d, _ in pairs]
    y = [t for _, t in pairs]
    if any(b <= a for a, b in zip(x, x[1:], strict=False)):
        raise DesignError(f"{key}={str(path)!r}: deflections must be distinct")
    if x[0] >= 0.0:  # one-sided: mirror
        start = 1 if x[0] == 0.0 else 0
        x = [-v for v in reversed(x[start:])] + x
        y = [-v for v in reversed(y[start:])] + y
        if start == 0:  # no zero row given: the curve passes through the origin
            k = len(x) // 2
            x.insert(k, 0.0)
            y.insert(k, 0.0)
    slope = [(y[k + 1] - y[k]) / (x[k + 1] - x[k]) for k in range(len(x) - 1)]
    if min(slope) <= 0:
        raise DesignError(f"{key}={str(path)!r}: torque must increase with deflection")
    return x, y


# -- STL -------------------------------------------------------------------------------------


def extrude_to_triangles(points_m: np.ndarray, triangles: np.ndarray, thickness_m: float):
    """A closed, outward-oriented triangle surface of the planar mesh extruded by thickness.

    ``points_m`` (2, n), counter-clockwise ``triangles`` (3, m). Returns (vertices (3, 2n),
    faces (k, 3)): bottom (reversed), top, and one quad per boundary edge.
    """
    n = points_m.shape[1]
    vertices = np.vstack([
        np.hstack([points_m, points_m]),
        np.concatenate([np.zeros(n), np.full(n, thickness_m)]),
    ])  # fmt: skip
    tri = triangles.T
    bottom = tri[:, [0, 2, 1]]
    top = tri + n
    edges = np.vstack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    key = np.sort(edges, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    boundary = edges[counts[inverse.ravel()] == 1]  # directed: the domain on the left
    a, b = boundary[:, 0], boundary[:, 1]
    sides = np.vstack([np.column_stack([a, b, b + n]), np.column_stack([a, b + n, a + n])])
    return vertices, np.vstack([bottom, top, sides])


def write_stl(path: Path, vertices_m: np.ndarray, faces: np.ndarray) -> None:
    """Binary STL in millimetres."""
    v = vertices_m.T * 1e3
    p0, p1, p2 = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    normal = np.cross(p1 - p0, p2 - p0)
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    with path.open("wb") as handle:
        handle.write(b"sea-arm torsional spring, mm".ljust(80, b" "))
        handle.write(struct.pack("<I", len(faces)))
        record = np.zeros(len(faces), dtype=[("d", "<f4", (12,)), ("a", "<u2")])
        record["d"] = np.hstack([normal, p0, p1, p2]).astype("<f4")
        handle.write(record.tobytes())


def read_stl(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(unique vertices (n, 3) [mm], faces (m, 3)) of a binary STL, vertices merged exactly."""
    data = path.read_bytes()
    count = struct.unpack("<I", data[80:84])[0]
    record = np.frombuffer(data[84:], dtype=[("d", "<f4", (12,)), ("a", "<u2")], count=count)
    corners = record["d"][:, 3:].reshape(-1, 3)
    unique, index = np.unique(corners, axis=0, return_inverse=True)
    return unique, index.reshape(-1, 3)


def write_sweep_csv(path: Path, rows: list[dict]) -> None:
    keys: list[str] = []
    for row in rows:
        keys += [k for k in row if k not in keys and not k.startswith("_")]
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=keys)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v)
                             for k, v in row.items() if not k.startswith("_")})  # fmt: skip
