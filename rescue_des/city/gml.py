"""RoboCup Rescue GML maps (``map.gml`` + ``scenario.xml``, the current RCRS format).

``map.gml`` (root ``rcr:map``) holds ``rcr:nodelist`` (``gml:Node``, a ``gml:id`` and
``gml:coordinates`` "x,y" in metres), ``rcr:edgelist`` (``gml:Edge``, two ``gml:directedNode``
with ``xlink:href="#id"``), ``rcr:buildinglist`` / ``rcr:roadlist`` (``rcr:building`` /
``rcr:road`` areas whose ``gml:Face`` is a ring of ``gml:directedEdge``, orientation ``+`` or
``-``; an edge with ``rcr:neighbour="id"`` is passable into that area) and ``rcr:spacelist``
(ignored). Namespaces: ``rcr`` = ``urn:roborescue:map:gml``, ``gml`` =
``http://www.opengis.net/gml``, ``xlink`` = ``http://www.w3.org/1999/xlink``.

How a GML map becomes a :class:`~rescue_des.city.model.City`:

- **Road graph = adjacency of road areas.** Every road area is one node at its polygon
  centroid (``node_xy``; ``node_ids`` = the road areas' ids, in ``rcr:roadlist`` order). Every
  unordered pair of road areas that share a passable edge (listed by either area) is one road:
  head = the area earlier in ``rcr:roadlist``, tail = the later one; length = |c1 − m| + |m − c2|
  with c the centroids and m the shared edge's midpoint; width = the shared edge's length. When
  a pair shares several passable edges, the longest one gives both midpoint and width. Roads
  are ordered by (head, tail) and ``road_ids`` is their running index 0..R−1 (GML has no road
  ids). Degenerate geometry never yields a zero: length and width are at least 1 mm.
- **Buildings**: footprint = the ring of the area's edge nodes in order (each directed edge
  contributes its start node; ``-`` reverses an edge; a ring whose orientations do not chain is
  re-chained by shared end nodes), ``building_xy`` = polygon centroid (vertex mean if the area
  is zero), floors = ``rcr:floors`` (default 1, at least 1; kept as given, where RCRS's GIS caps
  them at ``gis.map.max-floor``, 3 unless configured), material = ``rcr:buildingcode``
  (default 0): 0 wood, 1 steel, any other concrete (``model.material_of_code``).
  ``rcr:importance`` (default 1) is checked to be a number but has no field in ``City``. The attributes may sit on the ``gml:Face`` (as RCRS writes them)
  or on the ``rcr:building`` element.
- **Entrance**: the node of the first road area that a passable edge of the building leads to
  (the building's own ``rcr:neighbour`` edges in order, then road areas listing the building).
  A building that only neighbours buildings follows building neighbours breadth-first until it
  reaches a road area. A building with no path to a road area gets the road-area node nearest
  to its centroid.
- Centroids are the polygon centroids (shoelace); a zero-area polygon uses its vertex mean.
- **Coordinates in degrees.** Older RCRS maps in this format (its ``maps/gml/southampton``,
  ``maps/gml/test`` of that time) give ``gml:coordinates`` as "longitude,latitude" in
  degrees: the RCRS of their time read the format as latitude/longitude and scaled it to
  millimetres, today's reads metres. A map whose nodes all lie within ±180, ±90 and span less
  than one unit (no city is under a metre across, every city is under a degree) is read as
  degrees and projected onto a plane tangent at the centre of its bounding box, with the WGS84
  lengths of a degree of latitude and of longitude there, origin at the box's south-west
  corner (``degrees_to_metres``); over a city the projection's error is far below a metre.
  (That RCRS scaled both axes by one length, a metre's size in latitude; here longitude has
  its own, shorter by cos φ, so east-west lengths are not stretched.) RCRS's own test map of that time (``maps/gml/test``, degrees near 0, 0) loads so as a map
  184 × 156 m across; read as metres it was 1.6 mm across, with every road 1 mm long.
- An edge's start node is its ``gml:directedNode`` with orientation ``-`` and its end the one
  with ``+`` (document order when orientations are absent). A ``rcr:neighbour`` naming an
  ``rcr:spacelist`` entry is accepted and ignored; one naming no area at all is an error.
- Source ids are compared as strings (``"#"`` of an href stripped). ``node_ids`` and
  ``building_ids`` are int64 when every id is an integer, else arrays of ``str``.

``scenario.xml`` (root ``scenario:scenario``, namespace ``urn:roborescue:map:scenario``) holds
one element per item, each with ``scenario:location`` (an area id of the map) but aftershocks:

- ``fire`` → ``population.fire_points``; ``refuge``, ``firestation``, ``policeoffice``,
  ``ambulancecentre`` → ``City.refuges`` etc.: these must be buildings. Refuges are sorted by
  building index and listed once (a repeat is ignored, the first one's beds kept);
  ``scenario:bedCapacity`` → ``refuge_beds`` (a non-negative integer; -1 when absent);
  ``scenario:refillCapacity`` is accepted and ignored (every refuge refills at the fire
  model's rate).
- ``hydrant``: a road area; stored in ``City.hydrants`` as the first road (lowest index)
  incident to that area's node. A hydrant on a road area with no road is an error.
- ``gasstation``: accepted and its location checked, otherwise ignored.
- ``civilian``: civilians live in buildings. One on a building stays there; one on a road area
  goes to the first building (in ``rcr:buildinglist`` order) whose entrance is that area's
  node, else to the building whose centroid is nearest to the area's centroid.
- ``firebrigade``, ``policeforce``, ``ambulanceteam``: a road area's own node, or a building's
  entrance node.
- ``aftershock`` (RCRS since 2013; no location): ``scenario:time``, the cycle (2 or later),
  and ``scenario:intensity``, a number from 0 → ``City.aftershocks`` (cycle, intensity), in
  cycle order; a run strikes them (``scripts.ScriptRunner.map_aftershock``) unless
  ``[map] use_map_aftershocks = false``.

No ``scenario.xml`` means an empty population and no refuges, centres or hydrants. An element
of any other kind (or namespace) is an error naming it. Elements and attributes without a
namespace are accepted as if in the expected one.

Every problem is a :class:`~rescue_des.errors.MapFormatError` naming the file and the element
id or line: malformed XML (line and column), a missing required list entry or attribute, a
reference to an id that does not exist, a non-numeric coordinate, a scenario location the map
does not have. Both files are parsed by the standard library's expat into ElementTree elements,
so that each message can also give the line of the offending element.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from xml.parsers import expat

import numpy as np

from rescue_des.city.model import City, Population, building_at_node, material_of_code
from rescue_des.errors import MapFormatError, read_input

RCR = "urn:roborescue:map:gml"
#: coordinates beyond this (metres; UTM northings reach 1e7) are broken data: areas and distances overflow
MAX_COORDINATE_M = 1e9
GML = "http://www.opengis.net/gml"
XLINK = "http://www.w3.org/1999/xlink"
SCENARIO = "urn:roborescue:map:scenario"

#: root elements of the other GML map formats RCRS reads (its modules/maps), named in the error
OTHER_FORMATS = {"{http://www.opengis.net/app}Topology": "the Meijo University GML format (RCRSGML)"}

MAX_AFTERSHOCK_INTENSITY = 1e6  # RCRS reads any float and uses min(1, intensity): bound only the absurd

MIN_LENGTH = 1e-3  # metres: floor for road lengths and widths of degenerate geometry

SCENARIO_KINDS = (
    "fire",
    "refuge",
    "hydrant",
    "gasstation",
    "civilian",
    "firebrigade",
    "policeforce",
    "ambulanceteam",
    "firestation",
    "policeoffice",
    "ambulancecentre",
    "aftershock",
)
_BUILDING_KINDS = {"fire", "refuge", "firestation", "policeoffice", "ambulancecentre"}


# --------------------------------------------------------------------------- XML reading


class _Doc:
    """A parsed XML file: its root and the line of every element's start tag."""

    def __init__(self, path: Path, root: ET.Element, lines: dict[ET.Element, int]) -> None:
        self.path = path
        self.root = root
        self._lines = lines

    def where(self, elem: ET.Element) -> str:
        line = self._lines.get(elem)
        return f"line {line}" if line is not None else "?"

    def error(self, elem: ET.Element | None, message: str) -> MapFormatError:
        prefix = f"{self.where(elem)}: " if elem is not None else ""
        return MapFormatError(prefix + message, path=self.path)


def _name(raw: str) -> str:
    """expat's ``uri}local`` to ElementTree's ``{uri}local``."""
    return "{" + raw if "}" in raw else raw


def _parse_xml(path: Path) -> _Doc:
    """Parse with expat into an ElementTree, keeping each element's line for messages."""
    data = read_input(path, MapFormatError)

    builder = ET.TreeBuilder()
    lines: dict[ET.Element, int] = {}
    parser = expat.ParserCreate(namespace_separator="}")

    def start(tag: str, attrs: dict[str, str]) -> None:
        elem = builder.start(_name(tag), {_name(k): v for k, v in attrs.items()})
        lines[elem] = parser.CurrentLineNumber

    parser.StartElementHandler = start
    parser.EndElementHandler = lambda tag: builder.end(_name(tag))
    parser.CharacterDataHandler = builder.data
    try:
        parser.Parse(data, True)
    except expat.ExpatError as exc:
        raise MapFormatError(
            f"malformed XML: {expat.ErrorString(exc.code)}: line {exc.lineno}, column {exc.offset}",
            path=path,
        ) from None
    except LookupError as exc:  # an XML declaration naming an encoding Python does not know
        raise MapFormatError(f"malformed XML: line 1: {exc}", path=path) from None
    return _Doc(path, builder.close(), lines)


def _attr(elem: ET.Element, ns: str | None, name: str) -> str | None:
    """An attribute by namespaced name, or the same local name without a namespace."""
    if ns is not None:
        value = elem.get(f"{{{ns}}}{name}")
        if value is not None:
            return value
    return elem.get(name)


def _children(parent: ET.Element | None, ns: str, local: str) -> list[ET.Element]:
    if parent is None:
        return []
    return [c for c in parent if c.tag in (f"{{{ns}}}{local}", local)]


def _ref(value: str) -> str:
    value = value.strip()
    return value[1:] if value.startswith("#") else value


def _id_array(ids: list[str]) -> np.ndarray:
    try:
        return np.asarray([int(i) for i in ids], dtype=np.int64)
    except (ValueError, OverflowError):  # not all numbers, or numbers past int64: kept as text
        return np.asarray(ids, dtype=str)


# --------------------------------------------------------------------------- geometry


def polygon_centroid(poly: np.ndarray) -> np.ndarray:
    """Area centroid of a polygon (shoelace); its vertex mean when the area is zero."""
    if len(poly) == 0:
        return np.zeros(2)
    if len(poly) >= 3:
        x, y = poly[:, 0], poly[:, 1]
        # Shift to the first vertex so large coordinates do not cost precision.
        x = x - x[0]
        y = y - y[0]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cross = x * yn - xn * y
        a = cross.sum() / 2.0
        if abs(a) > 1e-12 * max(1.0, float(np.ptp(x) * np.ptp(y))):
            cx = ((x + xn) * cross).sum() / (6.0 * a)
            cy = ((y + yn) * cross).sum() / (6.0 * a)
            return np.array([cx + poly[0, 0], cy + poly[0, 1]])
    return poly.mean(axis=0)


def _ring(segments: list[tuple[str, str]]) -> list[str]:
    """Vertex ring of directed edges: each edge's start node, re-chained if orientations disagree."""
    n = len(segments)
    if all(segments[i][1] == segments[(i + 1) % n][0] for i in range(n)):
        return [a for a, _ in segments]
    segs = list(segments)
    if n >= 2 and segs[0][1] not in segs[1] and segs[0][0] in segs[1]:
        segs[0] = segs[0][::-1]
    for i in range(1, n):
        prev_end = segs[i - 1][1]
        if segs[i][0] != prev_end and segs[i][1] == prev_end:
            segs[i] = segs[i][::-1]
    return [a for a, _ in segs]


# --------------------------------------------------------------------------- map.gml


@dataclass
class _Area:
    ident: str
    kind: str  # "road" or "building"
    elem: ET.Element
    ring: list[str]  # node ids
    neighbours: list[tuple[str, str, ET.Element]]  # (neighbour area id, edge id, element), edge order
    floors: int = 1
    code: int = 0
    adjacent: list[str] = field(default_factory=list)  # own neighbours, then areas listing this one


def _int_attr(doc: _Doc, elem: ET.Element, name: str, default: int, owner: str) -> int:
    raw = _attr(elem, RCR, name)
    if raw is None:
        return default
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value != int(value) or abs(value) >= 2**31:
        raise doc.error(elem, f"{owner}: rcr:{name} expects an integer (below 2^31 in size), got {raw!r}")
    return int(value)


def _read_nodes(doc: _Doc) -> dict[str, tuple[float, float]]:
    nodes: dict[str, tuple[float, float]] = {}
    for nl in _children(doc.root, RCR, "nodelist"):
        for node in _children(nl, GML, "Node"):
            ident = _attr(node, GML, "id")
            if not ident:
                raise doc.error(node, "gml:Node without gml:id")
            if ident in nodes:
                raise doc.error(node, f"node {ident}: duplicate gml:id")
            coords = node.find(f".//{{{GML}}}coordinates")
            if coords is not None:
                text = (coords.text or "").strip()
                parts = text.split(",")
            else:
                pos = node.find(f".//{{{GML}}}pos")
                if pos is None:
                    raise doc.error(node, f'node {ident}: no gml:coordinates (expected "x,y" in metres)')
                text = (pos.text or "").strip()
                parts = text.split()
            try:
                xy = [float(p) for p in parts]
            except ValueError:
                xy = []
            if len(xy) not in (2, 3) or not all(math.isfinite(v) for v in xy):
                raise doc.error(node, f'node {ident}: coordinates {text!r} are not two numbers "x,y" (metres)')
            if any(abs(v) > MAX_COORDINATE_M for v in xy[:2]):
                raise doc.error(
                    node, f"node {ident}: coordinate out of range (|x|, |y| ≤ {MAX_COORDINATE_M:.0e} m), got {text!r}"
                )
            nodes[ident] = (xy[0], xy[1])
    return nodes


def looks_like_degrees(points) -> bool:
    """Whether node coordinates are longitude/latitude in degrees rather than metres: all within
    ±180 and ±90, spanning less than one unit (see the module's docstring)."""
    xy = np.asarray(list(points), dtype=np.float64).reshape(-1, 2)
    if len(xy) < 2:
        return False
    lon, lat = xy[:, 0], xy[:, 1]
    span = max(float(np.ptp(lon)), float(np.ptp(lat)))
    return bool(0 < span < 1.0 and np.all(np.abs(lon) <= 180) and np.all(np.abs(lat) <= 90))


def degrees_to_metres(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """(longitude, latitude) in degrees → (x east, y north) in metres from the south-west corner
    of their bounding box, on the plane tangent at the box's centre. A degree there is
    111132.92 − 559.82 cos 2φ + 1.175 cos 4φ − 0.0023 cos 6φ metres of latitude and
    111412.84 cos φ − 93.5 cos 3φ + 0.118 cos 5φ metres of longitude (the WGS84 ellipsoid's
    series at latitude φ)."""
    xy = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    low, high = xy.min(axis=0), xy.max(axis=0)
    phi = math.radians(float(low[1] + high[1]) / 2)
    per_lat = 111132.92 - 559.82 * math.cos(2 * phi) + 1.175 * math.cos(4 * phi) - 0.0023 * math.cos(6 * phi)
    per_lon = 111412.84 * math.cos(phi) - 93.5 * math.cos(3 * phi) + 0.118 * math.cos(5 * phi)
    metres = (xy - low) * np.array([per_lon, per_lat])
    return [(float(x), float(y)) for x, y in metres]


def _read_edges(doc: _Doc, nodes: dict[str, tuple[float, float]]) -> dict[str, tuple[str, str]]:
    edges: dict[str, tuple[str, str]] = {}
    for el in _children(doc.root, RCR, "edgelist"):
        for edge in _children(el, GML, "Edge"):
            ident = _attr(edge, GML, "id")
            if not ident:
                raise doc.error(edge, "gml:Edge without gml:id")
            if ident in edges:
                raise doc.error(edge, f"edge {ident}: duplicate gml:id")
            ends = _children(edge, GML, "directedNode")
            if len(ends) != 2:
                raise doc.error(edge, f"edge {ident}: expected 2 gml:directedNode, found {len(ends)}")
            refs = []
            for end in ends:
                href = _attr(end, XLINK, "href")
                if href is None:
                    raise doc.error(end, f"edge {ident}: gml:directedNode without xlink:href")
                ref = _ref(href)
                if ref not in nodes:
                    raise doc.error(end, f"edge {ident}: node {ref} is not in rcr:nodelist")
                refs.append(ref)
            # GML topology: orientation "-" marks the start node, "+" the end; else document order.
            if [_attr(e, None, "orientation") for e in ends] == ["+", "-"]:
                refs.reverse()
            edges[ident] = (refs[0], refs[1])
    return edges


def _read_areas(doc: _Doc, edges: dict[str, tuple[str, str]]) -> tuple[list[_Area], set[str]]:
    areas: list[_Area] = []
    seen: set[str] = set()
    spaces: set[str] = set()
    for sl in _children(doc.root, RCR, "spacelist"):
        for sp in sl:
            ident = _attr(sp, GML, "id")
            if ident:
                spaces.add(ident)
    for list_name, kind in (("buildinglist", "building"), ("roadlist", "road")):
        for lst in _children(doc.root, RCR, list_name):
            for elem in _children(lst, RCR, kind):
                ident = _attr(elem, GML, "id")
                if not ident:
                    raise doc.error(elem, f"rcr:{kind} without gml:id")
                if ident in seen:
                    raise doc.error(elem, f"{kind} {ident}: duplicate area gml:id")
                seen.add(ident)
                segments: list[tuple[str, str]] = []
                neighbours: list[tuple[str, str, ET.Element]] = []
                for de in elem.iter(f"{{{GML}}}directedEdge"):
                    href = _attr(de, XLINK, "href")
                    if href is None:
                        raise doc.error(de, f"{kind} {ident}: gml:directedEdge without xlink:href")
                    ref = _ref(href)
                    if ref not in edges:
                        raise doc.error(de, f"{kind} {ident}: edge {ref} is not in rcr:edgelist")
                    orient = (_attr(de, None, "orientation") or "+").strip()
                    if orient not in ("+", "-"):
                        raise doc.error(de, f"{kind} {ident}: edge {ref} orientation {orient!r}, expected '+' or '-'")
                    a, b = edges[ref]
                    segments.append((a, b) if orient == "+" else (b, a))
                    nb = _attr(de, RCR, "neighbour")
                    if nb is not None and nb.strip():
                        neighbours.append((_ref(nb), ref, de))
                if not segments:
                    raise doc.error(elem, f"{kind} {ident}: no gml:directedEdge (an area needs a boundary)")
                area = _Area(ident, kind, elem, _ring(segments), neighbours)
                if kind == "building":
                    owner = f"building {ident}"
                    face = elem.find(f"{{{GML}}}Face")
                    holders = [e for e in (face, elem) if e is not None]

                    def holder(name: str, holders: list[ET.Element] = holders) -> ET.Element:
                        return next((e for e in holders if _attr(e, RCR, name) is not None), holders[-1])

                    area.floors = max(_int_attr(doc, holder("floors"), "floors", 1, owner), 1)
                    area.code = _int_attr(doc, holder("buildingcode"), "buildingcode", 0, owner)
                    imp_at = holder("importance")
                    imp = _attr(imp_at, RCR, "importance")
                    if imp is not None:
                        try:
                            float(imp)
                        except ValueError:
                            raise doc.error(imp_at, f"{owner}: rcr:importance expects a number, got {imp!r}") from None
                areas.append(area)
    return areas, spaces


# --------------------------------------------------------------------------- scenario.xml


@dataclass
class _Placed:
    civilians: list[int] = field(default_factory=list)
    fire_brigades: list[int] = field(default_factory=list)
    police_forces: list[int] = field(default_factory=list)
    ambulance_teams: list[int] = field(default_factory=list)
    fire_points: list[int] = field(default_factory=list)
    refuges: dict[int, int] = field(default_factory=dict)  # building index -> beds
    fire_stations: list[int] = field(default_factory=list)
    police_offices: list[int] = field(default_factory=list)
    ambulance_centres: list[int] = field(default_factory=list)
    hydrants: list[int] = field(default_factory=list)
    aftershocks: list[tuple[int, float]] = field(default_factory=list)  # (cycle, intensity)


# --------------------------------------------------------------------------- loader


def load_gml(folder: str | Path) -> City:
    """Load a GML map folder (``map.gml`` and optional ``scenario.xml``) as a :class:`City`."""
    folder = Path(folder)
    if not folder.is_dir():
        raise MapFormatError("GML map folder not found", path=folder)
    map_path = folder / "map.gml"
    doc = _parse_xml(map_path)
    if doc.root.tag not in (f"{{{RCR}}}map", "map"):
        other = OTHER_FORMATS.get(doc.root.tag)
        hint = f": this is {other}, which RCRS's map tools convert to this one" if other else ""
        raise doc.error(doc.root, f"root element is {doc.root.tag!r}, expected rcr:map ({RCR}){hint}")

    nodes = _read_nodes(doc)
    if looks_like_degrees(nodes.values()):
        nodes = dict(zip(nodes, degrees_to_metres(list(nodes.values())), strict=True))
    edges = _read_edges(doc, nodes)
    areas, spaces = _read_areas(doc, edges)
    by_id = {a.ident: a for a in areas}

    roads = [a for a in areas if a.kind == "road"]
    buildings = [a for a in areas if a.kind == "building"]
    if not roads:
        raise MapFormatError("no road areas (rcr:roadlist is missing or empty)", path=map_path)
    node_index = {a.ident: k for k, a in enumerate(roads)}
    building_index = {a.ident: k for k, a in enumerate(buildings)}

    def ring_xy(area: _Area) -> np.ndarray:
        return np.asarray([nodes[n] for n in area.ring], dtype=np.float64).reshape(-1, 2)

    def edge_xy(edge_id: str) -> tuple[np.ndarray, np.ndarray]:
        a, b = edges[edge_id]
        return np.asarray(nodes[a], dtype=np.float64), np.asarray(nodes[b], dtype=np.float64)

    # Neighbour links: check every reference, then make adjacency symmetric.
    for area in areas:
        for nb, edge_id, de in area.neighbours:
            if nb not in by_id and nb not in spaces:
                raise doc.error(
                    de,
                    f"{area.kind} {area.ident}: edge {edge_id} has rcr:neighbour {nb}, which is not an area of the map",
                )
    for area in areas:
        for nb, _, _ in area.neighbours:
            if nb in by_id and nb != area.ident and nb not in area.adjacent:
                area.adjacent.append(nb)
    for area in areas:
        for nb, _, _ in area.neighbours:
            other = by_id.get(nb)
            if other is not None and other is not area and area.ident not in other.adjacent:
                other.adjacent.append(area.ident)

    node_xy = np.asarray([polygon_centroid(ring_xy(a)) for a in roads], dtype=np.float64).reshape(-1, 2)

    # Roads: one per unordered pair of adjacent road areas, the longest shared edge.
    best: dict[tuple[int, int], tuple[float, str]] = {}
    for area in roads:
        i = node_index[area.ident]
        for nb, edge_id, _ in area.neighbours:
            j = node_index.get(nb)
            if j is None or j == i:
                continue
            key = (min(i, j), max(i, j))
            p, q = edge_xy(edge_id)
            w = float(np.linalg.norm(q - p))
            if key not in best or w > best[key][0]:
                best[key] = (w, edge_id)
    keys = sorted(best)
    head = np.asarray([k[0] for k in keys], dtype=np.int64)
    tail = np.asarray([k[1] for k in keys], dtype=np.int64)
    length = np.empty(len(keys), np.float64)
    width = np.empty(len(keys), np.float64)
    for r, key in enumerate(keys):
        w, edge_id = best[key]
        p, q = edge_xy(edge_id)
        m = 0.5 * (p + q)
        length[r] = np.linalg.norm(node_xy[key[0]] - m) + np.linalg.norm(m - node_xy[key[1]])
        width[r] = w
    length = np.maximum(length, MIN_LENGTH)
    width = np.maximum(width, MIN_LENGTH)

    # Buildings.
    footprints = tuple(ring_xy(b) for b in buildings)
    building_xy = np.asarray([polygon_centroid(p) for p in footprints], dtype=np.float64).reshape(-1, 2)
    entrance = np.empty(len(buildings), np.int64)
    for k, b in enumerate(buildings):
        entrance[k] = _entrance(b, by_id, node_index, node_xy, building_xy[k])

    placed = _read_scenario(
        folder / "scenario.xml",
        by_id,
        node_index,
        building_index,
        entrance,
        node_xy,
        building_xy,
        head,
        tail,
    )

    ref_idx = np.asarray(sorted(placed.refuges), dtype=np.int64)
    beds = np.asarray([placed.refuges[int(i)] for i in ref_idx], dtype=np.int64)

    def arr(values: list[int]) -> np.ndarray:
        return np.asarray(values, dtype=np.int64)

    return City(
        name=folder.resolve().name,
        node_xy=node_xy,
        road_head=head,
        road_tail=tail,
        road_length=length,
        road_width=width,
        building_xy=building_xy,
        building_footprint=footprints,
        building_floors=np.asarray([b.floors for b in buildings], dtype=np.int64),
        building_material=material_of_code([b.code for b in buildings]),
        building_entrance=entrance,
        refuges=ref_idx,
        fire_stations=arr(placed.fire_stations),
        police_offices=arr(placed.police_offices),
        ambulance_centres=arr(placed.ambulance_centres),
        hydrants=arr(placed.hydrants),
        refuge_beds=beds,
        aftershocks=tuple(sorted(placed.aftershocks)),
        population=Population(
            civilians=arr(placed.civilians),
            fire_brigades=arr(placed.fire_brigades),
            police_forces=arr(placed.police_forces),
            ambulance_teams=arr(placed.ambulance_teams),
            fire_points=arr(placed.fire_points),
        ),
        node_ids=_id_array([a.ident for a in roads]),
        road_ids=np.arange(len(keys), dtype=np.int64),
        building_ids=_id_array([b.ident for b in buildings]),
    )


def _entrance(
    building: _Area,
    by_id: dict[str, _Area],
    node_index: dict[str, int],
    node_xy: np.ndarray,
    centre: np.ndarray,
) -> int:
    """First road area reached breadth-first through building neighbours; else the nearest node."""
    seen = {building.ident}
    queue = deque([building])
    while queue:
        area = queue.popleft()
        for nb in area.adjacent:
            if nb in node_index:
                return node_index[nb]
            if nb not in seen:
                seen.add(nb)
                queue.append(by_id[nb])
    return int(np.argmin(np.linalg.norm(node_xy - centre, axis=1)))


def _whole_number(raw: str | None) -> int | None:
    """A scenario attribute written as an integer (spaces around allowed), else None: the caller checks its range."""
    try:
        return int((raw or "").strip())
    except ValueError:
        return None


def _aftershock(doc: _Doc, elem: ET.Element) -> tuple[int, float]:
    """(cycle, intensity) of a ``scenario:aftershock``: ``scenario:time`` a cycle after the
    first (RCRS strikes the main quake at cycle 1 and an aftershock at any later one),
    ``scenario:intensity`` a number from 0 (RCRS scales the debris by min(1, intensity))."""
    raw_time, raw_intensity = _attr(elem, SCENARIO, "time"), _attr(elem, SCENARIO, "intensity")
    cycle = _whole_number(raw_time)
    if cycle is None or not 2 <= cycle < 2**31:
        raise doc.error(elem, f"scenario:aftershock: time expects a cycle from 2 (whole number), got {raw_time!r}")
    try:
        intensity = float((raw_intensity or "").strip())
    except ValueError:
        intensity = -1.0
    if not (math.isfinite(intensity) and 0 <= intensity <= MAX_AFTERSHOCK_INTENSITY):
        raise doc.error(
            elem,
            f"scenario:aftershock: intensity expects a number from 0 to {MAX_AFTERSHOCK_INTENSITY:g}, "
            f"got {raw_intensity!r}",
        )
    return cycle, intensity


def _read_scenario(
    path: Path,
    by_id: dict[str, _Area],
    node_index: dict[str, int],
    building_index: dict[str, int],
    entrance: np.ndarray,
    node_xy: np.ndarray,
    building_xy: np.ndarray,
    head: np.ndarray,
    tail: np.ndarray,
) -> _Placed:
    placed = _Placed()
    if not path.exists():
        return placed
    doc = _parse_xml(path)
    if doc.root.tag not in (f"{{{SCENARIO}}}scenario", "scenario"):
        raise doc.error(doc.root, f"root element is {doc.root.tag!r}, expected scenario:scenario ({SCENARIO})")

    for elem in doc.root:
        tag = elem.tag
        ns, _, local = tag[1:].partition("}") if tag.startswith("{") else ("", "", tag)
        if ns not in ("", SCENARIO) or local not in SCENARIO_KINDS:
            raise doc.error(elem, f"unknown scenario element {tag!r}, expected one of {', '.join(SCENARIO_KINDS)}")
        if local == "aftershock":
            placed.aftershocks.append(_aftershock(doc, elem))
            continue
        loc = _attr(elem, SCENARIO, "location")
        if loc is None or not loc.strip():
            raise doc.error(elem, f"scenario:{local} without scenario:location")
        loc = _ref(loc)
        area = by_id.get(loc)
        if area is None:
            raise doc.error(elem, f"scenario:{local} location {loc} is not an area of map.gml")

        if local in _BUILDING_KINDS:
            if area.kind != "building":
                raise doc.error(elem, f"scenario:{local} location {loc} is a road area, expected a building")
            b = building_index[loc]
            if local == "fire":
                placed.fire_points.append(b)
            elif local == "refuge":
                raw = _attr(elem, SCENARIO, "bedCapacity")
                beds = -1
                if raw is not None:
                    beds = _whole_number(raw)
                    if beds is None or not 0 <= beds < 2**31:
                        raise doc.error(
                            elem,
                            f"scenario:refuge {loc}: bedCapacity expects an integer from 0 to 2^31 - 1, got {raw!r}",
                        )
                placed.refuges.setdefault(b, beds)
            elif local == "firestation":
                placed.fire_stations.append(b)
            elif local == "policeoffice":
                placed.police_offices.append(b)
            else:
                placed.ambulance_centres.append(b)
        elif local == "hydrant":
            if area.kind != "road":
                raise doc.error(elem, f"scenario:hydrant location {loc} is a building, expected a road area")
            n = node_index[loc]
            incident = np.flatnonzero((head == n) | (tail == n))
            if len(incident) == 0:
                raise doc.error(
                    elem, f"scenario:hydrant location {loc}: the road area has no road to another road area"
                )
            placed.hydrants.append(int(incident[0]))
        elif local == "gasstation":
            pass
        elif local == "civilian":
            if area.kind == "building":
                placed.civilians.append(building_index[loc])
            else:
                if len(building_xy) == 0:
                    raise doc.error(elem, f"scenario:civilian location {loc}: the map has no building to put it in")
                placed.civilians.append(building_at_node(node_index[loc], entrance, building_xy, node_xy))
        else:
            node = node_index[loc] if area.kind == "road" else int(entrance[building_index[loc]])
            {
                "firebrigade": placed.fire_brigades,
                "policeforce": placed.police_forces,
                "ambulanceteam": placed.ambulance_teams,
            }[local].append(node)
    return placed
