"""sea-arm's PyBullet dynamics against MuJoCo, an independent engine (``sea-arm validate``)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sea_arm.cli import main
from sea_arm.validation.checks import modal_fit

pytest.importorskip("mujoco")

MODAL_TOL = 1e-6  # relative, on a noise-free analytic response


def test_modal_fit_recovers_a_known_damped_oscillation():
    f_n, zeta, dt = 7.3, 0.21, 1e-3
    t = np.arange(0.0, 1.0, dt)
    wn = 2 * math.pi * f_n
    wd = wn * math.sqrt(1 - zeta**2)
    x = 0.3 + np.exp(-zeta * wn * t) * np.cos(wd * t + 0.4)
    f_fit, z_fit = modal_fit(x, dt, 2)
    assert f_fit == pytest.approx(f_n, rel=MODAL_TOL)
    assert z_fit == pytest.approx(zeta, rel=MODAL_TOL)


@pytest.mark.parametrize("seed", [0, 7])
def test_validate_passes_every_check(capsys, seed):
    assert main(["validate", "--json", "--seed", str(seed), "--poses", "8"]) == 0
    results = json.loads(capsys.readouterr().out)
    failed = [c["name"] for c in results["checks"] if not c["pass"]]
    assert not failed
    assert results["mass_matrix_max_rel_error"] <= 0.01
    names = " ".join(c["name"] for c in results["checks"])
    for part in ("gravity", "mass matrix", "motor locked", "servo holding", "pulse",
                 "shoulder_pitch spring mode", "elbow spring mode"):  # fmt: skip
        assert part in names
    assert {"name", "value", "bound", "unit", "pass"} <= set(results["checks"][0])


def test_validate_refuses_bad_input(capsys):
    assert main(["validate", "--poses", "0"]) == 2
    assert "--poses" in capsys.readouterr().err
