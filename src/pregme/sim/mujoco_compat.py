"""What differs between the MuJoCo releases pregme supports (3.3.1 to 4.x), in one place.

No other module reads MuJoCo's version; ``docs/mujoco.md`` lists every difference and why it is
handled the way it is. In short:

* **The version number.** ``mujoco.mj_version()`` and ``mjVERSION_HEADER`` (what ``pregme._sim``
  was compiled against) count differently before and after 3.5.0: the digits run together
  before (3.3.1 -> 331), ``major * 1_000_000 + minor * 1000 + patch`` from 3.5.0 on (4.2.0 ->
  4_002_000). :func:`version_tuple` reads both.
* **The Python package.** From 4.0 the ``mujoco`` wheel is split into ``mujoco``, ``mujoco-core``
  (the library and headers, still installed in ``site-packages/mujoco``) and ``mujoco-studio``;
  the build of ``pregme._sim`` finds them in the same place either way (``CMakeLists.txt``).
* **The oldest release.** 3.3.0's ``mj_jacDot`` lacks the term for the motion of the reference
  point (fixed in 3.3.1, MuJoCo's changelog), which makes the recorded end-effector
  acceleration wrong; hence ``mujoco>=3.3.1`` in ``pyproject.toml`` and :data:`OLDEST`.
* **Warnings.** 4.x dropped ``mjWARN_VGEOMFULL`` (a visualisation buffer); pregme reads warnings
  by name (``Plant.warnings``, the runner's ``mjWARN_BAD*``), never by index, so nothing changes.
"""

from __future__ import annotations

import mujoco

#: The oldest supported release and the first unsupported one (``pyproject.toml``'s pin).
OLDEST = (3, 3, 1)
FIRST_UNSUPPORTED = (5, 0, 0)


def version_tuple(number: int) -> tuple[int, int, int]:
    """``(major, minor, patch)`` of a MuJoCo version number (``mj_version()``, ``mjVERSION_HEADER``)."""
    number = int(number)
    if number >= 1_000_000:  # 3.5.0 and later: 4.2.0 -> 4_002_000
        return number // 1_000_000, number // 1000 % 1000, number % 1000
    return number // 100, number // 10 % 10, number % 10  # before 3.5.0: 3.3.1 -> 331


def version_text(number: int) -> str:
    """A MuJoCo version number as people write it, ``"4.2.0"``."""
    return ".".join(map(str, version_tuple(number)))


#: The loaded MuJoCo's version.
LOADED = version_tuple(mujoco.mj_version())
