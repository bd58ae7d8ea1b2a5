"""Every campaign row carries its PFL table (sea_arm/safety/pfl/rows.py): the same margins as
`sea-arm pfl`'s exact computation on the run's own states, a still-instant bound that is a
bound, and the summary's pass rate per body region."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sea_arm.campaign import samples as campaign_samples
from sea_arm.campaign.run import run_campaign
from sea_arm.runner import build_config
from sea_arm.safety.pfl import pfl_metrics
from sea_arm.safety.pfl.rows import RowPfl
from sea_arm.scenarios.social_params import HANDSHAKE_PFL, pfl_spec

FAST = tuple(campaign_samples.FIDELITIES["fast"])


def _row_and_exact(world, spec, sample, varied: bool) -> tuple[dict, dict]:
    """A sample's row PFL table and `sea-arm pfl`'s exact one on the same run."""
    config = campaign_samples.sample_config(world.base, sample)
    metrics, recorder = world._simulate(config, varied)
    row = world._row_pfl(config, sample, recorder, metrics)
    exact, _ = pfl_metrics(recorder.controller_arrays(), world.sim.model, config, spec,
                           metrics["peak_contact_force_n"])  # fmt: skip
    return row, exact


def test_row_margins_are_the_exact_ones_along_the_nominal_run():
    world = campaign_samples.World("handshake", FAST, True)
    spec = pfl_spec(HANDSHAKE_PFL, world.sim.description)
    for sample in campaign_samples.draw_samples(3, 5):
        row, exact = _row_and_exact(world, spec, sample, False)
        for region in spec.regions:
            mine, theirs = row["by_region"][region], exact["by_region"][region]
            # the reach is the nominal's bit for bit; the return uses its configurations with
            # this run's rates: 2 mm/s apart on 2.8 m/s permissible speeds here
            assert mine["min_margin_m_s"] == pytest.approx(theirs["min_margin_m_s"], abs=0.01)
            assert (mine["link"], mine["pass"]) == (theirs["link"], theirs["pass"])
        assert row["contact"]["pressure_n_per_cm2"] == pytest.approx(
            exact["contact"]["pressure_n_per_cm2"]
        )


def test_a_varied_servo_is_judged_along_the_base_arms_nominal_run_within_its_margin():
    world = campaign_samples.World("handshake", FAST, True)
    spec = pfl_spec(HANDSHAKE_PFL, world.sim.description)
    for sample in campaign_samples.draw_samples(2, 0, vary=["friction_scale", "latency_ms"]):
        row, exact = _row_and_exact(world, spec, sample, True)
        for region in spec.regions:
            assert row["by_region"][region]["min_margin_m_s"] == pytest.approx(
                exact["by_region"][region]["min_margin_m_s"], abs=0.01
            )


def test_a_still_instant_is_one_no_point_can_move_at():
    config = build_config("handshake")
    from sea_arm.world.simulation import Simulation

    with Simulation(config) as sim:
        rows = RowPfl(sim.model, config, "sea")
        model = sim.model
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-1.5, 1.5, model.model.nq)
        rates = rng.normal(0.0, 1.0, model.model.nv)
        jacobians, _ = rows._at(q)
        speeds = np.linalg.norm(jacobians @ rates, axis=1)
        assert np.all(speeds <= rows.bound @ np.abs(rates) + 1e-12)


@pytest.mark.slow  # two small exact campaigns (~15 s)
def test_campaign_rows_and_summary_carry_the_pfl(tmp_path):
    summary = run_campaign("handshake", 3, 0, tmp_path, workers=1)
    rows = [json.loads(line) for line in (tmp_path / "rows.jsonl").read_text().splitlines()]
    assert all(set(r["metrics"]["pfl"]["by_region"]) == {"hand", "lower_arm"} for r in rows)
    pfl = summary["pfl"]
    assert pfl["rows"] == 3 and pfl["by_region"]["hand"]["pass_rate"] == 1.0
    assert pfl["by_region"]["hand"]["min_margin_m_s"] == min(
        r["metrics"]["pfl"]["by_region"]["hand"]["min_margin_m_s"] for r in rows
    )
    assert summary["pass_rate"]["power and force limiting"] == 1.0
    by_area = pfl["contact"]["pass_rate_by_area"]  # the grip's pressure on each hand area
    assert set(by_area) >= {"palm_d", "thenar_eminence", "forefinger_pad_d"}
    assert all(rate == 1.0 for rate in by_area.values())
    assert any(c["criterion"] == "power and force limiting" for c in summary["worst_cases"])
    # and without: no table, and the manifest says so
    bare = run_campaign("handshake", 2, 0, tmp_path / "bare", workers=1,
                        pfl=False)  # fmt: skip
    assert "pfl" not in bare
    assert json.loads((tmp_path / "bare" / "campaign.json").read_text())["pfl"] is False
