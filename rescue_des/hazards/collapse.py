"""Earthquake damage, collapse blockades, buriedness and collapse injuries.

The rules and their sources: docs/model.md, Earthquake, Collapse and debris, Burial.

Pure functions of numpy arrays; every random draw comes from the ``numpy.random.Generator``
passed in, and each function draws a fixed number of variates per element whatever the
inputs (so two runs with the same seed stay in step even when, say, the intensity differs).
Lengths are metres.

Modelling choices of ours (each is tested; docs/calibration.md):

* **Damage classes** are coded ``NONE=0, SLIGHT=1, MODERATE=2, SEVERE=3, DESTROYED=4``.
* **Intensity** ``s >= 0`` scales the quake twice, both monotone: (a) the probability of
  each damaged class is multiplied by ``min(s, 1)`` and the rest goes to *none* (a weaker
  quake damages fewer buildings); (b) the brokenness (clipped to 0–100; 0 for class
  *none*, which *RCRS* collapse leaves unbroken — N(0, 5) would break half of the intact
  buildings a little and bury everyone in them) is multiplied
  by ``s`` and clipped to 0–100 again (a weaker quake breaks them less, a stronger one more, saturating at 100). At
  ``s = 1`` the RCRS table holds exactly; at ``s = 0`` nothing is damaged. The class is drawn
  by inverse CDF from one uniform per building and brokenness from one standard normal per
  building, so for a fixed seed each building's class and brokenness are non-decreasing in
  ``s``. For ``s > 1`` the class stays the drawn class; only brokenness grows.
* **Blockades**: a building with brokenness ``b`` spreads debris a distance
  ``d = 7 m × floors × b/100 × U(0.1, 0.4)``. The road it faces (of the roads at its entrance
  node, the nearest to it) takes a block of width ``d`` (blocking every road of the node made
  half of a dense city impassable); any other road whose midpoint lies at distance ``r < d`` from the
  building's point takes ``d − r`` (what is left of the debris when it reaches the road).
  Debris of several buildings overlaps rather than stacks: the widest block on a road wins
  (summing made every downtown junction impassable), clipped to the road's width.
* **Blocked length**: the debris covers the building's frontage plus its spread on each side,
  ``facing + 2d`` on incident roads and ``facing + 2√(d² − r²)`` (the chord) on nearby ones,
  clipped to the road's length; the repair cost is block width × blocked length (m²).
* **Clearing rate**: a police removes 10 m² of repair cost per cycle on maps from files, RCRS's
  ``clear.repair.rate`` (``boot/config/clear.cfg``: "square meters per timestep per police
  force"; RCRS's repair cost is a blockade's area in m², as here). On generated cities it is
  20, ours: the rate the generated city's figures were calibrated with. A scenario's
  ``[police] clear_rate`` overrides both (``engine.clear_rate_for``; the probes:
  docs/findings/calibration-probes.md, "Clearing rate").
* **Passable**: ``width − block ≥ passage_width`` (the scenario's ``[disaster] passage_width``,
  3 m by default; the function's own default is 2 m), and a road with no block
  at all is always passable (some legacy roads are narrower than that and must stay usable).
  ``[disaster] passage = "lanes"`` takes RCRS legacy traffic's rule on maps that record lanes
  (legacy ``road.bin``): a road passes while one of its lanes stays free (``passable``). Not
  the default (docs/findings/calibration-probes.md, "Passage: the lane rule").
* **Buriedness bands**: partial ``0 < b ≤ 25``, half ``25 < b ≤ 50``, all ``b > 50``;
  brokenness 0 never buries. A buried person gets exactly the table value.
* **Injuries** follow the *RCRS* misc simulator (``misc.injury.*``): everyone inside a building
  with brokenness > 0 draws a collapse injury by material (:func:`initial_injury`), the newly
  buried also a bury injury (:func:`bury_injury`), and everyone inside a burning building a fire
  injury every cycle (:func:`fire_injury`). Rescue agents take 0.2 × d₀ truncated to an integer
  (fire: brigades only). *RCRS* keeps one table for every degree of collapse, and so does this.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

NONE, SLIGHT, MODERATE, SEVERE, DESTROYED = 0, 1, 2, 3, 4
CLASS_NAMES = ("none", "slight", "moderate", "severe", "destroyed")

#: p(class) per material (rows wood, steel, concrete), columns in class code order
#: none, slight, moderate, severe, destroyed (RCRS ``collapse.cfg`` lists them destroyed-first).
DAMAGE_PROBABILITIES = np.array(
    [
        [0.40, 0.10, 0.15, 0.15, 0.20],  # wood
        [0.20, 0.20, 0.20, 0.20, 0.20],  # steel
        [0.10, 0.10, 0.20, 0.25, 0.35],  # concrete
    ]
)
#: mean brokenness per class code; sd ``BROKENNESS_SD``.
BROKENNESS_MEAN = np.array([0.0, 25.0, 50.0, 75.0, 100.0])
BROKENNESS_SD = 5.0

#: debris spread: d = SPREAD_PER_FLOOR × floors × brokenness/100 × U(SPREAD_LOW, SPREAD_HIGH)
SPREAD_PER_FLOOR = 7.0
SPREAD_LOW, SPREAD_HIGH = 0.1, 0.4
PASSAGE_WIDTH = 2.0

#: buriedness by material (rows) and band (columns partial, half, all)
BURIEDNESS_TABLE = np.array([[20, 30, 60], [20, 35, 70], [35, 60, 80]])
BURY_PROBABILITY = np.array([1.0, 0.008, 0.008])

#: collapse injury (*RCRS* ``misc.injury.collapse.<material>.<degree>.<slight|serious|critical>``, the
#: same for every degree): probabilities per material (rows wood, steel, concrete), and d₀
COLLAPSE_INJURY_P = np.array([[0.5, 0.3, 0.02], [0.1, 0.03, 0.005], [0.1, 0.03, 0.005]])
INJURY_D0 = np.array([2.0, 10.0, 10000.0])
#: bury injury of the newly buried (``misc.injury.bury.*``) and fire injury per cycle in a burning
#: building (``misc.injury.fire.*``): probabilities and d₀ of slight / serious / critical
BURY_INJURY_P, BURY_INJURY_D0 = np.array([0.4, 0.5, 0.1]), np.array([3.0, 15.0, 100.0])
FIRE_INJURY_P, FIRE_INJURY_D0 = np.array([0.4, 0.2, 0.1]), np.array([5.0, 20.0, 100.0])
AGENT_INJURY_FACTOR = 0.2  # misc.injury.*.multiplier.{ambulance,police,fire} (fire: only brigades)


def draw_damage(material: np.ndarray, intensity: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Damage class (int8, 0 none … 4 destroyed) and brokenness (0–100) per building.

    ``intensity`` scales the class probabilities by ``min(intensity, 1)`` and brokenness by
    ``intensity`` (see the module docstring). Draws one uniform and one normal per building.
    """
    material = np.asarray(material, dtype=np.int64)
    if intensity < 0 or not np.isfinite(intensity):
        raise ValueError(f"intensity must be a finite number >= 0, got {intensity!r}")
    n = len(material)
    u = rng.random(n)
    z = rng.standard_normal(n)
    scale = min(float(intensity), 1.0)
    # Cumulative bounds from the most to the least damaged class, scaled by the intensity:
    # u below scale·p(destroyed) is destroyed, and so on; the rest is none.
    damaged = DAMAGE_PROBABILITIES[:, :0:-1]  # destroyed, severe, moderate, slight
    bounds = np.cumsum(damaged, axis=1)[material] * scale  # (n, 4)
    steps = (u[:, None] >= bounds).sum(axis=1)  # 0 → destroyed … 4 → none
    damage_class = (DESTROYED - steps).astype(np.int8)
    raw = BROKENNESS_MEAN[damage_class] + BROKENNESS_SD * z
    raw = np.where(damage_class > NONE, raw, 0.0)  # RCRS collapse draws brokenness for damaged classes only
    brokenness = np.clip(np.clip(raw, 0.0, 100.0) * float(intensity), 0.0, 100.0)
    return damage_class, brokenness


def spread_distance(floors: np.ndarray, brokenness: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Debris spread d (m) = 7 × floors × brokenness/100 × U(0.1, 0.4); one uniform per building."""
    floors = np.maximum(np.asarray(floors, dtype=float), 1.0)
    factor = rng.uniform(SPREAD_LOW, SPREAD_HIGH, size=len(floors))
    return SPREAD_PER_FLOOR * floors * np.asarray(brokenness, dtype=float) / 100.0 * factor


def blockades_with_length(
    road_head: np.ndarray,
    road_tail: np.ndarray,
    road_width: np.ndarray,
    node_xy: np.ndarray,
    building_xy: np.ndarray,
    entrance: np.ndarray,
    floors: np.ndarray,
    brokenness: np.ndarray,
    rng: np.random.Generator,
    facing: np.ndarray | float = 10.0,
    road_length: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Block width and blocked length (m) per road from the collapsed buildings.

    Roads incident to a building's entrance node take the full spread ``d``; other roads
    whose midpoint is at ``r < d`` from the building take ``d − r``. The widest block on a
    road wins, clipped to ``[0, road_width]``; the blocked length is the longest debris
    front (``facing + 2d`` or ``facing + 2√(d² − r²)``), clipped to the road's length. An
    entrance of ``-1`` means none (no incident roads).
    """
    road_head = np.asarray(road_head, dtype=np.int64)
    road_tail = np.asarray(road_tail, dtype=np.int64)
    width = np.asarray(road_width, dtype=float)
    node_xy = np.asarray(node_xy, dtype=float)
    entrance = np.asarray(entrance, dtype=np.int64)
    n_roads = len(road_head)
    n_b = len(entrance)
    face = np.broadcast_to(np.asarray(facing, dtype=float), (n_b,))
    mid = 0.5 * (node_xy[road_head] + node_xy[road_tail]) if n_roads else np.zeros((0, 2))
    length = np.linalg.norm(node_xy[road_head] - node_xy[road_tail], axis=1) if road_length is None else road_length
    d = spread_distance(floors, brokenness, rng)
    block = np.zeros(n_roads)
    front = np.zeros(n_roads)
    if n_roads == 0 or not np.any(d > 0):
        return block, front

    # The road the building faces: of the roads at its entrance node, the nearest to it.
    has_entrance = np.flatnonzero((entrance >= 0) & (d > 0))
    facing_road = _facing_road(road_head, road_tail, node_xy, np.asarray(building_xy, float), entrance, has_entrance)
    ok = facing_road >= 0
    np.maximum.at(block, facing_road[ok], d[has_entrance][ok])
    np.maximum.at(front, facing_road[ok], (face[has_entrance] + 2 * d[has_entrance])[ok])

    # Nearby roads: pairs (building, road) with midpoint distance < d, not incident.
    hit = np.flatnonzero(d > 0)
    pairs = cKDTree(np.asarray(building_xy, dtype=float)[hit]).sparse_distance_matrix(
        cKDTree(mid), float(d[hit].max()), output_type="ndarray"
    )
    if len(pairs):
        b = hit[pairs["i"]]
        r = pairs["j"]
        dist = pairs["v"]
        fr = np.full(n_b, -1, np.int64)
        fr[has_entrance] = facing_road
        keep = (dist < d[b]) & (r != fr[b])
        np.maximum.at(block, r[keep], (d[b] - dist)[keep])
        chord = face[b] + 2.0 * np.sqrt(np.maximum(d[b] ** 2 - dist**2, 0.0))
        np.maximum.at(front, r[keep], chord[keep])
    block = np.clip(block, 0.0, width)
    front = np.where(block > 0, np.minimum(front, length), 0.0)
    return block, front


def _facing_road(
    road_head: np.ndarray,
    road_tail: np.ndarray,
    node_xy: np.ndarray,
    building_xy: np.ndarray,
    entrance: np.ndarray,
    buildings: np.ndarray,
) -> np.ndarray:
    """For each of ``buildings``, the road at its entrance node nearest to it (-1 if none)."""
    n_nodes = len(node_xy)
    ends = np.concatenate([road_head, road_tail])
    roads = np.concatenate([np.arange(len(road_head)), np.arange(len(road_head))])
    order = np.argsort(ends, kind="stable")
    ends, roads = ends[order], roads[order]
    offsets = np.searchsorted(ends, np.arange(n_nodes + 1))
    start, stop = offsets[entrance[buildings]], offsets[entrance[buildings] + 1]
    counts = stop - start
    out = np.full(len(buildings), -1, np.int64)
    if counts.sum() == 0:
        return out
    owner = np.repeat(np.arange(len(buildings)), counts)
    pos = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts) + np.repeat(start, counts)
    cand = roads[pos]
    a, b = node_xy[road_head[cand]], node_xy[road_tail[cand]]
    p = building_xy[buildings[owner]]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12), 0.0, 1.0)
    dist = np.linalg.norm(a + ab * t[:, None] - p, axis=1)
    pick = np.lexsort((cand, dist, owner))  # per owner: nearest first, ties by road index
    first = np.ones(len(pick), bool)
    first[1:] = owner[pick][1:] != owner[pick][:-1]
    out[owner[pick][first]] = cand[pick][first]
    return out


#: m² of repair cost a police clears per cycle on maps from files: RCRS's (module docstring)
RCRS_CLEAR_RATE = 10.0
#: m² per cycle on generated cities: the rate their figures were calibrated with (module docstring)
GENERATED_CITY_CLEAR_RATE = 20.0


def repair_cost(block_width: np.ndarray, blocked_length: np.ndarray) -> np.ndarray:
    """Repair cost in m²: block width × the length of road the debris covers (docs/model.md, Collapse and debris)."""
    return np.asarray(block_width, dtype=float) * np.asarray(blocked_length, dtype=float)


def passable(
    road_width: np.ndarray,
    block_width: np.ndarray,
    passage_width: float = PASSAGE_WIDTH,
    lanes: np.ndarray | None = None,
) -> np.ndarray:
    """True where a vehicle gets through: ``width − block ≥ passage_width``, or where the road
    carries no block. With ``lanes`` ((R, 2): lanes toward head and toward tail, as a legacy
    ``road.bin`` gives them), RCRS legacy traffic's rule instead (its ``traffic`` simulator's
    road: lane width = width / all lanes; the block covers half its width from each side; a
    lane is lost once the block's half covers half of it, rounding half up; the road passes
    while a direction keeps a lane). A road with no lanes recorded passes by width."""
    width = np.asarray(road_width, dtype=float)
    block = np.asarray(block_width, dtype=float)
    by_width = (width - block >= passage_width) | (block <= 0.0)
    if lanes is None:
        return by_width
    lanes = np.asarray(lanes)
    total = lanes.sum(axis=1)
    has_lanes = total > 0
    # in whole millimetres, as RCRS keeps width and block: the same double arithmetic, so a block
    # of exactly half a lane rounds as there (in metres, 834 mm / 2 / 278 mm lands under 1.5)
    width_mm = np.maximum(np.rint(width * 1000.0), 1.0)
    block_mm = np.rint(block * 1000.0)
    lost = np.floor(block_mm / 2.0 / (width_mm / np.where(has_lanes, total, 1)) + 0.5)
    by_lanes = (lost < lanes.max(axis=1)) | (block <= 0.0)
    return np.where(has_lanes, by_lanes, by_width)


def lanes_for(passage: str, road_lanes: np.ndarray | None) -> np.ndarray | None:
    """The lanes ``passable`` takes under a scenario's ``[disaster] passage`` rule."""
    return road_lanes if passage == "lanes" else None


def _band(brokenness: np.ndarray) -> np.ndarray:
    """-1 for intact (0), 0 partial (0, 25], 1 half (25, 50], 2 all (50, 100]."""
    b = np.asarray(brokenness, dtype=float)
    band = np.digitize(b, [25.0, 50.0], right=True)
    return np.where(b > 0, band, -1)


def buriedness(material: np.ndarray, brokenness: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Buriedness (int) per person inside, from their building's material and brokenness.

    Buried with probability 1.0 (wood) or 0.008 (steel, concrete) when brokenness > 0;
    a buried person gets the table value for the brokenness band. One uniform per person.
    """
    material = np.asarray(material, dtype=np.int64)
    band = _band(brokenness)
    u = rng.random(len(material))
    value = BURIEDNESS_TABLE[material, np.maximum(band, 0)]
    buried = (band >= 0) & (u < BURY_PROBABILITY[material])
    return np.where(buried, value, 0).astype(np.int64)


def _draw_injury(u: np.ndarray, p: np.ndarray, d0: np.ndarray) -> np.ndarray:
    """slight / serious / critical with probabilities ``p`` (rows per person or one row) from one
    uniform each: the first ``p[0]`` of [0, 1) is slight, the next ``p[1]`` serious, then critical."""
    p = np.broadcast_to(np.asarray(p, dtype=float), (len(u), 3))
    edges = np.cumsum(p, axis=1)
    return np.where(u < edges[:, 0], d0[0], np.where(u < edges[:, 1], d0[1], np.where(u < edges[:, 2], d0[2], 0.0)))


def agent_share(d0: np.ndarray, is_agent: np.ndarray, factor: float = AGENT_INJURY_FACTOR) -> np.ndarray:
    """Rescue agents take ``factor`` × the injury, truncated to an integer (*RCRS* misc multipliers)."""
    return np.where(np.asarray(is_agent, dtype=bool), np.floor(d0 * factor), d0)


def initial_injury(
    material: np.ndarray, brokenness: np.ndarray, is_agent: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Collapse damage d₀ per person inside a collapsed building (0 = unhurt), *RCRS* misc:
    by material, slight / serious / critical with p wood .5/.3/.02, steel and concrete
    .1/.03/.005, d₀ = 2 / 10 / 10000 (critical kills at once); none when the building is intact.
    One uniform per person.
    """
    material = np.asarray(material, dtype=np.int64)
    u = rng.random(len(material))
    d0 = _draw_injury(u, COLLAPSE_INJURY_P[material], INJURY_D0)
    d0 = np.where(_band(brokenness) >= 0, d0, 0.0)
    return agent_share(d0, is_agent)


def bury_injury(is_agent: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Bury damage d₀ of each newly buried person, *RCRS* misc: slight / serious / critical with
    p .4/.5/.1 (every material), d₀ = 3 / 15 / 100. One uniform per person."""
    is_agent = np.asarray(is_agent, dtype=bool)
    u = rng.random(len(is_agent))
    return agent_share(_draw_injury(u, BURY_INJURY_P, BURY_INJURY_D0), is_agent)


def fire_injury(is_agent: np.ndarray, is_fire_brigade: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Fire damage added to each person inside a burning building, every cycle they are there
    (*RCRS* misc, ``processBurningBuildings``): slight / serious / critical with p .4/.2/.1,
    d₀ = 5 / 20 / 100; fire brigades take 0.2 of it (their multiplier), other agents all of it.
    One uniform per person."""
    u = rng.random(len(is_agent))
    d0 = _draw_injury(u, FIRE_INJURY_P, FIRE_INJURY_D0)
    return agent_share(d0, is_fire_brigade)
