"""The Cortex-M7 firmware (embedded/): built for QEMU's mps2-an500, run, compared with the host.

Needs Debian's gcc-arm-none-eabi, libnewlib-arm-none-eabi and qemu-system-arm (.ci/run installs
them); skips, saying which is missing, only where they cannot be had.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


def _firmware():
    spec = importlib.util.spec_from_file_location("pregme_firmware", REPO / "embedded" / "firmware.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["pregme_firmware"] = mod
    spec.loader.exec_module(mod)
    return mod


fw = _firmware()


@pytest.fixture(scope="module")
def toolchain():
    try:
        tl = fw.tools()
        fw.eigen_include()
    except fw.ToolMissing as err:
        pytest.skip(f"embedded toolchain unavailable: {err}")
    return tl


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """The recorded trial and the generated sources (no toolchain needed)."""
    root = tmp_path_factory.mktemp("embedded")
    trial, params = fw.generate(root / "gen", 500)
    return root, trial, params


def test_heap_references_fail_the_link(toolchain, tmp_path):
    ok = fw.link_probe("int main() { volatile int x = 3; return x - 3; }\n", tmp_path / "ok", toolchain)
    assert ok.returncode == 0, ok.stderr
    m = fw.link_probe("#include <cstdlib>\nint main() { void* volatile p = std::malloc(8); return p == nullptr; }\n",
                      tmp_path / "malloc", toolchain)
    assert m.returncode != 0 and "malloc" in m.stderr
    n = fw.link_probe("int main() { int* volatile p = new int(3); return *p - 3; }\n", tmp_path / "new", toolchain)
    assert n.returncode != 0 and "_Znwj" in n.stderr


def test_recorded_trial_is_a_closed_loop_flight(generated):
    _, trial, _ = generated
    assert len(trial) == 500
    np.testing.assert_allclose(trial.dt, 0.004, rtol=1e-6)
    pos_ticks = np.count_nonzero(trial.flags & fw.POSITION_TICK)
    assert 180 <= pos_ticks <= 220  # the 100 Hz motion capture over 2 s
    assert np.count_nonzero(trial.flags & fw.NEW_MANOEUVRE) == 1  # the setpoint step, 0.5 s in
    np.testing.assert_allclose(trial.pd[-1] - trial.pd[0], [0.8, -0.8, 0.8], atol=1e-6)
    assert np.ptp(trial.w[:, 0]) > 0.05  # the vehicle manoeuvres (body rates vary)
    np.testing.assert_allclose(np.linalg.norm(trial.q, axis=1), 1.0, atol=1e-6)


_BASELINES: dict = {}


def _baseline(root, scalar, toolchain):
    """The harness alone (sizes), built once per scalar."""
    if scalar not in _BASELINES:
        elf = fw.build("none", scalar, root / "gen", root / f"none-{scalar}", toolchain)
        _BASELINES[scalar] = fw.sizes(elf, toolchain)
    return _BASELINES[scalar]


@pytest.mark.parametrize("name,scalar,rotors", [("pregme", "float", 4), ("px4", "float", 4), ("indi", "float", 4),
                                                ("pregme", "double", 4), ("pregme", "float", 6)])
def test_firmware_matches_host_double_core(generated, toolchain, name, scalar, rotors):
    root, trial, params = generated
    base = _baseline(root, scalar, toolchain)
    row = fw.measure(name, scalar, root / "gen", root, trial, params, toolchain, base, rotors)
    assert row["rotors"] == rotors and sum(n for _, n in fw.outputs(name, rotors)) + (name == "pregme") == \
        np.asarray(fw.host_outputs(name, trial, params[rotors][name])).shape[1]
    print(fw.format_report([row], {scalar: base}))
    assert row["updates"] == len(trial) - 1
    for label, res in row["agreement"].items():
        if "worst_ratio" in res:
            assert res["worst_ratio"] <= 1.0, (label, res)
    assert row["agreement"].get("status flags", {}).get("mismatched_ticks", 0) == 0
    # It fits a Pixhawk 4 (2 MB flash, 512 KB RAM) with a wide margin, and the counter counts.
    assert row["sizes"]["flash"] < 256 * 1024 and row["sizes"]["ram"] < 64 * 1024
    assert 0 < row["stack_painted_bytes"] < 16 * 1024
    assert 0 < row["stack_static"]["step_chain_bytes"] < 16 * 1024
    assert row["instructions_per_counter_tick"] == pytest.approx(40.0, rel=0.01)  # 25 MHz SysTick, 1 ns/instr
    assert 300 < row["instructions_mean"] < 100000


def test_comparison_catches_a_swapped_axis(generated):
    """The tolerance is tight enough to see a defect: torque x and y exchanged on the host side."""
    _, trial, params = generated
    host = fw.host_outputs("pregme", trial, params[4]["pregme"])
    wrong = host.copy()
    wrong[:, [5, 6]] = wrong[:, [6, 5]]
    res = fw.compare("pregme", "float", wrong, host)
    assert res["torque[3] N·m"]["worst_ratio"] > 1.0
    assert fw.compare("pregme", "float", host, host)["torque[3] N·m"]["worst_ratio"] == 0.0


def test_script_rejects_bad_arguments(capsys):
    assert fw.main(["--ticks", "1"]) == 2
    assert fw.main(["--scalars", "half"]) == 2
    assert fw.main(["--controllers", "lqr"]) == 2
    assert "lqr" in capsys.readouterr().err
    assert fw.main(["--rotors", "5"]) == 2
    assert "--rotors='5'" in capsys.readouterr().err
