"""The core's golden run: its outputs over recorded closed-loop inputs, stored before a rewrite.

``tests/data/core_golden.npz`` holds (1) the controller's inputs at every 250 Hz tick of two
closed-loop simulator trials flown with PreGME (``setpoint`` seed 0 from 0.5 s before the step,
2 s; ``circle`` seed 1 from 1 s in, 1 s), rounded to float32 as the firmware's table is;
(2) the double core's parameters for each configuration in :data:`CONFIGS` (the presets and
the ablation switches), stored with the data so that a later change of a preset does not change
the reference; (3) the core's outputs over those inputs, as the core was when the file was
written (before the cost work of issue 15 item 2): the rotor thrusts and the status word at every
tick (the achieved thrust and torque are B times the rotor thrusts), and, for the two presets, the
diagnostics at every :data:`DIAG_EVERY`-th tick (about 350 kB in all).

``tests/test_core_golden.py`` replays the inputs through the installed core and compares.
Regenerate (only for an intended change of behaviour, saying so in the commit):
``python tests/core_golden.py --write``.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data" / "core_golden.npz"

# name -> (preset, changes to the config): every switch of the core's computation once.
CONFIGS: dict[str, tuple[str, dict]] = {
    "paper": ("paper", {}),
    "tuned": ("tuned", {}),
    "no_eso_compensation": ("paper", {"eso_compensation": False}),
    "no_preset": ("paper", {"preset_trajectory": False}),
    "linear_gain": ("paper", {"observer_gain": "linear"}),
    "no_omega_d": ("paper", {"omega_d_feedforward": False}),
    "fixed_c": ("paper", {"feasible_preset": False}),
    "no_limits": ("paper", {"saturation_limits": False}),
    "no_motor_model": ("paper", {"motor_model": False}),
    "restart_attitude": ("paper", {"restart_attitude_on_manoeuvre": True}),
}
TRIALS = (("setpoint", 0, 1.5, 500), ("circle", 1, 1.0, 250))  # scenario, seed, start s, ticks
DIAG_EVERY = 7  # coprime with the 5-tick position pattern: every phase of it is sampled
DIAG_KEYS = ("rho_p", "beta_p", "z_p", "s_p", "rho_q", "beta_q", "z_q", "s_q", "delta_hat_v", "delta_hat_w",
             "T_vec", "c_p", "q_err", "omega_d", "omega_d_dot", "thrust_cmd", "torque_cmd")
DIAG_CONFIGS = ("paper", "tuned")
INPUT_KEYS = ("p", "v", "q", "w", "pd", "vd", "ad", "yaw", "dt", "position_age", "flags")


def _firmware():
    spec = importlib.util.spec_from_file_location("pregme_firmware", REPO / "embedded" / "firmware.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("pregme_firmware", mod)
    spec.loader.exec_module(mod)
    return mod


def params_to_dict(p, prefix: str = "") -> dict[str, np.ndarray]:
    """Every field of a core parameter struct (nested structs flattened as a.b), as arrays."""
    from pregme import _core

    out = {}
    for name in dir(p):
        if name.startswith("_"):
            continue
        value = getattr(p, name)
        if callable(value):
            continue
        if isinstance(value, _core.ObserverGain):
            out[prefix + name] = np.asarray(int(value.value))
        elif isinstance(value, (bool, int, float, np.ndarray)):
            out[prefix + name] = np.asarray(value)
        else:
            out.update(params_to_dict(value, prefix + name + "."))
    return out


def params_from_dict(d: dict[str, np.ndarray]):
    """The core parameter struct back from params_to_dict()'s arrays."""
    from pregme import _core

    p = _core.ControllerParams()
    for key, value in d.items():
        *path, leaf = key.split(".")
        obj = p
        chain = []
        for part in path:
            chain.append((obj, part))
            obj = getattr(obj, part)
        if leaf == "gain":
            v = _core.ObserverGain(int(value))
        elif value.dtype == np.bool_:
            v = bool(value)
        elif value.ndim == 0:
            v = float(value)
        else:
            v = np.array(value, dtype=float)
        setattr(obj, leaf, v)
        for parent, part in reversed(chain):  # nanobind returns copies of nested structs
            setattr(parent, part, obj)
            obj = parent
    return p


def config_params(name: str):
    from pregme.control.config import get_preset
    from pregme.control.core import core_params
    from pregme.sim.plant import Plant

    preset, changes = CONFIGS[name]
    return core_params(get_preset(preset).replace(**changes), Plant().vehicle_info)


def replay(params, inputs: dict[str, np.ndarray]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The core over the inputs: commands (ticks - 1, 9: rotor thrust 4, thrust, torque 3, flags)
    and the diagnostics at ticks 1, 1 + DIAG_EVERY, ... (the index of the commands' rows)."""
    from pregme import _core

    fw_flags = (1, 2, 4, 8)  # embedded/firmware.py: position tick, position valid, IMU valid, new manoeuvre
    t = {k: np.asarray(inputs[k], dtype=np.float64) for k in INPUT_KEYS if k != "flags"}
    flags = np.asarray(inputs["flags"], dtype=np.uint32)
    c = _core.PreGMEController(params)
    c.reset(t["p"][0], t["v"][0], t["q"][0], t["w"][0], t["pd"][0], t["vd"][0], t["ad"][0], t["yaw"][0])
    cmds, diags = [], {k: [] for k in DIAG_KEYS}
    for k in range(1, len(flags)):
        fl = int(flags[k])
        args = (t["p"][k], t["v"][k], t["q"][k], t["w"][k], t["pd"][k], t["vd"][k], t["ad"][k], t["yaw"][k])
        if fl & fw_flags[3]:
            c.restart_manoeuvre(*args)
        f, thrust, torque, status = c.update(*args, t["dt"][k], bool(fl & fw_flags[0] and fl & fw_flags[1]),
                                             bool(fl & fw_flags[1]), t["position_age"][k], bool(fl & fw_flags[2]))
        cmds.append(np.concatenate([f, [thrust], torque, [status]]))
        if (k - 1) % DIAG_EVERY == 0:
            d = c.diagnostics()
            for key in DIAG_KEYS:
                diags[key].append(np.asarray(d[key], dtype=float))
    return np.asarray(cmds), {k: np.asarray(v) for k, v in diags.items()}


def record_inputs() -> dict[str, dict[str, np.ndarray]]:
    fw = _firmware()
    out = {}
    for scenario, seed, start_s, ticks in TRIALS:
        trial = fw.record_trial(ticks, scenario=scenario, seed=seed, start_s=start_s)
        out[scenario] = {k: getattr(trial, k) for k in INPUT_KEYS}
    return out


def load() -> tuple[dict, dict, dict]:
    """(inputs per trial, params per config, expected outputs per (config, trial))."""
    with np.load(DATA) as z:
        data = {k: z[k] for k in z.files}
    inputs = {s: {k: data[f"in/{s}/{k}"] for k in INPUT_KEYS} for s, *_ in TRIALS}
    params = {}
    for name in CONFIGS:
        pre = f"params/{name}/"
        params[name] = {k[len(pre):]: v for k, v in data.items() if k.startswith(pre)}
    expected = {}
    for name in CONFIGS:
        for s, *_ in TRIALS:
            pre = f"out/{name}/{s}/"
            expected[name, s] = {k[len(pre):]: v for k, v in data.items() if k.startswith(pre)}
    return inputs, params, expected


def write() -> None:
    inputs = record_inputs()
    data = {}
    for s, d in inputs.items():
        for k, v in d.items():
            data[f"in/{s}/{k}"] = v
    for name in CONFIGS:
        pd = params_to_dict(config_params(name))
        for k, v in pd.items():
            data[f"params/{name}/{k}"] = v
        p = params_from_dict(pd)
        for s in inputs:
            cmds, diags = replay(p, inputs[s])
            data[f"out/{name}/{s}/rotor_thrust"] = cmds[:, :4]
            data[f"out/{name}/{s}/flags"] = cmds[:, 8].astype(np.uint32)
            if name in DIAG_CONFIGS:
                for k, v in diags.items():
                    data[f"out/{name}/{s}/{k}"] = v
    DATA.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(DATA, **data)
    print(f"wrote {DATA} ({DATA.stat().st_size} B): {len(CONFIGS)} configurations x {len(inputs)} trials")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="record the inputs and store the installed core's outputs")
    if ap.parse_args().write:
        write()
