"""What the integration tests share: the real CLI in a subprocess."""
from __future__ import annotations

import os
import subprocess
import sys


def ocmg(*args, cwd=None, timeout: float = 900):
    """`python -m ocmg ARGS...` as a user runs it; output captured as text, the terminal 300 columns wide so that
    rich does not wrap the lines the tests read."""
    return subprocess.run([sys.executable, "-m", "ocmg", *map(str, args)], capture_output=True, text=True, cwd=cwd,
                          timeout=timeout, env=dict(os.environ, COLUMNS="300"))
