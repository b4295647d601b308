"""The error of a scenario that cannot be built (its own module: every scenario layer raises it).

Re-exported as :class:`flexgps.planning.scenarios.ScenarioError` and ``flexgps.ScenarioError``.
"""

from __future__ import annotations

__all__ = ["ScenarioError"]


class ScenarioError(ValueError):
    """A scenario (built-in name or TOML file) that cannot be loaded; the message says why."""


ScenarioError.__module__ = "flexgps.planning.scenarios"  # where users import it from
