"""Three views of a vehicle (``pregme vehicle``): from above, behind and the right; base frame FLU, m.

Drawn from plain geometry (the boxes' corners, the arm's capsules, the rotor discs' centres), so
this module knows nothing of MuJoCo; :func:`pregme.sim.vehicle_summary.summarize` supplies it.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from pregme.plotting.figures import _new, save

# (title, horizontal axis, vertical axis): indices into FLU (x forward, y left, z up)
_VIEWS = (("top (x forward, y left)", 1, 0), ("from behind (y left, z up)", 1, 2),
          ("from the right (x forward, z up)", 0, 2))
_EDGES = [(a, b) for a, b in itertools.combinations(range(8), 2) if bin(a ^ b).count("1") == 1]  # of a box


def three_views(geometry: dict, title: str, path: str | Path) -> Path:
    """Draw ``geometry`` (boxes (8, 3) corner arrays, capsules (a, b, radius), the closest-approach
    capsules, rotor disc centres, the propeller radius, spins) in three views and save a PNG."""
    fig = _new((12.0, 4.4))
    axes = fig.subplots(1, 3)
    r = geometry["propeller_radius_m"]
    for ax, (name, h, v) in zip(axes, _VIEWS):
        sign_h = -1.0 if h == 1 else 1.0  # y left drawn to the left (top and front views)
        for corners in geometry["boxes"]:
            for a, b in _EDGES:
                ax.plot(sign_h * corners[[a, b], h], corners[[a, b], v], color="0.35", lw=0.8)
        for key, colour, lw_scale, label in (("capsules", "tab:blue", 1.0, "arm at rest"),
                                             ("capsules_closest", "tab:red", 0.6, "closest approach to a rotor")):
            for i, (a, b, rad) in enumerate(geometry.get(key, [])):
                ax.plot(sign_h * np.array([a[h], b[h]]), [a[v], b[v]], color=colour, solid_capstyle="round",
                        lw=max(1.0, lw_scale * rad * 150), alpha=0.8, label=label if i == 0 else None)
        for k, (c, spin) in enumerate(zip(geometry["discs"], geometry["spin"])):
            colour = "tab:orange" if spin > 0 else "tab:green"
            if v == 2:  # seen edge-on
                ax.plot(sign_h * np.array([c[h] - r, c[h] + r]), [c[v], c[v]], color=colour, lw=2.5)
            else:
                ax.add_patch(_circle((sign_h * c[h], c[v]), r, colour))
                ax.annotate(str(k + 1), (sign_h * c[h], c[v]), ha="center", va="center", fontsize=9)
        ax.set_title(name, fontsize=10)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel("m")
    if geometry.get("capsules"):  # a vehicle without an arm has nothing to label
        axes[0].legend(loc="lower left", fontsize=8)
    fig.suptitle(f"{title}: rotors 1.. in the controllers' order (orange CCW, green CW)", fontsize=11)
    return save(fig, path)


def _circle(centre, radius, colour):
    from matplotlib.patches import Circle

    return Circle(centre, radius, facecolor=colour, alpha=0.25, edgecolor=colour)
