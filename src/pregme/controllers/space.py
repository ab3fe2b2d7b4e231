"""Parameter spaces: what a tuner may change in a controller, with units, bounds and scale.

Each controller module declares its space next to its defaults (``PARAMETER_SPACE`` or named
spaces in ``pregme.controllers.pregme``, ``px4``, ``indi``, ``flight``); the registry names which
space belongs to which controller (:func:`pregme.controllers.registry.parameter_space`). This
module is a leaf (numpy and the errors only), so the controllers and the tuner both import it.

A space maps three forms into each other:

* **values**: ``{parameter name: number}`` in the parameter's unit (what a person reads);
* **the unit cube**: a vector ``u`` in ``[0, 1]^n`` in the order of :attr:`ParameterSpace.params`
  (what an optimiser searches): ``u = (x − low)/(high − low)`` on a linear scale,
  ``u = ln(x/low)/ln(high/low)`` on a log scale;
* **controller options**: the keyword arguments of the controller's factory (what flies), the
  space's ``fixed`` options plus each parameter written into its targets. A target is an option
  path (``"position.alpha"``: key ``alpha`` of the nested dict ``position``) and, for a vector
  option, the axes it sets (``(0, 1)``: x and y; ``None``: a scalar option).

Bad input (an unknown name, a value outside its bounds, a non-finite or out-of-cube vector) raises
:class:`~pregme.errors.ConfigError` with one line naming the parameter, its value and the valid
range; the CLI prints it and exits with code 2.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from pregme.errors import ConfigError

SCALES = ("log", "linear")


@dataclass(frozen=True)
class Parameter:
    """One tunable number of a controller.

    Attributes
    ----------
    name : str
        Unique within its space (what values and the CLI call it).
    unit : str
        Its unit, e.g. ``"1/s"``, ``"Hz"``, ``"m"``, ``"1"`` (dimensionless).
    low, high : float
        Search bounds, ``low < high`` (``low > 0`` on a log scale).
    scale : {"log", "linear"}
    default : float or None
        The controller's default; None where it depends on the vehicle (the space's
        ``vehicle_defaults`` gives it).
    targets : tuple of (str, tuple of int or None)
        The options it sets: ``(path, axes)``; default ``((name, None),)``.
    description : str
        What it is, in a few words.
    """

    name: str
    unit: str
    low: float
    high: float
    scale: str = "log"
    default: float | None = None
    targets: tuple = ()
    description: str = ""

    def __post_init__(self):
        if self.scale not in SCALES:
            raise ValueError(f"parameter {self.name}: scale={self.scale!r}; valid: {SCALES}")
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high):
            raise ValueError(f"parameter {self.name}: bounds [{self.low}, {self.high}] are not an interval")
        if self.scale == "log" and not self.low > 0.0:
            raise ValueError(f"parameter {self.name}: a log scale needs low > 0 (got {self.low})")
        if not self.targets:
            object.__setattr__(self, "targets", ((self.name, None),))

    def range_text(self) -> str:
        unit = "" if self.unit in ("", "1") else f" {self.unit}"
        return f"[{self.low:g}, {self.high:g}]{unit}, {self.scale} scale"

    def check(self, value, controller: str) -> float:
        """``value`` as a float inside the bounds, else a ConfigError naming this parameter."""
        if isinstance(value, (bool, np.bool_)):
            ok = False
        else:
            try:
                x = float(value)
                ok = math.isfinite(x) and self.low <= x <= self.high
            except (TypeError, ValueError):
                ok = False
        if not ok:
            raise ConfigError(f"{controller} parameter {self.name}={value!r} is outside its range {self.range_text()}")
        return x

    def to_unit(self, x: float) -> float:
        """Position of ``x`` in ``[low, high]`` as a number in [0, 1] (by the scale)."""
        if self.scale == "log":
            return math.log(x / self.low) / math.log(self.high / self.low)
        return (x - self.low) / (self.high - self.low)

    def from_unit(self, u: float) -> float:
        """The value at ``u`` in [0, 1]; ends map exactly to ``low`` and ``high``."""
        if u <= 0.0:
            return float(self.low)
        if u >= 1.0:
            return float(self.high)
        if self.scale == "log":
            return float(self.low * math.exp(u * math.log(self.high / self.low)))
        return float(self.low + u * (self.high - self.low))


def _get_path(options: dict, path: str):
    node = options
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node


def _set_path(options: dict, path: str, axes, value: float, vector_defaults: dict) -> None:
    *parents, leaf = path.split(".")
    node = options
    for key in parents:
        node = node.setdefault(key, {})
    if axes is None:
        node[leaf] = value
        return
    if leaf not in node:
        node[leaf] = list(vector_defaults.get(path, [math.nan] * 3))
    vec = list(node[leaf])
    for a in axes:
        vec[a] = value
    node[leaf] = vec


@dataclass(frozen=True)
class ParameterSpace:
    """The tunable parameters of one controller and how they become its options.

    Attributes
    ----------
    controller : str
        Registry name of the controller this space is for.
    params : tuple of Parameter
        In the order of the unit-cube vector.
    fixed : dict
        Options passed with every point (e.g. ``{"preset": "paper"}``).
    vector_defaults : dict
        For a vector option only partly covered by parameters: its full default (path -> 3 values).
        Every vector option the parameters set must be fully covered or listed here.
    vehicle_defaults : callable, optional
        ``f(vehicle) -> {name: value}`` for parameters whose default depends on the vehicle.
    note : str
        What is left out of the space and why, in a sentence.
    """

    controller: str
    params: tuple[Parameter, ...]
    fixed: dict = field(default_factory=dict)
    vector_defaults: dict = field(default_factory=dict)
    vehicle_defaults: Callable | None = None
    note: str = ""

    def __post_init__(self):
        names = [p.name for p in self.params]
        if len(set(names)) != len(names):
            raise ValueError(f"{self.controller}: parameter names repeat: {names}")
        seen: dict = {}
        for p in self.params:
            for path, axes in p.targets:
                for a in (None,) if axes is None else axes:
                    if (path, a) in seen:
                        raise ValueError(f"{self.controller}: {path}[{a}] is set by both {seen[path, a]} and {p.name}")
                    seen[path, a] = p.name

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    def __len__(self) -> int:
        return len(self.params)

    def parameter(self, name: str) -> Parameter:
        for p in self.params:
            if p.name == name:
                return p
        raise ConfigError(f"{self.controller} has no parameter {name!r}; valid: {', '.join(self.names)}")

    def defaults(self, vehicle=None) -> dict[str, float]:
        """The controller's default values of the parameters (``vehicle`` where they depend on it)."""
        values = {p.name: p.default for p in self.params}
        if self.vehicle_defaults is not None:
            if vehicle is None:
                missing = [n for n, v in values.items() if v is None]
                if missing:
                    raise ConfigError(f"{self.controller}: the defaults of {', '.join(missing)} depend on the "
                                      "vehicle; pass vehicle=")
            else:
                values.update(self.vehicle_defaults(vehicle))
        return values

    def check(self, values: dict) -> dict[str, float]:
        """``values`` complete and inside the bounds, as floats in the space's order."""
        if not isinstance(values, dict):
            raise ConfigError(f"{self.controller} parameter values={values!r} must be a mapping name -> number")
        unknown = [k for k in values if k not in self.names]
        if unknown:
            raise ConfigError(f"{self.controller} has no parameter {unknown[0]!r}; valid: {', '.join(self.names)}")
        missing = [n for n in self.names if n not in values]
        if missing:
            raise ConfigError(f"{self.controller} parameter {missing[0]} is missing (every one of "
                              f"{', '.join(self.names)} is needed)")
        return {p.name: p.check(values[p.name], self.controller) for p in self.params}

    def with_values(self, changes: dict, vehicle=None) -> dict[str, float]:
        """The defaults with ``changes`` (some parameters by name) applied and checked."""
        values = self.defaults(vehicle)
        for name in changes:
            self.parameter(name)
        values.update(changes)
        return self.check(values)

    def to_unit(self, values: dict) -> np.ndarray:
        """The unit-cube vector of ``values`` (checked)."""
        v = self.check(values)
        return np.array([p.to_unit(v[p.name]) for p in self.params])

    def from_unit(self, u, *, clip: bool = False) -> dict[str, float]:
        """The values at unit-cube point ``u``. Outside [0, 1]: an error naming the coordinate's
        parameter, or with ``clip=True`` (an optimiser's samples) the nearest bound."""
        try:
            x = np.asarray(u, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(f"{self.controller} unit-cube point u={u!r} must be {len(self)} numbers") from None
        if x.shape != (len(self),):
            raise ConfigError(f"{self.controller} unit-cube point has shape {x.shape}; expected ({len(self)},) "
                              f"for {', '.join(self.names)}")
        out = {}
        for p, ui in zip(self.params, x):
            if not math.isfinite(ui) or (not clip and not 0.0 <= ui <= 1.0):
                raise ConfigError(f"{self.controller} unit-cube coordinate of {p.name} u={float(ui)!r} must be in [0, 1]")
            out[p.name] = p.from_unit(float(ui))
        return out

    def options(self, values: dict) -> dict:
        """The controller's factory options for ``values`` (checked): ``fixed`` plus each target."""
        v = self.check(values)
        opts = copy.deepcopy(self.fixed)
        for p in self.params:
            for path, axes in p.targets:
                _set_path(opts, path, axes, v[p.name], self.vector_defaults)
        for path in {t[0] for p in self.params for t in p.targets if t[1] is not None}:
            vec = _get_path(opts, path)
            if any(not math.isfinite(float(x)) for x in vec):
                raise ValueError(f"{self.controller}: vector option {path} is not fully covered by the space")
        return opts

    def values_of(self, options: dict) -> dict[str, float]:
        """The parameter values that ``options`` carry (the inverse of :meth:`options`): each read from
        its first target; every target of a parameter must agree."""
        out = {}
        for p in self.params:
            read = []
            for path, axes in p.targets:
                x = _get_path(options, path)
                if x is None:
                    raise ConfigError(f"{self.controller} options carry no {path} for parameter {p.name}")
                read += [float(x)] if axes is None else [float(x[a]) for a in axes]
            if any(r != read[0] for r in read):
                raise ConfigError(f"{self.controller} options set {p.name}'s targets to different values {read}")
            out[p.name] = read[0]
        return self.check(out)

    def table(self, vehicle=None) -> str:
        """The space as a Markdown table (name, unit, bounds, scale, default, what it is)."""
        try:
            defaults = self.defaults(vehicle)
        except ConfigError:
            defaults = {p.name: p.default for p in self.params}
        lines = [f"{self.controller}: {len(self)} parameters" + (f" ({self.note})" if self.note else ""), "",
                 "| parameter | unit | low | high | scale | default | what |", "|---|---|---|---|---|---|---|"]
        for p in self.params:
            d = defaults[p.name]
            lines.append(f"| {p.name} | {p.unit} | {p.low:g} | {p.high:g} | {p.scale} | "
                         f"{'vehicle' if d is None else f'{d:g}'} | {p.description} |")
        return "\n".join(lines)


def parse_assignments(items, space: ParameterSpace) -> dict[str, float]:
    """``["NAME=VALUE", ...]`` (a CLI's ``--param``) as values by name, each checked against ``space``."""
    out = {}
    for item in items:
        name, sep, text = str(item).partition("=")
        if not sep:
            raise ConfigError(f"--param {item!r} must be NAME=VALUE; names of {space.controller}: "
                              f"{', '.join(space.names)}")
        p = space.parameter(name.strip())
        try:
            value = float(text)
        except ValueError:
            raise ConfigError(f"{space.controller} parameter {p.name}={text!r} is not a number; "
                              f"range {p.range_text()}") from None
        out[p.name] = p.check(value, space.controller)
    return out
