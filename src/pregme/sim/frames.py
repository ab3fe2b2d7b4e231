"""The one place where MuJoCo's z-up frames meet the controller's NED/FRD frames.

MuJoCo world: x forward, y left, z up. MuJoCo body frame of the base: x forward, y left,
z up (FLU). Controller world: NED with north = MuJoCo x; body: FRD. Both pairs differ by
the same proper rotation ``C = diag(1, -1, -1)`` (a half turn about x), so

* vectors:      ``v_ned = C v_mj``         (positions, velocities, forces, angular rates)
* rotations:    ``R_ned = C R_mj C``
* quaternions:  ``(w, x, y, z)_ned = (w, x, -y, -z)_mj`` (scalar-first, Hamilton)

``C`` is its own inverse, so every function here is its own inverse too.
"""

from __future__ import annotations

import numpy as np

_FLIP = np.array([1.0, -1.0, -1.0])
_QFLIP = np.array([1.0, 1.0, -1.0, -1.0])


def vec_mj_to_ned(v: np.ndarray) -> np.ndarray:
    """Vector(s) in MuJoCo's z-up world (or FLU body) to NED (or FRD); shape (..., 3)."""
    return np.asarray(v, dtype=float) * _FLIP


vec_ned_to_mj = vec_mj_to_ned


def quat_mj_to_ned(q: np.ndarray) -> np.ndarray:
    """Attitude quaternion (w, x, y, z) of a FLU body in the z-up world to FRD-in-NED; shape (..., 4)."""
    return np.asarray(q, dtype=float) * _QFLIP


quat_ned_to_mj = quat_mj_to_ned


def rot_mj_to_ned(R: np.ndarray) -> np.ndarray:
    """Rotation matrix (body to world) from the MuJoCo frames to NED/FRD; shape (..., 3, 3)."""
    R = np.asarray(R, dtype=float)
    return R * np.outer(_FLIP, _FLIP)


rot_ned_to_mj = rot_mj_to_ned
