"""pregme: PreGME prescribed-performance control of aerial manipulators, and a MuJoCo benchmark.

Conventions (stated once, used everywhere):

* Controller frames: world NED, body FRD, ``n = e3 = [0, 0, 1]``. MuJoCo's z-up world is
  converted at the simulator boundary only (:mod:`pregme.sim.frames`).
* Quaternions: Hamilton, scalar-first ``(w, x, y, z)``; ``q_WB`` rotates body vectors into
  the world frame.
* SI units everywhere.
"""

__version__ = "0.1.0"
