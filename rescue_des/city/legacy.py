"""RoboCup Rescue legacy binary maps (the 2006-era format the papers ran on).

A folder holds ``node.bin``, ``road.bin``, ``building.bin``, ``gisini.txt`` and optionally
``blockades.lst``. Integers are int32 little-endian. Each ``.bin`` file has a 12-byte header,
a record count, then records that each start with a size word. The size word is not
consistent across files of the sample maps (node records count it, road records do not),
so records are parsed by their structure and the file's total length must add up exactly.

Read as RCRS's own GIS and blockade simulator (2006) read them, where they accept more than
the sample maps show: a civilian may start on a node or a road (it goes into the first building
whose entrance is that node, a road's head, else the nearest building, as a GML civilian on a
road area does); ``blockades.lst`` may carry ``#`` comment lines; without ``blockades.lst`` the
block field of ``road.bin`` gives the starting blockades; a building code other than 0 (wood)
or 1 (steel) is concrete. Nodes, roads and buildings share one id space (``gisini.txt`` names
any of them by id alone), so an id in two files is an error. Where RCRS is laxer, this reader
refuses on purpose: an unknown ``gisini.txt`` key (RCRS skips the line: a typo such as
``FireBrigde=`` would drop every brigade), a ``blockades.lst`` with more or fewer lines than
roads, a block wider than its road (RCRS clamps it with a warning). One departure in what is
read: a building's size is its footprint polygon's area, where RCRS's fire simulator takes the
ground area ``building.bin`` stores (docs/calibration.md).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from rescue_des.city.model import City, Population, building_at_node, material_of_code
from rescue_des.errors import MapFormatError, read_input

HEADER_INTS = 3
MM = 1e-3

GISINI_KINDS = {
    "FireStation",
    "PoliceOffice",
    "AmbulanceCenter",
    "AmbulanceCentre",
    "Refuge",
    "Civilian",
    "FireBrigade",
    "PoliceForce",
    "AmbulanceTeam",
    "FirePoint",
}


class _IntReader:
    """Walks an int32 buffer and reports the byte offset of anything that does not fit."""

    def __init__(self, path: Path) -> None:
        self.path = path
        raw = read_input(path, MapFormatError)
        if len(raw) % 4:
            raise MapFormatError(f"size {len(raw)} bytes is not a multiple of 4 (int32 records expected)", path=path)
        self.ints = np.frombuffer(raw, dtype="<i4")
        self.pos = 0

    def take(self, n: int, what: str) -> np.ndarray:
        if n < 0:
            raise MapFormatError(f"byte offset {4 * self.pos}: negative {what} count {n}", path=self.path)
        if self.pos + n > len(self.ints):
            raise MapFormatError(
                f"byte offset {4 * self.pos}: truncated, expected {n} more int32 for {what} "
                f"but the file ends at byte {4 * len(self.ints)}",
                path=self.path,
            )
        out = self.ints[self.pos : self.pos + n]
        self.pos += n
        return out

    def one(self, what: str) -> int:
        return int(self.take(1, what)[0])

    def count(self, min_record_ints: int) -> int:
        """Read the record count and check that the file can hold that many records."""
        self.take(HEADER_INTS, "header")
        offset = 4 * self.pos
        n = self.one("record count")
        if n < 0:
            raise MapFormatError(f"byte offset {offset}: negative record count {n}", path=self.path)
        room = len(self.ints) - self.pos
        if n * min_record_ints > room:
            raise MapFormatError(
                f"byte offset {offset}: record count {n} needs at least {4 * n * min_record_ints} bytes "
                f"but only {4 * room} remain",
                path=self.path,
            )
        return n

    def done(self) -> None:
        if self.pos != len(self.ints):
            raise MapFormatError(
                f"byte offset {4 * self.pos}: {4 * (len(self.ints) - self.pos)} bytes left after the "
                f"last record (padded file or wrong record count)",
                path=self.path,
            )


def read_nodes(path: Path) -> tuple[np.ndarray, np.ndarray]:
    r = _IntReader(path)
    n = r.count(min_record_ints=1 + 4 + 1)
    ids = np.empty(n, np.int64)
    xy = np.empty((n, 2), np.float64)
    for k in range(n):
        r.one("record size")
        ids[k], x, y, n_edges = (int(v) for v in r.take(4, "node"))
        xy[k] = (x * MM, y * MM)
        r.take(n_edges, "node edges")
        r.take(6 * n_edges + 1, "node trailer")
    r.done()
    _unique(ids, "node", path)
    return ids, xy


def read_roads(path: Path) -> dict[str, np.ndarray]:
    r = _IntReader(path)
    n = r.count(min_record_ints=17)
    out = {k: np.empty(n, np.int64) for k in ("id", "head", "tail", "length", "width", "block")}
    out["lanes"] = np.empty((n, 2), np.int64)
    for k in range(n):
        r.one("record size")
        rec = r.take(16, "road")
        out["id"][k], out["head"][k], out["tail"][k], out["length"][k] = rec[:4]
        out["width"][k], out["block"][k] = rec[9], rec[10]
        out["lanes"][k] = rec[13], rec[14]  # linesToHead, linesToTail
        if rec[9] <= 0:  # a road of no width passes nothing: a broken record, not a map
            raise MapFormatError(
                f"byte offset {4 * (r.pos - 16 + 9)}: road {out['id'][k]} has width {rec[9]} mm, expected > 0",
                path=path,
            )
        for field_index in (13, 14):
            if rec[field_index] < 0:
                raise MapFormatError(
                    f"byte offset {4 * (r.pos - 16 + field_index)}: road {out['id'][k]} has "
                    f"{rec[field_index]} lanes {'toward head' if field_index == 13 else 'toward tail'}, expected ≥ 0",
                    path=path,
                )
    r.done()
    _unique(out["id"], "road", path)
    return out


def _unique(ids: np.ndarray, what: str, path: Path) -> None:
    """Ids name objects in gisini.txt and in other files: two records of one id are an error."""
    values, counts = np.unique(ids, return_counts=True)
    if (counts > 1).any():
        raise MapFormatError(f"{what} id {int(values[counts > 1][0])} is given twice", path=path)


def _unique_across(folder: Path, node_ids: np.ndarray, road_ids: np.ndarray, building_ids: np.ndarray) -> None:
    """RCRS keeps one id space for nodes, roads and buildings (gisini.txt names any of them by
    id alone): an id in two files is an error naming both."""
    files = (("node.bin", node_ids), ("road.bin", road_ids), ("building.bin", building_ids))
    for i, (name_a, a) in enumerate(files):
        for name_b, b in files[i + 1 :]:
            both = np.intersect1d(a, b)
            if len(both):
                raise MapFormatError(f"id {int(both[0])} is in both {name_a} and {name_b}", path=folder / name_b)


def read_buildings(path: Path) -> dict[str, object]:
    r = _IntReader(path)
    n = r.count(min_record_ints=1 + 8 + 1 + 3 + 2)
    ids = np.empty(n, np.int64)
    xy = np.empty((n, 2), np.float64)
    floors = np.empty(n, np.int64)
    code = np.empty(n, np.int64)
    entrances: list[np.ndarray] = []
    footprints: list[np.ndarray] = []
    for k in range(n):
        r.one("record size")
        ids[k], x, y, floors[k] = (int(v) for v in r.take(4, "building"))
        xy[k] = (x * MM, y * MM)
        r.take(4, "building")
        n_ent = r.one("entrance count")
        entrances.append(r.take(n_ent, "entrances").astype(np.int64))
        r.take(3, "building")
        code[k] = r.one("building code")
        n_apex = r.one("apex count")
        if n_apex < 3:
            raise MapFormatError(
                f"byte offset {4 * (r.pos - 1)}: building {ids[k]} has {n_apex} apexes, a footprint needs 3", path=path
            )
        footprints.append(r.take(2 * n_apex, "apexes").reshape(-1, 2).astype(np.float64) * MM)
    r.done()
    _unique(ids, "building", path)
    return {
        "id": ids,
        "xy": xy,
        "floors": floors,
        "code": code,
        "entrances": entrances,
        "footprints": footprints,
    }


_INDEXED = re.compile(r"([A-Za-z]+?)(\d+)")
_INT = re.compile(r"-?\d+")
_POSITION = re.compile(r"(-?\d+)\s*(?:,\s*-?\d+)?")  # id, or a road and the metres along it
_IMPORTANT = re.compile(r"ImportantBuilding\s+-?\d+")  # RCRS's MapFiles: "ImportantBuilding <id>=<importance>"


def read_gisini(path: Path) -> list[tuple[int, str, int]]:
    """(line number, kind, id) for every object of ``gisini.txt``, in the file's order.

    Two layouts are read. The 2006 maps' ``Kind=id`` (a moving object's ``Kind=road,metres`` when
    it starts on a road, and ``ImportantBuilding <id>=<importance>`` lines, as RCRS's MapFiles
    writes them; importance is not modelled, so those are skipped); and the older one that RCRS's
    scenario maker still writes with ``--oldgis``: sections ``[MotionLessObject]``, ``[MovingObject]``,
    ``[Fires]``, counts ``KindNum=N`` and objects ``Kind<i>=0,0,id,…`` (the third field is the
    building, or a moving object's position). A key of neither layout is an error: a typo such
    as ``FireBrigde=`` must not silently leave the map without its brigades."""
    text = read_input(path, MapFormatError).decode("latin-1")
    out: list[tuple[int, str, int]] = []
    declared: dict[str, tuple[int, int]] = {}  # kind -> (line, count) of its KindNum line
    expected = ", ".join(sorted(GISINI_KINDS))
    for lineno, line in enumerate(text.splitlines(), start=1):
        line = line.strip()
        if not line or line.startswith("#") or (line.startswith("[") and line.endswith("]")):
            continue
        if "=" not in line:
            raise MapFormatError(f"line {lineno}: expected Kind=id, got {line[:40]!r}", path=path)
        key, _, value = (part.strip() for part in line.partition("="))
        if key in GISINI_KINDS:
            position = _POSITION.fullmatch(value)
            if not position:
                raise MapFormatError(f"line {lineno}: {key}= expects an integer id, got {value!r}", path=path)
            out.append((lineno, key, int(position.group(1))))
            continue
        if _IMPORTANT.fullmatch(key):
            if not _INT.fullmatch(value):
                raise MapFormatError(f"line {lineno}: {key}= expects an integer importance, got {value!r}", path=path)
            continue
        if key.endswith("Num") and key[:-3] in GISINI_KINDS:
            if not _INT.fullmatch(value) or int(value) < 0:
                raise MapFormatError(f"line {lineno}: {key}= expects a count, got {value!r}", path=path)
            declared[key[:-3]] = (lineno, int(value))
            continue
        indexed = _INDEXED.fullmatch(key)
        if indexed and indexed.group(1) in GISINI_KINDS:
            fields = [f.strip() for f in value.split(",")]
            if len(fields) < 3 or not all(_INT.fullmatch(f) for f in fields):
                raise MapFormatError(
                    f"line {lineno}: {key}= expects comma-separated integers with the id third, got {value!r}",
                    path=path,
                )
            out.append((lineno, indexed.group(1), int(fields[2])))
            continue
        raise MapFormatError(f"line {lineno}: unknown key {key!r}; expected one of {expected}", path=path)
    for kind, (lineno, count) in declared.items():
        found = sum(1 for _, k, _ in out if k == kind)
        if found != count:
            raise MapFormatError(f"line {lineno}: {kind}Num={count}, but the file lists {found} {kind}", path=path)
    if not out:
        raise MapFormatError(f"lists no object; expected lines such as FireBrigade=id ({expected})", path=path)
    return out


def read_blockades(path: Path, n_roads: int) -> np.ndarray:
    """Block widths in mm, one per road, in the file's own order."""
    vals = []
    for lineno, line in enumerate(read_input(path, MapFormatError).decode("latin-1").splitlines(), start=1):
        line = line.strip()
        if not line or line.startswith("#"):  # RCRS's blockade simulator skips "#" lines too
            continue
        if not re.fullmatch(r"-?\d+", line):
            raise MapFormatError(f"line {lineno}: expected an integer block width in mm, got {line!r}", path=path)
        v = int(line)
        if not 0 <= v < 2**31:
            raise MapFormatError(f"line {lineno}: block width {v} mm out of range (0 to 2^31 - 1)", path=path)
        vals.append(v)
    if len(vals) != n_roads:
        raise MapFormatError(f"has {len(vals)} block widths, expected one per road ({n_roads})", path=path)
    return np.asarray(vals, dtype=np.int64)


def blockades_order(head_x_mm: np.ndarray, tail_x_mm: np.ndarray) -> np.ndarray:
    """The road order of ``blockades.lst``: by integer midpoint x, ties in ``road.bin`` order."""
    mid = (head_x_mm + tail_x_mm) // 2
    return np.argsort(mid, kind="stable")


def load_legacy(folder: str | Path) -> City:
    folder = Path(folder)
    if not folder.is_dir():
        raise MapFormatError("legacy map folder not found", path=folder)
    node_ids, node_xy = read_nodes(folder / "node.bin")
    roads = read_roads(folder / "road.bin")
    b = read_buildings(folder / "building.bin")

    _unique_across(folder, node_ids, roads["id"], b["id"])
    node_index = {int(i): k for k, i in enumerate(node_ids)}
    building_index = {int(i): k for k, i in enumerate(b["id"])}

    def node_of(raw: int, where: str, path: Path) -> int:
        try:
            return node_index[int(raw)]
        except KeyError:
            raise MapFormatError(f"{where}: node id {raw} is not in node.bin", path=path) from None

    head = np.array(
        [node_of(h, f"road {i}", folder / "road.bin") for i, h in zip(roads["id"], roads["head"], strict=True)]
    )
    tail = np.array(
        [node_of(t, f"road {i}", folder / "road.bin") for i, t in zip(roads["id"], roads["tail"], strict=True)]
    )
    head = head.astype(np.int64).reshape(-1)
    tail = tail.astype(np.int64).reshape(-1)

    entrance = np.empty(len(b["id"]), np.int64)
    for k, (bid, ents) in enumerate(zip(b["id"], b["entrances"], strict=True)):
        if len(ents) == 0:
            raise MapFormatError(f"building {bid} has no entrance node", path=folder / "building.bin")
        entrance[k] = node_of(ents[0], f"building {bid} entrance", folder / "building.bin")
    material = material_of_code(b["code"])

    road_index = {int(i): k for k, i in enumerate(roads["id"])}

    def node_or_road_head(ident: int) -> int | None:
        """The node an id names: a node itself, or a road's head (the older layout's position)."""
        if ident in node_index:
            return node_index[ident]
        return int(head[road_index[ident]]) if ident in road_index else None

    groups: dict[str, list[int]] = {k: [] for k in GISINI_KINDS}
    gis_path = folder / "gisini.txt"
    for lineno, kind, ident in read_gisini(gis_path):
        if kind in ("FireBrigade", "PoliceForce", "AmbulanceTeam"):
            at = node_or_road_head(ident)
            if at is not None:
                groups[kind].append(at)
            elif ident in building_index:  # some legacy maps start agents inside buildings
                groups[kind].append(int(entrance[building_index[ident]]))
            else:
                raise MapFormatError(
                    f"line {lineno}: {kind}={ident} is not a node, road or building of the map", path=gis_path
                )
        elif kind == "Civilian" and ident not in building_index and (at := node_or_road_head(ident)) is not None:
            # RCRS places civilians on nodes and roads too; here they live in buildings
            if len(entrance) == 0:
                raise MapFormatError(
                    f"line {lineno}: Civilian={ident}: the map has no building to put it in", path=gis_path
                )
            groups[kind].append(building_at_node(at, entrance, b["xy"], node_xy))
        else:
            if ident not in building_index:
                raise MapFormatError(f"line {lineno}: {kind}={ident} is not a building of the map", path=gis_path)
            groups[kind].append(building_index[ident])

    def arr(kind: str) -> np.ndarray:
        return np.asarray(groups[kind], dtype=np.int64)

    length = roads["length"].astype(np.float64) * MM
    width = roads["width"].astype(np.float64) * MM
    bad_len = np.flatnonzero(roads["length"] <= 0)
    if len(bad_len):
        # Fall back to the straight distance; some legacy tools wrote 0 for very short roads.
        length[bad_len] = np.linalg.norm(node_xy[head[bad_len]] - node_xy[tail[bad_len]], axis=1)

    block = None
    blk_path = folder / "blockades.lst"
    per_road = None
    if blk_path.exists():
        widths_mm = read_blockades(blk_path, len(head))
        order = blockades_order(
            (node_xy[head, 0] / MM).round().astype(np.int64), (node_xy[tail, 0] / MM).round().astype(np.int64)
        )
        per_road = np.empty(len(head), np.int64)
        per_road[order] = widths_mm
    elif (roads["block"] != 0).any():  # no blockades.lst: road.bin's own block field, as RCRS's GIS reads it
        blk_path = folder / "road.bin"
        per_road = roads["block"]
        bad = np.flatnonzero(per_road < 0)
        if len(bad):
            k = int(bad[0])
            raise MapFormatError(f"road {roads['id'][k]} has block {per_road[k]} mm, expected ≥ 0", path=blk_path)
    if per_road is not None:
        too_wide = np.flatnonzero(per_road > roads["width"])
        if len(too_wide):
            k = int(too_wide[0])
            raise MapFormatError(
                f"{len(too_wide)} block widths exceed their road's width (first: road {roads['id'][k]}, "
                f"block {per_road[k]} mm > width {roads['width'][k]} mm)",
                path=blk_path,
            )
        block = per_road.astype(np.float64) * MM

    centres = np.asarray(groups["AmbulanceCenter"] + groups["AmbulanceCentre"], dtype=np.int64)
    return City(
        name=folder.name,
        node_xy=node_xy,
        road_head=head,
        road_tail=tail,
        road_length=length,
        road_width=width,
        road_lanes=roads["lanes"],
        building_xy=b["xy"],
        building_footprint=tuple(b["footprints"]),
        building_floors=np.maximum(b["floors"], 1),
        building_material=material,
        building_entrance=entrance,
        refuges=np.unique(arr("Refuge")),
        fire_stations=arr("FireStation"),
        police_offices=arr("PoliceOffice"),
        ambulance_centres=centres,
        population=Population(
            civilians=arr("Civilian"),
            fire_brigades=arr("FireBrigade"),
            police_forces=arr("PoliceForce"),
            ambulance_teams=arr("AmbulanceTeam"),
            fire_points=arr("FirePoint"),
        ),
        initial_block_width=block,
        node_ids=node_ids,
        road_ids=roads["id"],
        building_ids=b["id"],
    )
