"""What the tests share: the real CLI in a subprocess, and parts the tests build."""
from __future__ import annotations

import os
import subprocess
import sys


def ocmg(*args, cwd=None, timeout: float = 900):
    """`python -m ocmg ARGS...` as a user runs it; output captured as text, the terminal 300 columns wide so that
    rich does not wrap the lines the tests read."""
    return subprocess.run([sys.executable, "-m", "ocmg", *map(str, args)], capture_output=True, text=True, cwd=cwd,
                          timeout=timeout, env=dict(os.environ, COLUMNS="300"))


def open_crate(size_mm=(1400.0, 1000.0, 680.0), wall_mm=20.0):
    """An open-topped crate: four walls and a floor as thin boxes (part frame, bottom at z = 0)."""
    import trimesh

    x, y, z = size_mm
    slabs = [((x, y, wall_mm), (0.0, 0.0, wall_mm / 2)),
             ((wall_mm, y, z), ((x - wall_mm) / 2, 0.0, z / 2)), ((wall_mm, y, z), (-(x - wall_mm) / 2, 0.0, z / 2)),
             ((x, wall_mm, z), (0.0, (y - wall_mm) / 2, z / 2)), ((x, wall_mm, z), (0.0, -(y - wall_mm) / 2, z / 2))]
    return trimesh.util.concatenate([trimesh.creation.box(extents=e, transform=trimesh.transformations.
                                                          translation_matrix(c)) for e, c in slabs])

