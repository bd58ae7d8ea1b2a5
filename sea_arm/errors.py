"""The one exception family of sea-arm."""

from __future__ import annotations


class SeaArmError(Exception):
    """Base class of every error sea-arm raises on purpose."""


class ConfigError(SeaArmError):
    """A configuration value is wrong: names the key, the value and what is expected."""

    def __init__(self, key: str, value: object, expected: str):
        self.key, self.value, self.expected = key, value, expected
        super().__init__(f"{key}={value!r}: {expected}")

    def prefixed(self, prefix: str) -> ConfigError:
        """The same error with ``prefix.`` in front of its key."""
        return ConfigError(
            f"{prefix}.{self.key}" if prefix else self.key, self.value, self.expected
        )


class ModelError(SeaArmError):
    """A URDF does not follow the SEA naming contract or cannot be loaded."""


class DesignError(SeaArmError):
    """A spring geometry is invalid, or no design in the envelope meets the target."""
