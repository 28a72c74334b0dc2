"""The run's mutable state: a road's blockade (``world.Roads``) shrinks as it is cleared."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_des.hazards import collapse
from rescue_des.world import Roads


def one_road(width: float = 6.0, block: float = 6.0, blocked_length: float = 10.0, length: float = 50.0) -> Roads:
    roads = Roads(np.array([width]), np.array([length]))
    roads.set_blocks(np.array([block]), np.array([blocked_length]))
    return roads


def test_a_block_costs_its_width_times_the_length_it_covers():
    roads = Roads(np.array([6.0, 6.0, 4.0]), np.array([50.0, 50.0, 30.0]))
    roads.set_blocks(np.array([3.0, 0.0, 9.0]), np.array([10.0, 10.0, 80.0]))
    np.testing.assert_array_equal(roads.block0, [3.0, 0.0, 4.0])  # never wider than its road
    np.testing.assert_array_equal(roads.blocked_length, [10.0, 0.0, 30.0])  # nor longer
    np.testing.assert_array_equal(roads.cost0, [30.0, 0.0, 120.0])
    roads.set_blocks(np.array([3.0, 0.0, 0.0]))  # without a length: the whole road (legacy maps)
    np.testing.assert_array_equal(roads.cost0, [150.0, 0.0, 0.0])


def test_the_block_narrows_in_proportion_as_its_cost_is_cleared():
    roads = one_road()  # 6 m wide over 10 m: 60 m²
    assert roads.clear(0, 15.0) == 15.0
    assert roads.cost[0] == pytest.approx(45.0) and roads.block[0] == pytest.approx(4.5)
    roads.clear(0, 15.0)
    assert roads.cost[0] == pytest.approx(30.0) and roads.block[0] == pytest.approx(3.0)
    assert roads.block0[0] == 6.0 and roads.cost0[0] == 60.0  # the start is kept


def test_a_road_opens_once_the_narrowed_block_leaves_the_passage_width():
    roads = one_road()  # a 6 m road: passable once the block is at most 6 − 2 = 4 m, 40 m² of cost
    assert roads.passage_width == collapse.PASSAGE_WIDTH == 2.0
    opened = []
    for _ in range(6):
        roads.clear(0, 10.0)
        opened.append(bool(roads.passable()[0]))
    assert opened == [False, True, True, True, True, True]


def test_clearing_stops_at_what_is_left_and_leaves_no_block():
    roads = one_road()
    roads.clear(0, 50.0)
    assert roads.clear(0, 25.0) == pytest.approx(10.0)  # only what was left
    assert roads.cost[0] == 0.0 and roads.block[0] == 0.0 and roads.passable()[0]
    assert roads.clear(0, 5.0) == 0.0


def test_more_debris_keeps_the_wider_block_and_names_the_roads_it_closes():
    roads = Roads(np.full(3, 6.0), np.full(3, 50.0))
    roads.set_blocks(np.array([5.0, 1.0, 0.0]), np.array([10.0, 10.0, 0.0]))
    closed = roads.add_blocks(np.array([2.0, 5.0, 1.0]), np.array([20.0, 20.0, 20.0]))
    np.testing.assert_array_equal(roads.block, [5.0, 5.0, 1.0])
    np.testing.assert_array_equal(roads.blocked_length, [10.0, 20.0, 20.0])
    assert closed.tolist() == [False, True, False]  # road 0 was closed already; road 2 still passes
