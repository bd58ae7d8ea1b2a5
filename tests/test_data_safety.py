"""Nothing lost, nothing leaked: torn rows, one writer per campaign, Ctrl-C, crashing workers,
a full disk, manifests, staged run folders and planted symlinks."""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sea_arm import campaign
from sea_arm.campaign import CampaignStoppedError, backends, read_rows, run_campaign, samples
from sea_arm.campaign import rows as rows_module
from sea_arm.errors import ConfigError
from tests.conftest import local_dask_cluster

N = 6
SEED = 3


def _lines(folder: Path) -> list[dict]:
    """Every line of rows.jsonl, parsed: raises if one is not JSON."""
    return [json.loads(line) for line in (folder / "rows.jsonl").read_text().splitlines()]


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "sea_arm.cli", *args]


def _campaign_command(out: Path, samples: int = N, workers: int = 2) -> list[str]:
    return _cli("campaign", "handshake", "--samples", str(samples), "--seed", str(SEED),
                "--workers", str(workers), "--out", str(out), "--quiet")  # fmt: skip


def _wait_rows(path: Path, count: int, process, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists() and path.read_bytes().count(b"\n") >= count:
            return
        assert process.poll() is None, "the campaign ended before the rows appeared"
        time.sleep(0.05)
    raise AssertionError(f"fewer than {count} rows after {timeout_s} s")


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    # zombies count as gone: look for a live member of the group
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            fields = (proc / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            return True
    return False


def test_a_torn_last_line_resumes_to_exactly_n_valid_rows(tmp_path):
    out = tmp_path / "c"
    run_campaign("handshake", N, SEED, out, workers=1)
    rows = out / "rows.jsonl"
    data = rows.read_bytes()
    lines = data.split(b"\n")
    # the last row cut in the middle (a kill mid-write, a full disk), no newline after it
    rows.write_bytes(b"\n".join(lines[: N - 1]) + b"\n" + lines[N - 1][:40])
    summary = run_campaign("handshake", N, SEED, out, workers=1)
    assert summary["computed_now"] == 1 and summary["rows"] == N
    parsed = _lines(out)  # every line is whole JSON now
    assert sorted(r["index"] for r in parsed) == list(range(N))
    assert (out / "rows.rejected.jsonl").read_bytes() == lines[N - 1][:40] + b"\n"


def test_a_full_disk_stops_in_one_line_with_the_rows_intact(tmp_path, monkeypatch):
    real_write, calls = os.write, []

    def full_after_two_rows(fd, data):
        calls.append(len(data))
        if len(calls) > 2:
            real_write(fd, data[: len(data) // 2])  # half a row lands, then the disk is full
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(fd, data)

    monkeypatch.setattr(rows_module.os, "write", full_after_two_rows)
    with pytest.raises(CampaignStoppedError, match="No space left on device.*kept"):
        run_campaign("handshake", N, SEED, tmp_path, workers=1)
    monkeypatch.undo()
    assert len(_lines(tmp_path)) == 2  # the torn third row was cut back
    assert run_campaign("handshake", N, SEED, tmp_path, workers=1)["rows"] == N


def test_a_second_campaign_on_the_same_folder_is_refused(tmp_path):
    out = tmp_path / "c"
    # a first campaign far too long to end before the second has started, however busy the host
    # (it is stopped with Ctrl-C once the second is refused)
    long = 400
    first = subprocess.Popen(_campaign_command(out, long, workers=1), start_new_session=True)
    try:
        _wait_rows(out / "rows.jsonl", 1, first)
        second = subprocess.run(_campaign_command(out, long), capture_output=True, text=True,
                                timeout=120)  # fmt: skip
        assert first.poll() is None, "the first campaign ended before the second started"
        assert second.returncode == 2
        message = second.stderr.strip().splitlines()
        assert len(message) == 1 and "held by PID" in message[0], second.stderr
        os.killpg(first.pid, signal.SIGINT)  # Ctrl-C
        assert first.wait(timeout=60) == 130
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
    indices = [r["index"] for r in _lines(out)]
    assert indices and len(set(indices)) == len(indices)  # one writer: no row twice


def test_ctrl_c_stops_the_campaign_and_its_workers_within_two_seconds(tmp_path):
    out = tmp_path / "c"
    samples = 40
    process = subprocess.Popen(
        _campaign_command(out, samples), start_new_session=True, stderr=subprocess.PIPE, text=True
    )
    try:
        _wait_rows(out / "rows.jsonl", 2, process)
        sent = time.monotonic()
        os.killpg(process.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
        process.wait(timeout=10)
        assert time.monotonic() - sent <= 2.0
        deadline = time.monotonic() + 2.0
        while _group_alive(process.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _group_alive(process.pid), "a worker of the campaign outlived it"
    finally:
        if _group_alive(process.pid):
            os.killpg(process.pid, signal.SIGKILL)
    message = process.stderr.read()
    process.stderr.close()
    assert process.returncode == 130 and "resume" in message
    kept = _lines(out)
    assert 2 <= len(kept) < samples
    assert len({r["index"] for r in kept}) == len(kept)


def test_sigterm_to_the_parent_alone_stops_its_workers(tmp_path):
    out = tmp_path / "c"
    process = subprocess.Popen(_campaign_command(out, 40), start_new_session=True,
                               stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        _wait_rows(out / "rows.jsonl", 2, process)
        sent = time.monotonic()
        process.terminate()  # the parent only, as `kill PID` does
        process.wait(timeout=10)
        while _group_alive(process.pid) and time.monotonic() - sent < 2.0:
            time.sleep(0.05)
        assert not _group_alive(process.pid)
    finally:
        if _group_alive(process.pid):
            os.killpg(process.pid, signal.SIGKILL)
    # and a resume completes
    assert run_campaign("handshake", 40, SEED, out, workers=2)["rows"] == 40


def test_a_sample_that_kills_its_worker_becomes_an_error_row(tmp_path, monkeypatch):
    real = campaign.World.run

    def deadly(self, sample):
        if sample.index == 2:
            os._exit(9)  # the worker process dies (a segfault in C, the OOM killer)
        return real(self, sample)

    monkeypatch.setattr(campaign.World, "run", deadly)  # fork: the workers see it too
    monkeypatch.setattr(samples, "_WORLDS", {})
    summary = run_campaign("handshake", N, SEED, tmp_path, workers=2)
    rows = read_rows(tmp_path / "rows.jsonl")
    assert sorted(rows) == list(range(N)) and summary["errors"] == 1
    assert "worker process died" in rows[2]["error"]
    assert all(rows[k]["error"] is None for k in rows if k != 2)


def test_the_manifest_guards_the_population(tmp_path):
    out = tmp_path / "c"
    run_campaign("handshake", 3, SEED, out, workers=1)
    with pytest.raises(ConfigError, match="--samples.*shrinking"):
        run_campaign("handshake", 2, SEED, out, workers=1)
    with pytest.raises(ConfigError, match="seed=3"):
        run_campaign("handshake", 3, SEED + 1, out, workers=1)
    assert run_campaign("handshake", 4, SEED, out, workers=1)["rows"] == 4  # extending is fine
    (out / "campaign.json").write_text("")  # an empty manifest: one line, not a traceback
    with pytest.raises(ConfigError, match="readable campaign.json"):
        run_campaign("handshake", 4, SEED, out, workers=1)
    (out / "campaign.json").unlink()  # rows without a manifest
    with pytest.raises(ConfigError, match="campaign.json is not"):
        run_campaign("handshake", 4, SEED, out, workers=1)


def test_an_unreachable_scheduler_is_one_line(tmp_path, monkeypatch):
    monkeypatch.setattr(backends, "DASK_CONNECT_TIMEOUT_S", 1.0)
    with pytest.raises(CampaignStoppedError, match="cannot reach the Dask scheduler.*again"):
        run_campaign("handshake", 2, SEED, tmp_path, backend="dask",
                     scheduler="tcp://127.0.0.1:9")  # fmt: skip
    with pytest.raises(ConfigError, match="--tls-ca-file"):
        run_campaign("handshake", 2, SEED, tmp_path, backend="dask",
                     scheduler="tls://127.0.0.1:9")  # fmt: skip


def test_campaign_symlinks_are_refused_and_commands_quoted(tmp_path):
    victim = tmp_path / "victim"
    victim.mkdir()
    out = tmp_path / "a b;touch X"
    run_campaign("handshake", 1, SEED, out, workers=1)  # a campaign's folder, then a link in it
    shutil.rmtree(out / "worst")
    (out / "worst").symlink_to(victim)
    with pytest.raises(ConfigError, match="not a symlink"):
        run_campaign("handshake", 2, SEED, out, workers=1)
    assert list(victim.iterdir()) == []
    (out / "worst").unlink()
    summary = run_campaign("handshake", 2, SEED, out, workers=1)
    import shlex

    argv = shlex.split(summary["worst_cases"][0]["replay"])
    assert argv[:3] == ["sea-arm", "run", "handshake"] and Path(argv[4]).is_file()
    assert argv[6].startswith(str(out))


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else b"")
            for p in sorted(folder.rglob("*"))}  # fmt: skip


@pytest.fixture(scope="module")
def earlier_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    out = root / "run"
    done = subprocess.run(_cli("run", "bench-fixed", "--out", str(out), "--quiet", "--no-replay"),
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    return out


def test_a_refused_run_leaves_the_folder_exactly_as_it_was(earlier_run):
    before = _snapshot(earlier_run)
    done = subprocess.run(_cli("run", "bench-fixed", "--out", str(earlier_run), "--quiet",
                               "--set", "controller.kp=banana"),
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 2 and done.stderr.startswith("error: ")
    assert _snapshot(earlier_run) == before
    assert sorted(p.name for p in earlier_run.parent.iterdir()) == ["run"]  # no stage left


def test_a_new_run_replaces_the_old_one_whole_and_a_planted_link_is_not_followed(
    earlier_run, tmp_path
):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    (earlier_run / "config.toml").unlink()
    (earlier_run / "config.toml").symlink_to(victim)
    # a file sea-arm did not write there: the run is refused, naming it, and it stays
    (earlier_run / "stale_figure.png").write_bytes(b"from somewhere else")
    command = _cli("run", "arm-hold", "--out", str(earlier_run), "--quiet", "--no-replay")
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 2 and "stale_figure.png" in done.stderr, done.stderr
    assert (earlier_run / "stale_figure.png").read_bytes() == b"from somewhere else"
    (earlier_run / "stale_figure.png").unlink()
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert victim.read_text() == "precious"
    assert not (earlier_run / "config.toml").is_symlink()
    assert json.loads((earlier_run / "metrics.json").read_text())["scenario"] == "arm-hold"


def test_the_report_refuses_a_planted_figure_link_and_encodes_its_links(earlier_run, tmp_path):
    from sea_arm.runner.report import write_report

    run = tmp_path / "javascript:alert(1)"
    run.mkdir()
    for name in ("metrics.json", "config.toml"):
        (run / name).write_bytes((earlier_run / name).read_bytes())
    (run / "replay.html").write_text("<html></html>")
    other = tmp_path / "other"
    other.mkdir()
    (other / "metrics.json").write_bytes((earlier_run / "metrics.json").read_bytes())
    page = write_report([run, other])
    assert page == tmp_path / "compare-report.html"  # inside the results tree
    text = page.read_text()
    assert 'href="./javascript%3Aalert%281%29/replay.html"' in text
    (run / "fig.png").symlink_to("/etc/passwd")
    with pytest.raises(ConfigError, match="not a symlink"):
        write_report([run])
    assert (
        "root:" not in (run / "report.html").read_text() if (run / "report.html").exists() else True
    )


def test_seaify_never_overwrites_its_inputs(tmp_path):
    from sea_arm.model import ROBOTS
    from sea_arm.robot.seaify import seaify

    urdf = Path(ROBOTS["arm"].urdf)
    with pytest.raises(ConfigError, match="does not overwrite the input"):
        seaify(urdf, {}, urdf)
    presets = tmp_path / "P.sea.toml"
    presets.write_text("")
    with pytest.raises(ConfigError, match="does not overwrite the input"):
        seaify(urdf, {}, tmp_path / "P.urdf", presets)
    assert presets.read_text() == ""


def _certificates(folder: Path) -> dict[str, str]:
    """A throwaway CA and one certificate for 127.0.0.1, with openssl (the README's recipe)."""
    import shutil

    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed")
    run = lambda *a: subprocess.run(a, cwd=folder, check=True, capture_output=True)  # noqa: E731
    run(
        "openssl",
        "req",
        "-x509",
        "-newkey",
        "rsa:2048",
        "-nodes",
        "-keyout",
        "ca-key.pem",
        "-out",
        "ca.pem",
        "-days",
        "1",
        "-subj",
        "/CN=sea-arm test CA",
    )
    run(
        "openssl",
        "req",
        "-newkey",
        "rsa:2048",
        "-nodes",
        "-keyout",
        "node-key.pem",
        "-out",
        "node.csr",
        "-subj",
        "/CN=127.0.0.1",
    )
    (folder / "ext.cnf").write_text("subjectAltName=IP:127.0.0.1,DNS:localhost\n")
    run("openssl", "x509", "-req", "-in", "node.csr", "-CA", "ca.pem", "-CAkey", "ca-key.pem",
        "-CAcreateserial", "-out", "node.pem", "-days", "1", "-extfile", "ext.cnf")  # fmt: skip
    return {"ca_file": str(folder / "ca.pem"), "cert": str(folder / "node.pem"),
            "key": str(folder / "node-key.pem")}  # fmt: skip


def test_a_campaign_on_a_tls_cluster(tmp_path):
    """A TLS-only scheduler and worker on 127.0.0.1 (certificates made with openssl, as in the
    README): the campaign with --tls-* gives the local backend's rows."""
    tls = _certificates(tmp_path)
    flags = ("--tls-ca-file", tls["ca_file"], "--tls-cert", tls["cert"], "--tls-key", tls["key"])
    with local_dask_cluster(1, flags) as address:
        summary = run_campaign("handshake", 2, SEED, tmp_path / "tls", backend="dask",
                               scheduler=address, tls=tls)  # fmt: skip
    assert summary["rows"] == 2 and summary["errors"] == 0
    local = run_campaign("handshake", 2, SEED, tmp_path / "local", workers=1)
    strip = lambda rows: {k: {f: v for f, v in r.items() if f != "wall_s"}  # noqa: E731
                          for k, r in rows.items()}  # fmt: skip
    assert strip(read_rows(tmp_path / "tls" / "rows.jsonl")) == strip(
        read_rows(tmp_path / "local" / "rows.jsonl")
    )
    assert local["rows"] == 2


def test_results_replace_only_what_sea_arm_wrote(tmp_path, monkeypatch):
    """A folder the results replace whole must be new, empty or sea-arm's own; never the folder
    the user stands in, nor one holding the run's input; a report goes to an .html file."""
    from sea_arm.io.outputs import MARKER, check_out_folder
    from sea_arm.runner.report import _check_report_path

    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("precious")
    with pytest.raises(ConfigError, match=r"holds notes.txt, which the results would replace"):
        check_out_folder(mine)
    check_out_folder(mine, replaced=False)  # a campaign or a demo writes beside them
    recording = tmp_path / "recording"
    recording.mkdir()
    (recording / MARKER).write_text("")
    with pytest.raises(ConfigError, match="does not hold this run's input"):
        check_out_folder(recording, inputs=[recording])  # identify REC --out REC
    with pytest.raises(ConfigError, match="does not hold this run's input"):
        check_out_folder(tmp_path, inputs=[recording / "log.csv"])
    monkeypatch.chdir(recording)
    for here in (".", "..", str(recording)):
        with pytest.raises(ConfigError, match="other than the current one"):
            check_out_folder(Path(here))
    for bad, why in ((tmp_path, "this is a folder"), (tmp_path / "x.txt", "ending in .html"),
                     (tmp_path / "no" / "x.html", "existing folder")):  # fmt: skip
        with pytest.raises(ConfigError, match=why):
            _check_report_path(bad)


def test_a_comparison_replaces_the_last_one_whole(tmp_path):
    from sea_arm.runner.compare import compare

    out = tmp_path / "cmp"
    compare("bench-fixed", "controller", out)
    (out / "rigid" / "stale.png").write_bytes(b"")  # a leftover of an earlier comparison
    compare("bench-fixed", "controller", out)
    assert not (out / "rigid" / "stale.png").exists()
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["rigid", "sea-hybrid", "sea-pid"]
