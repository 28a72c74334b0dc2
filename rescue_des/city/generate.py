"""Generated cities: the embedded default map, a stand-in for the RoboCup Rescue "Virtual City".

The papers ran on Virtual City (VC): about 1,300 buildings, 600 roads and 400 paths over some
1.5–2 km. We cannot ship that map, so the default scenario generates a city of the same size
and texture from a seed. Same ``CityParams`` and seed give the same ``City``, array for array:
every random draw comes from one ``numpy.random.Generator`` passed down, in a fixed order.

How a city is built, and why each step is there:

1. **Lattice.** Junctions on a grid whose street spacing varies by column and row and whose
   junctions are jittered, so blocks differ in size and no street is perfectly straight.
2. **Diagonal avenues** run corner to corner through lattice cells, so they meet the grid only
   at junctions (6- or 8-way) and never cross a street between nodes; opposite diagonals are
   placed to meet at a node.
3. **Missing segments.** Some interior street segments are left out, merging 1×k cells into
   longer blocks. Two missing segments in a row leave a junction with degree 2 (a mid-block
   node), and a missing segment may keep a short dead-end lane. Blocks stay 1×k rectangles of
   cells, so no junction loses all its roads and the graph stays connected by construction.
4. **Bends and curves.** A share of the segments get one intermediate node (a bend or a plain
   mid-block node), a few get three (a curve). These degree-2 nodes are what makes the number
   of paths (docs/model.md, Paths and partitions) smaller than the number of roads, as on VC.
5. **Buildings.** Each block's inscribed rectangle, kept clear of its side roads by half their
   width plus a setback, is cut into rows along its long side and the rows into lots; each
   lot gets one rectangle, a few L-shaped. Placement is vectorised over all lots.
6. **Clearance filter.** Every footprint is tested against every nearby road segment
   (diagonals and dead ends cut through blocks): a building is kept only if its distance to
   the segment exceeds half the road width plus ``MIN_CLEARANCE``.
7. **Target.** The lattice is sized to give somewhat more lots than ``buildings``; the surplus
   is dropped at random (vacant lots), so the count is exact. If a draw falls short the
   lattice is enlarged and drawn again.
8. **Attributes.** Floors grow toward a downtown centre, material follows floors (low houses
   mostly wood); the entrance is the nearest node of the building's own block boundary (for a
   block cut by a diagonal, on the building's side of it); refuges are large buildings spread
   over the map, fire points lie away from refuges.

Choices made here (docs/model.md, City): hydrants default to none (the 2006-era maps had
none); refuges have unlimited beds (``refuge_beds`` None); blockades come from the collapse
model, so ``initial_block_width`` is None. Lengths are metres from a (0, 0) corner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from rescue_des.city.model import City, Population

# P(material | floors) for floors 1..5, columns wood / steel / concrete: low houses are mostly
# wood, tall buildings mostly steel or concrete, which with few tall buildings gives "mostly wood".
MATERIAL_BY_FLOORS = np.array(
    [
        [0.85, 0.05, 0.10],
        [0.72, 0.10, 0.18],
        [0.45, 0.20, 0.35],
        [0.20, 0.30, 0.50],
        [0.10, 0.35, 0.55],
    ]
)
MAX_FLOORS = 5
MIN_CLEARANCE = 0.5  # m a footprint keeps from a road's edge, beyond the setback of its block
HASH_CELL = 64.0  # m, cell of the spatial hash that pairs buildings with nearby roads
POLY_VERTS = 6  # footprints are padded to this many vertices for vectorised geometry
MAX_ATTEMPTS = 4  # lattice enlargements tried when a draw yields fewer lots than the target
OVERSHOOT = 1.15  # lots drawn per building wanted, so that a draw rarely falls short
FILL = 1.1  # measured lots per cell over the analytic estimate of ``_lots_per_cell``
DIAGONAL_LOSS = 0.67  # measured share of a cell's lots lost where a diagonal crosses it


@dataclass(frozen=True)
class CityParams:
    """Knobs of the generated city; the defaults give a Virtual-City-like map of ~1,300 buildings."""

    buildings: int = 1300  # target number of buildings (exact unless the lattice falls short)
    block_width: float = 112.0  # m, mean east-west spacing of the north-south streets
    block_depth: float = 100.0  # m, mean north-south spacing of the east-west streets
    spacing_spread: float = 0.25  # street spacing varies uniformly by ± this share
    aspect: float = 1.25  # map width / height
    jitter: float = 3.0  # m, sd of each junction's displacement from the lattice
    avenue_every: int = 6  # every n-th grid line is an avenue
    avenue_width: tuple[float, float] = (8.0, 12.0)  # m, range of avenue widths
    street_width: tuple[float, float] = (4.0, 7.0)  # m, range of street widths
    lane_width: float = 3.0  # m, narrow lanes and dead ends
    lane_share: float = 0.10  # share of street segments that are narrow lanes
    missing_share: float = 0.08  # share of interior street segments left out (longer blocks)
    stacked_share: float = 0.55  # chance a missing segment continues past the next junction
    max_block_cells: int = 3  # longest block, in lattice cells
    dead_end_share: float = 0.4  # share of missing segments that keep a dead-end lane
    dead_end_length: tuple[float, float] = (0.3, 0.45)  # dead-end length, share of the segment
    edge_dead_end_share: float = 0.12  # share of border junctions with a road off the map
    edge_dead_end_length: tuple[float, float] = (20.0, 45.0)  # m, roads leading off the map
    bent_share: float = 0.3  # share of segments with one mid-block node, possibly a bend
    bend_offset: float = 5.0  # m, largest sideways offset of a bend node
    split_longer_than: float = 120.0  # m, segments longer than this always get a mid-block node
    curved_share: float = 0.05  # share of segments drawn as a curve of four roads
    curve_sagitta: float = 9.0  # m, largest bulge of a curve
    diagonals: int = 2  # diagonal avenues (alternating directions, meeting at a junction)
    diagonal_width: float = 10.0  # m, width of the diagonal avenues
    setback: float = 2.0  # m between a block's roads and its lots
    row_depth: float = 40.0  # m, target depth of a row of lots
    max_rows: int = 2  # rows of lots per block; a middle row would stand far from every node
    lot_frontage: float = 23.5  # m, mean lot width along the street
    frontage_spread: float = 0.3  # lognormal sd of a block's lot width (fine- or coarse-grained)
    depth_share: tuple[float, float] = (0.5, 0.9)  # building depth, share of its lot's depth
    min_side: float = 6.0  # m, smallest building side
    l_shape_share: float = 0.08  # share of L-shaped buildings
    floors_downtown: float = 3.6  # mean floors at the downtown centre
    floors_suburb: float = 1.4  # mean floors far from it
    downtown_radius: float = 0.35  # downtown radius, share of the half diagonal
    refuges: int = 4  # refuges (large buildings spread over the map)
    fire_stations: int = 1  # fire stations
    police_offices: int = 1  # police offices
    ambulance_centres: int = 1  # ambulance centres
    hydrants: int = 0  # hydrants on random roads (the papers' maps had none)
    civilians: int = 70  # civilians, in ordinary buildings
    fire_brigades: int = 10  # fire brigades, on nodes
    police_forces: int = 10  # police forces, on nodes
    ambulance_teams: int = 8  # ambulance teams, on nodes
    fire_points: int = 5  # buildings burning at cycle 1
    population_seed: int | None = None  # None: drawn with the map's seed; else its own stream
    fire_point_min_distance: float = 200.0  # m from the nearest refuge, where the map allows

    def __post_init__(self) -> None:
        if self.buildings < 1:
            raise ValueError(f"buildings must be at least 1, got {self.buildings}")
        if min(self.block_width, self.block_depth) < 40.0:
            raise ValueError("block_width and block_depth must be at least 40 m")
        if not 0.0 <= self.spacing_spread < 0.5:
            raise ValueError("spacing_spread must be in [0, 0.5)")
        small = 0.1 * min(self.block_width, self.block_depth)
        if max(self.jitter, self.bend_offset, self.curve_sagitta) > small:
            raise ValueError(f"jitter, bend_offset and curve_sagitta must be <= {small:g} m (10 % of a block)")
        if min(self.max_block_cells, self.avenue_every, self.max_rows) < 1:
            raise ValueError("max_block_cells, avenue_every and max_rows must be at least 1")
        counts = (
            self.refuges,
            self.fire_stations,
            self.police_offices,
            self.ambulance_centres,
            self.hydrants,
            self.civilians,
            self.fire_brigades,
            self.police_forces,
            self.ambulance_teams,
            self.fire_points,
            self.diagonals,
        )
        if min(counts) < 0:
            raise ValueError("counts of refuges, centres, hydrants, people and fires must be >= 0")


def generate_city(params: CityParams, seed: int, name: str = "virtual_city") -> City:
    """The generated city for ``params`` and ``seed`` (deterministic; see the module docstring)."""
    rng = np.random.default_rng(seed)
    cells = _cells_for(params.buildings, params)
    for attempt in range(MAX_ATTEMPTS):
        net, lots = _draw_layout(params, cells, rng)
        if len(lots.poly) >= params.buildings or attempt == MAX_ATTEMPTS - 1:
            break
        cells = math.ceil(cells * 1.08 * params.buildings / max(len(lots.poly), 1))
    if len(lots.poly) > params.buildings:
        lots = lots.take(np.sort(rng.choice(len(lots.poly), params.buildings, replace=False)))
    return _assemble(params, net, lots, rng, name)


# --------------------------------------------------------------------------- sizing


def _cells_for(buildings: int, params: CityParams) -> int:
    """Lattice cells expected to keep ``OVERSHOOT`` × ``buildings`` lots (an estimate; a draw
    that falls short is retried larger). Cells a diagonal crosses keep only part of their
    lots, and there are more of them, relatively, on small maps."""
    base = buildings * OVERSHOOT / _lots_per_cell(params)
    cells = base
    for _ in range(4):
        nx, ny = _lattice_shape(max(4, math.ceil(cells)), params)
        crossed = params.diagonals * min(nx - 1, ny - 1) if min(nx, ny) >= 4 else 0
        cells = base + DIAGONAL_LOSS * crossed
    return max(4, math.ceil(cells))


def _lots_per_cell(params: CityParams) -> float:
    """Lots an average cell keeps: rows across its short side times lots along its long side,
    scaled by ``FILL`` (measured: merged blocks and rounding give more, diagonals fewer)."""
    loss = 0.5 * sum(params.street_width) + 2.0 * params.setback + 2.0 * params.jitter
    inner_x, inner_y = params.block_width - loss, params.block_depth - loss
    short, long_ = sorted((max(inner_x, params.min_side), max(inner_y, params.min_side)))
    rows = min(max(1.0, round(short / params.row_depth)), params.max_rows)
    return FILL * rows * max(1.0, long_ / params.lot_frontage)


def _lattice_shape(cells: int, params: CityParams) -> tuple[int, int]:
    """Nodes per row and column for about ``cells`` cells with the map's aspect ratio."""
    cols = max(2, round(math.sqrt(cells * params.aspect * params.block_depth / params.block_width)))
    rows = max(2, round(cells / cols))
    return cols + 1, rows + 1


# --------------------------------------------------------------------------- network


@dataclass
class _Lattice:
    """Junction lattice: node ``i * ny + j`` is column i, row j; H segments first, then V."""

    nx: int
    ny: int
    xy: np.ndarray  # (nx * ny, 2)

    @property
    def n_h(self) -> int:
        return (self.nx - 1) * self.ny

    @property
    def n_seg(self) -> int:
        return self.n_h + self.nx * (self.ny - 1)

    @property
    def n_cells(self) -> int:
        return (self.nx - 1) * (self.ny - 1)

    def node(self, i: np.ndarray | int, j: np.ndarray | int) -> np.ndarray | int:
        return i * self.ny + j

    def hseg(self, i: np.ndarray | int, j: np.ndarray | int) -> np.ndarray | int:
        """Segment from node (i, j) to (i + 1, j)."""
        return i * self.ny + j

    def vseg(self, i: np.ndarray | int, j: np.ndarray | int) -> np.ndarray | int:
        """Segment from node (i, j) to (i, j + 1)."""
        return self.n_h + i * (self.ny - 1) + j

    def cell(self, i: np.ndarray | int, j: np.ndarray | int) -> np.ndarray | int:
        """Cell whose lower-left junction is (i, j)."""
        return i * (self.ny - 1) + j

    def segment_nodes(self) -> tuple[np.ndarray, np.ndarray]:
        hi, hj = np.divmod(np.arange(self.n_h), self.ny)
        vi, vj = np.divmod(np.arange(self.nx * (self.ny - 1)), self.ny - 1)
        a = np.concatenate([self.node(hi, hj), self.node(vi, vj)])
        b = np.concatenate([self.node(hi + 1, hj), self.node(vi, vj + 1)])
        return a, b

    def segment_cells(self) -> tuple[np.ndarray, np.ndarray]:
        """The two cells each segment separates (below/left first), -1 beyond the border."""
        hi, hj = np.divmod(np.arange(self.n_h), self.ny)
        vi, vj = np.divmod(np.arange(self.nx * (self.ny - 1)), self.ny - 1)
        h_lo = np.where(hj > 0, self.cell(hi, hj - 1), -1)
        h_hi = np.where(hj < self.ny - 1, self.cell(hi, np.minimum(hj, self.ny - 2)), -1)
        v_lo = np.where(vi > 0, self.cell(vi - 1, vj), -1)
        v_hi = np.where(vi < self.nx - 1, self.cell(np.minimum(vi, self.nx - 2), vj), -1)
        return np.concatenate([h_lo, v_lo]), np.concatenate([h_hi, v_hi])


def _make_lattice(nx: int, ny: int, params: CityParams, rng: np.random.Generator) -> _Lattice:
    """Junctions with varied street spacing and jitter: blocks of unequal size, no ruler lines."""
    xs = _spacings(nx - 1, params.block_width, params.spacing_spread, rng)
    ys = _spacings(ny - 1, params.block_depth, params.spacing_spread, rng)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    xy = np.column_stack([gx.ravel(), gy.ravel()]) + rng.normal(0.0, params.jitter, (nx * ny, 2))
    margin = params.edge_dead_end_length[1] + params.street_width[1]
    return _Lattice(nx, ny, xy - xy.min(axis=0) + margin)


def _spacings(n: int, mean: float, spread: float, rng: np.random.Generator) -> np.ndarray:
    """Street positions: n gaps of varied width, rescaled to average exactly ``mean`` so the
    map's size (and so its building count) does not wander with the draw."""
    gaps = rng.uniform(1 - spread, 1 + spread, n)
    return np.concatenate([[0.0], np.cumsum(gaps * (mean / gaps.mean()))])


@dataclass
class _Diagonals:
    """Diagonal avenues as node chains, and per cell the two junctions its diagonal joins."""

    chains: list[np.ndarray]
    cell_ends: np.ndarray  # (n_cells, 2) node ids, -1 where no diagonal crosses the cell


def _make_diagonals(lat: _Lattice, count: int, rng: np.random.Generator) -> _Diagonals:
    """Corner-to-corner avenues through the middle of the map; all offsets share one parity so
    that every pair of opposite diagonals meets at a junction, never between nodes."""
    nx, ny = lat.nx, lat.ny
    cell_ends = np.full((lat.n_cells, 2), -1, np.int64)
    chains: list[np.ndarray] = []
    if count == 0 or min(nx, ny) < 4:
        return _Diagonals(chains, cell_ends)
    spread = 0.12 * (nx + ny)
    parity = None
    used: dict[int, list[int]] = {1: [], -1: []}
    for k in range(count):
        direction = 1 if k % 2 == 0 else -1
        centre = (nx - 1) / 2 - direction * (ny - 1) / 2
        shift = (k // 2) * (nx + ny) / 4 * (1 if (k // 4) % 2 == 0 else -1)
        c = round(centre + shift + rng.uniform(-spread, spread))
        if parity is None:
            parity = c % 2
        elif c % 2 != parity:
            c += 1
        if any(abs(c - u) < 4 for u in used[direction]):
            continue
        i = np.arange(nx)
        j = direction * (i - c)
        ok = (j >= 0) & (j < ny)
        i, j = i[ok], j[ok]
        if len(i) < 3:
            continue
        used[direction].append(c)
        nodes = lat.node(i, j)
        chains.append(nodes)
        cj = np.minimum(j[:-1], j[1:])
        cells = lat.cell(i[:-1], cj)
        cell_ends[cells, 0] = nodes[:-1]
        cell_ends[cells, 1] = nodes[1:]
    return _Diagonals(chains, cell_ends)


@dataclass
class _Blocks:
    """Blocks as 1×k rectangles of cells, and which interior segments were left out."""

    removed: np.ndarray  # (n_seg,) bool
    cell_block: np.ndarray  # (n_cells,) block id
    extent: np.ndarray  # (n_blocks, 4) i0, i1, j0, j1 (inclusive cell indices)


def _merge_cells(
    lat: _Lattice,
    seg_lo: np.ndarray,
    seg_hi: np.ndarray,
    crossed: np.ndarray,
    params: CityParams,
    rng: np.random.Generator,
) -> _Blocks:
    """Leave out interior segments, merging cells into 1×k blocks (k ≤ ``max_block_cells``).

    A segment merges the two cells it separates; the merge is refused when it would make a
    block that is not a 1×k rectangle, or touches a cell a diagonal crosses. After a removal
    the segment beyond the next junction is tried with ``stacked_share``: two in a row leave
    that junction with degree 2."""
    n_cells = lat.n_cells
    rep = np.arange(n_cells)
    members = {c: [c] for c in range(n_cells)}
    direction = np.full(n_cells, -1)  # 0 = cells merged along x, 1 = along y
    removed = np.zeros(lat.n_seg, bool)
    interior = np.flatnonzero((seg_lo >= 0) & (seg_hi >= 0))
    target = round(params.missing_share * len(interior))

    def try_remove(s: int) -> bool:
        c1, c2 = int(seg_lo[s]), int(seg_hi[s])
        if crossed[c1] or crossed[c2]:
            return False
        r1, r2 = int(rep[c1]), int(rep[c2])
        d = 0 if s >= lat.n_h else 1
        if direction[r1] not in (-1, d) or direction[r2] not in (-1, d):
            return False
        if len(members[r1]) + len(members[r2]) > params.max_block_cells:
            return False
        for c in members.pop(r2):
            rep[c] = r1
            members[r1].append(c)
        direction[r1] = d
        removed[s] = True
        return True

    count = 0
    for s in rng.permutation(interior):
        if count >= target:
            break
        s = int(s)
        while try_remove(s):
            count += 1
            if count >= target or rng.random() >= params.stacked_share:
                break
            s = _next_in_line(lat, s)
            if s < 0 or seg_lo[s] < 0 or seg_hi[s] < 0:
                break

    roots = np.unique(rep)
    block_of_root = np.full(n_cells, -1)
    block_of_root[roots] = np.arange(len(roots))
    cell_block = block_of_root[rep]
    ci, cj = np.divmod(np.arange(n_cells), lat.ny - 1)
    extent = np.tile(np.array([lat.nx, -1, lat.ny, -1], np.int64), (len(roots), 1))
    np.minimum.at(extent[:, 0], cell_block, ci)
    np.maximum.at(extent[:, 1], cell_block, ci)
    np.minimum.at(extent[:, 2], cell_block, cj)
    np.maximum.at(extent[:, 3], cell_block, cj)
    return _Blocks(removed, cell_block, extent)


def _next_in_line(lat: _Lattice, s: int) -> int:
    """The segment continuing ``s`` past its far junction on the same street, -1 at the border."""
    if s < lat.n_h:
        i, j = divmod(s, lat.ny)
        return int(lat.hseg(i + 1, j)) if i + 1 < lat.nx - 1 else -1
    i, j = divmod(s - lat.n_h, lat.ny - 1)
    return int(lat.vseg(i, j + 1)) if j + 1 < lat.ny - 1 else -1


def _segment_widths(lat: _Lattice, params: CityParams, rng: np.random.Generator) -> np.ndarray:
    """Width per lattice segment: one width per street line (avenues every ``avenue_every``
    lines), with a share of ordinary segments narrowed to lanes."""

    def line_widths(n: int) -> np.ndarray:
        w = np.round(rng.uniform(*params.street_width, n) * 2) / 2
        avenue = (np.arange(n) + rng.integers(params.avenue_every)) % params.avenue_every == 0
        avenue[[0, -1]] = False
        w[avenue] = np.round(rng.uniform(*params.avenue_width, int(avenue.sum())) * 2) / 2
        return w

    h_line, v_line = line_widths(lat.ny), line_widths(lat.nx)
    hj = np.arange(lat.n_h) % lat.ny
    vi = np.arange(lat.nx * (lat.ny - 1)) // (lat.ny - 1)
    width = np.concatenate([h_line[hj], v_line[vi]])
    ordinary = width <= params.street_width[1]
    lane = ordinary & (rng.random(lat.n_seg) < params.lane_share)
    width[lane] = params.lane_width
    return width


@dataclass
class _Network:
    """The road graph plus what the block layout needs to know about each lattice segment."""

    node_xy: np.ndarray
    head: np.ndarray
    tail: np.ndarray
    width: np.ndarray
    seg_chain: np.ndarray  # (n_seg, 5) nodes along each lattice segment, -1 padded / removed
    seg_box: np.ndarray  # (n_seg, 4) xmin, xmax, ymin, ymax of the segment's nodes
    seg_width: np.ndarray  # (n_seg,)
    blocks: _Blocks
    block_stub_nodes: np.ndarray  # (n_blocks, k) dead-end nodes inside each block, -1 padded
    block_diag: np.ndarray  # (n_blocks, 2) diagonal ends through the block, -1 if none
    lattice: _Lattice


def _build_network(cells: int, params: CityParams, rng: np.random.Generator) -> _Network:
    """Lattice, diagonals, missing segments, bends and dead ends, as one road graph."""
    nx, ny = _lattice_shape(cells, params)
    lat = _make_lattice(nx, ny, params, rng)
    diag = _make_diagonals(lat, params.diagonals, rng)
    crossed = diag.cell_ends[:, 0] >= 0
    seg_a, seg_b = lat.segment_nodes()
    seg_lo, seg_hi = lat.segment_cells()
    blocks = _merge_cells(lat, seg_lo, seg_hi, crossed, params, rng)
    seg_w = _segment_widths(lat, params, rng)

    near_diag = (seg_lo >= 0) & crossed[np.maximum(seg_lo, 0)] | (seg_hi >= 0) & crossed[np.maximum(seg_hi, 0)]
    inner_xy, chain = _split_segments(lat.xy, seg_a, seg_b, ~blocks.removed, near_diag, params, rng)
    chain[blocks.removed] = -1
    xy = np.vstack([lat.xy, inner_xy])

    stub_from, stub_xy, stub_seg = _dead_ends(xy, seg_a, seg_b, blocks.removed, params, rng)
    stub_nodes = len(xy) + np.arange(len(stub_xy))
    xy = np.vstack([xy, stub_xy])
    edge_from, edge_xy, edge_w = _edge_dead_ends(lat, params, rng)
    edge_nodes = len(xy) + np.arange(len(edge_xy))
    xy = np.vstack([xy, edge_xy])

    head, tail, width = _collect_roads(
        chain,
        seg_w,
        diag.chains,
        (stub_from, stub_nodes, np.full(len(stub_nodes), params.lane_width)),
        (edge_from, edge_nodes, edge_w),
        params.diagonal_width,
    )
    stub_block = blocks.cell_block[np.maximum(seg_lo[stub_seg], 0)]
    block_diag = _block_diagonal(blocks, lat, diag)
    return _Network(
        node_xy=xy,
        head=head,
        tail=tail,
        width=width,
        seg_chain=chain,
        seg_box=_chain_boxes(xy, chain),
        seg_width=seg_w,
        blocks=blocks,
        block_stub_nodes=_group_padded(stub_block, stub_nodes, len(blocks.extent)),
        block_diag=block_diag,
        lattice=lat,
    )


def _collect_roads(
    chain: np.ndarray,
    seg_width: np.ndarray,
    diagonals: list[np.ndarray],
    stubs: tuple[np.ndarray, np.ndarray, np.ndarray],
    edge_stubs: tuple[np.ndarray, np.ndarray, np.ndarray],
    diagonal_width: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Head, tail and width of every road: the pieces of each lattice segment in order along
    it (segment by segment), then the diagonal avenues, dead ends and roads off the map."""
    ok = (chain[:, :-1] >= 0) & (chain[:, 1:] >= 0)
    heads = [chain[:, :-1][ok]]
    tails = [chain[:, 1:][ok]]
    widths = [np.broadcast_to(seg_width[:, None], ok.shape)[ok]]
    for nodes in diagonals:
        heads.append(nodes[:-1])
        tails.append(nodes[1:])
        widths.append(np.full(len(nodes) - 1, diagonal_width))
    for start, end, w in (stubs, edge_stubs):
        heads.append(start)
        tails.append(end)
        widths.append(w)
    return (
        np.concatenate(heads).astype(np.int64),
        np.concatenate(tails).astype(np.int64),
        np.concatenate(widths).astype(np.float64),
    )


def _chain_boxes(xy: np.ndarray, chain: np.ndarray) -> np.ndarray:
    """(xmin, xmax, ymin, ymax) of each chain's nodes; ±inf for removed segments."""
    valid = chain >= 0
    x, y = xy[np.maximum(chain, 0), 0], xy[np.maximum(chain, 0), 1]
    return np.column_stack(
        [
            np.where(valid, x, np.inf).min(1),
            np.where(valid, x, -np.inf).max(1),
            np.where(valid, y, np.inf).min(1),
            np.where(valid, y, -np.inf).max(1),
        ]
    )


def _split_segments(
    xy: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    kept: np.ndarray,
    near_diag: np.ndarray,
    params: CityParams,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Mid-block nodes: one (offset sideways into a bend) on ``bent_share`` of the segments and
    on every segment longer than ``split_longer_than`` (so no building is far from a node),
    three along a parabolic arc on ``curved_share``. Beside a diagonal, mid-block nodes stay
    on the straight line, so the segment cannot swing across the avenue.

    Returns the new nodes (numbered after ``xy``) and each segment's node chain, (n_seg, 5)
    padded with -1."""
    n = len(a)
    u = rng.random(n)
    free = kept & ~near_diag
    long_ = kept & (np.linalg.norm(xy[b] - xy[a], axis=1) > params.split_longer_than)
    curved = free & (u < params.curved_share)
    bent = ~curved & ((free & (u < params.curved_share + params.bent_share)) | long_)
    pa, pb = xy[a], xy[b]
    d = pb - pa
    normal = np.column_stack([-d[:, 1], d[:, 0]]) / np.linalg.norm(d, axis=1, keepdims=True)
    t_bend = rng.uniform(0.3, 0.7, n)
    off_bend = np.where(near_diag, 0.0, rng.uniform(-1.0, 1.0, n) * params.bend_offset)
    sag = rng.choice([-1.0, 1.0], n) * rng.uniform(0.5, 1.0, n) * params.curve_sagitta

    chain = np.full((n, 5), -1, np.int64)
    chain[:, 0] = a
    chain[:, 1] = b
    bi = np.flatnonzero(bent)
    bend_xy = pa[bi] + t_bend[bi, None] * d[bi] + off_bend[bi, None] * normal[bi]
    ids = len(xy) + np.arange(len(bi))
    chain[bi, 1], chain[bi, 2] = ids, b[bi]
    ci = np.flatnonzero(curved)
    ts = np.array([0.25, 0.5, 0.75])
    curve_xy = (
        pa[ci, None, :]
        + ts[None, :, None] * d[ci, None, :]
        + (4.0 * sag[ci, None] * ts * (1 - ts))[..., None] * normal[ci, None, :]
    ).reshape(-1, 2)
    ids = len(xy) + len(bi) + np.arange(3 * len(ci)).reshape(-1, 3)
    chain[ci, 1:4] = ids
    chain[ci, 4] = b[ci]
    return np.vstack([bend_xy, curve_xy]), chain


def _dead_ends(
    xy: np.ndarray, a: np.ndarray, b: np.ndarray, removed: np.ndarray, params: CityParams, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Dead-end lanes left where a segment is missing: from one end, part way along it.
    Returns start nodes, end points and the missing segment each lies on."""
    seg = np.flatnonzero(removed)
    keep = rng.random(len(seg)) < params.dead_end_share
    flip = rng.random(len(seg)) < 0.5
    frac = rng.uniform(*params.dead_end_length, len(seg))
    seg, flip, frac = seg[keep], flip[keep], frac[keep]
    start = np.where(flip, b[seg], a[seg])
    end = np.where(flip, a[seg], b[seg])
    pts = xy[start] + frac[:, None] * (xy[end] - xy[start])
    return start, pts, seg


def _edge_dead_ends(
    lat: _Lattice, params: CityParams, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roads leading off the map from a share of the border junctions (corners excluded)."""
    nx, ny = lat.nx, lat.ny
    sides = [
        (lat.node(np.arange(1, nx - 1), 0), (0.0, -1.0)),
        (lat.node(np.arange(1, nx - 1), ny - 1), (0.0, 1.0)),
        (lat.node(0, np.arange(1, ny - 1)), (-1.0, 0.0)),
        (lat.node(nx - 1, np.arange(1, ny - 1)), (1.0, 0.0)),
    ]
    nodes = np.concatenate([np.asarray(s[0]) for s in sides])
    outward = np.concatenate([np.tile(s[1], (len(np.atleast_1d(s[0])), 1)) for s in sides])
    keep = rng.random(len(nodes)) < params.edge_dead_end_share
    length = rng.uniform(*params.edge_dead_end_length, len(nodes))
    angle = rng.uniform(-0.3, 0.3, len(nodes))
    width = np.round(rng.uniform(*params.street_width, len(nodes)) * 2) / 2
    cos, sin = np.cos(angle), np.sin(angle)
    rot = np.column_stack([outward[:, 0] * cos - outward[:, 1] * sin, outward[:, 0] * sin + outward[:, 1] * cos])
    pts = lat.xy[nodes] + length[:, None] * rot
    return nodes[keep], pts[keep], width[keep]


def _block_diagonal(blocks: _Blocks, lat: _Lattice, diag: _Diagonals) -> np.ndarray:
    """Per block the diagonal's two junctions (only single-cell blocks are ever crossed)."""
    out = np.full((len(blocks.extent), 2), -1, np.int64)
    crossed = np.flatnonzero(diag.cell_ends[:, 0] >= 0)
    out[blocks.cell_block[crossed]] = diag.cell_ends[crossed]
    return out


def _group_padded(group: np.ndarray, values: np.ndarray, n_groups: int) -> np.ndarray:
    """``values`` gathered per group into an (n_groups, k) array padded with -1."""
    if len(group) == 0:
        return np.full((n_groups, 1), -1, np.int64)
    order = np.argsort(group, kind="stable")
    group, values = group[order], values[order]
    counts = np.bincount(group, minlength=n_groups)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    rank = np.arange(len(group)) - starts[group]
    out = np.full((n_groups, max(1, int(counts.max()))), -1, np.int64)
    out[group, rank] = values
    return out


# --------------------------------------------------------------------------- blocks and lots


def _block_sides(net: _Network) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Lattice segments on each side of each block: bottom, top, left, right, (n_blocks, k)."""
    lat, ext = net.lattice, net.blocks.extent
    i0, i1, j0, j1 = ext.T
    k = np.arange(max(1, int(max((i1 - i0).max(), (j1 - j0).max())) + 1))
    along_x = i0[:, None] + k
    along_y = j0[:, None] + k
    ok_x = along_x <= i1[:, None]
    ok_y = along_y <= j1[:, None]
    ax, ay = np.minimum(along_x, lat.nx - 2), np.minimum(along_y, lat.ny - 2)
    bottom = np.where(ok_x, lat.hseg(ax, j0[:, None]), -1)
    top = np.where(ok_x, lat.hseg(ax, j1[:, None] + 1), -1)
    left = np.where(ok_y, lat.vseg(i0[:, None], ay), -1)
    right = np.where(ok_y, lat.vseg(i1[:, None] + 1, ay), -1)
    return bottom, top, left, right


def _block_rects(net: _Network, params: CityParams) -> np.ndarray:
    """Each block's buildable rectangle (xlo, xhi, ylo, yhi): inside every side segment's node
    range, less half the road width and the setback. Side polylines lie within their nodes'
    bounding range, so the rectangle clears them by construction."""
    bottom, top, left, right = _block_sides(net)
    box, half = net.seg_box, 0.5 * net.seg_width

    def reduce(segs: np.ndarray, values: np.ndarray, fill: float, op) -> np.ndarray:
        v = np.where(segs >= 0, values[np.maximum(segs, 0)], fill)
        return op(v, axis=1)

    xlo = reduce(left, box[:, 1] + half, -np.inf, np.max) + params.setback
    xhi = reduce(right, box[:, 0] - half, np.inf, np.min) - params.setback
    ylo = reduce(bottom, box[:, 3] + half, -np.inf, np.max) + params.setback
    yhi = reduce(top, box[:, 2] - half, np.inf, np.min) - params.setback
    return np.column_stack([xlo, xhi, ylo, yhi])


@dataclass
class _Lots:
    """Candidate buildings: padded footprints and the block each stands in."""

    poly: np.ndarray  # (n, 6, 2) counter-clockwise, rectangles repeat their last vertex
    n_verts: np.ndarray  # (n,) 4 or 6
    block: np.ndarray  # (n,)

    def take(self, idx: np.ndarray) -> _Lots:
        return _Lots(self.poly[idx], self.n_verts[idx], self.block[idx])


def _make_lots(rects: np.ndarray, params: CityParams, rng: np.random.Generator) -> _Lots:
    """Rows along each block's long side, lots along the rows, one building per lot.

    Street rows put their building at the street edge; interior rows (wide blocks) centre it.
    Lot widths vary per block (a fine- or coarse-grained block) and per lot (jittered cuts)."""
    xlo, xhi, ylo, yhi = rects.T
    w, h = xhi - xlo, yhi - ylo
    good = (w >= params.min_side) & (h >= params.min_side)
    xlo, xhi, ylo, yhi, w, h = (v[good] for v in (xlo, xhi, ylo, yhi, w, h))
    blocks = np.flatnonzero(good)
    along_x = w >= h
    a_lo, a_len = np.where(along_x, xlo, ylo), np.where(along_x, w, h)
    c_lo, c_len = np.where(along_x, ylo, xlo), np.where(along_x, h, w)

    n_rows = np.clip(np.round(c_len / params.row_depth), 1, params.max_rows).astype(np.int64)
    row_block = np.repeat(np.arange(len(blocks)), n_rows)
    row_k = np.arange(len(row_block)) - np.repeat(np.cumsum(n_rows) - n_rows, n_rows)
    nr = n_rows[row_block]
    depth = c_len[row_block] / nr
    r_c0 = c_lo[row_block] + row_k * depth
    front = np.where(row_k == 0, -1, np.where(row_k == nr - 1, 1, 0))
    single = nr == 1
    front[single] = rng.choice([-1, 1], int(single.sum()))

    grain = np.exp(rng.normal(0.0, params.frontage_spread, len(blocks)))[row_block]
    length = a_len[row_block]
    n_lots = np.maximum(1, np.round(length / (params.lot_frontage * grain))).astype(np.int64)
    cuts = _jittered_cuts(n_lots, rng)
    lot_row = np.repeat(np.arange(len(row_block)), n_lots)
    first_cut = np.repeat(np.cumsum(n_lots + 1) - (n_lots + 1), n_lots)
    lot_k = np.arange(len(lot_row)) - np.repeat(np.cumsum(n_lots) - n_lots, n_lots)
    t0, t1 = cuts[first_cut + lot_k], cuts[first_cut + lot_k + 1]
    a0 = a_lo[row_block][lot_row] + t0 * length[lot_row]
    a1 = a_lo[row_block][lot_row] + t1 * length[lot_row]

    n = len(lot_row)
    gap = rng.uniform(0.5, 2.5, (n, 2))
    b_a0, b_a1 = a0 + gap[:, 0], a1 - gap[:, 1]
    d_lot = depth[lot_row]
    d_b = d_lot * rng.uniform(*params.depth_share, n)
    lot_front = front[lot_row]
    c0 = r_c0[lot_row]
    b_c0 = np.where(lot_front == -1, c0, np.where(lot_front == 1, c0 + d_lot - d_b, c0 + 0.5 * (d_lot - d_b)))
    b_c1 = b_c0 + d_b
    ok = (b_a1 - b_a0 >= params.min_side) & (d_b >= params.min_side)

    l_shape = rng.random(n) < params.l_shape_share
    notch = rng.uniform(0.3, 0.5, (n, 2))
    notch_hi_a = rng.random(n) < 0.5
    back_hi = np.where(lot_front == 0, rng.random(n) < 0.5, lot_front == -1)
    ax = along_x[row_block][lot_row]
    sel = np.flatnonzero(ok)
    poly, n_verts = _footprints(
        b_a0[sel], b_a1[sel], b_c0[sel], b_c1[sel], ax[sel], l_shape[sel], notch[sel], notch_hi_a[sel], back_hi[sel]
    )
    return _Lots(poly, n_verts, blocks[row_block[lot_row[sel]]])


def _jittered_cuts(n_lots: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Cut positions in [0, 1] for each row: n + 1 per row, ends fixed, inner cuts jittered
    by up to a quarter lot so neighbouring lots differ in width."""
    n_cut = n_lots + 1
    row = np.repeat(np.arange(len(n_lots)), n_cut)
    k = np.arange(len(row)) - np.repeat(np.cumsum(n_cut) - n_cut, n_cut)
    nl = n_lots[row]
    jitter = rng.uniform(-0.25, 0.25, len(row))
    jitter[(k == 0) | (k == nl)] = 0.0
    return (k + jitter) / nl


def _footprints(
    a0: np.ndarray,
    a1: np.ndarray,
    c0: np.ndarray,
    c1: np.ndarray,
    along_x: np.ndarray,
    l_shape: np.ndarray,
    notch: np.ndarray,
    notch_hi_a: np.ndarray,
    back_hi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Counter-clockwise polygons padded to ``POLY_VERTS``: rectangles, or L-shapes with a
    notch cut from a back corner (away from the street)."""
    n = len(a0)
    # unit-square shapes, notch at the (1, 1) corner, then mirrored into place
    u = np.empty((n, POLY_VERTS, 2))
    rect = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 1], [0, 1]], float)
    u[:] = rect
    li = np.flatnonzero(l_shape)
    na, nc = 1 - notch[li, 0], 1 - notch[li, 1]
    one, zero = np.ones(len(li)), np.zeros(len(li))
    u[li] = np.stack(
        [
            np.column_stack([zero, zero]),
            np.column_stack([one, zero]),
            np.column_stack([one, nc]),
            np.column_stack([na, nc]),
            np.column_stack([na, one]),
            np.column_stack([zero, one]),
        ],
        axis=1,
    )
    flip_a, flip_c = l_shape & ~notch_hi_a, l_shape & ~back_hi
    u[flip_a, :, 0] = 1 - u[flip_a, :, 0]
    u[flip_c, :, 1] = 1 - u[flip_c, :, 1]
    la = a0[:, None] + u[..., 0] * (a1 - a0)[:, None]
    lc = c0[:, None] + u[..., 1] * (c1 - c0)[:, None]
    x = np.where(along_x[:, None], la, lc)
    y = np.where(along_x[:, None], lc, la)
    poly = np.stack([x, y], axis=-1)
    n_verts = np.where(l_shape, 6, 4)
    # mirroring or swapping axes reverses the winding; restore counter-clockwise
    reverse = _signed_area(poly) < 0
    rev_idx = np.array([[3, 2, 1, 0, 0, 0], [5, 4, 3, 2, 1, 0]])
    idx = np.where(n_verts[:, None] == 6, rev_idx[1], rev_idx[0])
    poly[reverse] = np.take_along_axis(poly[reverse], idx[reverse][..., None], axis=1)
    return poly, n_verts


def _signed_area(poly: np.ndarray) -> np.ndarray:
    x, y = poly[..., 0], poly[..., 1]
    return 0.5 * (x * np.roll(y, -1, axis=1) - y * np.roll(x, -1, axis=1)).sum(axis=1)


# --------------------------------------------------------------------------- clearance


def _draw_layout(params: CityParams, cells: int, rng: np.random.Generator) -> tuple[_Network, _Lots]:
    """Network and the lots that keep clear of every road."""
    net = _build_network(cells, params, rng)
    lots = _make_lots(_block_rects(net, params), params, rng)
    keep = _clear_of_roads(lots.poly, net.node_xy[net.head], net.node_xy[net.tail], net.width)
    return net, lots.take(np.flatnonzero(keep))


def _clear_of_roads(poly: np.ndarray, a: np.ndarray, b: np.ndarray, width: np.ndarray) -> np.ndarray:
    """True where a footprint is farther than half the width plus ``MIN_CLEARANCE`` from every road."""
    reach = 0.5 * width + MIN_CLEARANCE
    r_lo, r_hi = np.minimum(a, b) - reach[:, None], np.maximum(a, b) + reach[:, None]
    p_lo, p_hi = poly.min(axis=1), poly.max(axis=1)
    bi, ri = _box_pairs(p_lo, p_hi, r_lo, r_hi)
    overlap = np.all((p_lo[bi] <= r_hi[ri]) & (r_lo[ri] <= p_hi[bi]), axis=1)
    bi, ri = bi[overlap], ri[overlap]
    dist = segment_polygon_distance(poly[bi], a[ri], b[ri])
    ok = np.ones(len(poly), bool)
    ok[bi[dist <= reach[ri]]] = False
    return ok


def _box_pairs(lo1: np.ndarray, hi1: np.ndarray, lo2: np.ndarray, hi2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs of boxes from two sets sharing a spatial-hash cell (a superset of overlaps)."""
    own1, key1 = _hash_cells(lo1, hi1)
    own2, key2 = _hash_cells(lo2, hi2)
    order = np.argsort(key2, kind="stable")
    key2, own2 = key2[order], own2[order]
    left = np.searchsorted(key2, key1, "left")
    count = np.searchsorted(key2, key1, "right") - left
    first = np.repeat(own1, count)
    pos = np.repeat(left - (np.cumsum(count) - count), count) + np.arange(int(count.sum()))
    second = own2[pos]
    pair = np.unique(first * len(lo2) + second)
    return pair // len(lo2), pair % len(lo2)


def _hash_cells(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each box's hash cells as (owner, key) rows."""
    c_lo = np.floor(lo / HASH_CELL).astype(np.int64)
    c_hi = np.floor(hi / HASH_CELL).astype(np.int64)
    span = c_hi - c_lo + 1
    count = span[:, 0] * span[:, 1]
    owner = np.repeat(np.arange(len(lo)), count)
    k = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    cx = c_lo[owner, 0] + k % span[owner, 0]
    cy = c_lo[owner, 1] + k // span[owner, 0]
    return owner, cx * (1 << 31) + cy


def segment_polygon_distance(poly: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance between each polygon (M, K, 2) and segment a–b (M, 2); 0 when they touch,
    cross, or the segment lies inside. Repeated vertices (padding) are harmless."""
    e0, e1 = poly, np.roll(poly, -1, axis=1)
    a3, b3 = a[:, None, :], b[:, None, :]
    d = np.minimum.reduce(
        [
            _point_segment_distance(a3, e0, e1),
            _point_segment_distance(b3, e0, e1),
            _point_segment_distance(e0, a3, b3),
        ]
    ).min(axis=1)
    o1, o2 = _cross(b3 - a3, e0 - a3), _cross(b3 - a3, e1 - a3)
    o3, o4 = _cross(e1 - e0, a3 - e0), _cross(e1 - e0, b3 - e0)
    crossing = np.any((o1 * o2 < 0) & (o3 * o4 < 0), axis=1)
    inside = _point_in_polygon(a, poly)
    return np.where(crossing | inside, 0.0, d)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _point_segment_distance(p: np.ndarray, s0: np.ndarray, s1: np.ndarray) -> np.ndarray:
    d = s1 - s0
    dd = (d * d).sum(-1)
    t = np.clip(((p - s0) * d).sum(-1) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - (s0 + t[..., None] * d), axis=-1)


def _point_in_polygon(p: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Crossing-number test of points (M, 2) in polygons (M, K, 2)."""
    x, y = p[:, 0:1], p[:, 1:2]
    xi, yi = poly[..., 0], poly[..., 1]
    xj, yj = np.roll(xi, -1, axis=1), np.roll(yi, -1, axis=1)
    straddle = (yi > y) != (yj > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = xi + (y - yi) * (xj - xi) / (yj - yi)
    return (np.count_nonzero(straddle & (x < x_at), axis=1) % 2) == 1


# --------------------------------------------------------------------------- assembly


def _assemble(params: CityParams, net: _Network, lots: _Lots, rng: np.random.Generator, name: str) -> City:
    """Turn network and lots into a ``City`` with attributes, specials and population."""
    polys = tuple(p[:k].copy() for p, k in zip(lots.poly, lots.n_verts, strict=True))
    centroid = _centroids(lots.poly)
    area = np.abs(_signed_area(lots.poly))
    floors = _floors(centroid, net.node_xy, params, rng)
    material = _materials(floors, rng)
    entrance = _entrances(net, lots, centroid)
    length = np.linalg.norm(net.node_xy[net.head] - net.node_xy[net.tail], axis=1)

    taken = np.zeros(len(polys), bool)
    refuges = _spread_pick(centroid, area, params.refuges, taken, 0.9, rng)
    fire_stations = _spread_pick(centroid, area, params.fire_stations, taken, 0.5, rng)
    police_offices = _spread_pick(centroid, area, params.police_offices, taken, 0.5, rng)
    ambulance_centres = _spread_pick(centroid, area, params.ambulance_centres, taken, 0.5, rng)
    hydrants = np.sort(rng.choice(len(net.head), min(params.hydrants, len(net.head)), replace=False))
    # a population seed places people, agents and fires anew on the same map
    pop_rng = rng if params.population_seed is None else np.random.default_rng(params.population_seed)
    population = _population(params, net.node_xy, centroid, area * floors, taken, refuges, pop_rng)
    return City(
        name=name,
        node_xy=net.node_xy,
        road_head=net.head,
        road_tail=net.tail,
        road_length=length,
        road_width=net.width.astype(np.float64),
        building_xy=centroid,
        building_footprint=polys,
        building_floors=floors,
        building_material=material,
        building_entrance=entrance,
        refuges=refuges,
        fire_stations=fire_stations,
        police_offices=police_offices,
        ambulance_centres=ambulance_centres,
        hydrants=hydrants.astype(np.int64),
        refuge_beds=None,
        population=population,
        initial_block_width=None,
    )


def _centroids(poly: np.ndarray) -> np.ndarray:
    """Area centroids (inside the footprint for rectangles and these L-shapes)."""
    x, y = poly[..., 0], poly[..., 1]
    xn, yn = np.roll(x, -1, axis=1), np.roll(y, -1, axis=1)
    c = x * yn - xn * y
    a = 0.5 * c.sum(axis=1)
    cx = ((x + xn) * c).sum(axis=1) / (6 * a)
    cy = ((y + yn) * c).sum(axis=1) / (6 * a)
    return np.column_stack([cx, cy])


def _floors(centroid: np.ndarray, node_xy: np.ndarray, params: CityParams, rng: np.random.Generator) -> np.ndarray:
    """Floors 1–5, taller toward a downtown centre drawn near the middle of the map."""
    lo, hi = node_xy.min(axis=0), node_xy.max(axis=0)
    centre = 0.5 * (lo + hi) + rng.normal(0.0, 0.08, 2) * (hi - lo)
    half_diag = 0.5 * float(np.linalg.norm(hi - lo))
    r = np.linalg.norm(centroid - centre, axis=1) / (params.downtown_radius * half_diag)
    mean = params.floors_suburb + (params.floors_downtown - params.floors_suburb) * np.exp(-(r**2))
    p = np.clip((mean - 1.0) / (MAX_FLOORS - 1), 0.0, 1.0)
    return 1 + rng.binomial(MAX_FLOORS - 1, p).astype(np.int64)


def _materials(floors: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Material code from ``MATERIAL_BY_FLOORS``: 0 wood, 1 steel, 2 concrete."""
    cum = np.cumsum(MATERIAL_BY_FLOORS, axis=1)[floors - 1]
    u = rng.random(len(floors))
    return np.minimum((u[:, None] >= cum).sum(axis=1), 2).astype(np.int64)


def _entrances(net: _Network, lots: _Lots, centroid: np.ndarray) -> np.ndarray:
    """The nearest node of the building's own block boundary (its side roads, their bend nodes,
    dead ends inside the block); across a diagonal only the junctions on the building's side
    count. Nearness is to the footprint's bounding box, ties broken toward its centre."""
    bottom, top, left, right = _block_sides(net)
    sides = np.concatenate([bottom, top, left, right], axis=1)
    chain = np.where(sides[..., None] >= 0, net.seg_chain[np.maximum(sides, 0)], -1)
    cand = np.concatenate([chain.reshape(len(sides), -1), net.block_stub_nodes], axis=1)[lots.block]
    pts = net.node_xy[np.maximum(cand, 0)]
    lo, hi = lots.poly.min(axis=1), lots.poly.max(axis=1)
    gap = np.maximum(np.maximum(lo[:, None, :] - pts, pts - hi[:, None, :]), 0.0)
    score = np.linalg.norm(gap, axis=-1) + 0.25 * np.linalg.norm(pts - centroid[:, None, :], axis=-1)
    score[cand < 0] = np.inf
    ends = net.block_diag[lots.block]
    cut = ends[:, 0] >= 0
    if cut.any():
        p0, p1 = net.node_xy[ends[cut, 0]], net.node_xy[ends[cut, 1]]
        side_b = _cross(p1 - p0, centroid[cut] - p0)
        side_c = _cross((p1 - p0)[:, None, :], pts[cut] - p0[:, None, :])
        score[cut] = np.where(side_b[:, None] * side_c < -1e-6, np.inf, score[cut])
    return cand[np.arange(len(cand)), np.argmin(score, axis=1)].astype(np.int64)


def _spread_pick(
    centroid: np.ndarray, area: np.ndarray, count: int, taken: np.ndarray, quantile: float, rng: np.random.Generator
) -> np.ndarray:
    """``count`` untaken buildings of at least the ``quantile`` area, spread over the map: one
    per cell of a coarse grid of anchors (cells drawn at random), the nearest to its anchor."""
    if count == 0 or not (~taken).any():
        return np.zeros(0, np.int64)
    free = ~taken
    big = free & (area >= np.quantile(area[free], quantile))
    lo, hi = centroid.min(axis=0), centroid.max(axis=0)
    cols = math.ceil(math.sqrt(count))
    rows = math.ceil(count / cols)
    cells = rng.permutation(cols * rows)[:count]
    anchors = lo + (np.column_stack([cells % cols, cells // cols]) + rng.uniform(0.3, 0.7, (count, 2))) * (
        (hi - lo) / [cols, rows]
    )
    picked = []
    for anchor in anchors:
        pool = big & ~taken
        if not pool.any():
            pool = ~taken
        if not pool.any():
            break
        idx = np.flatnonzero(pool)
        best = int(idx[np.argmin(np.linalg.norm(centroid[idx] - anchor, axis=1))])
        taken[best] = True
        picked.append(best)
    return np.array(picked, np.int64)


def place_population(city: City, seed: int) -> City:
    """The city with its population placed anew, as many of each kind as it has now: the PRL
    paper's second map is "the same Virtual City with a different distribution of civilians,
    agents and ignition points". Civilians go to ordinary buildings (by floor area), agents to
    random nodes, fire points to ordinary buildings away from the refuges."""
    pop = city.population
    params = CityParams(
        civilians=len(pop.civilians),
        fire_brigades=len(pop.fire_brigades),
        police_forces=len(pop.police_forces),
        ambulance_teams=len(pop.ambulance_teams),
        fire_points=len(pop.fire_points),
    )
    placed = _population(
        params,
        city.node_xy,
        city.building_xy,
        city.building_total_area,
        city.special_buildings(),
        city.refuges,
        np.random.default_rng(seed),
    )
    return replace(city, population=placed)


def _population(
    params: CityParams,
    node_xy: np.ndarray,
    centroid: np.ndarray,
    total_area: np.ndarray,
    special: np.ndarray,
    refuges: np.ndarray,
    rng: np.random.Generator,
) -> Population:
    """Civilians in ordinary buildings (weighted by floor area), agents on distinct random
    nodes, fire points in ordinary buildings away from the refuges."""
    ordinary = np.flatnonzero(~special)
    civilians = np.zeros(0, np.int64)
    if len(ordinary):  # a map of nothing but refuges and centres has no place for civilians
        w = total_area[ordinary] / total_area[ordinary].sum()
        civilians = np.sort(rng.choice(ordinary, params.civilians, p=w))
    n_agents = params.fire_brigades + params.police_forces + params.ambulance_teams
    nodes = rng.choice(len(node_xy), n_agents, replace=n_agents > len(node_xy))
    fb, pf = params.fire_brigades, params.police_forces
    return Population(
        civilians=civilians.astype(np.int64),
        fire_brigades=nodes[:fb].astype(np.int64),
        police_forces=nodes[fb : fb + pf].astype(np.int64),
        ambulance_teams=nodes[fb + pf :].astype(np.int64),
        fire_points=_fire_points(params, centroid, ordinary, refuges, rng),
    )


def _fire_points(
    params: CityParams, centroid: np.ndarray, ordinary: np.ndarray, refuges: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Ordinary buildings at least ``fire_point_min_distance`` from every refuge; if too few
    qualify, the farthest ones."""
    count = min(params.fire_points, len(ordinary))
    if count == 0:
        return np.zeros(0, np.int64)
    if len(refuges):
        d = np.linalg.norm(centroid[ordinary, None, :] - centroid[None, refuges, :], axis=-1).min(axis=1)
    else:
        d = np.full(len(ordinary), np.inf)
    far = ordinary[d >= params.fire_point_min_distance]
    if len(far) >= count:
        return np.sort(rng.choice(far, count, replace=False)).astype(np.int64)
    return np.sort(ordinary[np.argsort(-d, kind="stable")[:count]]).astype(np.int64)
