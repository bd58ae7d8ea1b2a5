"""Shared fixtures and tolerances (named, with units)."""

from __future__ import annotations

import signal as _signal

import pybullet as pb
import pytest

from sea_arm.config import default_config
from sea_arm.model import ROBOTS, RobotModel

# A background `make test &` (or nohup) starts with SIGINT ignored, and children inherit an
# ignored signal: the suite's Ctrl-C tests send SIGINT to the commands they start, so the suite
# gives SIGINT back a handler (a child's exec then resets it to the default).
if _signal.getsignal(_signal.SIGINT) == _signal.SIG_IGN:
    _signal.signal(_signal.SIGINT, _signal.default_int_handler)


@pytest.fixture(params=sorted(ROBOTS))
def robot_name(request) -> str:
    return request.param


@pytest.fixture
def client():
    cid = pb.connect(pb.DIRECT)
    yield cid
    pb.disconnect(cid)


def load(client_id: int, robot: str) -> tuple[int, RobotModel]:
    path = ROBOTS[robot].urdf
    body = pb.loadURDF(
        str(path), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client_id
    )
    return body, RobotModel(path)


def config_for(robot: str, **sections):
    """Default config of ``robot`` with sections replaced, e.g. sensors=SensorConfig(ideal=True)."""
    import dataclasses

    return dataclasses.replace(default_config(robot), **sections)


def assert_gravity_agrees(
    client_id: int, body: int, model: RobotModel, samples: int, seed: int, tol_nm: float
) -> None:
    """PyBullet's inverse dynamics at rest equal Pinocchio's generalised gravity, joint by joint
    (matched by name), at ``samples`` seeded random configurations within the limits; and both
    know the same movable joints."""
    import numpy as np

    order = [
        pb.getJointInfo(body, j, physicsClientId=client_id)[1].decode()
        for j in range(pb.getNumJoints(body, physicsClientId=client_id))
        if pb.getJointInfo(body, j, physicsClientId=client_id)[2] != pb.JOINT_FIXED
    ]
    assert sorted(order) == sorted(model.dof_names)
    rng = np.random.default_rng(seed)
    zeros = [0.0] * len(order)
    for _ in range(samples):
        positions = {n: float(rng.uniform(*model.position_limits[n])) for n in order}
        tau_pb = pb.calculateInverseDynamics(
            body, [positions[n] for n in order], zeros, zeros, physicsClientId=client_id
        )
        tau_pin = model.gravity(model.q_from_dict(positions))
        for name, tau in zip(order, tau_pb, strict=True):
            assert tau == pytest.approx(tau_pin[model.v_index[name]], abs=tol_nm), name


CHROMIUM = __import__("shutil").which("chromium")


def chromium_screenshot(page, png, profile, size=(640, 480), budget_ms=1000):
    """A headless-chromium screenshot of ``page`` as an RGB int array (skips, or fails in CI,
    without chromium)."""
    import os
    import subprocess

    import numpy as np
    from PIL import Image

    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing in CI: .ci/run installs it")
        pytest.skip("chromium is not installed (apt-get install chromium)")
    subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--enable-unsafe-swiftshader",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--no-first-run", f"--user-data-dir={profile}", f"--window-size={size[0]},{size[1]}",
         f"--virtual-time-budget={budget_ms}", f"--screenshot={png}", f"file://{page}"],
        check=True, capture_output=True, timeout=120,
    )  # fmt: skip
    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def _checkout_files() -> set[str]:
    """Files in the checkout, ignored ones included (results under runs/ would be), without
    caches."""
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    done = subprocess.run(["git", "status", "--porcelain", "--ignored", "--untracked-files=all"],
                          cwd=root, capture_output=True, text=True)  # fmt: skip
    if done.returncode != 0:  # not a git checkout (an sdist): nothing to compare
        return set()
    skip = ("__pycache__", ".pytest_cache", ".egg-info", ".venv", ".ruff_cache", ".hypothesis",
            ".grimp_cache")  # fmt: skip
    # new files only (untracked or ignored): a developer may edit tracked files meanwhile; an
    # empty folder (git lists none) by name
    folders = {f"folder {d.name}/" for d in root.iterdir() if d.is_dir() and d.name == "runs"}
    return folders | {
        line
        for line in done.stdout.splitlines()
        if line[:2] in ("??", "!!") and not any(s in line for s in skip)
    }


@pytest.fixture(scope="session", autouse=True)
def tests_never_write_into_the_checkout():
    before = _checkout_files()
    yield
    added = sorted(_checkout_files() - before)
    assert not added, f"the tests wrote into the checkout: {added[:10]}"


def free_port() -> int:
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@__import__("contextlib").contextmanager
def local_dask_cluster(workers: int, tls_flags: tuple[str, ...] = (), tuned: bool = True):
    """A real Dask scheduler and ``workers`` one-thread workers on 127.0.0.1 (TLS-only when
    ``tls_flags`` give --tls-ca-file/--tls-cert/--tls-key); yields the scheduler's address.
    ``tuned``: the workers have the settings the README gives (DASK_WORKER_SETTINGS)."""
    import os
    import shutil
    import subprocess
    import sys
    import time
    from pathlib import Path

    from sea_arm.campaign import DASK_WORKER_ENV

    dask = shutil.which("dask", path=str(Path(sys.executable).parent))
    assert dask, "the dask CLI comes with the project's dev dependencies"
    port = free_port()
    protocol = "tls" if tls_flags else "tcp"
    address = f"{protocol}://127.0.0.1:{port}"
    tuning = dict(item.split("=") for item in DASK_WORKER_ENV.split()) if tuned else {}
    quiet = {"env": {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False", **tuning},
             "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}  # fmt: skip
    scheduler = [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"]
    if tls_flags:
        scheduler += ["--protocol", "tls", *tls_flags]
    processes = [subprocess.Popen(scheduler, **quiet)]
    try:
        time.sleep(2.0)
        for _ in range(workers):
            processes.append(subprocess.Popen(
                [dask, "worker", address, "--nworkers", "1", "--nthreads", "1", "--host",
                 "127.0.0.1", "--no-dashboard", *tls_flags], **quiet))  # fmt: skip
        yield address
    finally:
        for process in processes[::-1]:
            process.terminate()
        for process in processes:
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
