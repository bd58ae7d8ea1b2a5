"""sea-arm's pytest plugin: automated handshake safety tests for *your* robot, in *your* CI.

Installed with the package (``[project.entry-points.pytest11]``), so any pytest run sees it::

    import pytest

    @pytest.mark.sea_safety
    def test_my_arm_survives_a_tug(sea_run):
        run = sea_run("handshake-tug", robot="my_arm.robot.toml")
        run.assert_safe()                      # every criterion of the verdict
        run.assert_contact_force_below(20.0)   # N, at the hand

    @pytest.mark.sea_safety
    def test_a_population_shakes_my_arms_hand(sea_campaign):
        campaign = sea_campaign("handshake", robot="my_arm.robot.toml")  # --sea-samples people
        campaign.assert_safe()

- ``sea_run(scenario, robot=..., sets=(), seed=0)``: one run (:class:`SeaRun`);
- ``sea_campaign(scenario="handshake", robot=..., samples=None, seed=0, sets=(), vary=())``: a
  seeded campaign (:class:`SeaCampaign`) of ``samples`` people (default ``--sea-samples``);
- results are cached in pytest's cache (``.pytest_cache/``, ``--cache-clear`` forgets them),
  keyed by the scenario, the settings, the seed, sea-arm's version and the bytes of the robot
  description, its URDF and its ``.sea.toml``: a re-run of an unchanged test is fast, a changed
  robot is simulated again;
- a failing assertion names the criterion, the joint, the value, the bound and the shell-quoted
  command that replays the run (``sea-arm run ...``);
- ``@pytest.mark.sea_safety`` marks such tests (``pytest -m sea_safety`` runs only them).
"""

from __future__ import annotations

import hashlib
import json
import math
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

DEFAULT_SAMPLES = 20


def pytest_addoption(parser) -> None:
    group = parser.getgroup("sea-arm", "sea-arm safety tests")
    group.addoption(
        "--sea-samples",
        type=int,
        default=DEFAULT_SAMPLES,
        metavar="N",
        help=f"people in each sea_campaign fixture's campaign (default {DEFAULT_SAMPLES})",
    )


def pytest_configure(config) -> None:
    config.addinivalue_line(
        "markers", "sea_safety: a sea-arm safety test of a robot (the sea_run and sea_campaign "
        "fixtures)"
    )  # fmt: skip


def _file_digest(path: Path, digest) -> None:
    digest.update(str(path.name).encode())
    digest.update(path.read_bytes() if path.is_file() else b"")


def _robot_digest(robot: str | None, digest) -> None:
    """The description's bytes, and its URDF's and .sea.toml's, in ``digest``."""
    if not robot:
        return
    from .model.description import BUILT_IN, load

    description = load(robot)
    if robot not in BUILT_IN and description.path is not None:
        _file_digest(Path(description.path), digest)
    _file_digest(description.urdf, digest)
    if description.sea_toml is not None:
        _file_digest(description.sea_toml, digest)


def _key(kind: str, *parts: Any, robot: str | None = None) -> str:
    from . import __version__

    digest = hashlib.sha256(json.dumps([kind, __version__, *parts], default=str).encode())
    _robot_digest(robot, digest)
    return digest.hexdigest()[:24]


def _robot_sets(robot: str | None, sets) -> list[str]:
    out = []
    if robot:
        path = robot if robot in ("arm", "bench", "rig") else str(Path(robot).resolve())
        out.append(f"robot={json.dumps(path)}")
    return out + list(sets)


def _replay(scenario: str, sets: list[str], seed: int) -> str:
    command = ["sea-arm", "run", scenario]
    for item in sets:
        command += ["--set", item]
    return shlex.join([*command, "--seed", str(seed)])


@dataclass
class SeaRun:
    """One run's metrics, its configuration (as ``config.toml`` has it), its verdict and the
    command that replays it."""

    scenario: str
    metrics: dict
    config: dict
    replay: str
    cached: bool = False

    @property
    def verdict(self):
        from .safety.verdict import judge

        return judge(self.metrics, self.config)

    @property
    def joints(self) -> dict[str, dict]:
        return self.verdict.joints

    def _fail(self, criterion: str, joint: str, value: str, bound: str) -> None:
        pytest.fail(
            f"{self.scenario}: {criterion}: {joint}: {value} (bound {bound}); replay: "
            f"{self.replay}",
            pytrace=False,
        )

    def assert_no_overload(self) -> None:
        from .safety.metrics import OVERLOAD_MIN_S

        for joint, row in self.joints.items():
            if row.get("servo_overload"):
                self._fail("servo overload", joint,
                           f"at its cap ({row.get('servo_load', math.nan):.2f} of "
                           f"{row.get('servo_max_torque_nm', math.nan):.3g} N m)",
                           f"less than {OVERLOAD_MIN_S * 1000:g} ms at the cap")  # fmt: skip

    def assert_deflection_within(self, fraction: float = 1.0) -> None:
        """Every spring within ``fraction`` of its design deflection."""
        for joint, row in self.joints.items():
            peak, design = row.get("peak_spring_deflection_deg"), row.get("design_deflection_deg")
            if isinstance(peak, (int, float)) and design and peak > fraction * design:
                self._fail("spring deflection", joint, f"{peak:.2f} deg",
                           f"{fraction * design:.2f} deg ({fraction:g} x design)")  # fmt: skip

    def assert_contact_force_below(self, limit_n: float) -> None:
        force = float(self.metrics.get("peak_contact_force_n") or 0.0)
        if force > limit_n:
            self._fail("peak contact force", "the person", f"{force:.2f} N", f"{limit_n:g} N")

    def assert_no_false_switch(self) -> None:
        for joint, row in self.joints.items():
            if row.get("false_switches"):
                self._fail("false switches", joint, f"{row['false_switches']}", "0")

    def assert_safe(self) -> None:
        """Every criterion of the run's verdict (:func:`sea_arm.safety.verdict.judge`)."""
        self.assert_no_overload()
        self.assert_deflection_within(1.0)
        self.assert_no_false_switch()
        verdict = self.verdict
        if not verdict.safe:
            self._fail("verdict", "the run", "; ".join(verdict.failures), "every criterion met")


@dataclass
class SeaCampaign:
    """A campaign's rows and summary, and how to replay any of its people."""

    scenario: str
    rows: list[dict]
    summary: dict
    folder: Path
    replays: dict[int, str] = field(default_factory=dict)

    def failing(self) -> list[dict]:
        return [row for row in self.rows if not row["ok"]]

    def assert_safe(self) -> None:
        """No failing person; else the first ones, with their criteria and replay commands."""
        failing = self.failing()
        if not failing:
            return
        lines = []
        for row in failing[:5]:
            replay = self.replays.get(row["index"], f"see {self.folder}/worst/")
            lines.append(f"  #{row['index']}: {'; '.join(row['failures'])}; replay: {replay}")
        pytest.fail(
            f"{self.scenario} campaign: {len(failing)} of {len(self.rows)} people fail "
            f"(bound: none):\n" + "\n".join(lines),
            pytrace=False,
        )


def _whole_campaign(folder: Path, samples: int) -> dict | None:
    """The summary of a cached campaign with every row, or None."""
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return summary if summary.get("rows") == samples else None


@pytest.fixture
def sea_run(request):
    """``sea_run(scenario, robot=None, sets=(), seed=0) -> SeaRun``, cached in pytest's cache."""
    cache = request.config.cache

    def run(scenario: str, robot: str | None = None, sets=(), seed: int = 0) -> SeaRun:
        from . import scenarios
        from .config.build import to_dict
        from .runner.run import _jsonable, build_config

        all_sets = _robot_sets(robot, sets)
        # keyed by the robot's bytes, not its path (a fixture's folder differs every session)
        key = "sea_arm/run/" + _key("run", scenario, list(sets), seed, robot=robot)
        replay = _replay(scenario, all_sets, seed)
        stored = cache.get(key, None)
        if stored is not None:
            return SeaRun(scenario, stored["metrics"], stored["config"], replay, cached=True)
        config = build_config(scenario, sets=all_sets, seed=seed)
        metrics = _jsonable(scenarios.get(scenario).run(config).metrics)
        plain = _jsonable(to_dict(config))
        cache.set(key, {"metrics": metrics, "config": plain})
        return SeaRun(scenario, metrics, plain, replay)

    return run


@pytest.fixture
def sea_campaign(request):
    """``sea_campaign(scenario="handshake", robot=None, samples=None, seed=0, sets=(), vary=())
    -> SeaCampaign``; ``samples`` defaults to ``--sea-samples``. The campaign's folder lives in
    pytest's cache, so a re-run resumes it (nothing to compute when it is whole)."""
    cache = request.config.cache
    default = request.config.getoption("--sea-samples")

    def campaign(scenario: str = "handshake", robot: str | None = None, samples: int | None = None,
                 seed: int = 0, sets=(), vary=()) -> SeaCampaign:  # fmt: skip
        import warnings

        from .campaign.run import run_campaign
        from .errors import SeaArmWarning

        samples = default if samples is None else samples
        all_sets = _robot_sets(robot, sets)
        key = _key("campaign", scenario, list(sets), seed, list(vary), samples, robot=robot)
        folder = Path(cache.mkdir("sea_arm_campaigns")) / key
        summary = _whole_campaign(folder, samples)
        if summary is None:  # not run yet, or cut short, or the robot's file moved since
            if folder.exists():
                import shutil

                shutil.rmtree(folder)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", SeaArmWarning)  # notes, not verdicts
                summary = run_campaign(scenario, samples, seed, folder, workers=1, vary=vary,
                                       sets=all_sets)  # fmt: skip
        rows = [json.loads(line) for line in (folder / "rows.jsonl").read_text().splitlines()
                if line.strip()]  # fmt: skip
        rows.sort(key=lambda row: row["index"])
        from .campaign.run import FIDELITIES
        from .campaign.summary import _replay_command

        used = summary.get("fidelity", "exact")
        replays = {row["index"]: _replay_command(scenario, FIDELITIES[used] + tuple(all_sets),
                                                 row, folder)
                   for row in rows if not row["ok"] and row.get("params")}  # fmt: skip
        return SeaCampaign(scenario, rows, summary, folder, replays)

    return campaign
