"""A results folder is sea-arm's and only sea-arm's: a file someone else put there is never
deleted (the run is refused, naming it), a killed run's staging folder is removed by the next
run into the same --out (and only that), and files honour the umask."""

from __future__ import annotations

import os
import stat
import subprocess
import sys

import pytest

from sea_arm.cli import main


def test_a_foreign_file_in_a_results_folder_is_never_deleted(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "bench-stiffness", "--no-replay", "--quiet", "--out", str(out)]) == 0
    assert main(["run", "bench-stiffness", "--no-replay", "--quiet", "--out", str(out)]) == 0
    (out / "notes.txt").write_text("my notes")
    capsys.readouterr()
    assert main(["run", "bench-stiffness", "--no-replay", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "notes.txt" in err and err.count("\n") == 1
    assert (out / "notes.txt").read_text() == "my notes"
    # what sea-arm adds later to its own folder (a report) is its own
    (out / "notes.txt").unlink()
    assert main(["report", str(out)]) == 0
    assert main(["run", "bench-stiffness", "--no-replay", "--quiet", "--out", str(out)]) == 0


def test_a_killed_runs_staging_folder_goes_with_the_next_run_and_only_it(tmp_path):
    out = tmp_path / "run"
    dead = tmp_path / ".run.new-dead1"
    dead.mkdir()
    (dead / ".sea-arm").write_text("sea-arm results\npid 999999999\n")
    (dead / "metrics.json").write_text("{}")
    other = tmp_path / ".run.new-notours"  # no marker: not ours, left alone
    other.mkdir()
    assert main(["run", "bench-stiffness", "--no-replay", "--quiet", "--out", str(out)]) == 0
    assert not dead.exists() and other.exists()


def _modes(root):
    bad = []
    for folder, dirs, files in os.walk(root):
        for name in dirs:
            mode = stat.S_IMODE(os.stat(os.path.join(folder, name)).st_mode)
            if mode != 0o755:
                bad.append((os.path.join(folder, name), oct(mode)))
        for name in files:
            mode = stat.S_IMODE(os.stat(os.path.join(folder, name)).st_mode)
            if mode != 0o644:
                bad.append((os.path.join(folder, name), oct(mode)))
    return bad


@pytest.mark.slow  # a run, a campaign, its report and a seaify in a fresh process (~25 s)
def test_files_honour_the_umask(tmp_path):
    import pybullet_data

    kuka = os.path.join(pybullet_data.getDataPath(), "kuka_iiwa", "model.urdf")
    script = (
        "import os, sys; os.umask(0o022); from sea_arm.cli import main; "
        "sys.exit(max(main(['run', 'bench-stiffness', '--quiet', '--out', "
        f"{str(tmp_path / 'r')!r}]),"
        f" main(['campaign', 'handshake', '--samples', '1', '--workers', '1', '--quiet', "
        f"'--out', {str(tmp_path / 'c')!r}]), main(['report', {str(tmp_path / 'c')!r}]),"
        f" main(['seaify', {kuka!r}, '--joint', 'lbr_iiwa_joint_6', '--out', "
        f"{str(tmp_path / 's' / 'kuka_sea.urdf')!r}])))"
    )
    (tmp_path / "s").mkdir()
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr
    for name in ("r", "c", "s"):
        assert os.listdir(tmp_path / name)
    assert _modes(tmp_path) == []


def test_a_full_disk_during_a_run_leaves_the_previous_results_and_fails(tmp_path, monkeypatch,
                                                                        capsys):  # fmt: skip
    import errno

    from sea_arm.viz import scene

    out = tmp_path / "run"
    assert main(["run", "bench-stiffness", "--quiet", "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}

    def full(self, path):
        with open(path, "w") as handle:
            handle.write("<html>half a pag")  # what a full disk leaves
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(scene.RunScene, "write_replay", full)
    capsys.readouterr()
    assert main(["run", "bench-stiffness", "--quiet", "--out", str(out)]) == 74
    err = capsys.readouterr().err
    assert "No space left on device" in err and err.count("\n") == 1
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert not list(tmp_path.glob(".run.new-*"))


def test_every_result_names_its_version_and_command_line(tmp_path):
    import json
    from importlib.metadata import version

    out = tmp_path / "a run"
    assert main(["run", "bench-stiffness", "--no-replay", "--quiet", "--out", str(out)]) == 0
    command = f"sea-arm run bench-stiffness --no-replay --quiet --out '{out}'"
    head = (out / "config.toml").read_text().split("\nrobot", 1)[0]
    assert f"# sea-arm {version('sea-arm')}; {command}" in head
    made = json.loads((out / "metrics.json").read_text())["provenance"]
    assert made["command"] == command and made["versions"]["pybullet"]
    assert made["machine"]["cores"] >= 1
    assert "made by sea-arm" in (out / "report.html").read_text()


def test_bad_inputs_a_new_user_tries_are_refused_in_one_line(tmp_path, capsys):
    csv = tmp_path / "log.csv"
    csv.write_text("time_s,goal_deg,servo_deg,spring_deg,mass_g\n0,0,0,0,-50\n0.01,0,0,0,0\n")
    binary = tmp_path / "log.bin.csv"
    binary.write_bytes(bytes(range(256)))
    cases = [
        (["identify", str(csv)], "mass_g"),
        (["identify", str(binary)], "binary"),
        (["identify", str(tmp_path / "x" / "log.npz")], "LOG"),
        (["spring", "design", "--target-ks-nm-per-deg", "0.066", "--max-torque-nm", "0.64",
          "--od-mm", "70", "--id-mm", "69", "--servo", "none", "--out", str(tmp_path / "s")],
         "--id-mm"),
        (["run", "elbow-fold", "--set", "scenario.contact=foot"], "scenario.contact"),
        (["run", "elbow-fold", "--set", "scenario.joint=wrist"], "scenario.joint"),
        (["safety-case", "arm", "--samples", "-1", "--out", str(tmp_path / "c")], "--samples"),
        (["campaign", "handshake", "--samples", "2", "--vary", "ks_scale", "--vary", "ks_scale",
          "--out", str(tmp_path / "v")], "--vary"),
    ]  # fmt: skip
    for argv, key in cases:
        (tmp_path / "x").mkdir(exist_ok=True)
        (tmp_path / "x" / "log.npz").write_bytes(b"PK")
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert key in err and err.count("\n") == 1 and "Traceback" not in err, (argv, err)
