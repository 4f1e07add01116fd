"""The `reach` stage: spray poses in the part frame -> joint solutions of the cell's robot, split into pieces that
each run from one presentation of the part (turntable index or station).

Each path is first densified (every <= grid_mm and 5 deg, each pose kept as one sample), so that what the robot does
between far-apart poses (after RDP) is checked too. With placement "auto" the part's placement is chosen first
(robot.placement). Then for every sample, every presentation, every sampled gun roll about the spray axis and all 8
OPW branches, one vectorised IK search (robot.ik.candidates) gives the candidate joint vectors within limits and away
from the wrist singularity; with a linear track the robot base follows the gun along the rail (TrackConfig.follow).
Per path and presentation a dynamic programme over the (roll, branch) states picks the sequence with the least joint
motion (squared joint steps in seconds at full joint speed, plus a small preference for postures near home). With the
part mesh, the robot body (robot.body: gun, wrist, forearm, upper arm) is checked at the chosen states; states that
hit the part are dropped and the programme rerun. A second programme over the presentations then cuts each path into
pieces: it leaves as few samples unreached as any presentation allows, then uses as few cuts as it can. Pieces
overlap by overlap_mm at each cut so the paint blends. A piece is also cut where the robot would swing into the part
between two clear samples (robot.body.fill_steps). Only samples no presentation reaches are unreachable; each
unreachable pose is listed with the reason (IK, joint limit, wrist singularity, the robot link hitting the part, or,
for a part that stands on a turntable or fixture, a gun below the part's lowest point).

TCP frame: z = spray direction (the Paths approach vector, nozzle -> surface); x is transported along each path
with the least rotation from an initial "up" guess, then turned by the chosen roll.
"""
from .result import Piece, Reach
from .samples import reference_frames
from .pieces import MAX_STEP_DEG
from .solve import reach
from .extend import extend_reach, select_reach

__all__ = ["MAX_STEP_DEG", "Piece", "Reach", "extend_reach", "reach", "reference_frames", "select_reach"]
