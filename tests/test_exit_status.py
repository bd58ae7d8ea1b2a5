"""One exit-status convention for the commands that judge (0 done and passed, 1 done and the
verdict failed, 2 refused input, 130 interrupted, 70 an internal error): a CI can gate on them."""

from __future__ import annotations

import pytest

from sea_arm.cli import main


def test_a_run_exits_1_when_unsafe_and_0_when_safe(tmp_path, capsys):
    assert main(["run", "handshake-tug", "--set", "controller.mode=rigid", "--no-replay",
                 "--out", str(tmp_path / "rigid")]) == 1  # fmt: skip
    assert "UNSAFE" in capsys.readouterr().out
    assert main(["run", "handshake", "--no-replay", "--out", str(tmp_path / "sea")]) == 0
    assert "SAFE" in capsys.readouterr().out
    # a scenario that judges nothing exits 0 when done
    assert main(["run", "bench-stiffness", "--no-replay", "--out", str(tmp_path / "k")]) == 0


@pytest.mark.slow  # four handshake-tug runs (~12 s)
def test_compare_exits_1_when_a_variant_is_unsafe_and_prints_a_short_table(tmp_path, capsys):
    assert main(["compare", "handshake-tug", "--by", "controller",
                 "--out", str(tmp_path / "c")]) == 1  # fmt: skip
    out = capsys.readouterr().out
    assert "rigid: UNSAFE" in out and "--all: every metric" in out
    table = out.split("metric", 1)[1].split("(the verdict", 1)[0]
    assert len(table.strip().splitlines()) <= 21  # its header and at most 20 rows


@pytest.mark.parametrize("sets, status", [([], 0), (["controller.mode=rigid"], 1)])
def test_campaign_exits_1_when_any_sample_fails(tmp_path, sets, status):
    words = [w for s in sets for w in ("--set", s)]
    assert main(["campaign", "handshake", "--samples", "2", "--workers", "1", "--quiet", *words,
                 "--out", str(tmp_path / "c")]) == status  # fmt: skip


def test_refused_input_exits_2(tmp_path, capsys):
    assert main(["run", "handshake", "--set", "controller.mode=nope", "--out",
                 str(tmp_path / "x")]) == 2  # fmt: skip
    assert "controller.mode" in capsys.readouterr().err


def test_a_ctrl_c_while_the_engines_load_exits_130_quietly():
    import os
    import signal
    import subprocess
    import sys
    import time

    entry = os.path.join(os.path.dirname(sys.executable), "sea-arm")
    if not os.path.exists(entry):
        pytest.skip("the sea-arm entry point is not installed beside this interpreter")
    process = subprocess.Popen([entry, "keys"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)  # fmt: skip
    time.sleep(0.5)  # Python is up, the package (PyBullet, Pinocchio) is still loading
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=60)
    assert process.returncode == 130, (process.returncode, err)
    assert "Traceback" not in err and err.strip() == "interrupted"
