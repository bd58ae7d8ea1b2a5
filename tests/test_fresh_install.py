"""sea-arm as a user installs it: a wheel in a new virtualenv. Gymnasium finds the environments
without ``import sea_arm`` (the wheel's sea_arm_gym.pth), and ``pytest examples/`` runs the
user-robot safety tests through the installed pytest plugin."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # builds a wheel and a virtualenv: about 45 s (make test-all)

ROOT = Path(__file__).resolve().parents[1]
PIP = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--quiet"]


@pytest.fixture(scope="module")
def fresh_venv(tmp_path_factory) -> Path:
    """A new virtualenv with the wheel built from this checkout; its dependencies are this
    environment's."""
    tmp = tmp_path_factory.mktemp("fresh")
    source = tmp / "source"  # the build writes build/ and *.egg-info: not into the checkout
    skip = (".venv", ".git", "site", "runs", "build", "*.egg-info", "__pycache__", ".*cache*")
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(*skip))
    subprocess.run([*PIP, "wheel", "--no-deps", "-w", str(tmp / "dist"), str(source)],
                   check=True, timeout=600)  # fmt: skip
    (wheel,) = (tmp / "dist").glob("sea_arm-*.whl")
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    ask = "import sysconfig; print(sysconfig.get_path('purelib'))"
    purelib = subprocess.run([str(python), "-c", ask], capture_output=True, text=True,
                             check=True).stdout.strip()  # fmt: skip
    # this environment's site-packages as a path, and cmeel's hook (pinocchio's and placo's
    # prefix); not this environment's other .pth files (the editable sea-arm)
    Path(purelib, "dependencies.pth").write_text(
        sysconfig.get_path("purelib") + "\nimport cmeel_pth\n"
    )
    subprocess.run([*PIP, "--python", str(python), "install", "--no-deps", "--no-index",
                    str(wheel)], check=True, timeout=300)  # fmt: skip
    assert Path(purelib, "sea_arm_gym.pth").is_file()
    return venv


def run(venv: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run([str(venv / "bin" / "python"), *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=900)  # fmt: skip


def test_gymnasium_makes_the_environments_without_importing_sea_arm(fresh_venv, tmp_path):
    code = (
        "import sys, gymnasium as g\n"
        "assert 'sea_arm' not in sys.modules\n"
        "print(sorted(k for k in g.registry if k.startswith('sea_arm/')))\n"
        "env = g.make('sea_arm/Handshake-v0')\n"
        "obs, info = env.reset(seed=0)\n"
        "obs, reward, terminated, truncated, info = env.step(env.action_space.sample() * 0)\n"
        "print(env.spec.max_episode_steps, obs.shape, 'sea_arm' in sys.modules)\n"
        "print(sys.modules['sea_arm'].__file__)\n"
    )
    done = run(fresh_venv, "-c", code, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    ids, episode, where = done.stdout.splitlines()
    assert ids == "['sea_arm/Bench-v0', 'sea_arm/Handshake-v0', 'sea_arm/Wave-v0']"
    assert episode.startswith("600 ") and episode.endswith(" True")
    assert where.startswith(str(fresh_venv))  # the installed package, not the checkout


def test_pytest_examples_runs_the_plugins_user_robot_tests(fresh_venv, tmp_path):
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    done = run(fresh_venv, "-m", "pytest", "examples/", "--sea-samples", "3", "-p", "no:randomly",
               "-q", cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "3 passed" in done.stdout
