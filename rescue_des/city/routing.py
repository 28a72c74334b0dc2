"""Shortest routes on the road graph with scipy's csgraph (integer-indexed, ~8× faster than networkx).

Each agent routes on its own belief: the caller passes the roads it believes blocked, and
those edges are left out for that query. Parallel roads between the same two nodes: the
shortest open one carries the route. The graph of a given blocked set can be kept
(``matrix``) and reused for many queries while the belief does not change.

Searches are bounded (``RouteTrees``): a route to a target a few hundred metres away does not
need the whole map searched. scipy's Dijkstra with a ``limit`` settles the nodes within it in
the order a search of the whole map does, equal route lengths included, so a bounded search
gives the same tree there and the same routes (checked on every reference run: digests
unchanged, and by ``tests/test_speedups.py`` on a grid of equal roads).

Many searches need not run at all: when the shortest route of the graph without blockades
avoids every road a belief knows blocked, it is a shortest route of that belief too (leaving
roads out cannot shorten a route), so ``RouteTrees`` answers with it. Among routes of equal
length it may pick another than a search of the belief would (on the reference runs it never
did); every answer is a shortest route on the belief.

On big maps a search toward a target whose distances on the open map are known (the refuges,
where civilians walk) is goal-directed (``RouteTrees._goal_search``): the same shortest routes,
found by settling the nodes off the way by less than the search's bound instead of every node
within a bound around the source. The same caveat on equal routes holds (on the reference runs
no route changed).

An answer found on one belief also serves others (``RouteTrees._known_answer``): a route for
every belief that blocks at least the same roads and none of its own, "out of reach" for every
belief that blocks at least the same, and "out of reach" beyond a closed pocket while every
road out of it stays blocked. The same caveat again; again no reference run's route changed.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra


@dataclass(frozen=True)
class RoadGraph:
    n_nodes: int
    head: np.ndarray
    tail: np.ndarray
    length: np.ndarray
    node_xy: np.ndarray | None = None  # (N, 2), for the straight-line bound of bounded searches
    _pairs: dict[tuple[int, int], list[int]] = field(default_factory=dict, repr=False, compare=False)
    _base: csr_matrix | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        order = np.argsort(self.length, kind="stable")
        for r in order:
            a, b = int(self.head[r]), int(self.tail[r])
            if a == b:
                continue
            self._pairs.setdefault((a, b), []).append(int(r))
            self._pairs.setdefault((b, a), []).append(int(r))
        base = self.matrix(None)
        base.sort_indices()
        # where each road's two entries sit in the matrix's data (for in-place masking)
        pos = {}
        for row in range(self.n_nodes):
            for k in range(base.indptr[row], base.indptr[row + 1]):
                pos[(row, int(base.indices[k]))] = k
        object.__setattr__(self, "_base", base)
        object.__setattr__(self, "_pos", pos)
        parallel = {key: roads for key, roads in self._pairs.items() if len(roads) > 1}
        object.__setattr__(self, "_parallel", parallel)
        entries = np.full((len(self.head), 2), -1, np.int64)
        for r in range(len(self.head)):
            a, b = int(self.head[r]), int(self.tail[r])
            if a != b:
                entries[r] = (pos[(a, b)], pos[(b, a)])
        object.__setattr__(self, "_entries", entries)

    def masked_data(
        self, blocked: np.ndarray | None, shift: np.ndarray | None = None, out: np.ndarray | None = None
    ) -> np.ndarray:
        """The base matrix's entries with blocked roads at infinite length, each entry plus
        ``shift`` (aligned with the entries) when given: into ``out`` (overwritten), else a new array."""
        base = self._base
        if shift is not None:
            data = np.add(base.data, shift, out=out)
        elif out is not None:
            out[:] = base.data
            data = out
        else:
            data = base.data.copy()
        if blocked is None:
            return data
        bad = self._entries[np.flatnonzero(blocked)]
        bad = bad[bad[:, 0] >= 0].ravel()
        data[bad] = np.inf
        for (a, b), roads in self._parallel.items():
            if blocked[roads].any():
                open_len = [self.length[r] for r in roads if not blocked[r]]
                at = self._pos[(a, b)]
                data[at] = (max(min(open_len), 1e-6) if open_len else np.inf) + (0.0 if shift is None else shift[at])
        return data

    def masked(self, blocked: np.ndarray, out: csr_matrix | None = None) -> csr_matrix:
        """The base graph with blocked roads at infinite length: a copy of the data, no rebuild.

        ``out`` (a matrix from an earlier call) is reused in place."""
        base = self._base
        if out is not None:
            self.masked_data(blocked, out=out.data)
            return out
        out = csr_matrix((self.masked_data(blocked), base.indices.copy(), base.indptr.copy()), shape=base.shape)
        out.has_sorted_indices = True
        return out

    def matrix(self, blocked: np.ndarray | None = None) -> csr_matrix:
        """The undirected graph without the blocked roads (duplicates: the shortest is kept)."""
        keep = np.flatnonzero(self.head != self.tail)
        if blocked is not None:
            keep = keep[~blocked[keep]]
        rows = np.concatenate([self.head[keep], self.tail[keep]])
        cols = np.concatenate([self.tail[keep], self.head[keep]])
        w = np.maximum(np.concatenate([self.length[keep], self.length[keep]]), 1e-6)
        m = csr_matrix((self.n_nodes, self.n_nodes))
        if len(rows):
            # csr_matrix sums duplicates; take the minimum instead by sorting longest-first and overwriting
            order = np.argsort(-w, kind="stable")
            key = rows[order] * self.n_nodes + cols[order]
            _, last = np.unique(key[::-1], return_index=True)
            pick = order[::-1][last]
            m = csr_matrix((w[pick], (rows[pick], cols[pick])), shape=(self.n_nodes, self.n_nodes))
        return m

    def distances(self, sources, blocked: np.ndarray | None = None, matrix: csr_matrix | None = None) -> np.ndarray:
        """Route lengths (m) from each source node to every node; inf where unreachable."""
        m = self.matrix(blocked) if matrix is None else matrix
        return dijkstra(m, directed=True, indices=sources)  # the matrix is symmetric

    def road_between(self, a: int, b: int, blocked: np.ndarray | None) -> int:
        for r in self._pairs[(a, b)]:
            if blocked is None or not blocked[r]:
                return r
        raise KeyError((a, b))

    def route(
        self, source: int, target: int, blocked: np.ndarray | None = None, matrix: csr_matrix | None = None
    ) -> list[int] | None:
        """Road indices from source to target in travel order, [] when equal, None when unreachable."""
        if source == target:
            return []
        m = self.matrix(blocked) if matrix is None else matrix
        dist, pred = dijkstra(m, directed=True, indices=source, return_predecessors=True)
        if not np.isfinite(dist[target]):
            return None
        return self.walk_back(pred, source, target, blocked)

    def walk_back(self, pred: np.ndarray, source: int, target: int, blocked: np.ndarray | None) -> list[int]:
        """The roads from ``source`` to ``target`` along a shortest-path tree (``pred``)."""
        roads: list[int] = []
        node = target
        while node != source:
            prev = int(pred[node])
            roads.append(self.road_between(prev, node, blocked))
            node = prev
        roads.reverse()
        return roads


class RouteTrees:
    """Shortest-path trees kept across queries, keyed by (blocked set, source node).

    A route depends only on the graph's blocked roads, the source and the target, so agents
    whose beliefs block the same roads (none, at first; or a stuck civilian that doubts and
    re-learns the same blockade) share one search, and later targets from a source are read
    off the same tree. Each search is bounded: it stops at a route length a few times the
    straight line to its target (``reach``; on graphs of ``BOUNDED_FROM_NODES`` nodes and more:
    below, a search of the whole map costs little more than its fixed part, measured on the
    default city, Virtual City and 5,000 buildings) and, when the target lies beyond, is done again
    with a bound four times larger, then unbounded; a search that ends inside a closed pocket
    (no open road leads out of what it reached) needs no second. The answer is the one a
    search of the whole map gives (``RoadGraph.route``; see the module's docstring): only its
    cost changes, about the share of the map within reach. Before a search, the route without
    blockades is tried, when it is at hand (``_unblocked_at_hand``: from ``ideal_pred``, every source's
    unblocked tree of a small map, or from what was kept under ``IDEAL``). On bounded graphs, a
    target in ``goal_distances`` gets a goal-directed search instead, whose tree is not kept.
    Least recently used trees go first beyond ``max_bytes``; the routes already read off a
    tree are kept longer (up to ``max_routes``), since the same agent asks the same question
    again and again (a stuck civilian, every cycle).

    A searched answer also holds for other blocked sets, which ``_known_answer`` tries before a
    search: a route found with the blocked set *S'* is a shortest route for any *S* ⊇ *S'* that
    it avoids, and a target out of reach with *S'* is out of reach with *S* (the same argument
    as for the graph without blockades, which is *S'* = ∅). And a search that finds no route
    has reached a closed pocket: every road out of it was blocked. While all those roads stay
    blocked, nothing beyond the pocket can be reached from its source, whatever else changed
    (a locked agent that learns of a blockade far away asks again, in the same pocket).
    """

    BOUNDED_FROM_NODES = 3000  # smaller graphs are searched whole: a search's fixed cost dominates there
    REACH_FACTOR = 2.0  # first bound: this many times the straight line, ...
    REACH_ROADS = 6.0  # ... and at least this many median roads
    WIDEN = 4.0  # a search that fell short is done again this much farther, then whole

    IDEAL = b"ideal"  # the key under which callers ask for routes on the graph without blockades

    ALL_IDEAL_UP_TO_NODES = 1000  # graphs this small get every source's tree without blockades at once

    GOAL_FIRST = 0.3  # a goal-directed search first allows a detour of this share of the open-map route

    KNOWN_PER_QUESTION = 4  # searched answers kept per (source, target), and pockets per source, newest first

    def __init__(
        self,
        graph: RoadGraph,
        max_bytes: int = 64 * 2**20,
        max_routes: int = 50_000,
        ideal_pred: np.ndarray | None = None,
        goal_distances: dict[int, np.ndarray] | None = None,
    ) -> None:
        self.graph = graph
        self.ideal_pred = ideal_pred  # (N, N): row s, the tree from s without blockades (``all_ideal_trees``)
        # target node → its route length from every node on the graph without blockades (the
        # refuges': what civilians walk toward), for goal-directed searches (``_goal_search``)
        self.goal_distances = goal_distances or {}
        self._goal_delta: dict[int, np.ndarray] = {}
        self._goal_matrix: csr_matrix | None = None
        self.max_trees = max(8, max_bytes // max(1, 4 * graph.n_nodes))
        self.max_routes = max_routes
        self._trees: OrderedDict[tuple[bytes, int], tuple[np.ndarray, float]] = OrderedDict()
        self._routes: OrderedDict[tuple[bytes, int, int], list[int] | None] = OrderedDict()
        open_roads = graph.length[graph.head != graph.tail]
        self._min_reach = self.REACH_ROADS * float(np.median(open_roads)) if len(open_roads) else 0.0
        # (source, target) → [(the blocked roads, the route or None)] of its latest searches
        self._answers: OrderedDict[tuple[int, int], list[tuple[np.ndarray, list[int] | None]]] = OrderedDict()
        # source → [(which nodes a closed pocket around it holds, the blocked roads out of it)]
        self._pockets: OrderedDict[int, list[tuple[np.ndarray, np.ndarray]]] = OrderedDict()
        self.max_questions = max(1, max_routes // 5)  # keys of ``_answers``
        self.max_pocket_sources = max(8, max_bytes // 4 // self.KNOWN_PER_QUESTION // max(1, graph.n_nodes))
        self.hits = 0
        self.misses = 0
        self.known_answers = 0  # answered from earlier searches (``_known_answer``) ...
        self.pocket_answers = 0  # ... of which by a closed pocket
        self.widened = 0
        self.ideal_answers = 0
        self.goal_searches = 0

    def reach(self, source: int, target: int) -> float:
        """The first bound of a search from ``source`` for ``target``."""
        xy = self.graph.node_xy
        if xy is None or self.graph.n_nodes < self.BOUNDED_FROM_NODES:
            return np.inf
        straight = float(np.hypot(*(xy[target] - xy[source])))
        return max(self.REACH_FACTOR * straight, self._min_reach)

    def route(
        self,
        source: int,
        target: int,
        key: bytes,
        blocked: np.ndarray | None,
        matrix: Callable[[], csr_matrix],
    ) -> list[int] | None:
        """Road indices source → target ([] when equal, None when unreachable) on the graph
        ``matrix()`` builds for the blocked set named by ``key`` (called only on a miss)."""
        if source == target:
            return []
        if key == self.IDEAL and self.ideal_pred is not None:
            return self._read(self.ideal_pred[source], source, target, None)
        question = (key, source, target)
        if question in self._routes:
            self.hits += 1
            self._routes.move_to_end(question)
            route = self._routes[question]
            return None if route is None else list(route)
        tree = self._trees.get((key, source))
        if _covers(tree, target):
            self.hits += 1
            self._trees.move_to_end((key, source))
            return self._keep(question, self._read(tree[0], source, target, blocked))
        if blocked is not None and key != self.IDEAL:
            known = self._known_answer(source, target, blocked)
            if known is not False:
                return self._keep(question, known)
        self.misses += 1
        limit = self.reach(source, target)
        if np.isfinite(limit) and target in self.goal_distances:
            route = self._goal_search(source, target, blocked)
        else:
            if tree is not None:  # the kept tree stops short of this target: search farther
                limit = max(limit, tree[1] * self.WIDEN)
            tree = self._search(matrix(), source, target, limit)
            self._trees[(key, source)] = tree
            self._trees.move_to_end((key, source))
            if len(self._trees) > self.max_trees:
                self._trees.popitem(last=False)
            route = self._read(tree[0], source, target, blocked)
            if route is None:  # a search that falls short of its target is complete
                self._remember_pocket(source, tree[0])
        if blocked is not None:
            self._remember(self._answers, (source, target), (np.flatnonzero(blocked), route), self.max_questions)
        return self._keep(question, route)

    def _known_answer(self, source: int, target: int, blocked: np.ndarray) -> list[int] | bool | None:
        """An answer that holds for ``blocked`` without a search (see the class docstring): the
        route or None, False when none is known. Leaving roads out cannot make a route shorter,
        so an answer found with fewer roads blocked holds when its route avoids the others: first
        the open map's (``_unblocked_at_hand``), then a closed pocket's, then earlier searches'."""
        unblocked = self._unblocked_at_hand(source, target)
        if unblocked is None or (unblocked is not False and not blocked[unblocked].any()):
            self.ideal_answers += 1
            return unblocked
        for inside, exits in self._pockets.get(source, ()):
            if not inside[target] and blocked[exits].all():
                self.known_answers += 1
                self.pocket_answers += 1
                return None
        for known_blocked, route in self._answers.get((source, target), ()):
            if blocked[known_blocked].all() and (route is None or not blocked[route].any()):
                self.known_answers += 1
                return None if route is None else list(route)
        return False

    def _remember_pocket(self, source: int, pred: np.ndarray) -> None:
        """Keep the closed pocket a complete search from ``source`` reached (``pred``: its tree)."""
        inside = pred >= 0
        inside[source] = True
        exits = np.flatnonzero(inside[self.graph.head] != inside[self.graph.tail])
        self._remember(self._pockets, source, (inside, exits), self.max_pocket_sources)

    def _remember(self, memory: OrderedDict, key, entry, max_keys: int) -> None:
        """Put ``entry`` first under ``key``, keeping ``KNOWN_PER_QUESTION`` entries a key and
        ``max_keys`` keys (least recently added first out)."""
        entries = memory.pop(key, [])
        memory[key] = [entry, *entries[: self.KNOWN_PER_QUESTION - 1]]
        if len(memory) > max_keys:
            memory.popitem(last=False)

    def _read(self, pred: np.ndarray, source: int, target: int, blocked: np.ndarray | None) -> list[int] | None:
        """The route to ``target`` off a tree of predecessors, None when the tree does not reach it."""
        return None if pred[target] < 0 else self.graph.walk_back(pred, source, target, blocked)

    def _keep(self, question: tuple[bytes, int, int], route: list[int] | None) -> list[int] | None:
        """Keep the answer (least recently asked first out) and hand out a copy."""
        self._routes[question] = route
        if len(self._routes) > self.max_routes:
            self._routes.popitem(last=False)
        return None if route is None else list(route)

    def _unblocked_at_hand(self, source: int, target: int) -> list[int] | bool | None:
        """The route without blockades when it is at hand without a search (``ideal_pred``, or
        what was kept under ``IDEAL``): the roads, None when unreachable, False when not at hand."""
        if self.ideal_pred is not None:
            return self._read(self.ideal_pred[source], source, target, None)
        kept = self._routes.get((self.IDEAL, source, target), False)
        if kept is not False:
            return kept
        tree = self._trees.get((self.IDEAL, source))
        return self._read(tree[0], source, target, None) if _covers(tree, target) else False

    def _goal_search(self, source: int, target: int, blocked: np.ndarray | None) -> list[int] | None:
        """The route to a target whose open-map distances ``h`` are known, by Dijkstra on the
        lengths ``w(u, v) + h(v) - h(u)`` (A* with an exact lower bound: blockades only
        lengthen routes). Those lengths add up, along any route from the source, to its length
        less ``h(source)``, so the shortest routes are the same, and the search settles only the
        nodes whose detour is within its bound: on a grid, the rectangle between the two ends
        instead of a disc around the source. Bounds: ``GOAL_FIRST`` of ``h(source)`` (at least
        the first bound's minimum), ``WIDEN`` times that, then none; a closed pocket ends it.
        The tree serves this target only, so it is not kept (the route is)."""
        h = self.goal_distances[target]
        if not np.isfinite(h[source]):  # cut off on the open map: on the belief's too
            return None
        if self._goal_matrix is None:
            base = self.graph._base
            self._goal_matrix = csr_matrix((base.data.copy(), base.indices, base.indptr), shape=base.shape)
            self._goal_matrix.has_sorted_indices = True
        reduced = self._goal_matrix
        self.graph.masked_data(blocked, self._delta(target, h), out=reduced.data)
        np.maximum(reduced.data, 0.0, out=reduced.data)  # ≥ 0 but for rounding
        self.goal_searches += 1
        first = max(self.GOAL_FIRST * float(h[source]), self._min_reach)
        for bound in (first, first * self.WIDEN, np.inf):
            dist, pred = dijkstra(reduced, directed=True, indices=source, return_predecessors=True, limit=bound)
            if pred[target] >= 0:
                return self._read(pred, source, target, blocked)
            if bound == np.inf or not has_frontier(reduced, np.isfinite(dist)):
                self._remember_pocket(source, pred)
                return None
            self.widened += 1
        raise AssertionError("unreachable: the last bound is infinite")

    def _delta(self, target: int, h: np.ndarray) -> np.ndarray:
        """``h(v) - h(u)`` for every entry (u, v) of the graph's matrix (∞ where the target is
        out of reach of both ends), kept per target."""
        delta = self._goal_delta.get(target)
        if delta is None:
            base = self.graph._base
            rows = np.repeat(np.arange(self.graph.n_nodes), np.diff(base.indptr))
            hu, hv = h[rows], h[base.indices]
            delta = np.full(len(hv), np.inf)
            ok = np.isfinite(hu) & np.isfinite(hv)
            delta[ok] = hv[ok] - hu[ok]
            self._goal_delta[target] = delta
        return delta

    def _search(self, m: csr_matrix, source: int, target: int, limit: float) -> tuple[np.ndarray, float]:
        """(predecessors, bound) of a search that reached ``target`` or all it can reach (the
        bound is then ∞: the tree is complete): at ``limit``, then ``WIDEN`` times farther, then
        without a bound."""
        for bound in (limit, limit * self.WIDEN, np.inf):
            dist, pred = dijkstra(m, directed=True, indices=source, return_predecessors=True, limit=bound)
            if pred[target] >= 0 or bound == np.inf:
                return pred.astype(np.int32), bound
            if not has_frontier(m, np.isfinite(dist)):  # a closed pocket: the target is out of reach
                return pred.astype(np.int32), np.inf
            self.widened += 1
        raise AssertionError("unreachable: the last bound is infinite")


def _covers(tree: tuple[np.ndarray, float] | None, target: int) -> bool:
    """Whether a kept tree answers for ``target``: it reaches it, or it is complete (the target
    is out of reach)."""
    return tree is not None and (tree[0][target] >= 0 or tree[1] == np.inf)


def all_ideal_trees(graph: RoadGraph, matrix: csr_matrix) -> np.ndarray | None:
    """Every source's shortest-path tree on the graph without blockades (``matrix``), as rows of
    predecessors, for graphs of up to ``RouteTrees.ALL_IDEAL_UP_TO_NODES`` nodes (a few MB, a
    few hundredths of a second; kept with the prepared city, as a table of the map alone);
    None for bigger ones. Row s is what a search from s alone gives."""
    if graph.n_nodes > RouteTrees.ALL_IDEAL_UP_TO_NODES or graph.n_nodes == 0:
        return None
    _, pred = dijkstra(matrix, directed=True, return_predecessors=True)
    return pred.astype(np.int32)


def has_frontier(m: csr_matrix, reached: np.ndarray) -> bool:
    """Whether an open edge leads from a reached node to one not reached (a bounded search
    that has none has reached everything it could have)."""
    rows = np.flatnonzero(reached)
    start, stop = m.indptr[rows], m.indptr[rows + 1]
    counts = stop - start
    if counts.sum() == 0:
        return False
    at = np.repeat(start - np.cumsum(counts) + counts, counts) + np.arange(counts.sum())
    return bool((np.isfinite(m.data[at]) & ~reached[m.indices[at]]).any())


def road_graph(city) -> RoadGraph:
    return RoadGraph(city.n_nodes, city.road_head, city.road_tail, city.road_length, city.node_xy)
