"""sea-arm's Gymnasium environments, registered when Gymnasium is imported.

Gymnasium 1.x no longer loads the ``gymnasium.envs`` entry points, so ``gymnasium.make(
"sea_arm/Handshake-v0")`` in a fresh interpreter would not find them. The installed
``sea_arm_gym.pth`` runs :func:`install` at start-up: it waits for ``import gymnasium`` and then
registers the ids below with their entry points as strings, so nothing of sea-arm (PyBullet,
Pinocchio) is imported until an environment is made. ``import sea_arm.envs`` registers the same
table (a source tree without the ``.pth``).
"""

from __future__ import annotations

import sys

# id: (entry point, episode length in controller periods of 10 ms: the gesture, rounded up)
ENVS = {
    "sea_arm/Handshake-v0": ("sea_arm.envs.sea_env:HandshakeEnv", 600),
    "sea_arm/Wave-v0": ("sea_arm.envs.sea_env:WaveEnv", 550),
    "sea_arm/Bench-v0": ("sea_arm.envs.sea_env:BenchEnv", 800),
}


def register() -> None:
    """Register every id of :data:`ENVS` that Gymnasium does not know yet."""
    from gymnasium.envs.registration import register as gym_register
    from gymnasium.envs.registration import registry

    for env_id, (entry_point, steps) in ENVS.items():
        if env_id not in registry:
            gym_register(id=env_id, entry_point=entry_point, max_episode_steps=steps)


class _RegisterOnImport:
    """A meta-path finder that lets ``gymnasium`` import as usual, then calls :func:`register`."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)  # once: the real finders do the work
        for finder in sys.meta_path:
            find = getattr(finder, "find_spec", None)
            spec = find(name, path, target) if find else None
            if spec is not None:
                break
        else:
            return None
        loader = spec.loader
        if loader is None or not hasattr(loader, "exec_module"):
            return spec
        run = loader.exec_module

        def exec_module(module):
            run(module)
            try:
                register()
            except Exception:  # a broken registration must never break `import gymnasium`
                pass
            finally:
                del loader.exec_module  # the loader's own method again

        loader.exec_module = exec_module
        return spec


def install() -> None:
    """Register on the first ``import gymnasium`` (now, if it is imported already)."""
    if "gymnasium" in sys.modules:
        register()
    elif not any(isinstance(f, _RegisterOnImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _RegisterOnImport())
