"""Running a scenario: its configuration from the layers, its run, its results folder, report
and comparison."""

from .run import build_config, run_scenario

__all__ = ["build_config", "run_scenario"]
