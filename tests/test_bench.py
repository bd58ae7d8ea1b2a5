"""``sea-arm bench`` runs end to end and reports every figure the README quotes (its numbers
are the benchmark's, measured on a quiet machine; a test only checks they are there and sane)."""

from __future__ import annotations

import json
import subprocess
import sys

from sea_arm.bench import TARGETS, format_targets, judge_targets

KEYS = (
    "raw_step_us",
    "full_step_us",
    "floor_step_us",
    "overhead_ratio",
    "realtime_factor",
    "realtime_factor_ceiling",
    "realtime_factor_fast",
    "env_steps_per_s",
    "campaign_runs_per_min_1_worker",
    "campaign_runs_per_min_2_workers",
    "campaign_exact_runs_per_min_1_worker",
    "campaign_exact_runs_per_min_2_workers",
    "campaign_scaling_2_workers",
    "campaign_exact_scaling_2_workers",
)


def test_bench_reports_every_figure_with_its_configuration():
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "sea_arm.cli",
            "bench",
            "--json",
            "--seconds",
            "0.05",
            "--repeats",
            "1",
            "--campaign-samples",
            "4",
            "--campaign-rounds",
            "2",
        ],  # fmt: skip
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    figures = json.loads(done.stdout)
    for key in KEYS:
        assert figures[key] > 0, key
    assert figures["full_step_us"] > figures["raw_step_us"]  # the loop costs more than the step
    # the configuration the campaign figures used, named
    assert figures["campaign_fidelity"] == "fast"
    assert "physics.rate_hz=500" in figures["campaign_settings"]
    assert figures["campaign_samples"] == 4
    # two interleaved rounds: each figure is their median (of two: the mean), each ratio the
    # median of the rounds' ratios
    rounds = figures["campaign_by_round"]
    assert figures["campaign_rounds"] == 2 and len(rounds) == 2
    for key in ("campaign_runs_per_min_2_workers", "campaign_scaling_2_workers"):
        assert abs(figures[key] - (rounds[0][key] + rounds[1][key]) / 2) < 0.01, key
    for one in rounds:
        ratio = one["campaign_runs_per_min_2_workers"] / one["campaign_runs_per_min_1_worker"]
        assert abs(one["campaign_scaling_2_workers"] - ratio) < 0.006
    split = figures["sample_cost_ms"]
    assert split["physics_step"] > 0 and split["controller"] > 0 and split["other"] >= 0
    assert abs(sum(v for k, v in split.items() if k != "total") - split["total"]) < 1.0
    assert "bench: " in done.stderr  # progress, on stderr (stdout stays JSON)
    targets = figures["targets"]
    assert set(targets) == {key for key, _, _ in TARGETS}
    for key, bound, sense in TARGETS:
        row = targets[key]
        assert row["value"] == figures.get(key) and row["target"] == f"{sense} {bound:g}"
        if row["value"] is not None:
            assert row["met"] == (row["value"] <= bound if sense == "<=" else row["value"] >= bound)


def test_bench_prints_its_targets_first():
    figures = {
        "campaign_fidelity": "fast",
        "campaign_settings": "physics.rate_hz=500",
        "physics_rate_hz": 1000.0,
        "overhead_ratio": 2.5,
        "realtime_factor": 60.0,
        "campaign_runs_per_min_2_workers": 999.0,
        "campaign_scaling_2_workers": 1.9,
    }
    lines = format_targets(judge_targets(figures), figures)
    assert lines[0] == "targets:"
    by_key = {line.split()[0]: line for line in lines[1:]}
    assert by_key["overhead_ratio"].rstrip().endswith("NOT met")
    assert "met  (exact, 1000 Hz)" in by_key["realtime_factor"]
    assert "NOT met  (fast: physics.rate_hz=500)" in by_key["campaign_runs_per_min_2_workers"]
    assert " - " in by_key["dask_vs_local"] and "not measured" in by_key["dask_vs_local"]
