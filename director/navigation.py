"""Navigation: walking between named places through doors and around furniture.

A :class:`NavGrid` is an occupancy grid over the *floors* of a world (the visible
``plane`` objects lying flat: a cell is walkable only above a floor), from which
every visible object whose box reaches the band of a walking body
(:data:`BODY_BAND`, 5 cm .. 1.7 m above the ground: furniture, walls, shelves --
not ceilings, lamps or floors) is cut out, inflated by the walker's radius.  So a
doorway narrower than two radii plus a cell is closed, a wider one open.

:meth:`NavGrid.plan` finds the shortest 8-connected path with A* (networkx's
``astar_path``, the Euclidean distance as the admissible heuristic), then pulls
the string (drops every waypoint the straight segment can skip without crossing
an occupied cell): the result is a few world points, corners of the furniture's
inflated outline.  A start or goal inside an obstacle's margin is moved to the
nearest free cell (an actor standing close to a shelf, a goal on a sofa).

:class:`PathFollower` turns a path into the carrot of the existing locomotion
(``HumanoidAgent.set_walk``, which walks straight to its goal, turning toward
it): the point ``lookahead`` m further along the path than the walker's own
projection on it (pure pursuit), the goal itself at the end.  The agent keeps its
speed through the corners and slows down only for the goal.

Conventions: world frame z up (``director.world``), metres; headings in radians
about z, 0 = facing +x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from director.errors import DirectorError
from director.world import Quad

#: heights (m) of a walking body: objects whose box overlaps it are obstacles
BODY_BAND = (0.05, 1.7)
#: the walker's radius (m): obstacles are inflated by it
RADIUS = 0.3
#: grid cell (m)
CELL = 0.1


class NavigationError(DirectorError, ValueError):
    """No way between two places (clean message)."""

    user_facing = True  # (a behaviour's call: its message alone, hpts.phases)


@dataclass
class Footprint:
    name: str
    lo: np.ndarray  # (x, y)
    hi: np.ndarray


def floors_and_obstacles(world, ignore=()) -> tuple[list[Footprint], list[Footprint]]:
    """The floors (flat visible planes) and obstacle footprints of a world."""
    floors, obstacles = [], []
    skip = set(ignore)
    for o in world.objects.values():
        if not o.visible or o.kind == "actor" or o.name in skip:
            continue
        box = o.aabb()
        fp = Footprint(o.name, np.asarray(box.lo[:2], float), np.asarray(box.hi[:2], float))
        if isinstance(o.shape, Quad) and abs(float(o.pose[2, 2])) > 0.99 and box.hi[2] < 0.05:
            floors.append(fp)
        elif box.hi[2] > BODY_BAND[0] and box.lo[2] < BODY_BAND[1]:
            obstacles.append(fp)
    return floors, obstacles


class NavGrid:
    """An occupancy grid and its A* planner (see the module docstring)."""

    def __init__(self, floors: list[Footprint], obstacles: list[Footprint],
                 radius: float = RADIUS, cell: float = CELL):
        if not floors:
            raise NavigationError("no floor to walk on (a flat `plane` object)")
        self.cell = float(cell)
        self.radius = float(radius)
        lo = np.min([f.lo for f in floors], axis=0)
        hi = np.max([f.hi for f in floors], axis=0)
        self.origin = lo
        self.shape = tuple(int(math.ceil(v)) for v in (hi - lo) / self.cell)
        nx_, ny_ = self.shape
        cx = self.origin[0] + (np.arange(nx_) + 0.5) * self.cell
        cy = self.origin[1] + (np.arange(ny_) + 0.5) * self.cell
        X, Y = np.meshgrid(cx, cy, indexing="ij")
        floor = np.zeros(self.shape, bool)
        for f in floors:  # a cell is on a floor when its centre is (walls keep the margin)
            floor |= (X >= f.lo[0]) & (X <= f.hi[0]) & (Y >= f.lo[1]) & (Y <= f.hi[1])
        blocked = np.zeros(self.shape, bool)
        r = self.radius
        for o in obstacles:
            blocked |= ((X > o.lo[0] - r) & (X < o.hi[0] + r)
                        & (Y > o.lo[1] - r) & (Y < o.hi[1] + r))
        self.free = floor & ~blocked
        self.names = [o.name for o in obstacles]
        self._graph = None

    @classmethod
    def from_world(cls, world, radius: float = RADIUS, cell: float = CELL,
                   ignore=()) -> NavGrid:
        floors, obstacles = floors_and_obstacles(world, ignore)
        return cls(floors, obstacles, radius, cell)

    # -- cells -------------------------------------------------------------------
    def cell_of(self, p) -> tuple[int, int]:
        i, j = ((np.asarray(p, float)[:2] - self.origin) / self.cell).astype(int)
        return (int(np.clip(i, 0, self.shape[0] - 1)), int(np.clip(j, 0, self.shape[1] - 1)))

    def centre(self, c: tuple[int, int]) -> np.ndarray:
        return self.origin + (np.asarray(c, float) + 0.5) * self.cell

    def is_free(self, p) -> bool:
        p = np.asarray(p, float)[:2]
        inside = np.all(p >= self.origin) and np.all(p < self.origin + np.array(self.shape)
                                                     * self.cell)
        return bool(inside and self.free[self.cell_of(p)])

    def nearest_free(self, p, max_dist: float = 1.5) -> tuple[int, int] | None:
        """The free cell nearest to ``p`` within ``max_dist`` m, or None."""
        c = self.cell_of(p)
        if self.free[c]:
            return c
        k = int(math.ceil(max_dist / self.cell))
        i0, j0 = c
        sub = self.free[max(0, i0 - k):i0 + k + 1, max(0, j0 - k):j0 + k + 1]
        idx = np.argwhere(sub)
        if len(idx) == 0:
            return None
        idx = idx + [max(0, i0 - k), max(0, j0 - k)]
        pts = self.origin + (idx + 0.5) * self.cell
        d = np.linalg.norm(pts - np.asarray(p, float)[:2], axis=1)
        best = int(np.argmin(d))
        return (int(idx[best][0]), int(idx[best][1])) if d[best] <= max_dist else None

    # -- planning -----------------------------------------------------------------
    def graph(self):
        """The free cells as an 8-connected networkx graph (built once)."""
        if self._graph is None:
            import networkx as nx

            g = nx.Graph()
            free = self.free
            nx_, ny_ = self.shape
            for i, j in np.argwhere(free):
                i, j = int(i), int(j)
                g.add_node((i, j))
                for di, dj, w in ((1, 0, 1.0), (0, 1, 1.0), (1, 1, math.sqrt(2)),
                                  (1, -1, math.sqrt(2))):
                    a, b = i + di, j + dj
                    if 0 <= a < nx_ and 0 <= b < ny_ and free[a, b] and (
                            di == 0 or dj == 0 or (free[a, j] and free[i, b])):
                        g.add_edge((i, j), (a, b), weight=w)
            self._graph = g
        return self._graph

    def plan(self, start, goal) -> list[np.ndarray]:
        """World waypoints (x, y) from ``start`` to ``goal``: A* on the grid, then
        string pulling; the first point is ``start``, the last ``goal`` (each moved
        to the nearest free cell when it lies in an obstacle's margin)."""
        import networkx as nx

        s, g = self.nearest_free(start), self.nearest_free(goal)
        if s is None:
            raise NavigationError(f"the start {_fmt(start)} is not on a free floor")
        if g is None:
            raise NavigationError(f"the goal {_fmt(goal)} is not on a free floor")
        graph = self.graph()

        def h(a, b):
            return math.hypot(a[0] - b[0], a[1] - b[1])

        try:
            cells = nx.astar_path(graph, s, g, heuristic=h, weight="weight")
        except nx.NetworkXNoPath:
            raise NavigationError(f"no way from {_fmt(start)} to {_fmt(goal)} "
                                  "(closed doors or furniture in the way)") from None
        first = np.asarray(start, float)[:2] if self.free[s] and self.is_free(start) \
            else self.centre(s)
        last = np.asarray(goal, float)[:2] if self.is_free(goal) else self.centre(g)
        pts = [first] + [self.centre(c) for c in cells[1:-1]] + [last]
        return self.pull_string(pts)

    def segment_free(self, a, b) -> bool:
        """The straight segment a-b crosses free cells only (sampled at cell/2)."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = max(2, int(math.ceil(np.linalg.norm(b - a) / (self.cell / 2))) + 1)
        for u in np.linspace(0.0, 1.0, n):
            c = self.cell_of(a + u * (b - a))
            if not self.free[c]:
                return False
        return True

    def pull_string(self, pts: list[np.ndarray]) -> list[np.ndarray]:
        out = [pts[0]]
        i = 0
        while i < len(pts) - 1:
            j = len(pts) - 1
            while j > i + 1 and not self.segment_free(pts[i], pts[j]):
                j -= 1
            out.append(pts[j])
            i = j
        return out


def _fmt(p) -> str:
    p = np.asarray(p, float)
    return "(" + ", ".join(f"{v:.2f}" for v in p[:2]) + ")"


def path_length(pts) -> float:
    pts = np.asarray(pts, float)
    return float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))) if len(pts) > 1 else 0.0


class PathFollower:
    """The carrot of pure pursuit along a polyline (see the module docstring)."""

    def __init__(self, points, lookahead: float = 0.8):
        self.pts = np.asarray(points, float)[:, :2]
        seg = np.diff(self.pts, axis=0)
        self.lengths = np.linalg.norm(seg, axis=1)
        self.cum = np.concatenate([[0.0], np.cumsum(self.lengths)])
        self.lookahead = float(lookahead)
        self.progress = 0.0  # arc length reached (never goes back)

    @property
    def goal(self) -> np.ndarray:
        return self.pts[-1]

    def point_at(self, s: float) -> np.ndarray:
        s = float(np.clip(s, 0.0, self.cum[-1]))
        k = int(np.searchsorted(self.cum, s, side="right") - 1)
        k = min(k, len(self.lengths) - 1)
        if k < 0 or self.lengths[k] <= 0:
            return self.pts[min(k + 1, len(self.pts) - 1)].copy()
        u = (s - self.cum[k]) / self.lengths[k]
        return self.pts[k] + u * (self.pts[k + 1] - self.pts[k])

    def project(self, p) -> float:
        """Arc length of the point of the path nearest to ``p`` (not behind progress)."""
        p = np.asarray(p, float)[:2]
        best, best_s = math.inf, self.progress
        for k, L in enumerate(self.lengths):
            if self.cum[k + 1] < self.progress - 1e-9 or L <= 0:
                continue
            a, b = self.pts[k], self.pts[k + 1]
            u = float(np.clip((p - a) @ (b - a) / (L * L), 0.0, 1.0))
            d = float(np.linalg.norm(a + u * (b - a) - p))
            s = max(self.cum[k] + u * L, self.progress)
            if d < best - 1e-9:
                best, best_s = d, s
        return best_s

    def carrot(self, p) -> np.ndarray:
        self.progress = self.project(p)
        return self.point_at(self.progress + self.lookahead)


def turn_toward(yaw: float, want: float, rate: float, dt: float) -> tuple[float, bool]:
    """One tick of turning on the spot at ``rate`` rad/s; (new yaw, arrived)."""
    d = (want - yaw + math.pi) % (2 * math.pi) - math.pi
    step = float(np.clip(d, -rate * dt, rate * dt))
    return yaw + step, abs(d - step) < math.radians(2.0)
