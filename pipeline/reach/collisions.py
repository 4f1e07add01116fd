"""The robot body against the part at the states the programme chose (robot.body capsules)."""
from __future__ import annotations

import numpy as np

from ..robot.body import LINKS, body_hits, fill_steps
from ..robot.cell import CellConfig
from .result import Piece


ALL_CLEAR = -2    # `known` value: every state still valid at the sample has been checked and is clear


def _check_chosen(cell: CellConfig, mesh, cands, valid, states, to_part, known, p: int):
    """The body at the chosen state of presentation p's reachable samples not yet known clear: (samples (k,), link
    hits (k, L)); the clear ones are recorded in known."""
    idx = np.flatnonzero(valid[p].any(-1) & (known[p] != ALL_CLEAR) & (known[p] != states[p]))
    hits = body_hits(cell.robot, cell.flange_to_nozzle(), mesh, cands[p, idx, states[p, idx]].astype(np.float64),
                     to_part[p, idx]) if len(idx) else np.zeros((0, 1), bool)
    clear = ~hits.any(1)
    known[p, idx[clear]] = states[p, idx[clear]]
    return idx, hits


def drop_colliding_states(cell: CellConfig, mesh, cands, valid, states, to_part, hit_link, known) -> np.ndarray:
    """Check the robot body at the chosen state of every reachable sample; where it hits the part, test every valid
    state of that sample and drop those that hit too (valid is changed in place; hit_link gets the first link hit
    where no state is left). known (Pp, D): what earlier calls found clear (a state, ALL_CLEAR, or -1), updated in
    place, so that a rerun checks only the samples whose state changed. Returns (D,) bool: samples whose states
    changed under some presentation."""
    n_pres, n_dense = valid.shape[:2]
    affected = np.zeros(n_dense, bool)
    f2n = cell.flange_to_nozzle()
    for p in range(n_pres):
        idx, chosen_hits = _check_chosen(cell, mesh, cands, valid, states, to_part, known, p)
        bad = idx[chosen_hits.any(1)]
        if len(bad) == 0:
            continue
        affected[bad] = True
        known[p, bad] = ALL_CLEAR
        i, s = np.nonzero(valid[p, bad])
        hits = body_hits(cell.robot, f2n, mesh, cands[p, bad[i], s].astype(np.float64), to_part[p, bad[i]])
        valid[p, bad[i[hits.any(1)]], s[hits.any(1)]] = False
        gone = bad[~valid[p, bad].any(-1)]
        first = {}
        for k in np.flatnonzero(hits.any(1)):
            first.setdefault(int(bad[i[k]]), int(np.argmax(hits[k])))
        for g in gone:
            hit_link[p, g] = first.get(int(g), 0)
    return affected


def drop_colliding_samples(cell: CellConfig, mesh, cands, valid, states, to_part, hit_link, known) -> None:
    """The last check, with no rerun after it: a sample whose chosen state hits the part becomes unreachable from
    that presentation (all its states dropped, hit_link set), so that no unchecked posture goes into a piece."""
    for p in range(valid.shape[0]):
        idx, hits = _check_chosen(cell, mesh, cands, valid, states, to_part, known, p)
        bad = hits.any(1)
        valid[p, idx[bad]] = False
        hit_link[p, idx[bad]] = np.argmax(hits[bad], axis=1)


def split_at_swing_hits(cell: CellConfig, mesh, pieces: list[Piece], part_to_base: np.ndarray):
    """Pieces cut where the robot, turning fast between two neighbouring samples (more than body.CHECK_STEP_DEG in
    some joint, e.g. the wrist near its singularity), would hit the part at the postures body.fill_steps puts
    between them: both samples are clear, the swing between them is not. Returns (pieces, cuts), cuts: (piece,
    sample index k in it, link name) for each interval k -> k + 1 left out."""
    base_to_part = np.linalg.inv(part_to_base)
    q_all, to_part, owner = [], [], []
    for n, pc in enumerate(pieces):
        q, track, at = fill_steps(pc.joints_deg, pc.track_mm)
        inserted = np.setdiff1d(np.arange(len(q)), at)
        if len(inserted):
            q_all.append(q[inserted])
            to_part.append(cell.along_track(base_to_part[pc.presentation], track[inserted]))
            # the interval each inserted posture lies in
            owner.append(np.stack([np.full(len(inserted), n), np.searchsorted(at, inserted) - 1], axis=1))
    if not q_all:
        return pieces, []
    hits = body_hits(cell.robot, cell.flange_to_nozzle(), mesh, np.concatenate(q_all), np.concatenate(to_part))
    owner = np.concatenate(owner)
    bad = {}
    for (n, k), h in zip(owner[hits.any(1)], hits[hits.any(1)]):
        bad.setdefault(int(n), {}).setdefault(int(k), LINKS[int(np.argmax(h))])
    out, cuts = [], []
    for n, pc in enumerate(pieces):
        if n not in bad:
            out.append(pc)
            continue
        start = 0
        for k in sorted(bad[n]):
            cuts.append((pc, k, bad[n][k]))
            if k + 1 > start:
                out.append(Piece(pc.path, pc.presentation, pc.dense[start:k + 1], pc.joints_deg[start:k + 1],
                                 pc.track_mm[start:k + 1], pc.roll_deg[start:k + 1]))
            start = k + 1
        out.append(Piece(pc.path, pc.presentation, pc.dense[start:], pc.joints_deg[start:], pc.track_mm[start:],
                         pc.roll_deg[start:]))
    return out, cuts
