"""The motion stage: reached pieces -> a timed robot program.

route: approach, retract, run-in/run-out lines, air moves and the clearance test; timing: toppra on each move;
moves: the moves before timing; plan: the order of the pieces and the joined samples (retime); checks:
after-the-fact verification (verify).
"""
from .checks import verify
from .plan import retime
from .trajectory import Trajectory

__all__ = ["Trajectory", "retime", "verify"]
