"""The one exception family of sea-arm, and its one warning family."""

from __future__ import annotations


class SeaArmError(Exception):
    """Base class of every error sea-arm raises on purpose."""


SHOWN_CHARS = 200  # of a bad value in a ConfigError's line


class ConfigError(SeaArmError):
    """A configuration value is wrong: names the key, the value and what is expected."""

    def __init__(self, key: str, value: object, expected: str):
        self.key, self.value, self.expected = key, value, expected
        shown = repr(value)
        if len(shown) > SHOWN_CHARS:  # a million-element list is named, not printed
            shown = f"{shown[: SHOWN_CHARS - 20]}... ({len(shown)} characters)"
        super().__init__(f"{key}={shown}: {expected}")

    def prefixed(self, prefix: str) -> ConfigError:
        """The same error with ``prefix.`` in front of its key."""
        return ConfigError(
            f"{prefix}.{self.key}" if prefix else self.key, self.value, self.expected
        )


class ModelError(SeaArmError):
    """A URDF does not follow the SEA naming contract or cannot be loaded."""


class DesignError(SeaArmError):
    """A spring geometry is invalid, or no design in the envelope meets the target."""


class SizingError(SeaArmError):
    """An SEA's servo or spring cannot hold its link somewhere in the arm's range (the design
    check, :mod:`sea_arm.robot.sizing`)."""


class SeaArmWarning(UserWarning):
    """Base class of the warnings sea-arm gives: something works, but not as well as asked."""


class SizingWarning(SeaArmWarning):
    """The design check's one line on a joint that holds, but near or past a design limit."""


class MeshWarning(SeaArmWarning):
    """A mesh that seaify could not find: PyBullet loads the output only once it is found."""


class EstimatorWarning(SeaArmWarning):
    """The estimator's velocity filter or inertial term was changed to stay quiet at rest."""


class DaskWorkerWarning(SeaArmWarning):
    """Dask workers whose own periodic work (a statistical profile every 10 ms) slows every
    sample of a CPU-bound campaign."""


class FidelityWarning(SeaArmWarning):
    """A campaign at the fast fidelity outside the population and arm it was validated on."""


class ModelCheckWarning(SeaArmWarning):
    """The URDF's model is not what both engines will simulate: a link without ``<inertial>``
    (PyBullet and Pinocchio assume different masses), or PyBullet's mass or inertia of a link
    differing from the file's (:mod:`sea_arm.model.checks`)."""


class OutputError(SeaArmError):
    """A result could not be written (a full disk, a quota): the run fails whole and the
    previous results are left as they were (exit status 74)."""
