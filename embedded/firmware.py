"""The Cortex-M7 firmware build: record a trial, build for QEMU's mps2-an500, run, compare, measure.

``python embedded/firmware.py [--ticks N] [--scalars float,double]`` (``bash scripts/embedded.sh``)
does it all and prints, per controller and scalar, flash, RAM, stack and instructions per update.

1. **Inputs.** One closed-loop trial of the simulator (``setpoint``, PreGME, seed 0: the 2 s from
   0.5 s before the setpoint step, a new manoeuvre, with the arm swinging) is flown with a
   recording wrapper around the controller: at each 250 Hz tick the state, setpoint, health and
   ``dt`` the controller was given are stored, rounded to float32 (``trial_inputs.cpp``, a constant
   table in its own flash section ``.inputs``). The px4 and indi cores run open-loop over the same
   ticks, at the same 250 Hz (their rate-dependent filters are designed for it); what matters
   here is the work per update on real flight data, not their closed loop.
2. **Parameters.** Each core's parameters are the host's (``pregme.control.core_params``,
   ``px4_cascade_params``, ``indi_params`` on the paper vehicle), written as C++ assignments
   with every double printed exactly (``trial_params.hpp``). Each core is built twice: for the
   paper's quad (N = 4) and for the firmware's own test hexa (N = 6, :func:`hexa_vehicle`: the
   paper vehicle with a hexa-X of the same radius and total thrust), over the same recorded ticks.
3. **Build.** ``arm-none-eabi-g++`` (Debian, newlib), ``-mcpu=cortex-m7 -mfpu=fpv5-d16
   -mfloat-abi=hard`` (the STM32F765's FPU, double precision included, which QEMU's cortex-m7
   also emulates), ``-O2 -fno-exceptions -fno-rtti``, ``-fstack-usage``. The link wraps every heap
   entry (``malloc`` and friends, ``_sbrk``, ``operator new/delete``) to a symbol that does not
   exist, and links no libstdc++: any reference to the heap fails the link.
4. **Run.** ``qemu-system-arm -M mps2-an500 -icount shift=0``: the virtual clock moves 1 ns per
   executed instruction, so the SysTick counter (processor clock) read around each update counts
   instructions; a calibration loop of a known instruction count gives the instructions per tick.
5. **Compare.** The host's double core (``pregme._core``) is fed the same float32-rounded inputs
   with the same calls; every output of every tick is compared (tolerances: :data:`TOLERANCE`).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
FIRMWARE = HERE / "firmware"
CONTROLLERS = ("pregme", "px4", "indi")
ROTOR_COUNTS = (4, 6)  # the paper's quad and the firmware's test hexa
RATE_HZ = 250.0
CPU_HZ = 216e6  # STM32F765 (Pixhawk 4)

# Tolerance of the firmware's outputs against the host's double core, per output kind, as
# |fw - host| <= atol + rtol * |host|, fixed before the first run from an error budget: float32
# rounds each operation to 6e-8 relative; the ESOs, filters and integrators carry that error from
# tick to tick, and the laws' gains (up to ~1e2 per step in the attitude loop) amplify it, so over
# a few hundred ticks a few thousand ulps (1e-4 relative) are expected; the bound allows 3e-3
# relative plus a floor (3e-3 N on rotor thrusts of ~20 N, 3e-4 N·m or normalised units on torques
# that cross zero). A real defect is far larger: a wrong sign, a dropped term or two axes swapped
# changes an output by 1e-2 of its range or more (tests/test_embedded.py checks that a swap fails).
# Doubles must agree far tighter: the same IEEE operations, only libm and the compiler's choice of
# fused multiply-adds differ. The measured worst cases are in the report (README, Embedded).
TOLERANCE = {
    "float": {"rotor_thrust_N": (3e-3, 3e-3), "thrust_N": (3e-3, 3e-3), "torque_Nm": (3e-4, 3e-3),
              "normalised": (3e-4, 3e-3)},
    "double": {"rotor_thrust_N": (1e-9, 1e-9), "thrust_N": (1e-9, 1e-9), "torque_Nm": (1e-10, 1e-9),
               "normalised": (1e-10, 1e-9)},
}

# Output columns per controller (as main.cpp's emit() prints them, N rotors) and their tolerance kind.
def outputs(name: str, n: int = 4) -> list[tuple[str, int]]:
    return {"pregme": [("rotor_thrust_N", n), ("thrust_N", 1), ("torque_Nm", 3)],
            "px4": [("normalised", n), ("normalised", 3), ("normalised", 1)],
            "indi": [("rotor_thrust_N", n), ("torque_Nm", 3), ("thrust_N", 1)]}[name]


def output_names(name: str, n: int = 4) -> list[str]:
    return {"pregme": [f"rotor_thrust[{n}] N", "thrust N", "torque[3] N·m"],
            "px4": [f"motors[{n}]", "torque_sp[3]", "thrust_sp"],
            "indi": [f"rotor_thrust[{n}] N", "torque[3] N·m", "thrust N"]}[name]

POSITION_TICK, POSITION_VALID, IMU_VALID, NEW_MANOEUVRE = 1, 2, 4, 8

HEAP_SYMBOLS = ("malloc", "free", "calloc", "realloc", "_malloc_r", "_free_r", "_calloc_r", "_realloc_r",
                "_sbrk", "_sbrk_r", "memalign", "_memalign_r", "_Znwj", "_Znaj", "_ZdlPv", "_ZdaPv", "_ZdlPvj",
                "_ZdaPvj", "_ZnwjRKSt9nothrow_t", "_ZnajRKSt9nothrow_t")


class ToolMissing(RuntimeError):
    """The cross toolchain or QEMU is not installed."""


def tools() -> dict[str, str]:
    """Paths of the tools, or ToolMissing naming what is absent and the Debian packages."""
    names = {"cxx": "arm-none-eabi-g++", "size": "arm-none-eabi-size", "qemu": "qemu-system-arm"}
    found = {k: shutil.which(v) for k, v in names.items()}
    missing = [names[k] for k, v in found.items() if v is None]
    if missing:
        raise ToolMissing(f"{', '.join(missing)} not found (Debian: apt-get install gcc-arm-none-eabi "
                          "libnewlib-arm-none-eabi qemu-system-arm)")
    # newlib's C library for the hard-float Cortex-M7 multilib.
    probe = subprocess.run([found["cxx"], "-mcpu=cortex-m7", "-mfpu=fpv5-d16", "-mfloat-abi=hard",
                            "-print-file-name=libc.a"], capture_output=True, text=True)
    if probe.returncode != 0 or not Path(probe.stdout.strip()).is_absolute():
        raise ToolMissing("newlib for arm-none-eabi not found (Debian: apt-get install libnewlib-arm-none-eabi)")
    return found


def eigen_include() -> Path:
    """Eigen's headers from the cmeel-eigen wheel of the running Python environment."""
    import sysconfig

    for base in {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}:
        inc = Path(base) / "cmeel.prefix" / "include" / "eigen3"
        if (inc / "Eigen" / "Core").exists():
            return inc
    raise ToolMissing("Eigen headers not found in this environment: pip install '.[test]' (cmeel-eigen)")


# ---------------------------------------------------------------------------------------------
# 1. The recorded trial.

@dataclass
class Trial:
    """The controller's inputs at each tick (float32-rounded), as the firmware sees them."""

    p: np.ndarray
    v: np.ndarray
    q: np.ndarray
    w: np.ndarray
    accel: np.ndarray
    pd: np.ndarray
    vd: np.ndarray
    ad: np.ndarray
    yaw: np.ndarray
    dt: np.ndarray
    position_age: np.ndarray
    flags: np.ndarray

    VEC = ("p", "v", "q", "w", "accel", "pd", "vd", "ad")

    def __len__(self) -> int:
        return len(self.dt)

    def save(self, path: Path) -> None:
        np.savez(path, **{k: getattr(self, k) for k in self.__dataclass_fields__})

    @classmethod
    def load(cls, path: Path) -> "Trial":
        with np.load(path) as z:
            return cls(**{k: z[k] for k in cls.__dataclass_fields__})


class _Recorder:
    """A controller wrapper that stores what the wrapped controller is given."""

    def __init__(self, inner):
        self.inner = inner
        self.name = inner.name
        self.rate_hz = inner.rate_hz
        self.rows: list[tuple] = []

    def _record(self, s, r, dt: float) -> None:
        flags = ((POSITION_TICK if s.mocap_new else 0) | (POSITION_VALID if s.mocap_valid else 0)
                 | (IMU_VALID if s.imu_valid else 0) | (NEW_MANOEUVRE if r.new_manoeuvre else 0))
        self.rows.append((s.p_W, s.v_W, s.q_WB, s.omega_B, s.accel_B, r.p_W, r.v_W, r.a_W, r.yaw, dt,
                          s.mocap_age(), flags))

    def reset(self, s, r) -> None:
        self._record(s, r, 1.0 / self.rate_hz)
        self.inner.reset(s, r)

    def update(self, s, r, dt):
        self._record(s, r, dt)
        return self.inner.update(s, r, dt)


def record_trial(ticks: int, scenario: str = "setpoint", seed: int = 0, start_s: float = 1.5) -> Trial:
    """Fly ``scenario`` with PreGME and return what it was given over ``ticks`` 250 Hz ticks from
    ``start_s`` (default: the setpoint scenario from 0.5 s before its step, arm swinging)."""
    from pregme.sim.plant import Plant
    from pregme.sim.runner import make_any_controller, run_trial

    vehicle = Plant().vehicle_info
    rec = _Recorder(make_any_controller("pregme", vehicle, {"rate_hz": RATE_HZ}))
    k0 = int(round(start_s * RATE_HZ))
    run_trial(scenario, rec, seed=seed, duration_s=(k0 + ticks + 1) / RATE_HZ)
    rows = rec.rows[k0:k0 + ticks]
    if len(rows) < ticks:
        raise RuntimeError(f"the trial gave {len(rows)} ticks, {ticks} asked for")
    cols = list(zip(*rows))
    f32 = lambda c: np.asarray(c, dtype=np.float64).astype(np.float32)  # noqa: E731
    vec = {k: f32(c) for k, c in zip(Trial.VEC, cols[:8])}
    return Trial(**vec, yaw=f32(cols[8]), dt=f32(cols[9]), position_age=f32(cols[10]),
                 flags=np.asarray(cols[11], dtype=np.uint32))


# ---------------------------------------------------------------------------------------------
# 2. The parameters, and the host's double cores.

def hexa_vehicle(quad):
    """The firmware's test hexa: ``quad`` (a VehicleInfo) with six upright rotors on a hexa-X of the
    quad's mean rotor radius and height (rotor i at 30° + 60° i from the nose, CCW/CW alternating
    around the ring) and the same total thrust range (each rotor 4/6 of the quad's)."""
    from dataclasses import replace

    r = np.asarray(quad.rotor_pos_B, dtype=float)
    radius, z = float(np.mean(np.hypot(r[:, 0], r[:, 1]))), float(np.mean(r[:, 2]))
    phi = np.radians(30.0 + 60.0 * np.arange(6))
    pos = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), np.full(6, z)])
    return replace(quad, rotor_pos_B=pos, rotor_spin=np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0]),
                   thrust_max_N=quad.thrust_max_N * 4.0 / 6.0, thrust_min_N=quad.thrust_min_N * 4.0 / 6.0,
                   rotor_axis_B=None)


def host_params(rotors: int = 4):
    """The three cores' double parameter structs for the paper vehicle (rotors = 4) or the test hexa
    (rotors = 6, :func:`hexa_vehicle`), as the host builds them."""
    from pregme.control.config import get_preset
    from pregme.control.core import core_params
    from pregme.controllers.indi import indi_params
    from pregme.controllers.px4 import px4_cascade_params
    from pregme.sim.plant import Plant

    vehicle = Plant().vehicle_info
    if rotors == 6:
        vehicle = hexa_vehicle(vehicle)
    elif rotors != 4:
        raise ValueError(f"rotors={rotors!r}: valid: {ROTOR_COUNTS}")
    pregme = core_params(get_preset("paper"), vehicle)
    px4 = px4_cascade_params(vehicle, rate_hz=RATE_HZ, att_rate_hz=RATE_HZ)
    indi, _ = indi_params(vehicle, rate_hz=RATE_HZ)
    return {"pregme": pregme, "px4": px4, "indi": indi}


def _lit(x) -> str:
    """An exact C++ literal of a double (or a bool)."""
    if isinstance(x, (bool, np.bool_)):
        return "true" if x else "false"
    return float(x).hex() if math.isfinite(float(x)) else "NAN"


def _assign(lhs: str, value) -> str:
    a = np.asarray(value)
    if a.ndim == 0:
        return f"  {lhs} = {_lit(a.item())};"
    return f"  {lhs} << {', '.join(_lit(v) for v in a.reshape(-1))};"  # Eigen's comma order: row-major


_FIELDS = {
    "pregme": ["mass", "inertia", "gravity", "rotors.pos_B", "rotors.spin", "rotors.yaw_moment_coeff",
               "rotors.thrust_min", "rotors.thrust_max"]
              + [f"{loop}.{f}" for loop in ("position", "attitude")
                 for f in ("envelope.rho0", "envelope.rho_inf", "envelope.l", "envelope.c", "alpha", "eps", "K",
                           "Lambda")]
              + ["w", "d", "eso_compensation", "preset_trajectory", "restart_attitude_on_manoeuvre", "q0_min",
                 "min_thrust", "omega_d_filter_s", "omega_d_max", "omega_d_dot_max", "omega_d_feedforward",
                 "motor_time_constant", "max_position_age"],
    "px4": [f"position.{f}" for f in ("pos_p", "vel_p", "vel_i", "vel_d", "vel_max_xy", "vel_max_up", "vel_max_down",
                                      "thr_min", "thr_max", "thr_xy_margin", "tilt_max", "hover_thrust")]
           + ["attitude.gain", "attitude.yaw_weight", "attitude.rate_max"]
           + [f"rate.{f}" for f in ("p", "i", "d", "ff", "int_lim")]
           + ["rate_loop_hz", "att_rate_hz", "pos_rate_hz", "gyro_cutoff_hz", "dgyro_cutoff_hz",
              "vel_deriv_cutoff_hz", "max_position_age", "rotor_pos", "rotor_spin"],
    "indi": ["mass", "inertia", "rotor_pos", "rotor_spin", "yaw_moment_coeff", "thrust_min", "thrust_max",
             "motor_time_constant", "gravity", "filter_cutoff_hz", "k_att", "k_rate", "k_pos", "k_vel", "rate_max",
             "vel_max_xy", "vel_max_z", "acc_incr_max_xy", "acc_incr_max_z", "tilt_max", "max_position_age"],
}


def _get(obj, dotted: str):
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


def rotors_of(params) -> int:
    """N of a core parameter struct (its rotor layout's rows)."""
    a = params.rotors.pos_B if hasattr(params, "rotors") else params.rotor_pos
    return int(np.asarray(a).shape[0])


def params_header(params: dict) -> str:
    """trial_params.hpp: one template per core that fills its parameter struct with the host's values."""
    n = rotors_of(params["pregme"])
    out = ["// Generated by embedded/firmware.py from the host's parameters (pregme._core). Do not edit.",
           "#pragma once", "", "namespace trial {", "", f"constexpr int kRotors = {n};", ""]
    for name in CONTROLLERS:
        out.append(f"template <typename P>\nvoid {name}Params(P& p) {{")
        for f in _FIELDS[name]:
            out.append(_assign(f"p.{f}", _get(params[name], f)))
        if name == "pregme":
            gain = int(params[name].gain.value) if hasattr(params[name].gain, "value") else int(params[name].gain)
            out.append(f"  p.gain = static_cast<decltype(p.gain)>({gain});")
        out.append("}\n")
    out.append("}  // namespace trial")
    return "\n".join(out) + "\n"


def inputs_sources(trial: Trial) -> tuple[str, str]:
    """trial_inputs.hpp and trial_inputs.cpp: the recorded ticks as a constant table."""
    hpp = f"""// Generated by embedded/firmware.py: {len(trial)} ticks of a recorded closed-loop trial. Do not edit.
#pragma once
#include <cstdint>

namespace trial {{
struct Tick {{
  float p[3], v[3], q[4], w[3], accel[3], pd[3], vd[3], ad[3];
  float yaw, dt, position_age;
  std::uint32_t flags;
}};
enum : std::uint32_t {{ kPositionTick = {POSITION_TICK}, kPositionValid = {POSITION_VALID}, kImuValid = {IMU_VALID}, kNewManoeuvre = {NEW_MANOEUVRE} }};
constexpr int kNumTicks = {len(trial)};
extern const Tick kTicks[kNumTicks];
}}  // namespace trial
"""
    f = lambda x: float(x).hex() + "f"  # noqa: E731  (exact: the values are float32)
    rows = []
    for k in range(len(trial)):
        parts = ["{" + ", ".join(f(x) for x in getattr(trial, name)[k]) + "}" for name in Trial.VEC]
        parts += [f(trial.yaw[k]), f(trial.dt[k]), f(trial.position_age[k]), f"{int(trial.flags[k])}u"]
        rows.append("  {" + ", ".join(parts) + "},")
    cpp = ("// Generated by embedded/firmware.py. Do not edit.\n#include \"trial_inputs.hpp\"\n\n"
           "namespace trial {\n__attribute__((section(\".inputs\"))) const Tick kTicks[kNumTicks] = {\n"
           + "\n".join(rows) + "\n};\n}  // namespace trial\n")
    return hpp, cpp


def _d(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float64)


def host_outputs(name: str, trial: Trial, params) -> np.ndarray:
    """The host's double core over the trial, with the calls main.cpp makes: (ticks - 1, columns)."""
    from pregme import _core

    t = {k: _d(getattr(trial, k)) for k in trial.__dataclass_fields__}
    out = []
    if name == "pregme":
        c = _core.PreGMEController(params)
        c.reset(t["p"][0], t["v"][0], t["q"][0], t["w"][0], t["pd"][0], t["vd"][0], t["ad"][0], t["yaw"][0])
        for k in range(1, len(trial)):
            fl = int(trial.flags[k])
            args = (t["p"][k], t["v"][k], t["q"][k], t["w"][k], t["pd"][k], t["vd"][k], t["ad"][k], t["yaw"][k])
            if fl & NEW_MANOEUVRE:
                c.restart_manoeuvre(*args)
            f, thrust, torque, flags = c.update(*args, t["dt"][k], bool(fl & POSITION_TICK and fl & POSITION_VALID),
                                                bool(fl & POSITION_VALID), t["position_age"][k], bool(fl & IMU_VALID))
            out.append(np.concatenate([f, [thrust], torque, [flags]]))
    elif name == "px4":
        c = _core.Px4Cascade(params)
        c.reset(t["p"][0], t["v"][0], t["q"][0], t["w"][0])
        for k in range(1, len(trial)):
            fl = int(trial.flags[k])
            m = c.update(t["p"][k], t["v"][k], t["q"][k], t["w"][k], bool(fl & POSITION_TICK and fl & POSITION_VALID),
                         t["pd"][k], t["vd"][k], t["ad"][k], t["yaw"][k], 0.0, t["dt"][k], bool(fl & POSITION_VALID),
                         t["position_age"][k], bool(fl & IMU_VALID))
            s = c.status()
            out.append(np.concatenate([m, s["torque_sp"], [s["thrust_sp"]]]))
    elif name == "indi":
        c = _core.Indi(params)
        n = rotors_of(params)
        c.reset(t["p"][0], t["v"][0], t["q"][0], t["w"][0], t["accel"][0],
                np.full(n, params.mass * params.gravity / n))
        for k in range(1, len(trial)):
            fl = int(trial.flags[k])
            f = c.update(t["p"][k], t["v"][k], t["q"][k], t["w"][k], t["accel"][k], t["pd"][k], t["vd"][k],
                         t["ad"][k], t["yaw"][k], t["dt"][k], bool(fl & POSITION_VALID), t["position_age"][k],
                         bool(fl & IMU_VALID))
            s = c.status()
            out.append(np.concatenate([f, s["torque"], [s["thrust"]]]))
    else:
        raise ValueError(name)
    return np.asarray(out)


# ---------------------------------------------------------------------------------------------
# 3. Build.

CFLAGS = ["-mcpu=cortex-m7", "-mthumb", "-mfpu=fpv5-d16", "-mfloat-abi=hard", "-O2", "-std=gnu++17",
          "-fno-exceptions", "-fno-rtti", "-fno-threadsafe-statics", "-fno-use-cxa-atexit", "-fno-math-errno",
          "-ffunction-sections", "-fdata-sections", "-fstack-usage", "-fcallgraph-info=su", "-DNDEBUG", "-Wall", "-Wno-psabi"]


def link_flags(build: Path) -> list[str]:
    wrap = [f"-Wl,--wrap={s}" for s in HEAP_SYMBOLS]
    return (["-mcpu=cortex-m7", "-mthumb", "-mfpu=fpv5-d16", "-mfloat-abi=hard", "-nostartfiles",
             f"-T{FIRMWARE / 'mps2_an500.ld'}", "-Wl,--gc-sections", f"-Wl,-Map={build / 'map.txt'}"]
            + wrap + ["-Wl,--start-group", "-lm", "-lc", "-lgcc", "-Wl,--end-group"])


def _run(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, **kw)


def build(controller: str, scalar: str, gen: Path, out: Path, tl: dict | None = None, rotors: int = 4) -> Path:
    """Compile and link one firmware image (controller in CONTROLLERS or "none") for N = rotors
    (its parameters: gen/n<rotors>/trial_params.hpp); returns the ELF."""
    tl = tl or tools()
    out, gen = out.resolve(), gen.resolve()
    out.mkdir(parents=True, exist_ok=True)
    inc = ["-I", str(FIRMWARE), "-I", str(gen / f"n{rotors}"), "-I", str(gen), "-I", str(REPO / "cpp" / "include"),
           "-isystem", str(eigen_include())]
    defs = [f"-DPREGME_FW_{controller.upper()}", f"-DPREGME_FW_SCALAR={scalar}"]
    objs = []
    for src in (FIRMWARE / "main.cpp", FIRMWARE / "startup.cpp", gen / "trial_inputs.cpp"):
        obj = out / (src.stem + ".o")
        r = _run([tl["cxx"], *CFLAGS, *defs, *inc, "-c", str(src), "-o", str(obj)], cwd=out)
        if r.returncode != 0:
            raise RuntimeError(f"compiling {src.name} for {controller}/{scalar} failed:\n{r.stderr[-4000:]}")
        objs.append(str(obj))
    elf = out / "firmware.elf"
    r = _run([tl["cxx"].replace("g++", "gcc"), *objs, *link_flags(out), "-o", str(elf)])
    if r.returncode != 0:
        raise RuntimeError(f"linking {controller}/{scalar} failed:\n{r.stderr[-4000:]}")
    return elf


def link_probe(source: str, out: Path, tl: dict | None = None) -> subprocess.CompletedProcess:
    """Compile ``source`` (C++) with the firmware's startup and link it as the firmware is linked."""
    tl = tl or tools()
    out = out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    (out / "probe.cpp").write_text(source)
    objs = []
    for src in (out / "probe.cpp", FIRMWARE / "startup.cpp"):
        obj = out / (src.stem + ".o")
        r = _run([tl["cxx"], *CFLAGS, "-I", str(FIRMWARE), "-c", str(src), "-o", str(obj)])
        if r.returncode != 0:
            return r
        objs.append(str(obj))
    return _run([tl["cxx"].replace("g++", "gcc"), *objs, *link_flags(out), "-o", str(out / "probe.elf")])


def sizes(elf: Path, tl: dict | None = None) -> dict[str, int]:
    """Flash (text + rodata + data's load image, without the recorded trial) and RAM (data + bss)."""
    tl = tl or tools()
    r = _run([tl["size"], "-A", str(elf)])
    sec = {}
    for line in r.stdout.splitlines():
        m = re.match(r"^(\.\S+)\s+(\d+)\s+(\d+)", line)
        if m:
            sec[m.group(1)] = int(m.group(2))
    text = sec.get(".isr_vector", 0) + sec.get(".text", 0) + sec.get(".ARM.exidx", 0) + sec.get(".init_array", 0)
    rodata = sec.get(".rodata", 0)
    data, bss = sec.get(".data", 0), sec.get(".bss", 0)
    # newlib's reentrancy struct (errno and stdio state), linked because libm sets errno.
    nm = _run([tl["size"].replace("size", "nm"), "-S", str(elf)])
    impure = sum(int(m.group(1), 16) for m in re.finditer(r"^\S+ (\S+) [dD] impure_data$", nm.stdout, re.M))
    return {"text": text, "rodata": rodata, "data": data, "bss": bss, "flash": text + rodata + data,
            "ram": data + bss, "inputs": sec.get(".inputs", 0), "newlib_impure_data": impure}


def static_stack(out: Path) -> dict:
    """Worst stack of one update from GCC's call graph (-fcallgraph-info=su, main.ci): the deepest
    chain of static frames from step(). Functions of the prebuilt newlib (libm's sinf, atan2f, ...)
    have no stack information; they are listed, and the painted measurement covers them."""
    text = (out / "main.ci").read_text()
    frames, labels, edges = {}, {}, {}
    for m in re.finditer(r'node: \{ title: "([^"]+)" label: "([^"]*)"', text):
        title, label = m.group(1), m.group(2)
        labels[title] = label.split("\\n")[0]
        b = re.search(r"(\d+) bytes \((static|dynamic[^)]*)\)", label)
        if b:
            frames[title] = int(b.group(1))
    for m in re.finditer(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', text):
        edges.setdefault(m.group(1), []).append(m.group(2))
    external: set[str] = set()
    memo: dict[str, int] = {}

    def depth(node: str, seen: frozenset) -> int:
        if node not in frames:
            external.add(labels.get(node, node).split("(")[0].split()[-1] if node in labels else node)
            return 0
        if node in memo:
            return memo[node]
        deeper = [depth(t, seen | {node}) for t in edges.get(node, []) if t not in seen]
        memo[node] = frames[node] + max(deeper, default=0)
        return memo[node]

    steps = [t for t, lab in labels.items() if re.search(r"\bstep\(", lab)]
    worst = max((depth(t, frozenset()) for t in steps), default=0)
    libs = {x.replace("__builtin_", "") for x in external} - {"memset", "memcpy"}
    return {"step_chain_bytes": worst, "uncounted_library_calls": sorted(libs)}


# ---------------------------------------------------------------------------------------------
# 4. Run in QEMU.

@dataclass
class Run:
    ticks: np.ndarray          # counter ticks per update
    outputs: np.ndarray        # (updates, columns)
    calibration_ticks: int
    overhead_ticks: int
    stack_bytes: int
    calibration_instructions: int = 200000
    raw: str = field(default="", repr=False)

    @property
    def instructions_per_tick(self) -> float:
        return self.calibration_instructions / self.calibration_ticks

    def instructions(self) -> np.ndarray:
        return (self.ticks - self.overhead_ticks) * self.instructions_per_tick


def _unhex(tok: str) -> float:
    if len(tok) == 8:
        return float(np.frombuffer(bytes.fromhex(tok)[::-1], dtype="<f4")[0])
    return float(np.frombuffer(bytes.fromhex(tok)[::-1], dtype="<f8")[0])


def run_qemu(elf: Path, tl: dict | None = None, timeout_s: float = 300.0) -> Run:
    tl = tl or tools()
    r = _run([tl["qemu"], "-M", "mps2-an500", "-nographic", "-monitor", "none", "-serial", "none",
              "-semihosting-config", "enable=on,target=native", "-icount", "shift=0", "-kernel", str(elf)],
             timeout=timeout_s)
    text = r.stdout + r.stderr
    if r.returncode != 0 or "END" not in text:
        raise RuntimeError(f"QEMU run of {elf} failed (exit {r.returncode}):\n{text[-2000:]}")
    ticks, outs, cal, ovh, stack = [], [], None, None, None
    for line in text.splitlines():
        tok = line.split()
        if not tok:
            continue
        if tok[0] == "O":
            ticks.append(int(tok[1], 16))
            outs.append([_unhex(x) for x in tok[2:]])
        elif tok[0] == "CAL":
            cal = int(tok[1], 16)
        elif tok[0] == "OVH":
            ovh = int(tok[1], 16)
        elif tok[0] == "STACK":
            stack = int(tok[1], 16)
    return Run(np.asarray(ticks), np.asarray(outs), cal, ovh, stack, raw=text)


def firmware_outputs(name: str, run: Run) -> np.ndarray:
    """The run's outputs as the host's columns (pregme's flags word decoded as an integer)."""
    if name != "pregme":
        return run.outputs
    out = run.outputs.copy()
    # the last column was printed as a raw 32-bit word (not a float): undo _unhex's reading
    raw = [line.split()[-1] for line in run.raw.splitlines() if line.startswith("O ")]
    out[:, -1] = [int(x, 16) for x in raw]
    return out


# ---------------------------------------------------------------------------------------------
# 5. Compare and report.

def compare(name: str, scalar: str, fw: np.ndarray, host: np.ndarray, rotors: int = 4) -> dict:
    """Per output group: the worst |fw - host| and its ratio to the allowed bound (<= 1 passes)."""
    res, col = {}, 0
    for (kind, n), label in zip(outputs(name, rotors), output_names(name, rotors)):
        atol, rtol = TOLERANCE[scalar][kind]
        d = np.abs(fw[:, col:col + n] - host[:, col:col + n])
        bound = atol + rtol * np.abs(host[:, col:col + n])
        res[label] = {"max_abs_diff": float(d.max()), "worst_ratio": float((d / bound).max()),
                      "max_rel_diff": float((d / np.maximum(np.abs(host[:, col:col + n]), 1e-12)).max()),
                      "atol": atol, "rtol": rtol}
        col += n
    if name == "pregme":
        res["status flags"] = {"mismatched_ticks": int(np.sum(fw[:, col] != host[:, col]))}
    return res


def measure(name: str, scalar: str, gen: Path, build_root: Path, trial: Trial, params, tl, baseline: dict,
            rotors: int = 4):
    """Build, run and compare one image; ``params``: :func:`generate`'s, keyed by rotor count."""
    out = build_root / (f"{name}-{scalar}" if rotors == 4 else f"{name}-{scalar}-n{rotors}")
    elf = build(name, scalar, gen, out, tl, rotors)
    run = run_qemu(elf, tl)
    sz = sizes(elf, tl)
    instr = run.instructions()
    fw = firmware_outputs(name, run)
    host = host_outputs(name, trial, params[rotors][name])
    cmp = compare(name, scalar, fw, host, rotors)
    ok = all(v.get("worst_ratio", 0.0) <= 1.0 for v in cmp.values()) and \
        cmp.get("status flags", {}).get("mismatched_ticks", 0) == 0
    return {"controller": name, "scalar": scalar, "rotors": rotors, "sizes": sz,
            "controller_flash": sz["flash"] - baseline["flash"], "controller_ram": sz["ram"] - baseline["ram"],
            "stack_painted_bytes": run.stack_bytes, "stack_static": static_stack(out),
            "instructions_mean": float(instr.mean()), "instructions_max": float(instr.max()),
            "instructions_median": float(np.median(instr)),
            "instructions_per_counter_tick": run.instructions_per_tick,
            "us_at_216MHz_mean": float(instr.mean() / CPU_HZ * 1e6), "us_at_216MHz_max": float(instr.max() / CPU_HZ * 1e6),
            "updates": int(len(instr)), "agreement": cmp, "agrees": bool(ok)}


def generate(gen: Path, ticks: int, trial_cache: Path | None = None) -> tuple[Trial, dict]:
    """Record (or load) the trial and write the sources; returns it and {rotors: {core: params}}."""
    gen.mkdir(parents=True, exist_ok=True)
    if trial_cache is not None and trial_cache.exists():
        trial = Trial.load(trial_cache)
        if len(trial) != ticks:
            trial = record_trial(ticks)
    else:
        trial = record_trial(ticks)
    if trial_cache is not None:
        trial.save(trial_cache)
    params = {n: host_params(n) for n in ROTOR_COUNTS}
    hpp, cpp = inputs_sources(trial)
    (gen / "trial_inputs.hpp").write_text(hpp)
    (gen / "trial_inputs.cpp").write_text(cpp)
    for n, p in params.items():
        (gen / f"n{n}").mkdir(exist_ok=True)
        (gen / f"n{n}" / "trial_params.hpp").write_text(params_header(p))
    return trial, params


def format_report(rows: list[dict], baselines: dict) -> str:
    lines = ["Cortex-M7 (QEMU mps2-an500, -icount shift=0), arm-none-eabi-g++ -O2, fpv5-d16 hard float",
             "flash = text + rodata + data image, RAM = data + bss, both without the recorded trial (.inputs);",
             "'core' = the image minus the harness alone (PREGME_FW_NONE); stack: painted (measured after the run,",
             "below main, including configure/reset) and static (-fcallgraph-info=su: the deepest chain of",
             "frames from step(), newlib's libm calls not included: they are in the painted figure).",
             "us at 216 MHz = instructions / 216 (assumes 1 instruction per cycle: the M7 dual-issues simple",
             "integer/FP pairs but VDIV/VSQRT take 14 (f32) or 28 (f64) cycles; code and data in TCM or cache).", ""]
    for sc, b in baselines.items():
        lines.append(f"harness alone ({sc}): flash {b['flash']} B, RAM {b['ram']} B")
    lines.append("RAM includes newlib's reentrancy struct (impure_data, linked for libm's errno): "
                 + ", ".join(f"{r['controller']}/{r['scalar']} {r['sizes']['newlib_impure_data']} B" for r in rows))
    lines.append("")
    hdr = (f"{'controller':<8} {'N':>2} {'scalar':<6} {'flash B':>8} {'core B':>7} {'RAM B':>6} {'core B':>7} "
           f"{'stack B':>8} {'su B':>6} {'instr/upd':>10} {'max':>8} {'us@216':>7} {'agrees':>6}")
    lines.append(hdr)
    for r in rows:
        lines.append(f"{r['controller']:<8} {r.get('rotors', 4):>2} {r['scalar']:<6} {r['sizes']['flash']:>8} {r['controller_flash']:>7} "
                     f"{r['sizes']['ram']:>6} {r['controller_ram']:>7} {r['stack_painted_bytes']:>8} "
                     f"{r['stack_static']['step_chain_bytes']:>6} {r['instructions_mean']:>10.0f} {r['instructions_max']:>8.0f} "
                     f"{r['us_at_216MHz_mean']:>7.1f} {'yes' if r['agrees'] else 'NO':>6}")
    libs = sorted({x for r in rows for x in r["stack_static"]["uncounted_library_calls"]})
    lines.append(f"library calls outside the static stack figure: {', '.join(libs) or 'none'}")
    lines.append("")
    for r in rows:
        worst = ", ".join(f"{k}: {v['max_abs_diff']:.2e} ({v['worst_ratio']:.2f} of bound)"
                          for k, v in r["agreement"].items() if "max_abs_diff" in v)
        lines.append(f"{r['controller']}/N={r.get('rotors', 4)}/{r['scalar']} vs host double over {r['updates']} updates: {worst}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=500, help="recorded 250 Hz ticks (default 500 = 2 s)")
    ap.add_argument("--scalars", default="float,double", help="comma-separated: float, double")
    ap.add_argument("--controllers", default=",".join(CONTROLLERS))
    ap.add_argument("--out", default=str(REPO / "build" / "embedded"), help="build folder")
    ap.add_argument("--rotors", default=",".join(map(str, ROTOR_COUNTS)),
                    help="comma-separated rotor counts: 4 (the paper's quad), 6 (the test hexa)")
    ap.add_argument("--json", default=None, help="also write the measurements to this JSON file")
    args = ap.parse_args(argv)
    if not 2 <= args.ticks <= 20000:
        print(f"--ticks={args.ticks} must be in [2, 20000]", file=sys.stderr)
        return 2
    scalars = [s for s in args.scalars.split(",") if s]
    names = [c for c in args.controllers.split(",") if c]
    bad = [s for s in scalars if s not in ("float", "double")] + [c for c in names if c not in CONTROLLERS]
    if bad:
        print(f"unknown scalar/controller {bad[0]!r}; valid: float, double; {', '.join(CONTROLLERS)}", file=sys.stderr)
        return 2
    rotor_list = [r for r in args.rotors.split(",") if r]
    if not rotor_list or any(r not in {str(n) for n in ROTOR_COUNTS} for r in rotor_list):
        print(f"--rotors={args.rotors!r}: valid: comma-separated {', '.join(map(str, ROTOR_COUNTS))}", file=sys.stderr)
        return 2
    rotor_counts = [int(r) for r in rotor_list]
    try:
        tl = tools()
        eigen_include()
    except ToolMissing as err:
        print(f"embedded: {err}", file=sys.stderr)
        return 2
    root = Path(args.out)
    gen = root / "gen"
    trial, params = generate(gen, args.ticks, root / f"trial-{args.ticks}.npz")
    baselines = {sc: sizes(build("none", sc, gen, root / f"none-{sc}", tl), tl) for sc in scalars}
    rows = [measure(n, sc, gen, root, trial, params, tl, baselines[sc], nr)
            for nr in rotor_counts for sc in scalars for n in names]
    print(format_report(rows, baselines))
    if args.json:
        Path(args.json).write_text(json.dumps({"baselines": baselines, "rows": rows}, indent=1) + "\n")
    return 0 if all(r["agrees"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
