"""The robot: a walk around the obstacles at walking-robot speed with a limited turn rate.

Two walks (`twin.robot.walk`): `explore` repeatedly picks a floor cell it has visited least
(preferring near ones), so it covers the floor evenly and never repeats a route; `patrol` drives a
fixed loop of stops per site, as a survey robot does, pausing now and then. Either way the robot
plans the shortest collision-free path on a grid (scipy Dijkstra), straightens it, and follows it
with a pure-pursuit controller whose speed, turn rate and angular acceleration are limited. It never
moves to a point closer to an obstacle than its radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from visrssi.twin.settings import PatrolSettings, RobotSettings
from visrssi.twin.world import World

CLEARANCE_RES_M = 0.05
PLAN_RES_M = 0.2
STEP_S = 0.1


@dataclass(frozen=True)
class Trajectory:
    """The robot's rotation centre every STEP_S seconds from the session start (yaw unwrapped, rad).

    The camera sits `camera_forward_m` ahead of the rotation centre, as on real robots, so even a
    turn on the spot moves it and gives SfM some parallax.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray
    yaw_rate: np.ndarray
    camera_forward_m: float

    def pose_at(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rotation centre x, y and yaw (wrapped to [-pi, pi)), held constant outside the walk."""
        yaw = np.interp(times_s, self.t, self.yaw)
        return (np.interp(times_s, self.t, self.x), np.interp(times_s, self.t, self.y),
                (yaw + np.pi) % (2 * np.pi) - np.pi)

    def camera_at(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Camera centre x, y and heading: the point the pipeline's labels describe."""
        x, y, yaw = self.pose_at(times_s)
        return x + self.camera_forward_m * np.cos(yaw), y + self.camera_forward_m * np.sin(yaw), yaw

    def motion_at(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.interp(times_s, self.t, self.speed), np.interp(times_s, self.t, self.yaw_rate)


class RoutePlan:
    """Where the robot can drive: clearance to the nearest obstacle over the floor, and the planning graph
    built from it (the site's walls and obstacles, as site.json draws them, are contract.site.FloorPlan)."""

    def __init__(self, world: World, inflate_m: float):
        self.world = world
        nx, ny = int(round(world.width / CLEARANCE_RES_M)), int(round(world.depth / CLEARANCE_RES_M))
        gx, gy = np.meshgrid((np.arange(nx) + 0.5) * CLEARANCE_RES_M, (np.arange(ny) + 0.5) * CLEARANCE_RES_M,
                             indexing="ij")
        blocked = world.inside_any_box(np.column_stack([gx.ravel(), gy.ravel()])).reshape(nx, ny)
        # Pad with obstacle so the room's outline counts as a wall.
        free = np.pad(~blocked, 1, constant_values=False)
        self.clearance_map = ndimage.distance_transform_edt(free)[1:-1, 1:-1] * CLEARANCE_RES_M
        px, py = int(world.width / PLAN_RES_M), int(world.depth / PLAN_RES_M)
        self.nodes = np.column_stack([a.ravel() for a in np.meshgrid(
            (np.arange(px) + 0.5) * PLAN_RES_M, (np.arange(py) + 0.5) * PLAN_RES_M, indexing="ij")])
        self.shape = (px, py)
        self.node_free = self.clearance(self.nodes) >= inflate_m
        self.inflate_m = inflate_m
        self.graph = self._graph(px, py)

    def clearance(self, points: np.ndarray) -> np.ndarray:
        ij = np.floor(np.asarray(points) / CLEARANCE_RES_M).astype(int)
        ij[:, 0] = np.clip(ij[:, 0], 0, self.clearance_map.shape[0] - 1)
        ij[:, 1] = np.clip(ij[:, 1], 0, self.clearance_map.shape[1] - 1)
        return self.clearance_map[ij[:, 0], ij[:, 1]]

    def _graph(self, px, py):
        idx = np.arange(px * py).reshape(px, py)
        rows, cols, weights = [], [], []
        for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
            i0, i1 = max(0, -di), px - max(0, di)
            j0, j1 = max(0, -dj), py - max(0, dj)
            a = idx[i0:i1, j0:j1]
            b = idx[i0 + di:i1 + di, j0 + dj:j1 + dj]
            a, b = a.ravel(), b.ravel()
            midpoint = 0.5 * (self.nodes[a] + self.nodes[b])
            ok = self.node_free[a] & self.node_free[b] & (self.clearance(midpoint) >= self.inflate_m)
            rows.append(a[ok]), cols.append(b[ok])
            weights.append(np.full(ok.sum(), PLAN_RES_M * math.hypot(di, dj)))
        r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)
        n = px * py
        return coo_matrix((np.concatenate([w, w]), (np.concatenate([r, c]), np.concatenate([c, r]))),
                          shape=(n, n)).tocsr()

    def main_floor(self) -> np.ndarray:
        """The free nodes of the largest connected part of the floor. A walk starts there: from a
        pocket it cannot leave (a nook between walls on a drawn floor plan) every goal lies within
        reach of the start and the walk would never move."""
        free = np.nonzero(self.node_free)[0]
        labels = connected_components(self.graph, directed=False)[1][free]
        return free[labels == np.bincount(labels).argmax()]

    def nearest_node(self, point) -> int:
        free = np.nonzero(self.node_free)[0]
        return int(free[np.argmin(np.sum((self.nodes[free] - point) ** 2, axis=1))])

    def line_is_clear(self, a, b, margin_m: float | None = None) -> bool:
        """Whether the straight segment a -> b keeps `margin_m` (default: the planner's) clearance."""
        n = max(2, int(math.dist(a, b) / CLEARANCE_RES_M) + 1)
        pts = np.linspace(a, b, n)
        return bool(np.all(self.clearance(pts) >= (self.inflate_m if margin_m is None else margin_m)))

    def straighten(self, points: list) -> list:
        """Drop waypoints while the straight line to a later one keeps its clearance."""
        out, i = [points[0]], 0
        while i < len(points) - 1:
            j = len(points) - 1
            while j > i + 1 and not self.line_is_clear(points[i], points[j]):
                j -= 1
            out.append(points[j])
            i = j
        return out


def _free_run(plan: RoutePlan, start, heading: float, limit_m: float = 8.0) -> float:
    """How far the floor stays clear of obstacles straight ahead (up to `limit_m`)."""
    steps = np.arange(0.0, limit_m, CLEARANCE_RES_M)
    pts = np.column_stack([start[0] + steps * math.cos(heading), start[1] + steps * math.sin(heading)])
    blocked = np.nonzero(plan.clearance(pts) < CLEARANCE_RES_M)[0]
    return float(steps[blocked[0]]) if len(blocked) else limit_m


def _back_off(world: World, x: float, y: float, step_m: float, radius_m: float) -> tuple[float, float]:
    """One small step straight away from the nearest obstacle, if that keeps the robot clear."""
    eps = 0.01
    probe = np.array([[x + eps, y], [x - eps, y], [x, y + eps], [x, y - eps]])
    c = world.clearance(probe)
    gx, gy = c[0] - c[1], c[2] - c[3]
    norm = math.hypot(gx, gy)
    if norm == 0.0:
        return x, y
    nx, ny = x + step_m * gx / norm, y + step_m * gy / norm
    return (nx, ny) if world.clearance(np.array([[nx, ny]]))[0] >= radius_m else (x, y)


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class _LeastVisited:
    """Explore goals: a 1 m floor cell visited least (preferring near ones), at its most open node."""

    def __init__(self, world: World, plan: RoutePlan, robot: RobotSettings):
        self.cells = world.free_cells(1.0)
        # Each cell's goal is its most open node, so the robot rarely stops nose-to-wall.
        node_cell = np.floor(plan.nodes).astype(int)
        node_clearance = np.where(plan.node_free, plan.clearance(plan.nodes), -1.0)
        self.cell_node = np.array([int(np.argmax(np.where(np.all(node_cell == np.floor(c), axis=1),
                                                          node_clearance, -2.0))) for c in self.cells])
        self.reachable_cell = plan.node_free[self.cell_node]
        self.cell_index = {tuple(np.floor(c).astype(int)): k for k, c in enumerate(self.cells)}
        self.visits = np.zeros(len(self.cells))
        self.scale_m = robot.explore_scale_m

    def next_goal(self, dist: np.ndarray, rng: np.random.Generator, arrived: bool) -> tuple[int, float]:
        d_cell = dist[self.cell_node]
        weight = np.where(self.reachable_cell & np.isfinite(d_cell) & (d_cell > 1.0),
                          np.exp(-d_cell / self.scale_m) / (1.0 + self.visits) ** 4, 0.0)
        if weight.sum() == 0:
            weight = np.where(np.isfinite(d_cell), 1.0, 0.0)
        return int(self.cell_node[rng.choice(len(self.cells), p=weight / weight.sum())]), 0.0

    def moved(self, x: float, y: float) -> None:
        cell = self.cell_index.get((int(x), int(y)))
        if cell is not None:
            self.visits[cell] += STEP_S


def patrol_waypoints(plan: RoutePlan, count: int, jitter_m: float, rng: np.random.Generator) -> np.ndarray:
    """`count` patrol stops [count, 2] spread over the floor, in the order of a loop through them.

    Farthest-point sampling on path distance from a random open node puts the stops in different
    rooms and aisles; a nearest-neighbour tour orders them into a loop. Only nodes with room for the
    lateral variation (`jitter_m` beyond the planner's margin) qualify.
    """
    open_nodes = np.nonzero(plan.node_free & (plan.clearance(plan.nodes) >= plan.inflate_m + jitter_m))[0]
    if len(open_nodes) < count:
        raise ValueError(f"the floor has {len(open_nodes)} nodes with {jitter_m} m to spare beyond the "
                         f"planner's margin, fewer than twin.robot.patrol.waypoints ({count}); "
                         "lower the waypoint count or the jitter")
    chosen = [int(rng.choice(open_nodes))]
    nearest = dijkstra(plan.graph, indices=chosen[0])[open_nodes]
    while len(chosen) < count:
        candidate = np.where(np.isfinite(nearest), nearest, -1.0)
        chosen.append(int(open_nodes[np.argmax(candidate)]))
        nearest = np.minimum(nearest, dijkstra(plan.graph, indices=chosen[-1])[open_nodes])
    between = dijkstra(plan.graph, indices=chosen)[:, chosen]
    loop, left = [0], set(range(1, count))
    while left:
        loop.append(min(left, key=lambda j: between[loop[-1], j]))
        left.remove(loop[-1])
    return plan.nodes[[chosen[i] for i in loop]]


class _Patrol:
    """Patrol goals: the next stop of a fixed loop (this session's start and direction), sometimes
    another stop instead, each reached within `jitter_m` of its point, with occasional pauses."""

    def __init__(self, plan: RoutePlan, stops: np.ndarray, settings: PatrolSettings, rng: np.random.Generator):
        self.plan, self.stops, self.settings = plan, stops, settings
        self.stop = int(rng.integers(len(stops)))
        self.direction = 1 if rng.random() < 0.5 else -1

    def next_goal(self, dist: np.ndarray, rng: np.random.Generator, arrived: bool) -> tuple[int, float]:
        s = self.settings
        if arrived:  # else stalled on the way: try the same stop again from there
            step = int(rng.integers(1, len(self.stops))) if rng.random() < s.detour_prob else self.direction
            self.stop = (self.stop + step) % len(self.stops)
        point = self.stops[self.stop] + rng.uniform(-s.jitter_m, s.jitter_m, 2)
        pause = rng.uniform(*s.pause_s) if rng.random() < s.pause_prob else 0.0
        return self.plan.nearest_node(point), pause

    def moved(self, x: float, y: float) -> None:
        pass


def walk(world: World, duration_s: float, robot: RobotSettings, rng: np.random.Generator,
         site_seed: int, plan: RoutePlan | None = None) -> Trajectory:
    """The session's walk as `robot.walk` names it: `explore` or `patrol` (stops fixed per site)."""
    plan = plan or RoutePlan(world, robot.radius_m + robot.clearance_m)
    if robot.walk == "explore":
        return explore(world, duration_s, robot, rng, plan)
    settings = robot.patrol
    stops = patrol_waypoints(plan, settings.waypoints, settings.jitter_m,
                             np.random.default_rng([site_seed, 0x9A7]))
    return _drive(world, plan, duration_s, robot, rng, _Patrol(plan, stops, settings, rng))


def explore(world: World, duration_s: float, robot: RobotSettings, rng: np.random.Generator,
            plan: RoutePlan | None = None) -> Trajectory:
    """Simulate the exploring robot for `duration_s` seconds from a random free start pose."""
    plan = plan or RoutePlan(world, robot.radius_m + robot.clearance_m)
    return _drive(world, plan, duration_s, robot, rng, _LeastVisited(world, plan, robot))


def _drive(world: World, plan: RoutePlan, duration_s: float, robot: RobotSettings,
           rng: np.random.Generator, goals: _LeastVisited | _Patrol) -> Trajectory:
    """Follow the goals that `goals` picks, one planned path after another, from a random free start.

    After reaching a goal the robot stands still for the pause that came with it; a leg given up
    after 10 s without progress tells the picker so (`arrived` False).
    """
    x, y = plan.nodes[rng.choice(plan.main_floor())]
    # Start facing the longest free view, as an operator would place the robot.
    headings = np.linspace(-math.pi, math.pi, 72, endpoint=False)
    reach = [_free_run(plan, (x, y), h) for h in headings]
    yaw = float(headings[int(np.argmax(reach))])
    omega = 0.0
    here_clear = world.clearance(np.array([[x, y]]))[0]
    max_turn = math.radians(robot.max_turn_rate_deg_s)
    max_accel = math.radians(robot.max_turn_accel_deg_s2)
    lookahead = robot.lookahead_m
    steps = int(math.ceil(duration_s / STEP_S)) + 1
    rec = np.zeros((steps, 5))
    k, arrived = 0, True
    while k < steps:
        dist, pred = dijkstra(plan.graph, indices=plan.nearest_node((x, y)), return_predecessors=True)
        goal, pause_s = goals.next_goal(dist, rng, arrived)
        chain = [goal]
        while pred[chain[-1]] >= 0:
            chain.append(pred[chain[-1]])
        waypoints = plan.straighten([(x, y)] + [tuple(plan.nodes[n]) for n in reversed(chain)])
        cruise = rng.uniform(robot.speed_min_m_s, robot.speed_max_m_s)
        # Replan when the robot has not got closer to its waypoint for 10 s (blocked, say).
        target, stalled, best_gap = 1, 0, math.inf
        arrived = False
        while k < steps and stalled < 100:
            tx, ty = waypoints[target]
            # Move on to the next waypoint early only when the way there is clear; after a detour
            # the robot first returns to the planned line.
            if (math.hypot(tx - x, ty - y) < lookahead and target < len(waypoints) - 1
                    and plan.line_is_clear((x, y), waypoints[target + 1], robot.radius_m + 0.05)):
                target, best_gap = target + 1, math.inf
                continue
            if target == len(waypoints) - 1 and math.hypot(tx - x, ty - y) < 0.25:
                arrived = True
                break
            err = _wrap(math.atan2(ty - y, tx - x) - yaw)
            wanted = max(-max_turn, min(max_turn, 1.5 * err))
            omega += max(-max_accel * STEP_S, min(max_accel * STEP_S, wanted - omega))
            # Slow down to turn; while clear of the planner's margin keep rolling on an arc (radius
            # small enough to reach the waypoint) rather than pivoting, so frames keep a baseline.
            speed = cruise * max(0.0, 1.0 - abs(err) / math.radians(30))
            if here_clear >= plan.inflate_m:
                speed = max(speed, min(robot.turn_speed_m_s, 0.5 * math.hypot(tx - x, ty - y) * max_turn))
            nx = x + speed * STEP_S * math.cos(yaw)
            ny = y + speed * STEP_S * math.sin(yaw)
            next_clear = world.clearance(np.array([[nx, ny]]))[0]
            if next_clear < robot.radius_m:
                nx, ny = _back_off(world, x, y, robot.turn_speed_m_s * STEP_S, robot.radius_m)
                speed, next_clear = 0.0, world.clearance(np.array([[nx, ny]]))[0]
            gap = math.hypot(tx - nx, ty - ny)
            stalled, best_gap = (0, gap) if gap < best_gap - 0.01 else (stalled + 1, best_gap)
            rec[k] = (x, y, yaw, speed, omega)
            x, y, yaw, here_clear = nx, ny, yaw + omega * STEP_S, next_clear
            k += 1
            goals.moved(x, y)
        # A pause at the goal: standing still while the turn rate comes down within its limit.
        for _ in range(int(round(pause_s / STEP_S)) if arrived else 0):
            if k >= steps:
                break
            omega -= max(-max_accel * STEP_S, min(max_accel * STEP_S, omega))
            rec[k] = (x, y, yaw, 0.0, omega)
            yaw += omega * STEP_S
            k += 1
    t = np.arange(steps) * STEP_S
    return Trajectory(t, rec[:, 0], rec[:, 1], rec[:, 2], rec[:, 3], rec[:, 4], robot.camera_forward_m)


def coverage(world: World, trajectory: Trajectory, cell_m: float = 1.0) -> float:
    """Fraction of the free floor cells (on a `cell_m` grid) that the robot's centre entered."""
    cells = {tuple(c) for c in np.floor(world.free_cells(cell_m) / cell_m).astype(int)}
    visited = {tuple(c) for c in np.floor(np.column_stack([trajectory.x, trajectory.y]) / cell_m).astype(int)}
    return len(cells & visited) / len(cells)
