"""setuptools as pyproject.toml configures it, plus what a wheel needs beyond the package:

- ``sea_arm_gym.pth`` at the wheel's root, so that ``gymnasium.make("sea_arm/...")`` works without
  importing sea_arm first (see ``_sea_arm_gym.py``);
- the built-in robots (the checkout's ``urdf/``) as ``sea_arm/urdf/``, where
  :data:`sea_arm.model.description.URDF_DIR` finds them outside a checkout.
"""

import os

from setuptools import setup
from setuptools.command.build_py import build_py

PTH = "sea_arm_gym.pth"


class BuildPyWithPth(build_py):
    def run(self):
        super().run()
        self.copy_file(PTH, os.path.join(self.build_lib, PTH))
        self.copy_tree("urdf", os.path.join(self.build_lib, "sea_arm", "urdf"))

    def get_outputs(self, include_bytecode=True):
        urdf = [os.path.join(self.build_lib, "sea_arm", path) for path in _urdf_files()]
        return [*super().get_outputs(include_bytecode), os.path.join(self.build_lib, PTH), *urdf]


def _urdf_files():
    for folder, _, files in os.walk("urdf"):
        for name in files:
            if not name.endswith(".pyc"):
                yield os.path.join(folder, name)


setup(cmdclass={"build_py": BuildPyWithPth})
