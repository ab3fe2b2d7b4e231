"""Checks of the flags several verbs share (one line naming the flag, its value and what is valid)."""

from __future__ import annotations

import math

from pregme.errors import ConfigError


def check_trials(n: int) -> None:
    if not 1 <= n <= 1000:
        raise ConfigError(f"--trials={n} is not valid; valid: an integer in [1, 1000]")


def check_workers(n: int | None) -> None:
    """None: the verb's default."""
    if n is not None and not 1 <= n <= 256:
        raise ConfigError(f"--workers={n} is not valid; valid: an integer in [1, 256]")


def check_duration(s: float | None) -> None:
    """None: the scenario's own length."""
    if s is not None and not (math.isfinite(s) and 0.0 < s <= 3600.0):
        raise ConfigError(f"--duration={s} is not valid; valid: (0, 3600] s")


def add_plant_flag(parser) -> None:
    """``--plant ideal|lab|FILE.toml`` (pregme.scenarios.plant_effects), default: the scenario's."""
    parser.add_argument("--plant", default=None, metavar="ideal|lab|FILE.toml",
                        help="plant profile: the effects a real vehicle has (pregme.scenarios.plant_effects; "
                             "docs/real-flights.md); default: the scenario's plant (ideal)")


def check_plant(value: str | None) -> None:
    """None: the scenario's; else a loadable profile (one line naming it on error)."""
    if value is not None:
        from pregme.scenarios.plant_effects import load_plant

        load_plant(value)
