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
heading. No path is an answer, not an error.

`load_oriented_maps` is the one function that knows the traversability-map files
(docs/formats.md, `travmap/<map>/`); everything else sees `OrientedMaps`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from krocktrav.errors import DataError
from krocktrav.io import read_json, read_npy, write_json, write_npy

log = logging.getLogger(__name__)

# Samples along a primitive: at most this many grid cells apart.
_SAMPLE_CELLS = 0.5


@dataclass
class OrientedMaps:
    """Traversability probability per heading and grid point (NaN = unknown)."""

    probs: np.ndarray  # (K, ny, nx) float32
    headings_rad: np.ndarray  # (K,) 2 pi k / K
    xs: np.ndarray  # (nx,) world x of the grid's columns
    ys: np.ndarray  # (ny,) world y of the grid's rows
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.probs = np.asarray(self.probs, dtype=np.float32)
        self.headings_rad = np.asarray(self.headings_rad, dtype=np.float64)
        self.xs, self.ys = np.asarray(self.xs, float), np.asarray(self.ys, float)
        k, ny, nx = self.probs.shape
        if (len(self.headings_rad), len(self.ys), len(self.xs)) != (k, ny, nx):
            raise DataError(
                f"oriented maps of shape {self.probs.shape} with {len(self.headings_rad)} "
                f"headings, {len(self.ys)} rows and {len(self.xs)} columns"
            )
        if not np.allclose(self.headings_rad, 2 * np.pi * np.arange(k) / k, atol=1e-6):
            raise DataError(f"headings must be 2 pi k / K, got {self.headings_rad.tolist()}")
        if nx < 2 or ny < 2:
            raise DataError(f"oriented maps need at least 2 x 2 grid points, got {ny} x {nx}")
        dx, dy = np.diff(self.xs), np.diff(self.ys)
        if not (np.allclose(dx, dx[0]) and np.allclose(dy, dx[0]) and dx[0] > 0):
            raise DataError("the grid must be uniform with the same spacing in x and y")

    @property
    def spacing_m(self) -> float:
        return float(self.xs[1] - self.xs[0])

    @property
    def minimum(self) -> np.ndarray:
        return self.probs.min(axis=0)

    def cell(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Nearest grid (row, col) of world points (may lie off the grid)."""
        d = self.spacing_m
        return (
            np.rint((np.asarray(y) - self.ys[0]) / d).astype(np.int64),
            np.rint((np.asarray(x) - self.xs[0]) / d).astype(np.int64),
        )

    def heading_index(self, yaw) -> np.ndarray:
        k = len(self.headings_rad)
        return np.rint(np.asarray(yaw) / (2 * np.pi / k)).astype(np.int64) % k


def load_oriented_maps(npy: str | Path, sidecar: str | Path) -> OrientedMaps:
    """The adapter to the traversability-map files: `headings.npy` (K, ny, nx) and its
    `travmap.json` (headings_rad, resolution_m = grid spacing, origin_m = world x, y of
    grid point (0, 0)). The planner's maps made here (terrain, truth) use the same files."""
    probs = read_npy(npy)
    info = read_json(sidecar)
    try:
        k, ny, nx = probs.shape
        d, (x0, y0) = float(info["resolution_m"]), info["origin_m"]
        maps = OrientedMaps(
            probs, info["headings_rad"], x0 + d * np.arange(nx), y0 + d * np.arange(ny), info
        )
    except KeyError as e:
        raise DataError(f"{sidecar}: oriented-map sidecar has no {e}") from e
    except (ValueError, DataError) as e:
        raise DataError(f"{npy}: {e}") from e
    return maps


def save_oriented_maps(maps: OrientedMaps, out_dir: str | Path, **info) -> None:
    """Write maps in the traversability-map layout: headings.npy, min.npy, mean.npy and
    travmap.json (what `load_oriented_maps` reads, plus `info`)."""
    out = Path(out_dir)
    k, ny, nx = maps.probs.shape
    write_npy(out / "headings.npy", maps.probs)
    write_npy(out / "min.npy", maps.probs.min(axis=0))
    write_npy(out / "mean.npy", maps.probs.mean(axis=0))
    write_json(
        out / "travmap.json",
        {
            **info,
            "shape": [k, ny, nx],
            "headings_rad": maps.headings_rad.tolist(),
            "headings_deg": np.degrees(maps.headings_rad).tolist(),
            "resolution_m": maps.spacing_m,
            "origin_m": [float(maps.xs[0]), float(maps.ys[0])],
            "unknown_fraction": {
                "headings": float(np.isnan(maps.probs).mean()),
                "min": float(np.isnan(maps.probs.min(axis=0)).mean()),
            },
            "files": ["headings.npy", "min.npy", "mean.npy"],
        },
    )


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
            n = max(2, math.ceil(length / (_SAMPLE_CELLS * spacing_m)))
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


def clear_of_obstacles(maps: OrientedMaps, clearance_m: float) -> np.ndarray:
    """Per heading, the worst probability within clearance_m of each grid point (unknown
    spreads too): the robot follows a path within a few tenths of a metre, so a plan that
    grazes a wall would meet it."""
    import cv2

    r = int(round(clearance_m / maps.spacing_m))
    if r < 1:
        return maps.probs
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    # NaN as -1 so that erosion spreads it; back to NaN after.
    p = np.where(np.isnan(maps.probs), -1.0, maps.probs).astype(np.float32)
    out = np.stack([cv2.erode(p[k], disc, borderType=cv2.BORDER_REPLICATE) for k in range(len(p))])
    return np.where(out < 0, np.nan, out).astype(np.float32)


def build_lattice(maps: OrientedMaps, plan_cfg: dict) -> Lattice:
    """The sparse graph of every allowed primitive from every state."""
    import scipy.sparse as sp

    k_count, ny, nx = maps.probs.shape
    cost = plan_cfg["cost"]
    risk = cost["failure_m"] * cost["windows_per_m"]
    prims = primitives(k_count, maps.spacing_m, plan_cfg["step_m"], plan_cfg["turn_radius_m"])
    pad = max(int(np.ceil(np.abs(p.pos).max())) for p in prims) + 1
    probs = clear_of_obstacles(maps, plan_cfg["clearance_m"])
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
    states: int = 0


def plan_path(
    lat: Lattice,
    start: tuple[float, float, float],
    goal: tuple[float, float],
    plan_cfg: dict,
) -> PlanResult:
    """The cheapest lattice path from the start pose to within `tolerance_m` of the goal."""
    from scipy.sparse.csgraph import dijkstra

    maps = lat.maps
    k_count, ny, nx = lat.shape
    (si, sj), sk = maps.cell(start[0], start[1]), int(maps.heading_index(start[2]))
    si, sj = int(si), int(sj)
    if not (0 <= si < ny and 0 <= sj < nx):
        return PlanResult("no path", f"start {start[:2]} is off the maps' grid")
    # A free start heading: the robot is placed facing where its plan leaves (it cannot
    # turn on the spot); fixed: the start pose's heading.
    heads = [sk] if plan_cfg["start_heading"] == "fixed" else list(range(k_count))
    heads = [k for k in heads if np.isfinite(maps.probs[k, si, sj])]
    if not heads:
        return PlanResult("no path", "the start is on unknown ground")
    # Goal region: grid points within the tolerance of the goal, any heading.
    d = maps.spacing_m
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
        lat.graph, directed=True, indices=srcs, return_predecessors=True, min_only=True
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
    by_key = {(p.k0, p.dk): p for p in lat.prims}
    pts = [(float(maps.xs[jjs[0]]), float(maps.ys[iis[0]]), float(maps.headings_rad[ks[0]]))]
    cells, heads, dss = [], [], []
    for a in range(len(nodes) - 1):
        dk = int((ks[a + 1] - ks[a] + 1) % k_count) - 1
        p = by_key[(int(ks[a]), dk)]
        x = maps.xs[0] + (jjs[a] + p.pos[:, 1]) * d
        y = maps.ys[0] + (iis[a] + p.pos[:, 0]) * d
        pts.extend(zip(x.tolist(), y.tolist(), p.yaw.tolist(), strict=True))
        cells.append(np.rint(p.pos).astype(np.int64) + [iis[a], jjs[a]])
        heads.append(p.heading)
        dss.append(p.ds_m)
    if math.dist(pts[-1][:2], goal) > 1e-9:  # the last bit, inside the goal region
        pts.append((float(goal[0]), float(goal[1]), pts[-1][2]))
    length = float(np.linalg.norm(np.diff(np.array(pts)[:, :2], axis=0), axis=1).sum())
    if cells:
        cc, hh, ds = np.concatenate(cells), np.concatenate(heads), np.concatenate(dss)
        p_s = maps.probs[hh, cc[:, 0], cc[:, 1]].astype(np.float64)
        pmin = float(p_s.min())
        nlog = -np.log(np.clip(p_s, plan_cfg["cost"]["floor"], 1.0))
        path_p = float(np.exp(-(ds * nlog).sum() * plan_cfg["cost"]["windows_per_m"]))
    else:  # the start is already in the goal region
        pmin, path_p = float(maps.probs[ks[0], si, sj]), 1.0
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


# ------------------------------------------------------------------------ plan files


def plan_all(
    plan_cfg: dict,
    method: str,
    queries: list[dict],
    maps: OrientedMaps | None,
) -> list[dict]:
    """Plan every query ({"pair", "start": [x, y, yaw], "goal": [x, y]}) with one
    lattice; the straight method needs no maps."""
    lat = build_lattice(maps, plan_cfg) if method != "straight" else None
    out = []
    for q in queries:
        start, goal = tuple(q["start"]), tuple(q["goal"][:2])
        res = straight_line(start, goal) if lat is None else plan_path(lat, start, goal, plan_cfg)
        out.append({"pair": q["pair"], "start": list(start), "goal": list(goal), **asdict(res)})
        log.info("%s pair %s: %s %s", method, q["pair"], res.status, res.reason or "")
    return out


def run(
    cfg: dict,
    map_name: str,
    method: str,
    out: str,
    pairs_path: str | None = None,
    maps_npy: str | None = None,
    maps_sidecar: str | None = None,
    start: list[float] | None = None,
    goal: list[float] | None = None,
) -> dict:
    """The `krocktrav plan` command: plan the pairs of a pairs file, or one start/goal
    given on the command line; write the plan file (docs/formats.md)."""
    import time

    pc = cfg["plan"]
    seed = None
    if pairs_path is not None:
        pairs_file = read_json(pairs_path)
        if "pairs" not in pairs_file:
            raise DataError(f"{pairs_path}: not a pairs file (no 'pairs')")
        queries, seed = pairs_file["pairs"], pairs_file.get("seed")
    elif start is not None and goal is not None:
        queries = [{"pair": 0, "start": list(start), "goal": list(goal)}]
    else:
        raise DataError("plan: give --pairs, or --start X Y YAW and --goal X Y")
    maps = None
    if method != "straight":
        if maps_npy is None or maps_sidecar is None:
            raise DataError(f"plan: method '{method}' needs --maps and --maps-info")
        maps = load_oriented_maps(maps_npy, maps_sidecar)
    t0 = time.perf_counter()
    pairs = plan_all(pc, method, queries, maps)
    result = {
        "map": map_name,
        "method": method,
        "seed": seed,
        "maps": None if maps is None else {"file": str(maps_npy), "shape": list(maps.probs.shape)},
        "lattice": {k: pc[k] for k in ("step_m", "turn_radius_m", "tolerance_m", "cost")},
        "found": sum(p["status"] == "path" for p in pairs),
        "pairs": pairs,
    }
    # Time goes to the log, not the file: same config, same bytes.
    log.info(
        "%s %s: %d pairs planned in %.2f s", map_name, method, len(pairs), time.perf_counter() - t0
    )
    write_json(out, result)
    return result
