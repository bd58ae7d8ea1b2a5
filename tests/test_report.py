"""The report answers first: a verdict in ``#verdict`` (safe, or unsafe and why), per-joint
tables, then figures, the replay and the configuration; checked in a real browser."""

from __future__ import annotations

import re

import pytest

from sea_arm.runner import build_config, run_scenario
from tests.conftest import chromium_screenshot


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    root = tmp_path_factory.mktemp("reports")
    runs = {
        "rigid-tug": ("handshake-tug", ["controller.mode=rigid"]),
        "hybrid": ("handshake", []),
    }
    for name, (scenario, sets) in runs.items():
        run_scenario(scenario, build_config(scenario, sets=sets), root / name, replay=False)
    return root


def _verdict(page: str) -> str:
    match = re.search(r'<div id="verdict"[^>]*>(.*?)</div>', page, re.S)
    assert match, "no #verdict element"
    return re.sub(r"<[^>]+>", " ", match.group(1))


def test_rigid_tug_is_unsafe_and_says_why(reports):
    page = (reports / "rigid-tug" / "report.html").read_text()
    verdict = _verdict(page)
    assert "UNSAFE" in verdict and "elbow servo overload" in verdict
    # the answer comes before the figures and the raw metrics
    assert page.index('id="verdict"') < page.index("<img") < page.index("every metric")
    assert "peak servo torque / cap" in page and "design deflection [deg]" in page


def test_hybrid_handshake_is_safe(reports):
    verdict = _verdict((reports / "hybrid" / "report.html").read_text())
    assert "SAFE" in verdict and "UNSAFE" not in verdict


def test_the_verdict_is_what_a_browser_shows_first(reports, tmp_path):
    """The top of the page, as rendered: a red box for the unsafe run, a green one for the safe."""
    shots = {}
    for name in ("rigid-tug", "hybrid"):
        image = chromium_screenshot(reports / name / "report.html", tmp_path / f"{name}.png",
                                    tmp_path / f"profile-{name}", size=(1000, 700))  # fmt: skip
        top = image[60:200]
        red = (top[..., 0] > 220) & (top[..., 1] < 200) & (top[..., 2] < 200)
        green = (top[..., 1] > 220) & (top[..., 0] < 215) & (top[..., 2] < 215)
        shots[name] = (int(red.sum()), int(green.sum()))
    assert shots["rigid-tug"][0] > 20_000 and shots["rigid-tug"][1] < 2_000, shots
    assert shots["hybrid"][1] > 20_000 and shots["hybrid"][0] < 2_000, shots


def test_side_by_side_report_has_a_verdict_per_run(reports):
    from sea_arm.runner.report import write_report

    page = write_report([reports / "rigid-tug", reports / "hybrid"]).read_text()
    verdict = _verdict(page)
    assert "rigid-tug" in verdict and "UNSAFE" in verdict and "hybrid" in verdict


def test_an_untouched_gesture_has_nothing_to_recover_from(tmp_path):
    """The wave with nobody touching: no recovery time, and that is not a failure."""
    import json

    import tomllib

    from sea_arm.safety.verdict import judge

    out = tmp_path / "wave"
    run_scenario("wave", build_config("wave"), out, replay=False)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["recovery_time_s"] is None and metrics["peak_contact_force_n"] == 0.0
    verdict = judge(metrics, tomllib.loads((out / "config.toml").read_text()))
    assert verdict.safe, verdict.failures
