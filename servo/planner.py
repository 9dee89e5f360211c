"""Potential-field path planning for static scenes (thesis §2.5.1, after Khatib and
Latombe), the planned path then smoothed into a TCB spline (Annex C) and followed by
the path-following secondary task (eq 2.16).

The free space is sampled on a regular grid over ``bounds`` (a flat box plans in 2-D).
A cell is *free* when its centre is farther than ``clearance`` from every scene box.

* ``method="potential"`` — descent of U(q) = ½ k_att ‖q − q_goal‖² +
  Σ_i ½ k_rep (1/d_i − 1/d_0)² (d_i < d_0, d_i the distance to obstacle i, Khatib 86)
  from cell to best neighbour cell. When no neighbour is lower (a local minimum) the
  planner escapes by a random walk of k·``walk_steps`` free cells (k-th escape) drawn
  from the seeded
  generator (Barraquand & Latombe's randomized path planner), then resumes the descent.
* ``method="wavefront"`` — Latombe's NF1 navigation function: a breadth-first wave
  from the goal over free cells gives each cell its distance (in steps) to the goal;
  descending it never gets stuck.

The cell path is shortened by line-of-sight shortcuts (segments tested against the
boxes grown by ``clearance``) and turned into a :class:`~servo.spline.TCBSpline`.
Everything is deterministic for a given ``seed``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from itertools import product

import numpy as np

from servo.errors import ServoError
from servo.scene import AABB, SceneQuery
from servo.spline import TCBSpline


class PlanningError(ServoError):
    """No path: start or goal not free, goal unreachable, or iteration budget spent."""


@dataclass(frozen=True)
class PlannedPath:
    """A planned path: raw cell-centre points, shortened waypoints, the spline."""

    cells: np.ndarray
    waypoints: np.ndarray
    spline: TCBSpline
    method: str
    escapes: int

    @property
    def length(self) -> float:
        return self.spline.length


class GridMap:
    """Free/occupied grid over ``bounds`` for the boxes of a scene."""

    def __init__(self, scene: SceneQuery, bounds: AABB, resolution: float,
                 clearance: float) -> None:
        if not resolution > 0:
            raise ValueError(f"resolution must be positive, got {resolution}")
        self.bounds, self.res, self.clearance = bounds, float(resolution), float(clearance)
        ext = bounds.hi - bounds.lo
        self.shape = tuple(int(max(1, np.floor(e / self.res) + 1)) for e in ext)
        axes = [bounds.lo[k] + self.res * np.arange(self.shape[k]) for k in range(3)]
        self.centers = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
        self.boxes = list(scene.boxes())
        if self.boxes:
            d = np.stack([np.linalg.norm(self.centers - np.clip(self.centers, b.lo, b.hi),
                                         axis=-1) for b in self.boxes])
            self.obstacle_distance = d.min(axis=0)
            self.per_box_distance = d
        else:
            self.obstacle_distance = np.full(self.shape, np.inf)
            self.per_box_distance = np.zeros((0,) + self.shape)
        self.free = self.obstacle_distance > self.clearance
        flat = [k for k in range(3) if self.shape[k] > 1]
        self.neighbours = [np.array(o) for o in product(*[(-1, 0, 1) if k in flat else (0,)
                                                          for k in range(3)]) if any(o)]

    def cell(self, p) -> tuple[int, int, int]:
        idx = np.round((np.asarray(p, dtype=float) - self.bounds.lo) / self.res).astype(int)
        i, j, k = (int(np.clip(idx[a], 0, self.shape[a] - 1)) for a in range(3))
        return i, j, k

    def inside(self, c) -> bool:
        return all(0 <= c[k] < self.shape[k] for k in range(3))

    def segment_free(self, a, b) -> bool:
        return not any(box.expanded(self.clearance).segment_intersects(a, b)
                       for box in self.boxes)


def _potential(grid: GridMap, goal, k_att: float, k_rep: float, d0: float) -> np.ndarray:
    att = 0.5 * k_att * np.sum((grid.centers - goal) ** 2, axis=-1)
    d = np.maximum(grid.per_box_distance, 1e-6)
    rep = np.where(d < d0, 0.5 * k_rep * (1.0 / d - 1.0 / d0) ** 2, 0.0).sum(axis=0)
    return np.where(grid.free, att + rep, np.inf)


def _wavefront(grid: GridMap, goal_cell) -> np.ndarray:
    """NF1: steps from every free cell to the goal (inf where unreachable)."""
    dist = np.full(grid.shape, np.inf)
    dist[goal_cell] = 0.0
    queue = deque([goal_cell])
    while queue:
        c = queue.popleft()
        for o in grid.neighbours:
            n = (c[0] + o[0], c[1] + o[1], c[2] + o[2])
            if grid.inside(n) and grid.free[n] and dist[n] == np.inf:
                dist[n] = dist[c] + 1.0
                queue.append(n)
    return dist


def _shortcut(grid: GridMap, pts: np.ndarray) -> np.ndarray:
    """Greedy line-of-sight pruning of a polyline (keeps first and last points)."""
    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        j = len(pts) - 1
        while j > i + 1 and not grid.segment_free(pts[i], pts[j]):
            j -= 1
        out.append(pts[j])
        i = j
    return np.array(out)


def plan(scene: SceneQuery, start, goal, bounds: AABB, *, method: str = "potential",
         resolution: float = 0.25, clearance: float = 0.3, k_att: float = 1.0,
         k_rep: float = 1.0, influence: float = 1.0, walk_steps: int = 12,
         max_steps: int = 5000, seed: int = 0, tension: float = 0.0) -> PlannedPath:
    """Plan a collision-free path from ``start`` to ``goal`` and smooth it into a spline.

    Raises ValueError when the start or the goal is not 3 finite numbers inside
    ``bounds``, :class:`PlanningError` when one of them is not free or when no path is
    found within ``max_steps`` cell moves.
    """
    if method not in ("potential", "wavefront"):
        raise ValueError(f"method must be 'potential' or 'wavefront', got {method!r}")
    for label, p in (("start", start), ("goal", goal)):
        a = np.asarray(p, dtype=float)
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise ValueError(f"the {label} must be 3 finite numbers, got {p!r}")
        if np.any(a < bounds.lo) or np.any(a > bounds.hi):
            raise ValueError(f"the {label} {a.tolist()} is outside the planning bounds "
                             f"{bounds.lo.tolist()}–{bounds.hi.tolist()}")
    grid = GridMap(scene, bounds, resolution, clearance)
    s_cell, g_cell = grid.cell(start), grid.cell(goal)
    for label, c in (("start", s_cell), ("goal", g_cell)):
        if not grid.free[c]:
            raise PlanningError(f"the {label} is inside an obstacle (or within clearance)")
    goal = np.asarray(goal, dtype=float)
    escapes = 0
    if method == "wavefront":
        field = _wavefront(grid, g_cell)
        if not np.isfinite(field[s_cell]):
            raise PlanningError("the goal cannot be reached from the start")
    else:
        field = _potential(grid, grid.centers[g_cell], k_att, k_rep, influence)
    rng = np.random.default_rng(seed)
    path = [s_cell]
    c = s_cell
    steps = 0
    while c != g_cell:
        steps += 1
        if steps > max_steps:
            raise PlanningError(f"no path found within {max_steps} steps ({escapes} escapes)")
        nbrs = [(c[0] + o[0], c[1] + o[1], c[2] + o[2]) for o in grid.neighbours]
        nbrs = [n for n in nbrs if grid.inside(n) and grid.free[n]]
        if not nbrs:
            raise PlanningError("the start is enclosed by obstacles")
        best = min(nbrs, key=lambda n: (field[n], n))
        if field[best] < field[c]:
            c = best
            path.append(c)
            continue
        # local minimum of the potential: randomized escape (seeded)
        escapes += 1
        for _ in range(walk_steps * escapes):
            nb = [(c[0] + o[0], c[1] + o[1], c[2] + o[2]) for o in grid.neighbours]
            nb = [n for n in nb if grid.inside(n) and grid.free[n]]
            c = nb[int(rng.integers(len(nb)))]
            path.append(c)
            steps += 1
    pts = np.array([grid.centers[p] for p in path])
    pts[0] = np.asarray(start, dtype=float)
    pts[-1] = goal
    way = _shortcut(grid, pts)
    if len(way) == 2:
        way = np.array([way[0], 0.5 * (way[0] + way[1]), way[1]])
    return PlannedPath(pts, way, TCBSpline(way, tension=tension), method, escapes)
