"""Paths on oriented traversability maps: a state lattice searched with scipy's Dijkstra.

States are (heading k, row i, col j) at the maps' own grid and headings. From each state
three motion primitives leave: straight ahead `plan.step_m`, and arcs that turn one
heading step left or right (`plan.turn_radius_m` or wider). Krock cannot turn in place:
the gait steers by stride length, which gives arcs of about 2 m radius at best
(benchmarks/robot_turning.py); so there is no turn-in-place edge. A primitive's end is
rounded to the nearest grid point; the rounding is spread along it, so chained
primitives stay on the grid and each drawn sample is where the cost was read.

Each heading's map is first eroded by `plan.clearance_m` (the worst value nearby: the
robot follows a path within a few tenths of a metre). An edge's cost sums, over samples
every half cell along it, ds x (length + failure_m x
windows_per_m x -log p) with p the probability of the sample's cell at its nearest
heading (clamped at `cost.floor`): metres walked plus failure_m times -log of the path's
success probability, the windows taken as independent. A sample on an unknown (NaN) or
off-map cell removes the edge. The graph is one sparse matrix built with numpy (one
vectorised pass per primitive, not per state) and `scipy.sparse.csgraph.dijkstra`
searches it. The goal is reached by any state within `plan.tolerance_m` of it, at any
heading. No path is an answer, not an error. nav.planner judges the paths (predicted
success, refusal) and runs the planning jobs.

The maps come through `krocktrav.use.oriented_maps`, the one reader of their files.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from krocktrav.errors import DataError
from krocktrav.use.oriented_maps import OrientedMaps

log = logging.getLogger(__name__)

# Samples along a primitive: at most this many grid cells apart.
SAMPLE_CELLS = 0.5


# ------------------------------------------------------------------------ lattice


@dataclass(frozen=True)
class Primitive:
    k0: int  # heading index at the start
    dk: int  # heading change (-1, 0, +1)
    di: int  # end offset in rows (y)
    dj: int  # end offset in columns (x)
    pos: np.ndarray  # (S, 2) sample offsets in cells (row, col), the last is (di, dj)
    heading: np.ndarray  # (S,) heading index of each sample (the map it reads)
    yaw: np.ndarray  # (S,) heading of each sample, rad
    ds_m: np.ndarray  # (S,) length each sample stands for
    length_m: float


def primitives(k_count: int, spacing_m: float, step_m: float, radius_m: float) -> list:
    """Straight and one-heading-step arcs from every heading: step_m long, arcs at least
    radius_m * (2 pi / K) long (so never tighter than radius_m)."""
    if step_m < spacing_m:
        raise DataError(
            f"plan.step_m {step_m} m is shorter than the maps' grid spacing {spacing_m} m"
        )
    dth = 2 * np.pi / k_count
    out = []
    for k0 in range(k_count):
        th0 = k0 * dth
        for dk in (-1, 0, 1):
            length = step_m if dk == 0 else max(step_m, radius_m * dth)
            n = max(2, math.ceil(length / (SAMPLE_CELLS * spacing_m)))
            t = np.arange(1, n + 1) / n
            if dk == 0:
                x, y = length * t * math.cos(th0), length * t * math.sin(th0)
            else:
                r = length / (dk * dth)  # signed: left turns have r > 0
                th = th0 + dk * dth * t
                x, y = r * (np.sin(th) - math.sin(th0)), r * (math.cos(th0) - np.cos(th))
            col, row = x / spacing_m, y / spacing_m
            dj, di = int(round(col[-1])), int(round(row[-1]))
            # Spread the rounding of the end along the primitive.
            pos = np.stack([row + t * (di - row[-1]), col + t * (dj - col[-1])], axis=1)
            seg = np.diff(np.vstack([[0.0, 0.0], pos]), axis=0)
            ds = np.linalg.norm(seg, axis=1) * spacing_m
            heading = np.rint(k0 + dk * t).astype(np.int64) % k_count
            yaw = th0 + dk * dth * t
            out.append(Primitive(k0, dk, di, dj, pos, heading, yaw, ds, float(ds.sum())))
    return out


@dataclass
class Lattice:
    maps: OrientedMaps
    prims: list
    graph: object  # scipy.sparse.csr_matrix (N, N) of edge costs
    edges: int

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.maps.probs.shape

    def node(self, k, i, j):
        _, ny, nx = self.shape
        return (np.asarray(k) * ny + np.asarray(i)) * nx + np.asarray(j)

    def unravel(self, node):
        _, ny, nx = self.shape
        return np.unravel_index(node, self.shape)


def clear_of_obstacles(
    maps: OrientedMaps, clearance_m: float, heading_tolerance_deg: float = 0.0
) -> np.ndarray:
    """Per heading, the worst probability within clearance_m of each grid point and within
    heading_tolerance_deg of the heading, in whole heading steps (unknown spreads too):
    the robot follows a path within a few tenths of a metre and holds its heading only
    within some degrees (its body sways +-10 deg in a stride, pure pursuit cuts corners),
    so a plan that grazes a wall, or runs along a groove, would meet it."""
    import cv2

    r = int(round(clearance_m / maps.spacing_m))
    dk = int(round(heading_tolerance_deg / (360.0 / len(maps.probs))))
    if r < 1 and dk < 1:
        return maps.probs
    # NaN as -1 so that erosion spreads it; back to NaN after.
    out = np.where(np.isnan(maps.probs), -1.0, maps.probs).astype(np.float32)
    if r >= 1:
        disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        out = np.stack([cv2.erode(m, disc, borderType=cv2.BORDER_REPLICATE) for m in out])
    if dk >= 1:  # headings are a circle: the last one's neighbours include the first
        out = np.min([np.roll(out, s, axis=0) for s in range(-dk, dk + 1)], axis=0)
    return np.where(out < 0, np.nan, out).astype(np.float32)


def build_lattice(maps: OrientedMaps, plan_cfg: dict) -> Lattice:
    """The sparse graph of every allowed primitive from every state."""
    import scipy.sparse as sp

    k_count, ny, nx = maps.probs.shape
    cost = plan_cfg["cost"]
    risk = cost["failure_m"] * cost["windows_per_m"]
    prims = primitives(k_count, maps.spacing_m, plan_cfg["step_m"], plan_cfg["turn_radius_m"])
    pad = max(int(np.ceil(np.abs(p.pos).max())) for p in prims) + 1
    probs = clear_of_obstacles(maps, plan_cfg["clearance_m"], cost["heading_tolerance_deg"])
    known = np.isfinite(probs)
    nlogp = -np.log(np.clip(np.where(known, probs, 1.0), cost["floor"], 1.0))
    # Off the grid is unknown: pad so that every sample reads a cell.
    nlogp = np.pad(nlogp, ((0, 0), (pad, pad), (pad, pad)))
    ok_pad = np.pad(known, ((0, 0), (pad, pad), (pad, pad)), constant_values=False)
    rows, cols, vals = [], [], []
    base = np.arange(ny * nx).reshape(ny, nx)
    ii, jj = np.divmod(base, nx)
    for p in prims:
        c = np.zeros((ny, nx))
        ok = np.ones((ny, nx), bool)
        cells = np.rint(p.pos).astype(np.int64)
        for (ri, ci), k, ds in zip(cells, p.heading, p.ds_m, strict=True):
            sl = (k, slice(pad + ri, pad + ri + ny), slice(pad + ci, pad + ci + nx))
            ok &= ok_pad[sl]
            c += ds * (cost["length"] + risk * nlogp[sl])
        # The end state must be on the grid (its cell is then known by the last sample).
        ok &= (ii + p.di >= 0) & (ii + p.di < ny) & (jj + p.dj >= 0) & (jj + p.dj < nx)
        src = base[ok]
        rows.append(p.k0 * ny * nx + src)
        cols.append(((p.k0 + p.dk) % k_count) * ny * nx + src + p.di * nx + p.dj)
        vals.append(c[ok])
    n = k_count * ny * nx
    r, cl, v = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    graph = sp.csr_matrix((v, (r, cl)), shape=(n, n))
    return Lattice(maps, prims, graph, int(len(v)))


@dataclass
class PlanResult:
    status: str  # "path" or "no path"
    reason: str = ""
    waypoints: list = field(default_factory=list)  # [[x, y, yaw], ...]
    length_m: float | None = None
    cost: float | None = None
    min_probability: float | None = None
    path_probability: float | None = None  # prod p^(ds * windows_per_m): independent windows
    predicted_success: float | None = None  # path_probability through the SuccessModel
    refused: bool = False  # a path was found but predicted below min_success
    states: int = 0


def path_probability(p: np.ndarray, ds_m: np.ndarray, cost: dict) -> float:
    """prod p^(ds x windows_per_m) over a path's samples (p clamped at cost.floor): its
    success probability with the windows taken as independent."""
    nlog = -np.log(np.clip(p, cost["floor"], 1.0))
    return float(np.exp(-(ds_m * nlog).sum() * cost["windows_per_m"]))


def arc_length(w: np.ndarray) -> np.ndarray:
    """Cumulative length along a polyline's (x, y) (first column pair), from 0."""
    return np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(w[:, :2], axis=0), axis=1))]


def _path_probability(lat: Lattice, ks, iis, jjs, plan_cfg: dict):
    """Samples of a node path: drawn points, and the min and path probability read."""
    maps = lat.maps
    k_count = lat.shape[0]
    d = maps.spacing_m
    by_key = {(p.k0, p.dk): p for p in lat.prims}
    pts = [(float(maps.xs[jjs[0]]), float(maps.ys[iis[0]]), float(maps.headings_rad[ks[0]]))]
    cells, heads, dss = [], [], []
    for a in range(len(ks) - 1):
        dk = int((ks[a + 1] - ks[a] + 1) % k_count) - 1
        p = by_key[(int(ks[a]), dk)]
        x = maps.xs[0] + (jjs[a] + p.pos[:, 1]) * d
        y = maps.ys[0] + (iis[a] + p.pos[:, 0]) * d
        pts.extend(zip(x.tolist(), y.tolist(), p.yaw.tolist(), strict=True))
        cells.append(np.rint(p.pos).astype(np.int64) + [iis[a], jjs[a]])
        heads.append(p.heading)
        dss.append(p.ds_m)
    if not cells:  # the start is already in the goal region
        return pts, float(maps.probs[ks[0], iis[0], jjs[0]]), 1.0
    cc, hh, ds = np.concatenate(cells), np.concatenate(heads), np.concatenate(dss)
    p_s = maps.probs[hh, cc[:, 0], cc[:, 1]].astype(np.float64)
    return pts, float(p_s.min()), path_probability(p_s, ds, plan_cfg["cost"])


def plan_path(
    lat: Lattice,
    start: tuple[float, float, float],
    goal: tuple[float, float],
    plan_cfg: dict,
    start_heading: str | None = None,
    limit: float = np.inf,
) -> PlanResult:
    """The cheapest lattice path from the start pose to within `tolerance_m` of the goal.

    `start_heading` overrides plan.start_heading ("fixed" when replanning from where the
    robot walks: it faces one way); `limit` bounds the search's cost (a replan's path
    costs about what the rest of the last one did)."""
    from scipy.sparse.csgraph import dijkstra

    maps = lat.maps
    k_count, ny, nx = lat.shape
    (si, sj), sk = maps.cell(start[0], start[1]), int(maps.heading_index(start[2]))
    si, sj = int(si), int(sj)
    if not (0 <= si < ny and 0 <= sj < nx):
        return PlanResult("no path", f"start {start[:2]} is off the maps' grid")
    # A free start heading: the robot is placed facing where its plan leaves (it cannot
    # turn on the spot); fixed: the start pose's heading.
    mode = start_heading or plan_cfg["start_heading"]
    heads = [sk] if mode == "fixed" else list(range(k_count))
    heads = [k for k in heads if np.isfinite(maps.probs[k, si, sj])]
    if not heads:
        return PlanResult("no path", "the start is on unknown ground")
    # Goal region: grid points within the tolerance of the goal, any heading.
    gx, gy = np.meshgrid(maps.xs, maps.ys)
    near = np.hypot(gx - goal[0], gy - goal[1]) <= plan_cfg["tolerance_m"]
    if not near.any():
        return PlanResult("no path", f"the goal {list(goal)} is off the maps' grid")
    gi, gj = np.nonzero(near)
    goal_nodes = lat.node(
        np.repeat(np.arange(k_count), len(gi)), np.tile(gi, k_count), np.tile(gj, k_count)
    )
    srcs = [int(lat.node(k, si, sj)) for k in heads]
    dist, pred, _ = dijkstra(
        lat.graph,
        directed=True,
        indices=srcs,
        return_predecessors=True,
        min_only=True,
        limit=limit,
    )
    reached = dist[goal_nodes]
    if not np.isfinite(reached).any():
        return PlanResult(
            "no path",
            "no sequence of allowed moves reaches the goal (unknown ground or the turning "
            "radius in the way)",
            states=int(np.isfinite(dist).sum()),
        )
    end = int(goal_nodes[np.argmin(reached)])
    nodes = [end]
    while pred[nodes[-1]] >= 0:  # sources have no predecessor (-9999)
        nodes.append(int(pred[nodes[-1]]))
    nodes.reverse()
    ks, iis, jjs = lat.unravel(np.array(nodes))
    pts, pmin, path_p = _path_probability(lat, ks, iis, jjs, plan_cfg)
    if math.dist(pts[-1][:2], goal) > 1e-9:  # the last bit, inside the goal region
        pts.append((float(goal[0]), float(goal[1]), pts[-1][2]))
    length = float(np.linalg.norm(np.diff(np.array(pts)[:, :2], axis=0), axis=1).sum())
    return PlanResult(
        "path",
        waypoints=[[round(v, 6) for v in q] for q in pts],
        length_m=length,
        cost=float(dist[end]),
        min_probability=pmin,
        path_probability=path_p,
        states=int(np.isfinite(dist).sum()),
    )


def straight_line(start: tuple[float, float, float], goal: tuple[float, float]) -> PlanResult:
    """The baseline: walk the straight line, no map."""
    yaw = math.atan2(goal[1] - start[1], goal[0] - start[0])
    return PlanResult(
        "path",
        waypoints=[[start[0], start[1], yaw], [goal[0], goal[1], yaw]],
        length_m=math.dist(start[:2], goal),
    )


def resample(w: np.ndarray, step_m: float) -> np.ndarray:
    """Waypoints (x, y, yaw) every `step_m` along the path (a straight line has two),
    each taking the yaw of the waypoint its segment starts from."""
    s = arc_length(w)
    if s[-1] <= 0:
        return w[:1]
    t = np.r_[np.arange(0.0, s[-1], step_m), s[-1]]
    seg = np.clip(np.searchsorted(s, t, side="right") - 1, 0, len(w) - 1)
    return np.stack([np.interp(t, s, w[:, 0]), np.interp(t, s, w[:, 1]), w[seg, 2]], axis=1)
