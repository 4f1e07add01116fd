"""Pieces of passes -> ordered paths: serpentine within a region, a traveling-salesman order over the pieces
(networkx's greedy approximation on nozzle distances, each piece then run in the direction that shortens the air
moves), and neighbouring pieces joined into one path where the gun can stay on across the gap."""
from __future__ import annotations

import networkx as nx
import numpy as np
from scipy.spatial import cKDTree

Piece = tuple[np.ndarray, np.ndarray]  # positions (k, 3), approach (k, 3)


def serpentine(lines: list[list[Piece]]) -> list[Piece]:
    """A region's pass lines (segments along +u each) -> its pieces in boustrophedon order (every other line
    reversed), so that the end of one line lies next to the start of the next."""
    out = []
    for k, segments in enumerate(lines):
        if k % 2:
            segments = [(p[::-1], a[::-1]) for p, a in reversed(segments)]
        out.extend(segments)
    return out


def _ends(pieces: list[Piece], standoff_mm: float) -> np.ndarray:
    """(n, 2, 3) nozzle positions at the start and the end of every piece."""
    return np.stack([np.stack([p[0] - standoff_mm * a[0], p[-1] - standoff_mm * a[-1]]) for p, a in pieces])


def _nearest_neighbour(pieces: list[Piece], standoff_mm: float) -> list[Piece]:
    """Pieces chained greedily: from the end of the last one to the nearest free end of any other (a k-d tree over
    all ends), entered there; for more pieces than a complete graph can hold."""
    ends = _ends(pieces, standoff_mm).reshape(-1, 3)  # row 2 i + e: end e of piece i
    tree = cKDTree(ends)
    free = np.ones(len(pieces), bool)
    out, here, free[0] = [pieces[0]], ends[1], False
    while free.any():
        k = 8
        while True:
            _, idx = tree.query(here, k=min(k, len(ends)))
            hit = [j for j in np.atleast_1d(idx) if free[j // 2]]
            if hit or k >= len(ends):
                break
            k *= 4
        j = hit[0] if hit else 2 * int(np.flatnonzero(free)[0])
        i, e = divmod(int(j), 2)
        free[i] = False
        p, a = pieces[i]
        out.append((p, a) if e == 0 else (p[::-1], a[::-1]))
        here = ends[2 * i + 1 - e]
    return out


def tour(pieces: list[Piece], standoff_mm: float, max_graph: int = 150) -> list[Piece]:
    """Pieces in a short visiting order, each possibly reversed.

    Order: networkx greedy TSP over the complete graph of pieces weighted by the nearest nozzle distance between
    their ends (beyond max_graph pieces: nearest-neighbour chaining). Direction: for that order, a two-state dynamic
    programme picks each piece's direction so that the air moves (end of one to start of the next) are shortest."""
    n = len(pieces)
    if n <= 2:
        return list(pieces)
    if n > max_graph:
        return _nearest_neighbour(pieces, standoff_mm)
    ends = _ends(pieces, standoff_mm)
    # d[i, j, a, b]: from end a of piece i to end b of piece j
    d = np.linalg.norm(ends[:, None, :, None, :] - ends[None, :, None, :, :], axis=-1)
    near = d.min(axis=(2, 3))
    graph = nx.Graph()
    graph.add_weighted_edges_from((i, j, float(near[i, j])) for i in range(n) for j in range(i + 1, n))
    cycle = nx.approximation.greedy_tsp(graph, source=0)[:-1]
    # open the cycle at its longest edge: a tour, not a round trip
    gaps = [near[cycle[k], cycle[(k + 1) % n]] for k in range(n)]
    cut = int(np.argmax(gaps)) + 1
    order = cycle[cut:] + cycle[:cut]
    # state s of piece k: 0 run forward (exit at end 1), 1 reversed (exit at end 0)
    cost = np.zeros(2)
    back = []
    for prev, cur in zip(order[:-1], order[1:]):
        step = np.array([[d[prev, cur, 1 - sp, sc] for sc in (0, 1)] for sp in (0, 1)])  # [s_prev, s_cur]
        total = cost[:, None] + step
        back.append(total.argmin(axis=0))
        cost = total.min(axis=0)
    states = [int(cost.argmin())]
    for b in reversed(back):
        states.append(int(b[states[-1]]))
    states.reverse()
    return [(pieces[i][0][::-1], pieces[i][1][::-1]) if s else pieces[i] for i, s in zip(order, states)]


def join(pieces: list[Piece], max_gap_mm: float, max_turn_deg: float, spacing_mm: float) -> list[Piece]:
    """Consecutive pieces merged into one path when the next starts within max_gap_mm of where the last ended and
    the spray direction turns by at most max_turn_deg there; the gap is bridged by poses every ~spacing_mm."""
    out: list[list[np.ndarray]] = []
    cos_turn = np.cos(np.radians(max_turn_deg))
    for p, a in pieces:
        if out:
            lp, la = out[-1][0][-1], out[-1][1][-1]
            gap = np.linalg.norm(p[0] - lp)
            if gap <= max_gap_mm and la @ a[0] >= cos_turn:
                k = max(0, int(gap // spacing_mm))
                w = (np.arange(1, k + 1) / (k + 1))[:, None]
                bridge_a = (1 - w) * la + w * a[0]
                bridge_a /= np.linalg.norm(bridge_a, axis=1, keepdims=True)
                out[-1][0] = np.concatenate([out[-1][0], (1 - w) * lp + w * p[0], p])
                out[-1][1] = np.concatenate([out[-1][1], bridge_a, a])
                continue
        out.append([p, a])
    return [(p, a) for p, a in out]
