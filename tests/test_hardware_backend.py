"""The hardware backend against the emulated bus (separate processes, as on a bench): hw check
writes nothing; hw run bench-fixed writes the simulation's results folder with the simulation's
switch count; SIGTERM and SIGKILL mid-run leave the servo torque-off (SIGKILL through the
watchdog process; without it the servo keeps its torque, as MX 1.0 firmware does); a tripped
limit torques off."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import sea_arm
from sea_arm.runner import build_config, run_scenario

ROOT = Path(sea_arm.__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
OFF_WITHIN_S = 2.0  # torque off after a kill, at the latest [s]
START_WITHIN_S = 30.0  # the run reaches its scenario (LED on) [s], on a loaded 2-core machine
FAST_START = ["--move-s", "0.5", "--settle-s", "0.3"]


class EmulatorProcess:
    def __init__(self, tmp: Path, *extra: str):
        self.status = tmp / "status.json"
        self.process = subprocess.Popen(
            [sys.executable, "-m", "sea_arm.cli", "hw", "emulate", "bench-fixed", "--status",
             str(self.status), *extra],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
        )  # fmt: skip
        line = self.process.stdout.readline()
        assert line.startswith("port: "), line + self.process.stderr.read()
        self.port = line.split()[1]
        self.wait(lambda s: True)

    def read(self) -> dict:
        return json.loads(self.status.read_text())

    def wait(self, condition, within_s: float = START_WITHIN_S) -> dict:
        deadline = time.monotonic() + within_s
        while time.monotonic() < deadline:
            try:
                state = self.read()
                if condition(state):
                    return state
            except (FileNotFoundError, json.JSONDecodeError):
                pass
            time.sleep(0.02)
        raise AssertionError(f"emulator state not reached in {within_s} s")

    def torque(self) -> int:
        return self.read()["devices"]["1"]["torque_enable"]

    def stop(self) -> None:
        self.process.send_signal(signal.SIGTERM)
        self.process.communicate(timeout=10)


@pytest.fixture(scope="module")
def emulator(tmp_path_factory):
    emu = EmulatorProcess(tmp_path_factory.mktemp("emulator"))
    yield emu
    emu.stop()


# the emulator answers from another process when the host's scheduler lets it: the runs give the
# SDK a status-packet budget for a loaded host (two busy processes beside the suite), not the
# 34 ms an adapter with a 16 ms latency timer gets
LOADED_HOST_LATENCY_MS = 150.0


def hw_run(port: str, out: Path, *extra: str, quiet: bool = True) -> subprocess.Popen:
    command = [sys.executable, "-m", "sea_arm.cli", "hw", "run", "bench-fixed", "--port", port,
               "--out", str(out), "--latency-timer-ms", str(LOADED_HOST_LATENCY_MS),
               *(["--quiet"] if quiet else []), *extra]  # fmt: skip
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=ENV)  # fmt: skip


def test_hw_check_reads_and_writes_nothing(emulator, capsys, tmp_path, monkeypatch):
    from sea_arm.cli import main
    from sea_arm.hardware import check

    # the adapter's latency timer as Linux shows it, at FTDI's default of 16 ms
    sysfs = tmp_path / "usb-serial"
    (sysfs / Path(os.path.realpath(emulator.port)).name).mkdir(parents=True)
    (sysfs / Path(os.path.realpath(emulator.port)).name / "latency_timer").write_text("16\n")
    monkeypatch.setattr(check, "USB_SERIAL_SYSFS", sysfs)
    before = emulator.read()
    assert main(["hw", "check", "--port", emulator.port, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] and report["devices"]["servo"]["model"] == "MX-28"
    assert any("torque_limit is 1023; hw run writes 374" in n for n in report["notes"])
    assert report["latency_timer_ms"] == 16
    warning = next(n for n in report["notes"] if "latency timer is 16 ms" in n)
    assert "echo 1 | sudo tee" in warning and str(sysfs) in warning
    after = emulator.wait(lambda s: s["instructions"] > before["instructions"])
    assert after["devices"]["1"]["writes"] == before["devices"]["1"]["writes"]


def test_hw_run_bench_fixed_matches_the_simulation(emulator, tmp_path):
    # the simulation first: run beside the real-time bus it would take the emulator's core
    simulated = run_scenario("bench-fixed", build_config("bench-fixed"), tmp_path / "sim",
                             replay=False, report=False)  # fmt: skip
    run = hw_run(emulator.port, tmp_path / "hw", quiet=False)
    out, err = run.communicate(timeout=120)
    assert run.returncode == 0, err
    # the summary a simulated run prints, from the hardware run's own folder
    assert out.startswith("ran bench-fixed on ") and f"results in {tmp_path / 'hw'}/" in out, out
    assert "SAFE" in out or "switch_count" in out, out
    folder = tmp_path / "hw"
    assert {"config.toml", "metrics.json", "log.npz", "fixed_reference.png",
            "report.html"} <= {p.name for p in folder.iterdir()}  # fmt: skip
    metrics = json.loads((folder / "metrics.json").read_text())
    assert metrics["switch_count"] == simulated["switch_count"] == 2
    assert metrics["recovery_time_s"] == pytest.approx(simulated["recovery_time_s"], abs=0.2)
    assert metrics["torque_off_at_end"] and emulator.torque() == 0
    assert metrics["bus"]["periods"] == 1200 and metrics["bus"]["missed_reads"] <= 3
    assert metrics["backend"].startswith("hardware")


@pytest.mark.parametrize("how", ["SIGTERM", "SIGKILL"])
def test_a_killed_run_leaves_the_servo_torque_off(emulator, tmp_path, how):
    run = hw_run(emulator.port, tmp_path / "hw", *FAST_START)
    emulator.wait(lambda s: s["scenario_started"] and s["devices"]["1"]["torque_enable"] == 1)
    time.sleep(0.5)
    run.send_signal(getattr(signal, how))
    run.communicate(timeout=20)
    # the guard writes Torque Enable 0, then LED 0: two bus writes, and a status file written
    # between them shows the first alone; both within OFF_WITHIN_S
    killed = time.monotonic()
    emulator.wait(lambda s: s["devices"]["1"]["torque_enable"] == 0, OFF_WITHIN_S)
    left = OFF_WITHIN_S - (time.monotonic() - killed)
    state = emulator.wait(lambda s: s["devices"]["1"]["led"] == 0, max(left, 0.05))
    assert state["devices"]["1"]["torque_enable"] == 0
    if how == "SIGTERM":
        assert run.returncode == 130
        metrics = json.loads((tmp_path / "hw" / "metrics.json").read_text())
        assert metrics["interrupted"] == "while running" and metrics["torque_off_at_end"]


def test_without_the_watchdog_a_sigkill_leaves_the_torque_on(emulator, tmp_path):
    """What MX protocol 1.0 firmware does when its controller dies: it keeps its last goal."""
    from sea_arm.hardware.bus import DynamixelBus

    run = hw_run(emulator.port, tmp_path / "hw", *FAST_START, "--no-watchdog")
    emulator.wait(lambda s: s["scenario_started"])
    run.send_signal(signal.SIGKILL)
    run.communicate(timeout=20)
    time.sleep(OFF_WITHIN_S)
    assert emulator.torque() == 1
    with DynamixelBus(emulator.port, 1_000_000, 1) as bus:  # the person's own torque-off
        bus.write(1, 24, 1, 0)
        bus.write(1, 25, 1, 0)
    assert emulator.wait(lambda s: s["devices"]["1"]["torque_enable"] == 0, OFF_WITHIN_S)


def test_a_hot_servo_trips_the_run(tmp_path):
    emu = EmulatorProcess(tmp_path, "--fault", "temperature_c=90@0.5")
    try:
        run = hw_run(emu.port, tmp_path / "hw", *FAST_START)
        _, err = run.communicate(timeout=60)
        assert run.returncode == 3, err
        assert err.startswith("error: hardware limit at t = ") and err.count("\n") == 1
        assert "servo temperature [C] 90 > 70" in err
        metrics = json.loads((tmp_path / "hw" / "metrics.json").read_text())
        assert metrics["tripped"] and metrics["torque_off_at_end"] and emu.torque() == 0
    finally:
        emu.stop()


def test_the_latency_timer_is_read_where_linux_shows_it(tmp_path, monkeypatch):
    from sea_arm.hardware import check

    monkeypatch.setattr(check, "USB_SERIAL_SYSFS", tmp_path)
    (tmp_path / "ttyUSB0").mkdir()
    (tmp_path / "ttyUSB0" / "latency_timer").write_text("1\n")
    assert check.latency_timer_ms("/dev/ttyUSB0") == 1
    assert check.latency_note("/dev/ttyUSB0", 1, 16.0) is None  # 1 ms: nothing to fix
    assert check.latency_timer_ms("/dev/ttyACM7") is None  # not a USB-serial tty
    note = check.latency_note("/dev/ttyUSB0", 16, 16.0)
    assert note.startswith("warning:") and "16 ms" in note and "--latency-timer-ms 1" in note


@pytest.mark.slow
def test_the_loop_pays_the_bus_timing_the_model_predicts(tmp_path):
    # the emulator holds each status packet for its bytes, the Return Delay Time and a 12 ms
    # latency timer, as an FTDI adapter does: hw run's group read then takes what BusTiming
    # says more than on an ideal bus (the host's own pty and SDK polling measured alongside),
    # and its 100 Hz loop stretches to it (the emulator's own config runs at 50 Hz, where that
    # bus keeps its period)
    from sea_arm.catalogue.bus_timing import BusTiming

    def bus(name: str, *extra: str) -> dict:
        emu = (
            EmulatorProcess(tmp_path / name, *extra) if (tmp_path / name).mkdir() is None else None
        )
        try:
            run = hw_run(emu.port, tmp_path / name / "hw", *FAST_START)
            _, err = run.communicate(timeout=180)
            assert run.returncode == 0, err
        finally:
            emu.stop()
        return json.loads((tmp_path / name / "hw" / "metrics.json").read_text())["bus"]

    ideal = bus("ideal")
    timed = bus(
        "timed",
        "--set",
        "controller.rate_hz=50",
        "--set",
        "bus.timed=true",
        "--set",
        "bus.latency_timer_ms=12",
        "--set",
        "bus.return_delay_us=500",
    )
    predicted = BusTiming.of(1, 2, 1, 1e6, 500.0, 12.0)  # the servo and the encoder
    extra_ms = timed["group_read_median_ms"] - ideal["group_read_median_ms"]
    # measured 15.3-15.8 ms on the dev VM against 13.37: a ping to the emulator in-process is
    # 0.36 ms over the model and the host's read on an ideal bus 0.42 ms; the other ~2 ms of
    # the two-process path are not found yet
    assert predicted.read_s * 1e3 - 0.5 <= extra_ms <= predicted.read_s * 1e3 + 3.5
    # the loop's period: the read and the write, no longer the controller's 10 ms
    assert timed["period_median_ms"] >= timed["group_read_median_ms"]
    assert timed["period_median_ms"] > 10.0 * 1.15
    assert ideal["period_median_ms"] == pytest.approx(10.0, abs=0.5)
