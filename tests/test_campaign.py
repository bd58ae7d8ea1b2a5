"""Campaigns: resume after a kill, failure rows, the same rows on every backend and worker
count, and a summary that agrees with its rows."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sea_arm import campaign
from sea_arm.campaign import read_rows, run_campaign, samples
from tests.conftest import local_dask_cluster

SAMPLES = 16


def _rows(folder) -> dict[int, dict]:
    return {
        k: {f: v for f, v in r.items() if f != "wall_s"}
        for k, r in read_rows(Path(folder) / "rows.jsonl").items()
    }


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference")
    summary = run_campaign("handshake", SAMPLES, 11, out, workers=2)
    return out, summary


def test_two_workers_equal_one(reference, tmp_path):
    out, _ = reference
    run_campaign("handshake", SAMPLES, 11, tmp_path, workers=1)
    assert _rows(tmp_path) == _rows(out)
    assert len(_rows(out)) == SAMPLES


def test_resume_after_a_kill(reference, tmp_path):
    out, _ = reference
    command = [
        sys.executable,
        "-m",
        "sea_arm.cli",
        "campaign",
        "handshake",
        "--samples",
        str(SAMPLES),
        "--seed",
        "11",
        "--workers",
        "2",
        "--out",
        str(tmp_path),
        "--quiet",
    ]
    process = subprocess.Popen(command, start_new_session=True)
    rows_path = tmp_path / "rows.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if rows_path.exists() and len(rows_path.read_text().splitlines()) >= 4:
            break
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)  # the campaign and its workers, mid-run
    process.wait()
    partial = len(read_rows(rows_path))
    assert 4 <= partial < SAMPLES
    summary = run_campaign("handshake", SAMPLES, 11, tmp_path, workers=2)
    assert summary["computed_now"] == SAMPLES - partial
    lines = [
        json.loads(line)
        for line in rows_path.read_text().splitlines()
        if line.strip() and line.strip().endswith("}")
    ]
    indices = [row["index"] for row in lines]
    assert sorted(set(indices)) == list(range(SAMPLES))
    assert len(indices) == len(set(indices))  # every sample exactly once
    assert _rows(tmp_path) == _rows(out)


def test_a_failing_run_is_a_row(tmp_path, monkeypatch):
    real = campaign.World.run

    def flaky(self, sample):
        if sample.index == 3:
            raise RuntimeError("simulated crash")
        return real(self, sample)

    monkeypatch.setattr(campaign.World, "run", flaky)
    monkeypatch.setattr(samples, "_WORLDS", {})
    summary = run_campaign("handshake", 6, 11, tmp_path, workers=1)
    rows = read_rows(tmp_path / "rows.jsonl")
    assert len(rows) == 6 and summary["errors"] == 1
    assert rows[3]["error"] == "RuntimeError: simulated crash" and not rows[3]["ok"]
    assert all(rows[k]["error"] is None for k in rows if k != 3)


def test_summary_agrees_with_the_rows(reference):
    out, summary = reference
    rows = list(read_rows(out / "rows.jsonl").values())
    assert summary["rows"] == len(rows) == SAMPLES
    assert summary["safe"] == sum(r["ok"] for r in rows)
    overload = sum(any(r["metrics"]["servo_overload"].values()) for r in rows)
    assert summary["pass_rate"]["servo overload"] == pytest.approx(1 - overload / len(rows))
    false = sum(sum(r["metrics"]["false_switches"].values()) > 0 for r in rows)
    assert summary["pass_rate"]["false switches"] == pytest.approx(1 - false / len(rows))
    failing = [r for r in rows if not r["ok"]]
    assert summary["failing"] == len(failing)
    kinds = [c["kind"] for c in summary["worst_cases"]]
    assert kinds == ["failure"] * min(len(failing), 50) + ["closest call"] * (
        len(kinds) - min(len(failing), 50)
    )  # every failing run first, then the closest calls
    calls = [c for c in summary["worst_cases"] if c["kind"] == "closest call"]
    for criterion in {c["criterion"] for c in calls}:
        margins = [c["margin"] for c in calls if c["criterion"] == criterion]
        assert margins == sorted(margins)  # nearest the bound first
    assert (out / "envelope.png").stat().st_size > 10_000
    worst = summary["worst_cases"][0]
    assert worst["replay"].startswith("sea-arm run handshake --config ")
    assert Path(worst["replay"].split("--config ")[1].split()[0]).exists()


def test_variations_and_bad_input(tmp_path):
    samples = campaign.draw_samples(8, 5, ["controller_mode", "ks_scale"])
    assert {s.variation["controller_mode"] for s in samples} <= {"sea-hybrid", "sea-pid", "rigid"}
    assert all(0.8 <= s.variation["ks_scale"] <= 1.25 for s in samples)
    # a variation keeps the people of the same seed
    assert [s.person for s in samples] == [s.person for s in campaign.draw_samples(8, 5)]
    from sea_arm.errors import ConfigError

    with pytest.raises(ConfigError, match="--vary"):
        campaign.draw_samples(2, 0, ["gravity"])
    with pytest.raises(ConfigError, match="a campaign scenario"):
        run_campaign("wave", 2, 0, tmp_path)
    run_campaign("handshake", 1, 0, tmp_path / "c", workers=1)
    with pytest.raises(ConfigError, match="same campaign"):
        run_campaign("handshake", 1, 1, tmp_path / "c", workers=1)


def test_dask_backend_gives_the_same_rows(reference, tmp_path):
    out, _ = reference
    with local_dask_cluster(2) as address:
        summary = run_campaign(
            "handshake", SAMPLES, 11, tmp_path, backend="dask", scheduler=address
        )
    assert summary["rows"] == SAMPLES
    assert _rows(tmp_path) == _rows(out)


def test_dask_workers_that_profile_every_10_ms_get_a_warning(tmp_path):
    """Dask's default workers sample a profile every 10 ms (15-25 % slower samples): the
    campaign says how to start them, and still runs."""
    from sea_arm.errors import DaskWorkerWarning

    with local_dask_cluster(1, tuned=False) as address:
        with pytest.warns(DaskWorkerWarning, match="DASK_DISTRIBUTED__WORKER__PROFILE__INTERVAL"):
            summary = run_campaign("handshake", 1, 0, tmp_path, backend="dask", scheduler=address)
    assert summary["rows"] == 1


def test_failing_runs_come_first_in_the_summary_and_the_printout(tmp_path, capsys):
    """A campaign with failing runs (a rigid arm tugged hard: its elbow servo saturates) lists
    every one of them first, by criterion and margin, each with its replay command; the closest
    calls of the passing runs follow."""
    from sea_arm.cli import main

    argv = ["campaign", "handshake", "--samples", "6", "--seed", "2", "--workers", "1",
            "--set", "controller.mode=rigid", "--set", "population.tug_magnitude_n=[8, 12]",
            "--out", str(tmp_path / "c"), "--quiet"]  # fmt: skip
    assert main(argv) == 1  # done, and some samples failed: a CI can gate on it
    out = capsys.readouterr().out
    summary = json.loads((tmp_path / "c" / "summary.json").read_text())
    rows = read_rows(tmp_path / "c" / "rows.jsonl")
    failing = sorted(k for k, r in rows.items() if not r["ok"])
    assert failing and summary["failing"] == len(failing)
    listed = [c for c in summary["worst_cases"] if c["kind"] == "failure"]
    assert sorted(c["index"] for c in listed) == failing
    assert summary["worst_cases"][: len(listed)] == listed
    assert all(c["replay"].startswith("sea-arm run handshake --config ") for c in listed)
    overloads = [c for c in listed if c["criterion"] == "servo overload"]
    assert [c["margin"] for c in overloads] == sorted(c["margin"] for c in overloads)
    assert all(c["margin"] <= 0 for c in overloads)  # at the cap for 20 ms or more
    first = out.index("FAIL #")
    assert "closest calls" in out[first:] and out.count("FAIL #") == len(failing)


def test_a_rewritten_robot_description_is_not_run_from_a_stale_world(tmp_path):
    """A worker keeps its PyBullet world between samples, keyed by the campaign's settings; a
    robot description rewritten on disk under the same path (design arm's rounds change a
    servo) must be built again, not run with the old servo."""
    import os

    from sea_arm.campaign import samples as campaign_samples
    from sea_arm.model.description import URDF_DIR

    text = (
        (URDF_DIR / "arm.robot.toml")
        .read_text()
        .replace('urdf = "social_arm.urdf"', f'urdf = "{URDF_DIR / "social_arm.urdf"}"')
    )
    robot = tmp_path / "mine.robot.toml"
    robot.write_text(text)
    sets = (f"robot={robot}",)
    sample = campaign_samples.draw_samples(1, seed=0)[0]
    first = campaign_samples.run_sample("handshake", sets, sample)
    assert first["error"] is None
    text = text.replace('[servos.elbow]\nmodel = "MX-28"', '[servos.elbow]\nmodel = "MX-64"')
    robot.write_text(text)
    os.utime(robot, ns=(robot.stat().st_atime_ns, robot.stat().st_mtime_ns + 10**9))
    second = campaign_samples.run_sample("handshake", sets, sample)
    assert second["error"] is None
    worlds = [w for k, w in campaign_samples._WORLDS.items() if k[1] == sets]
    assert sorted(w.base.servos["elbow"].model for w in worlds) == ["MX-28", "MX-64"]
    for key in [k for k in campaign_samples._WORLDS if k[1] == sets]:
        del campaign_samples._WORLDS[key]
