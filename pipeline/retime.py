"""The `retime` stage, kept under its old name: see ocmg.motion (route, timing, plan, checks)."""
from .motion import Trajectory, retime, verify

__all__ = ["Trajectory", "retime", "verify"]
