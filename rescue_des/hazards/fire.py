"""Building fires as arrays: burning, radiation to neighbours, losses, water (docs/model.md, Fire).

One cycle (60 s) is :func:`step`: a handful of vector operations and one sparse
matrix-vector product, with no loop over buildings. Every function returns a new
:class:`FireState` and leaves its input untouched.

The energy balance of a cycle, in this order:

1. **Burn**: a building burns when it is burnable, ``T ≥ ignition_point`` and it has fuel,
   judged at the start of the cycle (so a building heated past ignition burns from the next one).
   It burns ``fuel₀ × max(0.005, T/1000 × fuel/fuel₀ × N(0.15, 0.02))`` (at most what is
   left), and that much energy is added to it (one fuel unit = one energy unit).
2. **Radiate**: every building sends ``(T + 293)⁴ × wall area × 0.011 × 5.67e-8``, capped at
   its energy. Building ``j`` receives ``absorbed_share × Σᵢ Wᵢⱼ × radiationᵢ``
   (:func:`neighbour_weights`; ``absorbed_share`` is 1 by default, a second knob to slow
   spread); the part of a row's radiation its weights do not cover goes to the sky, lost.
3. **Air**: each building then loses ``air_loss`` of its energy to the air. RCRS moves heat
   through a grid of air cells (``resq-fire.energy_loss``); without the grid that is one lumped
   loss, ours, calibrated (``bench/calibrate_fire.py``) so that a few fire points left alone
   spread over a city in a run without consuming it early: 0.075 on RCRS maps (``FireParams``)
   and :data:`GENERATED_CITY_AIR_LOSS` = 0.07 on generated cities, whose far larger footprints
   spread fire less. A scenario's ``[fire] air_loss`` overrides both. The measurements behind
   it: docs/findings/calibration-probes.md, "Heat lost to the air".

Choices of ours (docs/calibration.md):

* Non-flammable buildings (refuges, centres, and any with zero volume) never ignite and
  hold no energy: what reaches them is absorbed and lost (they shade the buildings behind).
* :func:`ignite` sets ``energy = max(energy, capacity × 47 × 1.5)``; it does nothing to a
  burnt-out or non-flammable building.
* :func:`apply_water` uses only the water needed to bring the energy to zero; the rest stays
  in the tank. A building that took any water is marked water-damaged.
* Fieryness after every operation, from the state (and the previous fieryness):
  8 when fuel is gone; else 1/2/3 when burning (fuel ≥ 66 % / ≥ 33 % / > 0 of fuel₀); else
  5/6/7 in the same bands when it was on fire before (1–3 or 5–7: extinguished, by water or by
  cooling); else 4 when water-damaged; else 0. So fuel never rises, burnt out is final, and an
  extinguished building re-ignites in its own fuel band: see :data:`ALLOWED_TRANSITIONS`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import IntEnum

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree


class Fieryness(IntEnum):
    """A building's fire state, numbered as RCRS numbers it (``FireState.fieryness``)."""

    UNBURNT = 0
    BURNING_HEAVY = 1  # burning with at least 66 % of its fuel left (RCRS: heating)
    BURNING_HALF = 2  # at least 33 % (RCRS: burning)
    BURNING_LITTLE = 3  # less (RCRS: inferno)
    WATER_DAMAGE = 4  # never burnt, wetted
    EXTINGUISHED_HEAVY = 5  # put out in the band of 1
    EXTINGUISHED_HALF = 6
    EXTINGUISHED_LITTLE = 7
    BURNT_OUT = 8


#: the states as plain ints, for arrays: numpy compares an array with an int many times faster
#: than with an enum member
(
    UNBURNT,
    BURNING_HEAVY,
    BURNING_HALF,
    BURNING_LITTLE,
    WATER_DAMAGE,
    EXTINGUISHED_HEAVY,
    EXTINGUISHED_HALF,
    EXTINGUISHED_LITTLE,
    BURNT_OUT,
) = (int(f) for f in Fieryness)
BURNING = (BURNING_HEAVY, BURNING_HALF, BURNING_LITTLE)
#: the states an agent that sees them reports (a fire, a fire put out, a burnt-out building)
REPORTED_FIERYNESS = frozenset({*BURNING, EXTINGUISHED_HEAVY, EXTINGUISHED_HALF, EXTINGUISHED_LITTLE, BURNT_OUT})

#: fieryness before → fieryness possible after one operation (step, ignite or apply_water).
ALLOWED_TRANSITIONS: dict[int, frozenset[int]] = {
    0: frozenset({0, 1, 4}),  # heated past ignition (at full fuel) or wetted
    1: frozenset({1, 2, 3, 5, 6, 7, 8}),  # burns down the bands, is put out, or burns out
    2: frozenset({2, 3, 6, 7, 8}),
    3: frozenset({3, 7, 8}),
    4: frozenset({4, 1}),  # a wet building still ignites if heated enough
    5: frozenset({5, 1}),  # re-ignition: fuel did not change while it was out
    6: frozenset({6, 2}),
    7: frozenset({7, 3}),
    8: frozenset({8}),  # burnt out is final
}


#: air loss of generated cities (module docstring): their coarser footprints need less to spread
GENERATED_CITY_AIR_LOSS = 0.07


@dataclass(frozen=True)
class FireParams:
    """Every number of the fire model: *RCRS* resq-fire's, or ours (docs/model.md, Fire)."""

    floor_height: float = 3.0  # m; volume = ground area × floors × floor_height
    walls_all_floors: bool = False  # radiating walls one floor high (RCRS), or as high as the building
    heat_capacity: tuple[float, float, float] = (1.1, 1.0, 1.5)  # per m³: wood, steel, concrete
    fuel_density: tuple[float, float, float] = (2400.0, 800.0, 350.0)  # fuel per m³, same order
    ignition_point: float = 47.0  # temperature at which a building burns (all codes)
    ignite_factor: float = 1.5  # an ignited building starts at capacity × ignition_point × this
    burn_rate_mean: float = 0.15  # mean of the normal factor in the burn rate
    burn_rate_sd: float = 0.02  # its standard deviation
    burn_min_fraction: float = 0.005  # a burning building burns at least this share of fuel₀
    radiation_coefficient: float = 0.011  # emissivity-like factor on the radiated energy
    stefan_boltzmann: float = 5.67e-8  # W m⁻² K⁻⁴, as RCRS uses it per cycle
    kelvin_offset: float = 293.0  # radiation uses (T + this)⁴
    neighbour_radius: float = 200.0  # m; radiation reaches buildings this close
    min_distance: float = 1.0  # m; floor on centre distances in the view factor
    absorbed_share: float = 1.0  # share of the radiation reaching a neighbour that it absorbs
    sectors: int = 32  # angular sectors of the shading approximation in neighbour_weights
    air_loss: float = 0.075  # share of energy lost to the air per cycle (calibrated on RCRS maps: module docstring)
    water_energy: float = 20.0  # energy removed per unit of water on a burning building (RCRS water_thermal_capacity)
    water_efficiency_not_burning: float = 0.2  # factor on that when it is not burning
    band_heavy: float = 0.66  # fuel/fuel₀ at or above: fieryness 1 / 5
    band_half: float = 0.33  # at or above (and below band_heavy): 2 / 6; below: 3 / 7
    # the brigade's figures: RCRS maps/gml/paris/config/resq-fire.cfg (agents/fire_brigade.py)
    max_water_per_cycle: float = 9000.0  # a brigade pours at most this per cycle
    water_range: float = 40.0  # m; from at most this far
    tank_capacity: float = 110000.0  # water a brigade carries
    refill_refuge: float = 10000.0  # water per cycle refilled at a refuge
    refill_hydrant: float = 8000.0  # water per cycle refilled at a hydrant


@dataclass(frozen=True)
class FireState:
    """Fire state of every building, indexed by building."""

    energy: np.ndarray  # float, ≥ 0
    fuel: np.ndarray  # float, ≥ 0, never rises
    fuel0: np.ndarray  # float, the fuel at start
    capacity: np.ndarray  # float, heat capacity (volume × material factor)
    fieryness: np.ndarray  # int8, 0–8
    water_damage: np.ndarray  # bool
    burnable: np.ndarray  # bool; False for refuges, centres and zero-volume buildings

    @property
    def n(self) -> int:
        return len(self.energy)


def init_fire(
    ground_area: np.ndarray,
    floors: np.ndarray,
    material: np.ndarray,
    non_flammable_mask: np.ndarray | None = None,
    params: FireParams | None = None,
) -> FireState:
    """Cold buildings: volume = ground area × max(floors, 1) × floor height."""
    params = params or FireParams()
    material = np.asarray(material, dtype=np.int64)
    volume = (
        np.asarray(ground_area, dtype=float) * np.maximum(np.asarray(floors, dtype=float), 1.0) * params.floor_height
    )
    capacity = volume * np.asarray(params.heat_capacity)[material]
    fuel0 = volume * np.asarray(params.fuel_density)[material]
    burnable = (capacity > 0) & (fuel0 > 0)
    if non_flammable_mask is not None:
        burnable &= ~np.asarray(non_flammable_mask, dtype=bool)
    n = len(material)
    return FireState(
        energy=np.zeros(n),
        fuel=fuel0.copy(),
        fuel0=fuel0,
        capacity=capacity,
        fieryness=np.zeros(n, dtype=np.int8),
        water_damage=np.zeros(n, dtype=bool),
        burnable=burnable,
    )


def wall_area(perimeter: np.ndarray, floors: np.ndarray, params: FireParams | None = None) -> np.ndarray:
    """Radiating wall area (m²) = perimeter × floor height, as *RCRS* ResQ fire builds a
    building's walls one floor high whatever its floors (× floors with ``walls_all_floors``)."""
    params = params or FireParams()
    storeys = np.maximum(np.asarray(floors, dtype=float), 1.0) if params.walls_all_floors else 1.0
    return np.asarray(perimeter, dtype=float) * storeys * params.floor_height


def temperature(state: FireState) -> np.ndarray:
    """Energy / capacity (0 where the capacity is 0)."""
    cap = state.capacity
    return np.divide(state.energy, cap, out=np.zeros_like(state.energy), where=cap > 0)


def neighbour_weights(
    building_xy: np.ndarray,
    ground_area: np.ndarray,
    perimeter: np.ndarray | None = None,
    params: FireParams | None = None,
) -> sp.csr_matrix:
    """Sparse ``W`` (csr, n × n): ``W[i, j]`` is the share of i's radiation that reaches j.

    A view-factor approximation of RCRS's rays, with shading. Building ``j`` seen from ``i``
    is a segment of facing length ``L_j`` (perimeter/4, or √area without a perimeter) across
    the line of sight at centre distance ``d = max(dist, min_distance)``, covering the angle
    ``2·atan(L_j / 2d)``. The directions around ``i`` are cut into ``sectors`` equal sectors;
    in each, buildings take the sector's rays nearest first, each the part of the sector it
    covers that nearer ones have not already taken, and what passes every building within
    ``neighbour_radius`` goes to the sky. So ``W[i, j] = Σ_sectors (unshaded cover of j) / sectors``,
    rows sum to ≤ 1, a building in a dense block shares nearly all its radiation with its
    first ring of neighbours, and a lone one loses most of it.
    """
    params = params or FireParams()
    xy = np.asarray(building_xy, dtype=float)
    n = len(xy)
    if perimeter is not None:
        facing = np.asarray(perimeter, dtype=float) / 4.0
    else:
        facing = np.sqrt(np.maximum(np.asarray(ground_area, dtype=float), 0.0))
    if n < 2:
        return sp.csr_matrix((n, n))
    tree = cKDTree(xy)
    # Growing radii: a row whose every sector is already fully shaded within a radius cannot
    # see anything farther, so its weights are final; the next radius only redoes the other
    # rows. The result equals one pass at the full radius, only faster in dense cities.
    radius = params.neighbour_radius
    radii = [r for r in _RADII if r < radius] + [radius]
    todo = np.arange(n)
    parts = []
    for k, r in enumerate(radii):
        found = cKDTree(xy[todo]).sparse_distance_matrix(tree, r, output_type="ndarray")
        rows = todo[found["i"]]
        cols = found["j"]
        distinct = rows != cols
        rr, cc, vv, full = _shaded(rows[distinct], cols[distinct], xy, facing, n, params)
        last = k == len(radii) - 1
        keep = np.ones(len(rr), dtype=bool) if last else full[rr]
        parts.append((rr[keep], cc[keep], vv[keep]))
        todo = todo[~full[todo]]
        if len(todo) == 0:
            break
    rows, cols, vals = (np.concatenate(x) for x in zip(*parts, strict=True))
    w = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
    w.sum_duplicates()
    return w


_RADII = (40.0, 80.0, 120.0)  # m; the growing radii of neighbour_weights before the full one


def _shaded(rows, cols, xy, facing, n, params):
    """Unshaded cover of each directed pair (rows → cols); also which rows are fully covered."""
    n_sec = int(params.sectors)
    if len(rows) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0), np.zeros(n, dtype=bool)
    delta = xy[cols] - xy[rows]
    dist = np.maximum(np.hypot(delta[:, 0], delta[:, 1]), params.min_distance)
    theta = np.arctan2(delta[:, 1], delta[:, 0])
    half = np.arctan(facing[cols] / (2.0 * dist))
    width = 2.0 * np.pi / n_sec
    lo, hi = theta - half, theta + half
    s_lo = np.floor(lo / width).astype(np.int64)
    count = np.floor(hi / width).astype(np.int64) - s_lo + 1
    # one entry per (pair, sector it overlaps), sorted by sector of the row, then distance
    rep = np.repeat(np.arange(len(rows)), count)
    first = np.repeat(np.cumsum(count) - count, count)
    sec = s_lo[rep] + (np.arange(len(rep)) - first)
    cover = (np.minimum(hi[rep], (sec + 1) * width) - np.maximum(lo[rep], sec * width)) / width
    cover = np.clip(cover, 0.0, 1.0)
    key = rows[rep] * n_sec + np.mod(sec, n_sec)
    order = np.argsort(key * (2.0 * params.neighbour_radius + 1.0) + dist[rep], kind="stable")
    key, cover, rep = key[order], cover[order], rep[order]
    total = np.cumsum(cover)
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    ends = np.r_[starts[1:], len(key)]
    base = np.repeat(total[starts] - cover[starts], ends - starts)
    before = total - cover - base
    got = np.clip(1.0 - before, 0.0, cover)
    # a row is fully covered when all its sectors have cover ≥ 1 within these pairs
    sector_cover = total[ends - 1] - base[starts]
    complete = np.bincount(key[starts] // n_sec, weights=sector_cover >= 1.0 - 1e-6, minlength=n)
    keep = got > 0
    return rows[rep[keep]], cols[rep[keep]], got[keep] / n_sec, complete >= n_sec


def _fieryness(
    prev: np.ndarray,
    energy: np.ndarray,
    fuel: np.ndarray,
    fuel0: np.ndarray,
    capacity: np.ndarray,
    water_damage: np.ndarray,
    burnable: np.ndarray,
    params: FireParams,
) -> np.ndarray:
    temp = np.divide(energy, capacity, out=np.zeros_like(energy), where=capacity > 0)
    ratio = np.divide(fuel, fuel0, out=np.zeros_like(fuel), where=fuel0 > 0)
    band = np.where(ratio >= params.band_heavy, 0, np.where(ratio >= params.band_half, 1, 2))
    burning = burnable & (temp >= params.ignition_point) & (fuel > 0)
    was_on_fire = ((prev >= BURNING_HEAVY) & (prev <= BURNING_LITTLE)) | (
        (prev >= EXTINGUISHED_HEAVY) & (prev <= EXTINGUISHED_LITTLE)
    )
    burnt = (prev == BURNT_OUT) | (burnable & (fuel <= 0))
    out = np.where(
        burnt,
        BURNT_OUT,
        np.where(
            burning,
            BURNING_HEAVY + band,
            np.where(was_on_fire, EXTINGUISHED_HEAVY + band, np.where(water_damage, WATER_DAMAGE, UNBURNT)),
        ),
    )
    return out.astype(np.int8)


def _update(state: FireState, params: FireParams, **changes) -> FireState:
    new = replace(state, **changes)
    fieryness = _fieryness(
        state.fieryness,
        new.energy,
        new.fuel,
        new.fuel0,
        new.capacity,
        new.water_damage,
        new.burnable,
        params,
    )
    return replace(new, fieryness=fieryness)


def ignitable(state: FireState, idx) -> np.ndarray:
    """The buildings of ``idx`` that a fire can take: burnable, with fuel left (so that what is
    announced as an ignition is what ``ignite`` sets alight)."""
    idx = np.atleast_1d(np.asarray(idx, dtype=np.int64))
    return idx[state.burnable[idx] & (state.fuel[idx] > 0)]


def ignite(state: FireState, idx, params: FireParams | None = None) -> FireState:
    """Set the buildings ``idx`` alight: energy = max(energy, capacity × 47 × 1.5).

    Burnt-out and non-flammable buildings are left as they are.
    """
    params = params or FireParams()
    ok = ignitable(state, idx)
    energy = state.energy.copy()
    start = state.capacity[ok] * params.ignition_point * params.ignite_factor
    energy[ok] = np.maximum(energy[ok], start)
    return _update(state, params, energy=energy)


def step(
    state: FireState,
    weights: sp.csr_matrix,
    wall_area: np.ndarray,
    params: FireParams | None = None,
    rng: np.random.Generator | None = None,
) -> FireState:
    """One 60 s cycle: burn, radiate to neighbours, lose to the air (module docstring).

    Draws one normal per building (burning or not) from ``rng``.
    """
    params = params or FireParams()
    if rng is None:
        raise ValueError("fire.step needs a numpy Generator (rng=...) for the burn rate")
    n = state.n
    noise = rng.normal(params.burn_rate_mean, params.burn_rate_sd, size=n)
    fuel0 = state.fuel0
    temp = temperature(state)
    burning = state.burnable & (temp >= params.ignition_point) & (state.fuel > 0)

    # 1. burn
    ratio = np.divide(state.fuel, fuel0, out=np.zeros(n), where=fuel0 > 0)
    rate = np.maximum(params.burn_min_fraction, temp / 1000.0 * ratio * noise)
    consumed = np.where(burning, np.minimum(state.fuel, fuel0 * rate), 0.0)
    fuel = state.fuel - consumed
    energy = state.energy + consumed

    # 2. radiate
    temp = np.divide(energy, state.capacity, out=np.zeros(n), where=state.capacity > 0)
    emitted = (temp + params.kelvin_offset) ** 4 * wall_area * params.radiation_coefficient * params.stefan_boltzmann
    emitted = np.minimum(energy, emitted)
    received = params.absorbed_share * (weights.T @ emitted)
    energy = np.where(state.burnable, energy - emitted + received, 0.0)

    # 3. air
    energy = np.maximum(energy * (1.0 - params.air_loss), 0.0)
    return _update(state, params, energy=energy, fuel=fuel)


def apply_water(state: FireState, idx, amount, params: FireParams | None = None):
    """Pour ``amount`` water on building ``idx``; returns ``(new state, water used)``.

    Each unit removes ``water_energy`` (× ``water_efficiency_not_burning`` unless it is
    burning) down to zero energy; only the water needed for that is used. With an int
    ``idx`` the water used is a float; with an array of distinct indices (and a scalar or
    matching array ``amount``) it is an array, one entry per index.
    """
    params = params or FireParams()
    scalar = np.ndim(idx) == 0
    idx = np.atleast_1d(np.asarray(idx, dtype=np.int64))
    if len(np.unique(idx)) != len(idx):
        raise ValueError("apply_water: indices must be distinct (sum the water per building first)")
    amount = np.broadcast_to(np.asarray(amount, dtype=float), idx.shape)
    if np.any(amount < 0):
        raise ValueError("apply_water: amount must be >= 0")
    fiery = state.fieryness[idx]
    burning = (fiery >= BURNING_HEAVY) & (fiery <= BURNING_LITTLE)
    per_unit = params.water_energy * np.where(burning, 1.0, params.water_efficiency_not_burning)
    needed = state.energy[idx] / per_unit
    used = np.where(state.burnable[idx], np.minimum(amount, needed), 0.0)
    energy = state.energy.copy()
    energy[idx] = np.maximum(energy[idx] - used * per_unit, 0.0)
    water_damage = state.water_damage.copy()
    water_damage[idx] |= used > 0
    new = _update(state, params, energy=energy, water_damage=water_damage)
    return new, (float(used[0]) if scalar else used)
