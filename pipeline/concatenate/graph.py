"""The link graph of one mask's segments and the chains read off it (reference 5.3, and our assignment)."""
from __future__ import annotations

import networkx as nx
from networkx.algorithms.tree.branchings import minimal_branching
import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from .config import ConcatConfig


def link_costs(segments: np.ndarray, config: ConcatConfig = ConcatConfig()
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Directed links (src j (E,), dst k (E,), cost (E,)) from the end of segment j to the start of segment k
    (reference 5.3).

    segments (m, lam, 6). cost = |last pose of j - first pose of k|^2 + w^2 |direction_j - start direction_k|^2,
    kept for the `knn` nearest starts of each end when below `max_edge_cost` and j != k. The directions are per
    config.cost: both segments' chords over lam - 1 ("chord"), j's last step and k's first ("paper"), or both first
    steps ("official").
    """
    m = len(segments)
    w = config.direction_weight
    if config.cost == "chord":
        start_dir = end_dir = (segments[:, -1, :3] - segments[:, 0, :3]) / (segments.shape[1] - 1)
    else:
        start_dir = segments[:, 1, :3] - segments[:, 0, :3]
        end_dir = segments[:, -1, :3] - segments[:, -2, :3] if config.cost == "paper" else start_dir
    start_feat = np.concatenate([segments[:, 0], w * start_dir], axis=1)
    end_feat = np.concatenate([segments[:, -1], w * end_dir], axis=1)
    k = min(m, config.knn)
    dist, idx = cKDTree(start_feat).query(end_feat, k=k)
    cost = np.asarray(dist).reshape(m, k) ** 2
    idx = np.asarray(idx).reshape(m, k)
    src = np.repeat(np.arange(m), k)
    ok = (idx.ravel() != src) & (cost.ravel() < config.max_edge_cost)
    return src[ok], idx.ravel()[ok], cost.ravel()[ok]


def chain_segments(segments: np.ndarray, config: ConcatConfig = ConcatConfig(), strong_cost: float | None = None
                   ) -> tuple[list[list[int]], list[list[int]]]:
    """Order one mask's segments into chains: (kept chains, discarded pieces), lists of segment indices.

    segments (m, lam, 6). The links (assignment or branching, per config.chaining) cut the segments into chains,
    longest first (most segments). The first is the mask's path; the others are spliced into it where the link
    graph allows (`splice_leftovers`), and what fits nowhere becomes its own path when it has at least
    `min_leftover_segments` segments, else it is discarded (all of them when that is None, as the official code
    does); with the assignment, only the segments held together by strong links (cost under strong_cost, default
    config.strong_link_floor; see assignment_chains) count towards that minimum.
    """
    m = len(segments)
    if m == 0:
        return [], []
    src, dst, cost = link_costs(segments, config)
    strong = np.inf
    if config.chaining == "assignment":
        strong = min(config.strong_link_floor if strong_cost is None else strong_cost, config.max_edge_cost)
        pieces = assignment_chains(m, src, dst, cost, strong, config.max_edge_cost)
    else:
        pieces = branching_chains(m, src, dst, cost, config.branching)
    kept, rest = pieces[:1], pieces[1:]
    minimum = config.min_leftover_segments
    if minimum is None:  # official: one chain per mask
        return kept, [sorted(c) for c in rest]
    links = dict(zip(zip(src.tolist(), dst.tolist()), cost.tolist()))
    if config.splice_leftovers:
        rest = _splice_pieces(kept, rest, links)
    # a leftover path needs `minimum` segments held together by strong links: stray segments of one mask that
    # only weak links join (spurious predictions) are no path
    support = [1 + sum(links.get((a, b), np.inf) < strong for a, b in zip(c[:-1], c[1:])) for c in rest]
    kept += [c for c, n in zip(rest, support) if n >= minimum]
    return kept, [sorted(c) for c, n in zip(rest, support) if n < minimum]


def assignment_chains(n_nodes: int, src: np.ndarray, dst: np.ndarray, cost: np.ndarray, strong_cost: float,
                      max_cost: float) -> list[list[int]]:
    """Chains (longest first, lists of node indices) from one-to-one assignments of segment ends to starts.

    First the links cheaper than strong_cost are assigned (each segment at most one successor and one
    predecessor, least total cost plus strong_cost per end left unlinked), which orders the segments where the
    evidence is clear; then the chains so formed are joined end to start the same way by the links under
    max_cost. Two rounds, because in one round with an unlinked end costing max_cost a mediocre link (e.g. a raster
    pass's end to a point in the middle of the previous pass) is worth reordering good links for.
    """
    first = _assign(n_nodes, src, dst, cost, strong_cost)
    piece_of = np.empty(n_nodes, int)
    for i, chain in enumerate(first):
        piece_of[chain] = i
    last = np.array([c[-1] for c in first])
    head = np.array([c[0] for c in first])
    joinable = (last[piece_of[src]] == src) & (head[piece_of[dst]] == dst) & (piece_of[src] != piece_of[dst])
    joined = _assign(len(first), piece_of[src[joinable]], piece_of[dst[joinable]], cost[joinable], max_cost)
    chains = [[node for piece in chain for node in first[piece]] for chain in joined]
    chains.sort(key=len, reverse=True)
    return chains


def _assign(n_nodes: int, src: np.ndarray, dst: np.ndarray, cost: np.ndarray, unmatched_cost: float
            ) -> list[list[int]]:
    """Chains from linear_sum_assignment of ends to starts on the dense (n, n) cost, non-links and links at or above
    unmatched_cost left unmade.

    The assignment closes cycles a path only passes through: a path that comes back to where it was before (a
    loop around a frame, then a second loop) has two ends wanting one start, and closing the loop is cheaper than
    leaving an end free. So links out of or into a cycle are taken first, cheapest first, where they connect it to
    another cycle or to a free chain end or start (the cycle is cut next to that link); a cycle with no such link is
    cut at its dearest link.
    """
    dense = np.full((n_nodes, n_nodes), float(unmatched_cost))
    np.minimum.at(dense, (src, dst), cost)
    rows, cols = linear_sum_assignment(dense)
    linked = dense[rows, cols] < unmatched_cost
    succ = np.full(n_nodes, -1)
    succ[rows[linked]] = cols[linked]
    pred = np.full(n_nodes, -1)
    pred[succ[succ >= 0]] = np.flatnonzero(succ >= 0)
    cycle = _cycle_ids(succ)
    if (cycle >= 0).any():
        _open_cycles(succ, pred, cycle, src, dst, cost, unmatched_cost)
    seen = np.zeros(n_nodes, bool)
    chains = []

    def walk(start):
        chain, node = [], start
        while node >= 0 and not seen[node]:
            seen[node] = True
            chain.append(int(node))
            node = succ[node]
        return chain

    for start in np.flatnonzero(pred < 0):
        chains.append(walk(start))
    for node in range(n_nodes):  # what is left lies on cycles nothing connects
        if not seen[node]:
            ring = [node]
            while succ[ring[-1]] != node:
                ring.append(int(succ[ring[-1]]))
            cut = int(np.argmax(dense[ring, np.roll(ring, -1)]))  # drop the link ring[cut] -> ring[cut + 1]
            chains.append(walk(ring[(cut + 1) % len(ring)]))
    return chains


def _open_cycles(succ, pred, cycle, src, dst, cost, max_cost) -> None:
    """Connect the cycles of succ/pred (cycle: (n,) id, -1 off cycles) in place through links w -> v (cheapest
    first) where w is a free end or on a closed cycle (cut after w) and v a free start or on another closed cycle
    (cut before v), never closing a new cycle."""
    closed = np.ones(int(cycle.max()) + 1, bool)
    touch = ((cycle[src] >= 0) | (cycle[dst] >= 0)) & (cycle[src] != cycle[dst]) & (cost < max_cost)
    for e in np.flatnonzero(touch)[np.argsort(cost[touch], kind="stable")]:
        w, v = int(src[e]), int(dst[e])
        w_cut = cycle[w] >= 0 and closed[cycle[w]]
        v_cut = cycle[v] >= 0 and closed[cycle[v]]
        if not (w_cut or succ[w] < 0) or not (v_cut or pred[v] < 0):
            continue
        if not (w_cut or v_cut) and _head(pred, w) == v:
            continue  # would close a chain on itself
        if w_cut:
            pred[succ[w]], succ[w] = -1, -1
            closed[cycle[w]] = False
        if v_cut:
            succ[pred[v]], pred[v] = -1, -1
            closed[cycle[v]] = False
        if _head(pred, w) == v:
            continue  # v's cycle was w's: cut open, not relinked
        succ[w], pred[v] = v, w


def _head(pred: np.ndarray, node: int) -> int:
    """The first node of node's chain (pred walk; pred must have no cycle through node)."""
    seen = 0
    while pred[node] >= 0 and seen <= len(pred):
        node, seen = int(pred[node]), seen + 1
    return node


def _cycle_ids(succ: np.ndarray) -> np.ndarray:
    """(n,) int: for each node on a cycle of the successor map succ (-1: no successor) its cycle's id 0.., else -1."""
    n = len(succ)
    ids = np.full(n, -1)
    state = np.zeros(n, int)  # 0 new, 1 on the current walk, 2 done
    n_cycles = 0
    for start in range(n):
        walk, node = [], start
        while node >= 0 and state[node] == 0:
            state[node] = 1
            walk.append(node)
            node = succ[node]
        if node >= 0 and state[node] == 1:  # the walk closed a cycle at node
            ids[walk[walk.index(node):]] = n_cycles
            n_cycles += 1
        state[walk] = 2
    return ids


def branching_chains(n_nodes: int, src: np.ndarray, dst: np.ndarray, cost: np.ndarray,
                     method: str = "fast") -> list[list[int]]:
    """Chains (longest first) of the reference's minimum branching (5.3): its forest cut into root-to-leaf chains
    with the most segments, repeatedly. method "fast": minimal_branching_edges; "networkx": the library's."""
    forest = nx.DiGraph()
    forest.add_nodes_from(range(n_nodes))
    if method == "networkx":
        graph = nx.DiGraph()
        graph.add_nodes_from(range(n_nodes))
        graph.add_weighted_edges_from(zip(src.tolist(), dst.tolist(), cost.tolist()))
        forest.add_edges_from(minimal_branching(graph).edges())
    else:
        chosen = minimal_branching_edges(n_nodes, src, dst, cost)
        forest.add_edges_from(zip(src[chosen].tolist(), dst[chosen].tolist()))
    pieces = []
    while forest.number_of_nodes():
        chain = nx.dag_longest_path(forest, weight=None)
        pieces.append(chain)
        forest.remove_nodes_from(chain)
    return pieces


def _splice_pieces(kept: list[list[int]], pieces: list[list[int]], links: dict) -> list[list[int]]:
    """Insert pieces into kept chains (in place) wherever both joints are links of the graph; returns the pieces that
    fit nowhere.

    The minimum branching lets a segment feed two successors, e.g. at a raster U-turn, where the next line's start
    can be cheaper to reach than the true successor; the longest chain then skips the detour and the detour is left
    over. Where the chain has u -> v with links u -> piece start and piece end -> v (or the piece fits before the
    chain's start or after its end), the piece goes there, at the least added cost.
    """
    left = list(pieces)
    changed = True
    while changed and left:
        changed = False
        for piece in list(left):
            a, b = piece[0], piece[-1]
            best = None  # (added cost, chain index, insert position)
            for ci, chain in enumerate(kept):
                if (b, chain[0]) in links:
                    best = min(best or (np.inf,), (links[b, chain[0]], ci, 0))
                if (chain[-1], a) in links:
                    best = min(best or (np.inf,), (links[chain[-1], a], ci, len(chain)))
                for i in range(len(chain) - 1):
                    u, v = chain[i], chain[i + 1]
                    if (u, a) in links and (b, v) in links:
                        added = links[u, a] + links[b, v] - links.get((u, v), 0.0)
                        best = min(best or (np.inf,), (added, ci, i + 1))
            if best is not None:
                _, ci, at = best
                kept[ci][at:at] = piece
                left.remove(piece)
                changed = True
    return left


def minimal_branching_edges(n_nodes: int, src: np.ndarray, dst: np.ndarray, cost: np.ndarray) -> np.ndarray:
    """(E,) bool: the edges of the branching that networkx's `minimal_branching` returns, computed fast.

    Same objective as networkx 3.x: weights become w' = 2 max(w) - min(w) + 1 - w (all positive) and the
    branching of largest total w' is taken, so it has as many edges as it can, then low cost. Solved with
    Chu-Liu/Edmonds: a virtual root with a zero-cost edge into every node; every node takes its cheapest
    in-edge; all cycles among those are contracted at once (costs into a cycle reduced by the in-edge they
    would replace) until none is left, then expanded. networkx's pure-Python version takes ~80 ms on a
    60-segment mask and ~37 s on 1266 segments; this takes about a millisecond (tests check both agree).
    """
    src, dst, cost = (np.asarray(x) for x in (src, dst, cost))
    n_edges = len(src)
    if n_edges == 0:
        return np.zeros(0, bool)
    root = n_nodes
    s = np.concatenate([src, np.full(n_nodes, root)]).astype(int)
    d = np.concatenate([dst, np.arange(n_nodes)]).astype(int)
    c = np.concatenate([cost - (2 * cost.max() - cost.min() + 1.0), np.zeros(n_nodes)])
    levels = []
    n = n_nodes + 1
    while True:
        order = np.lexsort((c, d))
        d_sorted = d[order]
        first = np.concatenate([[True], d_sorted[1:] != d_sorted[:-1]])
        best = np.full(n, -1)
        best[d_sorted[first]] = order[first]
        best_edge = np.maximum(best, 0)
        parent = np.where(best >= 0, s[best_edge], np.arange(n))  # the root (last node) points to itself
        label, in_cycle = _contract_cycles(parent)
        in_cycle[n - 1] = False
        if not in_cycle.any():
            chosen = best[best >= 0]
            break
        keep = label[s] != label[d]
        levels.append((d, best, in_cycle, keep))
        c = np.where(in_cycle[d], c - c[best_edge[d]], c)[keep]
        s, d, n = label[s][keep], label[d][keep], int(label.max()) + 1
    for d, best, in_cycle, keep in reversed(levels):
        chosen = np.flatnonzero(keep)[chosen]
        entered = np.zeros(len(in_cycle), bool)
        entered[d[chosen]] = True
        chosen = np.concatenate([chosen, best[in_cycle & ~entered]])
    mask = np.zeros(n_edges + n_nodes, bool)
    mask[chosen] = True
    return mask[:n_edges]


def _contract_cycles(parent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For a graph where node i points to parent[i]: (label (n,) contiguous, one per cycle and per node not on
    a cycle; on_cycle (n,) bool). Pointer doubling: after >= n steps every walk sits on a cycle, and the
    running minimum along the walk names the cycle."""
    n = len(parent)
    jump, smallest, steps = parent.copy(), np.arange(n), 1
    while steps < n:
        smallest = np.minimum(smallest, smallest[jump])
        jump = jump[jump]
        steps *= 2
    on_cycle = np.zeros(n, bool)
    on_cycle[jump] = True
    _, label = np.unique(np.where(on_cycle, smallest, np.arange(n)), return_inverse=True)
    return label.reshape(-1), on_cycle


