"""The ``px4-sitl`` row of Table I: the real PX4 firmware (SITL) flying Table I's scenarios through
``pregme px4-sim`` (:mod:`pregme.sim.px4_sitl`), stored and resumed like every other trial of the
sweep (label ``px4-sitl``) so that :func:`~pregme.experiments.table.build_table1` puts it beside
our port's ``px4`` row. Each trial needs a freshly started PX4 SITL (docs/px4.md: a shell loop
restarts it); the trials run one after the other on one instance."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from pregme.experiments.sweep import TrialSpec, evaluation_seeds, load_sweep, run_sweep

PX4_SITL_LABEL = "px4-sitl"


@dataclass(frozen=True)
class Px4SitlTrial:
    """The sweep's trial function for the row (picklable): one trial served to PX4 on ``instance``."""

    instance: int = 0
    connect_timeout_s: float = 300.0

    def __call__(self, spec: TrialSpec):
        from pregme.sim.px4_sitl import Px4SimOptions, fly_px4

        print(f"px4-sitl: start PX4 SITL (instance {self.instance}) for {spec.key}", flush=True)
        return fly_px4(spec.scenario, seed=spec.seed, duration_s=spec.duration_s,
                       options=Px4SimOptions(instance=self.instance, connect_timeout_s=self.connect_timeout_s))


def px4_sitl_specs(scenarios: Sequence[str], n_trials: int, duration_s: float | None = None) -> list[TrialSpec]:
    return [TrialSpec(scenario=s, controller="px4", seed=seed, label=PX4_SITL_LABEL, duration_s=duration_s)
            for s in scenarios for seed in evaluation_seeds(n_trials)]


def fly_px4_sitl_row(out_dir, scenarios: Sequence[str], n_trials: int, *, duration_s: float | None = None,
                     instance: int = 0, progress: bool = True) -> list[dict]:
    """Fly (or resume) the row's trials into ``out_dir``; returns their records."""
    return run_sweep(px4_sitl_specs(scenarios, n_trials, duration_s), Path(out_dir),
                     trial_fn=Px4SitlTrial(instance), backend="serial", progress=progress, desc="px4-sitl")


def table_records(out_dir, keys: set[str]) -> list[dict]:
    """The stored records of ``keys`` (a table's trials plus the row's)."""
    return [r for r in load_sweep(out_dir) if r["key"] in keys]
