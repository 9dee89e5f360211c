"""Navigation over the night grocery's sets: A* on the occupancy grid, doors, margins."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from director.navigation import (
    RADIUS,
    Footprint,
    NavGrid,
    NavigationError,
    PathFollower,
    floors_and_obstacles,
    path_length,
    turn_toward,
)
from director.scene_build import build_world
from director.story import load_story

STORY = Path(__file__).resolve().parents[1] / "stories" / "night_grocery" / "story.yaml"


@pytest.fixture(scope="module")
def world():
    return build_world(load_story(STORY))


@pytest.fixture(scope="module")
def grid(world):
    return NavGrid.from_world(world)


def _clear_of(path, obstacles, margin):
    """Every sampled point of the path is at least ``margin`` m outside every box."""
    pts = np.asarray(path)
    for a, b in zip(pts[:-1], pts[1:]):
        for u in np.linspace(0, 1, 40):
            p = a + u * (b - a)
            for o in obstacles:
                dx = max(o.lo[0] - p[0], 0.0, p[0] - o.hi[0])
                dy = max(o.lo[1] - p[1], 0.0, p[1] - o.hi[1])
                if math.hypot(dx, dy) < margin:
                    return o.name, p
    return None


def test_shelves_counter_and_walls_are_obstacles_floors_and_ceilings_are_not(world):
    floors, obstacles = floors_and_obstacles(world)
    names = {o.name for o in obstacles}
    assert {"shelf_isle", "counter", "sofa", "table", "partition_n", "shop_wall_n"} <= names
    assert not {"shop_ceiling", "house_ceiling", "shop_floor"} & names
    assert {f.name for f in floors} == {"shop_floor", "living_floor", "kitchen_floor"}


def test_jean_walks_round_the_isle_shelf_to_the_cookies(world, grid):
    start, goal = (-7.2, 1.6), (-10.2, -0.1)  # north of the isle shelf -> south of it
    path = grid.plan(start, goal)
    _, obstacles = floors_and_obstacles(world)
    assert _clear_of(path, obstacles, RADIUS - grid.cell) is None
    # the straight line crosses the shelf: the path is longer, and turns round its end
    assert path_length(path) > math.dist(start, goal) + 0.5
    assert max(p[0] for p in path) > -7.85  # the shelf's east end is at x = -7.8
    np.testing.assert_allclose(path[0], start)
    np.testing.assert_allclose(path[-1], goal)


def test_from_the_living_room_to_the_kitchen_through_the_doorway(world, grid):
    path = grid.plan((4.0, 1.5), (10.0, 1.5))
    crossing = [(a, b) for a, b in zip(path[:-1], path[1:]) if (a[0] - 8) * (b[0] - 8) <= 0]
    assert len(crossing) == 1
    a, b = crossing[0]
    y = a[1] + (8 - a[0]) * (b[1] - a[1]) / (b[0] - a[0])
    assert -0.6 + RADIUS - 0.1 <= y <= 0.6 - RADIUS + 0.1  # through the 1.2 m doorway
    _, obstacles = floors_and_obstacles(world)
    assert _clear_of(path, obstacles, RADIUS - grid.cell) is None


def test_the_grocery_and_the_house_are_not_connected(grid):
    with pytest.raises(NavigationError, match="no way from"):
        grid.plan((-7.2, 1.6), (5.0, -1.0))


def _room(door_width):
    floor = [Footprint("floor", np.array([0.0, 0.0]), np.array([6.0, 3.0]))]
    wall_lo = Footprint("wall_a", np.array([2.9, 0.0]), np.array([3.1, 1.5 - door_width / 2]))
    wall_hi = Footprint("wall_b", np.array([2.9, 1.5 + door_width / 2]), np.array([3.1, 3.0]))
    return NavGrid(floor, [wall_lo, wall_hi])


def test_a_door_wider_than_the_walker_is_open_a_narrow_one_closed():
    assert len(_room(1.0).plan((1.0, 1.5), (5.0, 1.5))) >= 2
    with pytest.raises(NavigationError, match="no way"):
        _room(0.5).plan((1.0, 1.5), (5.0, 1.5))  # 0.5 m < 2 x 0.3 m


def test_a_goal_inside_furniture_is_moved_to_the_nearest_free_cell(grid):
    path = grid.plan((5.0, -1.0), (4.9, 0.9))  # the table's centre
    end = path[-1]
    assert grid.is_free(end)
    assert math.dist(end, (4.9, 0.9)) < 0.3 + RADIUS + 0.15


def test_path_follower_carrot_runs_ahead_and_ends_on_the_goal():
    f = PathFollower([(0, 0), (2, 0), (2, 2)], lookahead=0.5)
    np.testing.assert_allclose(f.carrot((0.0, 0.1)), (0.5, 0.0), atol=1e-9)
    np.testing.assert_allclose(f.carrot((1.9, 0.0)), (2.0, 0.4), atol=1e-9)
    np.testing.assert_allclose(f.carrot((2.0, 1.9)), (2.0, 2.0), atol=1e-9)
    # progress never goes back, even if the walker drifts toward an earlier segment
    np.testing.assert_allclose(f.carrot((0.5, 0.0)), (2.0, 2.0), atol=1e-9)


def test_turn_toward_takes_the_short_way_at_the_given_rate():
    yaw, done = turn_toward(math.radians(170), math.radians(-170), rate=1.0, dt=0.04)
    assert yaw > math.radians(170) and not done  # through 180, not back through 0
    y, done = 0.0, False
    for _ in range(200):
        y, done = turn_toward(y, 1.0, 1.0, 0.04)
        if done:
            break
    assert done and abs(y - 1.0) < math.radians(2)
