"""A complete coverage path on the known map: an edge pass, boustrophedon cellular decomposition, then the floor
they missed.

First the edge pass, as vacuums drive it: the boundary of the robot's free
space followed all round (every wall and obstacle, the body at the margin).
Only a centre on that boundary sweeps the reachable floor's outermost strip;
lanes ending at a wall reach it only at their ends, and in a corridor a
little wider than the robot (the 0.4 m cells here) the edge pass along both
sides sweeps all of it, where one lane down the middle leaves 3 cm on each
side. Where the boundary turns round an obstacle's corner (on the raster, two
corners with a short chord between) the edge pass drives the arc instead
(:meth:`CoveragePlanner.rounded`): in the 0.4 m corridors that is two stops and
turns on the spot fewer at every corner of every obstacle. Then the lanes, over
what the edge pass left. The algorithm is Choset's boustrophedon cellular
decomposition (H. Choset and
P. Pignon, "Coverage path planning: the boustrophedon cellular decomposition",
Field and Service Robotics, 1998; H. Choset, "Coverage of known spaces: the
boustrophedon cellular decomposition", Autonomous Robots 9, 2000), on a raster
of the room, as lidar vacuums run it: the places the robot's centre may go
are split, by a line swept across the room, into cells where the slice of
free space stays one interval; each cell is swept in parallel lanes no
farther apart than the brush is wide (neighbouring lanes joined by a U-turn,
a half circle driven at speed, where one fits and the edge pass sweeps what
it cuts off the lanes' ends: :meth:`CoveragePlanner.u_turn`), the cells and edge loops are visited
(by shortest clear path) nearest first or most fresh floor per second first,
whichever order the plan's own coverage curve (:meth:`CoveragePlanner.estimated_curve`)
says reaches 90 % of the floor sooner, and a last phase visits, most fresh
floor per second first, whatever floor they left.

Why boustrophedon rather than Spiral-STC (Gabriely & Rimon, ICRA 2002):
STC needs a grid of 2D x 2D mega-cells (D the brush width, 0.30 m) and drops
every mega-cell an obstacle touches; this project's rooms are 0.4 m cells and
furniture placed anywhere, so those mega-cells never line up with free space
and STC would leave strips along most obstacles, and its path turns every
0.3 m where a lane runs the length of a cell. Boustrophedon lanes run as far
as the free space lets them, so the robot turns rarely, which is where a
differential-drive vacuum loses its time. The decomposition's one weakness
in these rooms, a corridor one robot wide swept across its length, is met by
sweeping each cell along whichever axis gives fewer, longer lanes.

Built from SciPy/OpenCV primitives: the clearance is OpenCV's exact distance
transform, the robot's free space one connected component of it
(``cv2.connectedComponents``), the routes SciPy's Dijkstra on the 8-connected
free-space pixels (``scipy.sparse.csgraph``), what a route sweeps the brush
kernel dilated along it (``cv2.line``, ``cv2.dilate``), what a place would
sweep a convolution (``cv2.filter2D``). No libraries fit: Fields2Cover (PyPI)
is source only and its build downloads OR-tools and three more projects;
opennav_coverage, ipa_coverage_planning and full_coverage_path_planner are
ROS packages; coverage-path-planner (PyPI) plans mowing patterns on polygons,
with no routes on a raster map and no replanning.

Coordinates: metres in the room frame; rasters are row 0 south, pixel
``[iy, ix]`` centred at ``((ix + .5) res, (iy + .5) res)``, as the dirt field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MARGIN_M = 0.005
"""Waypoints keep the body this far from the map's obstacles (the localiser is good to about a centimetre): a
waypoint on a pixel nearer than that moves out along the clearance's gradient (the raster's pixel centres
would otherwise cost a whole pixel, 2 cm, along every wall)."""
END_MARGIN_PX = 1
"""A lane facing an obstacle ends this many pixels short of the free space's edge: the bumper is 5 mm proud."""
LANE_OVERLAP_M = 0.03
"""Neighbouring lanes overlap this much, so a centimetre of estimate error leaves no strip between them."""
PREFERRED_CLEARANCE_M = 0.06
"""Routes between lanes prefer to keep the body this much farther from obstacles than it must."""
MIN_GAIN_PX = 1
"""A place is worth a visit when its brush would sweep this many floor pixels not yet swept."""
SNAP_M = 0.06
"""A route's end outside the free space is taken from the nearest free pixel within this."""
TRANSIT_CLEARANCE_M = 0.025
"""Routes keep the body this much clear of obstacles between their corners, where the free space allows."""
NARROW_PX = 5
"""A cell whose lanes' band is narrower than this (pixels) gets one lane down its middle (a corridor one robot wide);
``edge_lanes`` plans two, along both its sides, for the strips the middle lane leaves."""
STRAIGHT_ON = math.radians(35)
"""A corner turning less than this is driven through without stopping (the follower steers round it); a sharper one
is stopped at and turned on the spot."""
MIN_LOOP_PX = 6
"""Edge runs shorter than this many pixels are left to the patches (a place, not a path)."""
LOOP_SIMPLIFY_PX = 0.5
"""An edge loop keeps the corners it needs to stay this close (pixels) to the free space's boundary."""
ARC_STEP = math.radians(12)
"""Bends rounded into arcs (:meth:`CoveragePlanner.rounded`) turn this much at each of their corners."""
ROUND_MAX = math.radians(70)
"""Loop corners turning up to this much (each) may be rounded; a sharper one is a wall's corner, stopped at and turned
on the spot."""
ROUND_PAIR_M = 0.25
"""Two loop corners turning the same way this close together are one bend (the raster's chord of an arc round an
obstacle's corner) and rounded into an arc."""
LANE_MIN_GAIN = 0.15
"""A lane is planned when it would sweep at least this fraction of a fresh lane's floor (the rest: patches)."""
UTURN_MAX_LANES = 2.5
"""Two lanes of a cell at most this many lane spacings apart may be joined by a U-turn
(:meth:`CoveragePlanner.u_turn`)."""
UTURN_MISS_PX = 2
"""A U-turn is driven where it leaves at most this many pixels of the floor the lanes' ends it replaces would sweep."""
NEAR_CUT_M = 0.02
"""A lane a U-turn's cut would leave shorter than this is joined to the next by a transit instead."""
ORDERS = ("nearest", "rate", "pieces", "pieces_on")
"""The orders a plan's loops and cells may be visited in (:meth:`CoveragePlanner.plan`)."""
PIECE_ORDERS = ("pieces", "pieces_on")
"""The orders that visit the edge pass in pieces (:meth:`CoveragePlanner.loop_pieces`), not loop by loop."""
PIECES = False
"""Whether a room's plan may visit the edge pass in pieces (PIECE_ORDERS) where its own curve says that is sooner. Off:
of the shipped rooms it changes `furnished`'s plan only, whose robot then reaches 90 % of the floor 0.35 T_min sooner
(mean of seeds 0-5), but the living room, which shares that plan, covered less at 480 s on 9 of seeds 0-11 (mean
0.931 -> 0.918; docs/COVERAGE.md, "The edge pass in pieces")."""
PIECES_MARGIN = 0.05
"""With PIECES, a plan visiting the edge pass in pieces is kept only where it reaches ORDER_LEVEL this fraction sooner
than the best plan visiting it loop by loop: it has more legs and routes between them than its estimate charges for
(the follower brakes to a stop at every leg's end), and in the corridor rooms a 4 % sooner estimate was no sooner in
physics (docs/COVERAGE.md)."""
RATE_UNTIL = 0.95
"""The "rate" order, after the loop or cell nearest the start, picks the one with the most fresh floor per second
until this fraction of the floor is planned (for the time to 90 %), then the nearest (for the time to the end). Its
first pick is the nearest: picked by most fresh floor per second from the start, `ros/room`'s plan reaches 90 % later
by its own estimate (1.81 T_min against 1.63), and `furnished`'s plan drives the living room (the same furniture, a
person and a cat) to 0.793 of its floor at 480 s against 0.864 (mean of seeds 0-11)."""
ORDER_LEVEL = 0.9
"""Plans are judged first by when their own coverage curve reaches this fraction of the floor they are for ..."""
ORDER_SLACK = 0.02
"""... and those within this fraction of the soonest are as good: the shortest of them is kept."""
ON_FACTOR = 3.0
"""In the "pieces_on" order, the piece of the edge pass (or the cell) that begins where the robot is counts this many
times its fresh floor per second (and costs no stop): the edge pass is left only for what sweeps three times as fast,
since what it leaves behind costs a way back later."""
CUT_GAP_PX = 4
"""Corners of the edge pass turned on the spot this close together (pixels along it) are one corner to cut it at
(:meth:`CoveragePlanner.loop_pieces`)."""
JOIN_M = 0.03
"""A piece of the edge pass (:meth:`CoveragePlanner.loop_pieces`) that begins this close to where the last one ended
is driven on from it in the same leg."""
CURVE_STEP_M = 0.1
"""The plan's own coverage curve (:meth:`CoveragePlanner.estimated_curve`) is sampled this often along its path."""


@dataclass(frozen=True)
class Leg:
    """One piece of the path: drive through ``points`` (room-frame metres) in order."""

    points: tuple[tuple[float, float], ...]
    kind: str
    """"loop" (the edge pass along a wall or obstacle), "lane" (a sweep), "transit" (the way to the next loop or lane)
    or "patch" (the floor they left)."""

    def length(self) -> float:
        p = np.asarray(self.points)
        return float(np.hypot(*np.diff(p, axis=0).T).sum()) if len(p) > 1 else 0.0


@dataclass(frozen=True)
class Motion:
    """How fast the robot drives and turns, for estimating a plan's duration (turns cost what wheels allow)."""

    speed: float
    """Straight-line speed (m/s)."""
    turn_rate: float
    """Turning speed on the spot (rad/s)."""
    stop_s: float = 0.6
    """What a stop and restart costs beyond the distance (accelerating, settling)."""

    @classmethod
    def of(cls, spec, speed_fraction: float = 0.9) -> "Motion":
        v = spec.max_wheel_speed * speed_fraction
        return cls(v, v / (spec.wheel_base / 2))


def _runs(line: np.ndarray) -> list[tuple[int, int]]:
    """The [lo, hi] index intervals of True in a 1-D bool array."""
    d = np.diff(np.concatenate([[0], line.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist()))


def decompose(space: np.ndarray) -> list[list[tuple[int, int, int]]]:
    """Boustrophedon cells of ``space`` (bool [u, v]) swept along u: each cell a list of (u, lo, hi) slices.

    A cell goes on while the interval of slice u overlaps exactly one interval of slice u + 1 and that one
    overlaps only it; anywhere else (an obstacle begins or ends: Choset's critical points) cells end and begin.
    """
    cells: list[list[tuple[int, int, int]]] = []
    open_cells: dict[tuple[int, int], int] = {}  # interval of the previous slice -> its cell
    prev: list[tuple[int, int]] = []
    for u in range(space.shape[0]):
        runs = _runs(space[u])
        links = {r: [p for p in prev if p[0] <= r[1] and r[0] <= p[1]] for r in runs}
        back = {p: [r for r in runs if p[0] <= r[1] and r[0] <= p[1]] for p in prev}
        now: dict[tuple[int, int], int] = {}
        for r in runs:
            ps = links[r]
            if len(ps) == 1 and len(back[ps[0]]) == 1:
                k = open_cells[ps[0]]
            else:
                k = len(cells)
                cells.append([])
            cells[k].append((u, r[0], r[1]))
            now[r] = k
        open_cells, prev = now, runs
    return cells


class CoveragePlanner:
    """Plans complete coverage paths on a room's known map for a robot of ``radius`` with a brush of
    ``brush_radius`` (metres), and plans them again from anywhere, around places found blocked.

    ``target`` is the floor the plan promises to sweep: the brush around every place the body fits, connected to
    ``start`` (x, y): the reachable floor of :func:`robotsim.metrics.reachable_floor`, computed the same way.
    """

    def __init__(self, room, radius: float, brush_radius: float, start, motion: Motion,
                 pixels_per_cell: int = 20, margin: float = MARGIN_M, u_turns: bool = True):
        import cv2

        from robotsim.metrics import brush_kernel

        self.room, self.radius, self.brush_radius, self.motion = room, radius, brush_radius, motion
        self.u_turns = u_turns
        """Whether neighbouring lanes are joined by U-turns (:meth:`u_turn`) where one fits."""
        self._candidates: dict = {}  # what each loop or cell would sweep and its seconds (:meth:`_candidate`)
        self.res = res = room.cell_size / pixels_per_cell
        self.free = ~room.occupancy(res)
        padded = np.pad(self.free.astype(np.uint8), 1, constant_values=0)
        self.clearance = cv2.distanceTransform(padded, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1] * res - 0.5 * res
        self.kernel = brush_kernel(brush_radius, res)
        self.lane_px = max(1, int(math.floor((2 * brush_radius - LANE_OVERLAP_M) / res)))
        self.start_px = self.pixel(*start)
        self.margin = margin
        gy, gx = np.gradient(self.clearance)
        norm = np.maximum(np.hypot(gx, gy), 1e-9)
        self._out = (gx / norm, gy / norm)
        self.space_map = self._component(self.clearance >= radius - 1e-6)
        """Where the plan may put the robot's centre (bool raster): the map's free space at the margin."""
        self.target = self.sweep(self.space_map)
        """The floor the plan sweeps."""
        self.blocked = np.zeros_like(self.free)
        self._set_space(self.space_map)

    # ------------------------------------------------------------------ rasters

    def pixel(self, x: float, y: float) -> tuple[int, int]:
        n_y, n_x = self.free.shape
        return (min(n_y - 1, max(0, int(y / self.res))), min(n_x - 1, max(0, int(x / self.res))))

    def centre(self, iy: int, ix: int) -> tuple[float, float]:
        """The room-frame point of pixel (iy, ix), moved out to the margin where the pixel is nearer an obstacle."""
        x, y = (ix + 0.5) * self.res, (iy + 0.5) * self.res
        short = self.radius + self.margin - self.clearance[iy, ix]
        if short > 0:
            x, y = x + short * self._out[0][iy, ix], y + short * self._out[1][iy, ix]
        return (float(x), float(y))

    def _component(self, mask: np.ndarray, at=None) -> np.ndarray:
        import cv2

        iy, ix = self.start_px if at is None else at
        mask = mask.astype(np.uint8)
        if not mask[iy, ix]:
            near = self._nearest_true(mask.astype(bool), iy, ix)
            if near is None:
                return np.zeros(mask.shape, dtype=bool)
            iy, ix = near
        _, labels = cv2.connectedComponents(mask, connectivity=8)
        return labels == labels[iy, ix]

    @staticmethod
    def _nearest_true(mask: np.ndarray, iy: int, ix: int):
        pts = np.argwhere(mask)
        if len(pts) == 0:
            return None
        k = int(np.argmin((pts[:, 0] - iy) ** 2 + (pts[:, 1] - ix) ** 2))
        return int(pts[k, 0]), int(pts[k, 1])

    def sweep(self, centres: np.ndarray) -> np.ndarray:
        """The floor a brush sweeps from every True pixel of ``centres``."""
        import cv2

        return (cv2.dilate(centres.astype(np.uint8), self.kernel) > 0) & self.free

    def swept_by(self, points, into: np.ndarray | None = None) -> np.ndarray:
        """The centre pixels a path through ``points`` (metres) passes, drawn into ``into`` (a uint8 raster)."""
        import cv2

        out = np.zeros(self.free.shape, dtype=np.uint8) if into is None else into
        px = [(int((x / self.res)), int((y / self.res))) for x, y in points]
        if len(px) == 1:
            out[px[0][1], px[0][0]] = 1
        for a, b in zip(px, px[1:]):
            cv2.line(out, a, b, 1, 1, cv2.LINE_8)
        return out

    def gain(self, uncovered: np.ndarray) -> np.ndarray:
        """Per pixel: how many of the ``uncovered`` floor pixels a brush centred there would sweep."""
        import cv2

        return cv2.filter2D(uncovered.astype(np.float32), -1, self.kernel.astype(np.float32),
                            borderType=cv2.BORDER_CONSTANT)

    # ------------------------------------------------------------------ routes

    def _set_space(self, space: np.ndarray) -> None:
        """The robot's free space now (the map's less what was found blocked) and its route graph."""
        from scipy.sparse import coo_matrix

        self.space = space
        n_y, n_x = space.shape
        # Costlier near obstacles: transits keep off the walls the lanes run along.
        slack = np.clip((self.clearance - self.radius) / PREFERRED_CLEARANCE_M, 0.0, 1.0)
        cost = (1.0 + 2.0 * (1.0 - slack)).ravel()
        ys, xs = np.nonzero(space)
        rows, cols, weights = [], [], []
        for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
            ny, nx = ys + dy, xs + dx
            ok = (ny < n_y) & (nx >= 0) & (nx < n_x)
            ok[ok] = space[ny[ok], nx[ok]]
            a, b = ys[ok] * n_x + xs[ok], ny[ok] * n_x + nx[ok]
            rows.append(a)
            cols.append(b)
            weights.append(self.res * math.hypot(dx, dy) * 0.5 * (cost[a] + cost[b]))
        i, j, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)
        self.graph = coo_matrix((w, (i, j)), shape=(n_y * n_x, n_y * n_x)).tocsr()

    def block(self, x: float, y: float, radius: float) -> None:
        """Take the places within ``radius`` of (x, y) out of the free space (a bump: something the map lacks)."""
        cy, cx = (np.indices(self.free.shape) + 0.5) * self.res
        self.blocked |= np.hypot(cx - x, cy - y) <= radius
        self._set_space(self.space_map & ~self.blocked)

    def unblock(self) -> None:
        """Forget what was found blocked (people and pets move on)."""
        if self.blocked.any():
            self.blocked[:] = False
            self._set_space(self.space_map)

    def routes_from(self, x: float, y: float):
        """(distances, predecessors) over the free space from the free pixel nearest (x, y), and that pixel."""
        from scipy.sparse.csgraph import dijkstra

        iy, ix = self.pixel(x, y)
        if not self.space[iy, ix]:
            near = self._nearest_true(self.space, iy, ix)
            if near is None:
                return None
            iy, ix = near
        src = iy * self.free.shape[1] + ix
        dist, pred = dijkstra(self.graph, directed=False, indices=src, return_predecessors=True)
        return dist, pred, src

    def route_to(self, x: float, y: float, gx: float, gy: float) -> list[tuple[float, float]] | None:
        """The corners of the shortest clear route from (x, y) to (gx, gy) on the free space as it stands (the
        straight line when it keeps clear), None when there is none. Either end a little outside the free space (an
        estimate a few centimetres into the margin, a goal beside a place found blocked) is taken from the nearest
        free pixel the other end connects to, within SNAP_M."""
        a, b = self.pixel(x, y), self.pixel(gx, gy)
        if self.space[a] and self.space[b] and self._straight(a, b):
            return [(float(x), float(y)), (float(gx), float(gy))]
        routes = self.routes_from(x, y)
        if routes is None:
            return None
        dist, pred, src = routes
        n_x = self.free.shape[1]
        iy, ix = b
        dst = iy * n_x + ix
        if not math.isfinite(dist[dst]):
            k = int(math.ceil(SNAP_M / self.res))
            ys, xs = np.mgrid[max(0, iy - k):iy + k + 1, max(0, ix - k):ix + k + 1]
            ys, xs = ys.ravel(), xs.ravel()
            ok = (ys < self.free.shape[0]) & (xs < n_x)
            ys, xs = ys[ok], xs[ok]
            near = np.isfinite(dist[ys * n_x + xs]) & ((ys - iy) ** 2 + (xs - ix) ** 2 <= k * k)
            if not near.any():
                return None
            j = int(np.argmin(np.where(near, (ys - iy) ** 2 + (xs - ix) ** 2, np.iinfo(np.int64).max)))
            dst = int(ys[j] * n_x + xs[j])
        way = self.route(pred, src, dst)
        return way if way else None

    def route(self, pred, src: int, dst: int) -> list[tuple[float, float]]:
        """The shortest route's corners from ``src`` to ``dst`` (flat pixel indices), in metres."""
        n_x = self.free.shape[1]
        chain = [dst]
        while chain[-1] != src:
            p = int(pred[chain[-1]])
            if p < 0:
                return []
            chain.append(p)
        chain.reverse()
        cells = [divmod(c, n_x) for c in chain]  # (iy, ix)
        # String pulling: from each corner, on to the last pixel still in straight sight.
        keep, k = [0], 0
        while k < len(cells) - 1:
            j = k + 1
            while j + 1 < len(cells) and self._straight(cells[k], cells[j + 1]):
                j += 1
            keep.append(j)
            k = j
        return [self.centre(*cells[k]) for k in keep]

    def _straight(self, a, b, clear: bool = True) -> bool:
        """Whether the straight line between pixels a and b (iy, ix) stays in the free space, and (with ``clear``)
        away from its edge by TRANSIT_CLEARANCE_M wherever the ends are (a route cut close round a corner meets the
        corner when the estimate is a centimetre off)."""
        n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1]))) + 1
        ys = np.rint(np.linspace(a[0], b[0], n)).astype(int)
        xs = np.rint(np.linspace(a[1], b[1], n)).astype(int)
        if not self.space[ys, xs].all():
            return False
        if not clear:
            return True
        need = np.minimum(self.clearance[a], self.clearance[b])
        return bool((self.clearance[ys, xs] >= np.minimum(need, self.radius + TRANSIT_CLEARANCE_M) - 1e-9).all())

    # ------------------------------------------------------------------ the plan

    def lanes(self, axis: str, uncovered: np.ndarray,
              edge_lanes: bool = False) -> list[list[tuple[tuple[int, int], tuple[int, int]]]]:
        """Per boustrophedon cell (cells swept across ``axis``: "x" lanes run north-south), its lanes in sweep
        order, each ((iy, ix), (iy, ix)) from end to end, trimmed to the part that sweeps ``uncovered`` floor;
        lanes that would sweep little of it are left out."""
        space = self.space.T if axis == "x" else self.space
        full_gain = self.gain(np.ones_like(self.free))
        gain = self.gain(uncovered)
        out = []
        for cell in decompose(space):
            us = [u for u, _, _ in cell]
            band_lo = max(lo for _, lo, _ in cell)
            band_hi = min(hi for _, _, hi in cell)
            spans = {u: (lo, hi) for u, lo, hi in cell}
            narrow = not edge_lanes
            along = [(u, spans[u][0], spans[u][1]) for u in _evenly(us[0], us[-1], self.lane_px, narrow)]
            cross = []
            if band_lo <= band_hi:
                cross = [(v, us[0], us[-1]) for v in _evenly(band_lo, band_hi, self.lane_px, narrow)]
            # Each cell along whichever axis sweeps it sooner, counting what a lane set misses at what patches cost:
            # a corridor swept across its length would turn every lane's width.
            options = [[((u, lo), (u, hi)) for u, lo, hi in along]]
            if cross:
                options.append([((u0, v), (u1, v)) for v, u0, u1 in cross])
            cell_space = np.zeros(space.shape, dtype=bool)
            for u, lo, hi in cell:
                cell_space[u, lo:hi + 1] = True
            cell_floor = self.sweep(cell_space.T if axis == "x" else cell_space) & uncovered
            lanes = min(options, key=lambda opt: self._lane_set_cost(opt, axis, cell_floor))
            cell_lanes = []
            for a_uv, b_uv in lanes:
                pts = _pixels_between(a_uv, b_uv)
                pix = [(v, u) if axis == "x" else (u, v) for u, v in pts]  # (iy, ix)
                g = np.array([gain[p] for p in pix])
                full = np.array([full_gain[p] for p in pix])
                if g.sum() < LANE_MIN_GAIN * full.sum() or g.max() < MIN_GAIN_PX:
                    continue
                hit = np.flatnonzero(g >= MIN_GAIN_PX)
                a, b = pix[hit[0]], pix[hit[-1]]
                a, b = self._trim(a, b), self._trim(b, a)
                cell_lanes.append((a, b))
            if cell_lanes:
                out.append(cell_lanes)
        return out

    def _lane_set_cost(self, lanes, axis: str, floor: np.ndarray) -> float:
        """Estimated seconds to drive ``lanes`` ((u, v) ends) and to patch what they leave of ``floor``."""
        centres = np.zeros(self.free.shape, dtype=np.uint8)
        t = 0.0
        for a, b in lanes:
            pa, pb = ((a[1], a[0]), (b[1], b[0])) if axis == "x" else (a, b)
            self.swept_by([self.centre(*pa), self.centre(*pb)], centres)
            t += self.lane_time(max(abs(b[0] - a[0]), abs(b[1] - a[1])))
        missed = int((floor & ~self.sweep(centres)).sum())
        return t + missed * self.patch_s_per_px

    @property
    def patch_s_per_px(self) -> float:
        """What a patch costs per pixel it sweeps: a stop, a turn and a short drive for a third of a brush disc."""
        m = self.motion
        return (2 * m.stop_s + 0.5 * math.pi / m.turn_rate + 0.3 / m.speed) / (self.kernel.sum() / 3)

    def _trim(self, end, other):
        """``end`` moved END_MARGIN_PX towards ``other`` when it faces an obstacle (the next pixel on is not free)."""
        d = np.sign(np.subtract(end, other))
        beyond = (end[0] + d[0], end[1] + d[1])
        inside = 0 <= beyond[0] < self.free.shape[0] and 0 <= beyond[1] < self.free.shape[1]
        length = max(abs(end[0] - other[0]), abs(end[1] - other[1]))
        if (not inside or not self.space[beyond]) and length > 2 * END_MARGIN_PX:
            return (int(end[0] - d[0] * END_MARGIN_PX), int(end[1] - d[1] * END_MARGIN_PX))
        return end

    def lane_time(self, length_px: float) -> float:
        """Estimated seconds for a lane of ``length_px`` pixels and the two quarter turns that join it to the next."""
        m = self.motion
        return length_px * self.res / m.speed + math.pi / m.turn_rate + 2 * m.stop_s

    def leg_time(self, leg: Leg, heading: float | None) -> float:
        """Estimated seconds to drive ``leg`` from ``heading`` (turns on the spot at each corner)."""
        return sum(stop + drive for _, _, stop, drive in self._timed_segments(leg, heading))

    def _timed_segments(self, leg: Leg, heading: float | None):
        """``leg``'s segments from ``heading`` as (start, end, seconds stopped and turning before it, seconds
        driving it): the time model of :meth:`leg_time`."""
        m = self.motion
        h = heading
        for (x0, y0), (x1, y1) in zip(leg.points, leg.points[1:]):
            d = math.hypot(x1 - x0, y1 - y0)
            if d < 1e-9:
                continue
            th = math.atan2(y1 - y0, x1 - x0)
            turn = abs(math.remainder(th - h, 2 * math.pi)) if h is not None else math.pi
            yield (x0, y0), (x1, y1), (turn / m.turn_rate + m.stop_s if turn > STRAIGHT_ON else 0.0), d / m.speed
            h = th

    def estimated_curve(self, legs: list[Leg], floor: np.ndarray | None = None,
                        step_m: float = CURVE_STEP_M) -> tuple[np.ndarray, np.ndarray]:
        """The plan's own coverage curve: at the estimated time (s, :meth:`leg_time`'s model) after every
        ``step_m`` of ``legs`` driven, the fraction of the ``floor`` (default: the plan's target) its brush has swept
        (rasterised as :meth:`covered_by` counts it). What the order of a plan is judged by before any physics."""
        import cv2

        k = self.kernel.shape[0] // 2
        n_y, n_x = self.free.shape
        target = self.target if floor is None else floor
        covered = np.zeros((n_y, n_x), dtype=bool)
        n, done, t, h = max(1, int(target.sum())), 0, 0.0, None
        times, fractions = [0.0], [0.0]
        for leg in legs:
            for (x0, y0), (x1, y1), stop, drive in self._timed_segments(leg, h):
                t += stop
                pieces = max(1, int(math.ceil(math.hypot(x1 - x0, y1 - y0) / step_m)))
                for i in range(pieces):
                    a = (x0 + (x1 - x0) * i / pieces, y0 + (y1 - y0) * i / pieces)
                    b = (x0 + (x1 - x0) * (i + 1) / pieces, y0 + (y1 - y0) * (i + 1) / pieces)
                    (ax, ay), (bx, by) = ((int(x / self.res), int(y / self.res)) for x, y in (a, b))
                    lo_x, lo_y = max(0, min(ax, bx) - k), max(0, min(ay, by) - k)
                    hi_x, hi_y = min(n_x, max(ax, bx) + k + 1), min(n_y, max(ay, by) + k + 1)
                    line = np.zeros((hi_y - lo_y, hi_x - lo_x), dtype=np.uint8)
                    cv2.line(line, (ax - lo_x, ay - lo_y), (bx - lo_x, by - lo_y), 1, 1, cv2.LINE_8)
                    window = (slice(lo_y, hi_y), slice(lo_x, hi_x))
                    new = (cv2.dilate(line, self.kernel) > 0) & target[window] & ~covered[window]
                    covered[window] |= new
                    done += int(new.sum())
                    t += drive / pieces
                    times.append(t)
                    fractions.append(done / n)
                h = math.atan2(y1 - y0, x1 - x0)
        return np.asarray(times), np.asarray(fractions)

    def estimated_time_to(self, legs: list[Leg], level: float, floor: np.ndarray | None = None) -> float:
        """When the plan's own coverage curve (:meth:`estimated_curve`) of ``floor`` first reaches ``level``
        (inf: never)."""
        times, fractions = self.estimated_curve(legs, floor)
        hit = np.flatnonzero(fractions >= level - 1e-12)
        return float(times[hit[0]]) if len(hit) else math.inf

    def plan(self, x: float, y: float, covered: np.ndarray | None = None, axis: str | None = None,
             target: np.ndarray | None = None, min_gain: int = MIN_GAIN_PX, edge_lanes: bool = False,
             order: str | None = None) -> list[Leg]:
        """A coverage path from (x, y) over the ``target`` floor (default: the plan's) not yet ``covered``: the edge
        loops (:meth:`edge_loops`) and the boustrophedon cells' lanes over what they leave, visited in ``order``,
        then the patches (:meth:`patches`).

        ``order``: "nearest" (the nearest loop or cell next, by the shortest clear route), "rate" (the nearest first,
        then the one that sweeps the most fresh floor per second of getting there and driving it, until RATE_UNTIL of
        the floor is planned; nearest first after), "pieces" and "pieces_on" (the same as "rate" over the edge pass cut
        into pieces, :meth:`loop_pieces`; "pieces_on" keeping on along the edge pass unless another piece or cell
        sweeps ON_FACTOR times as fast) or None: of the first two, on both axes, the plan whose own coverage curve
        (:meth:`estimated_curve`) reaches ORDER_LEVEL of the floor soonest, the shortest of those within ORDER_SLACK
        of that; with PIECES, or so of the piece orders, where one of them reaches ORDER_LEVEL PIECES_MARGIN sooner
        than that (for a plan with nothing ``covered`` yet: a later plan over what is left, strips and corners, is
        visited loop by loop).
        ``axis``: "x" (lanes north-south), "y" (lanes east-west) or None (both tried)."""
        target = self.target if target is None else target
        covered = np.zeros_like(self.free) if covered is None else covered
        loops = self.edge_loops(target & ~covered, min_gain)
        axes = (axis,) if axis else ("x", "y")
        if order is not None:
            plans = [self._plan(x, y, covered, a, target, min_gain, edge_lanes,
                                self.loop_pieces(loops) if order in PIECE_ORDERS else loops, order) for a in axes]
            return plans[0] if len(plans) == 1 else self._soonest(plans, target & ~covered)[0]
        by_loops, t_loops = self._soonest([self._plan(x, y, covered, a, target, min_gain, edge_lanes, loops, o)
                                           for a in axes for o in ORDERS if o not in PIECE_ORDERS], target & ~covered)
        if not PIECES or covered.any():
            return by_loops
        by_pieces, t_pieces = self._soonest([self._plan(x, y, covered, a, target, min_gain, edge_lanes,
                                                        self.loop_pieces(loops), o)
                                             for a in axes for o in PIECE_ORDERS], target & ~covered)
        return by_pieces if t_pieces <= (1 - PIECES_MARGIN) * t_loops else by_loops

    def _soonest(self, plans: list[list[Leg]], floor: np.ndarray) -> tuple[list[Leg], float]:
        """Of ``plans``, the shortest of those whose own coverage curve of ``floor`` reaches ORDER_LEVEL within
        ORDER_SLACK of the soonest, and that soonest time."""
        level = [self.estimated_time_to(legs, ORDER_LEVEL, floor) for legs in plans]
        best = min(level)
        return min((legs for legs, t in zip(plans, level) if t <= best * (1 + ORDER_SLACK)), key=self.duration), best

    def _plan(self, x, y, covered, axis, target, min_gain, edge_lanes, loops, visit) -> list[Leg]:
        centres = np.zeros(self.free.shape, dtype=np.uint8)
        for loop in loops:
            self._draw_pixels(loop, centres)
        lane_floor = target & ~(covered | self.sweep(centres))
        cells: list = [("lanes", cell) for cell in self.lanes(axis, lane_floor, edge_lanes)]
        cells += [("loop", loop) for loop in loops]
        centres[:] = 0
        legs: list[Leg] = []
        pos = (x, y)
        full_gain = self.gain(np.ones_like(self.free))
        n_x = self.free.shape[1]
        m = self.motion
        to_do = int((target & ~covered).sum())
        on = ON_FACTOR if visit == "pieces_on" else None
        while cells:
            routes = self.routes_from(*pos)
            if routes is None:
                break
            dist, pred, src = routes
            fresh = target & ~(covered | self.sweep(centres)) if visit != "nearest" and legs else None
            if fresh is not None and fresh.sum() <= (1 - RATE_UNTIL) * to_do:
                fresh = None  # the rest nearest first: a few short pieces left far apart cost more than they sweep
            best = None
            for k, (kind, cell) in enumerate(cells):
                rate = None
                if fresh is not None:
                    sw, dur = self._candidate(kind, cell)
                    rate = (float((sw & fresh).sum()), dur)
                if kind == "loop":
                    d = dist[cell[:, 0] * n_x + cell[:, 1]]
                    i = int(np.argmin(d))
                    cost = _visit_cost(d[i], rate, m, on)
                    if math.isfinite(d[i]) and (best is None or cost < best[0]):
                        best = (cost, k, i, None)
                    continue
                for order in (cell, [(b, a) for a, b in cell][::-1]):
                    for flip in (False, True):
                        first = order[0][1] if flip else order[0][0]
                        d = dist[first[0] * n_x + first[1]]
                        cost = _visit_cost(d, rate, m, on)
                        if math.isfinite(d) and (best is None or cost < best[0]):
                            best = (cost, k, order, flip)
            if best is None or not math.isfinite(best[0]):
                break
            _, k, order, flip = best
            kind, cell = cells.pop(k)
            if kind == "loop":
                new = self._loop_legs(cell, order, pred, src)
                pos = new[-1].points[-1]
                if visit in PIECE_ORDERS and legs and legs[-1].kind == "loop" and \
                        math.dist(legs[-1].points[-1], new[-1].points[0]) < JOIN_M:
                    # The next piece of the edge pass where the last ended: one leg, driven on without a stop.
                    new = [Leg(legs.pop().points + new[-1].points[1:], "loop")]
            else:
                cell_legs = [(b, a) if (i % 2 == 1) != flip else (a, b) for i, (a, b) in enumerate(order)]
                first = cell_legs[0][0]
                way = self.route(pred, src, first[0] * n_x + first[1])
                new = [Leg(tuple(way), "transit")] if len(way) > 1 else []
                new += self._cell_legs(cell_legs, lane_floor)
                pos = new[-1].points[-1]
            for leg in new:
                self.swept_by(leg.points, centres)
            legs += new
            gain = self.gain(target & ~(covered | self.sweep(centres)))
            cells = [(kind, kept) for kind, kept in
                     ((kd, c if kd == "loop" else [ln for ln in c if self._useful(ln, gain, full_gain)])
                      for kd, c in cells) if len(kept)]
        legs += self.patches(pos, target & ~(covered | self.sweep(centres)), centres, min_gain)
        return legs

    def edge_loops(self, uncovered: np.ndarray, min_gain: int = MIN_GAIN_PX) -> list[np.ndarray]:
        """The edge pass, as a vacuum drives it: the boundary of the free space (every wall and obstacle followed
        with the body at the margin), as (iy, ix) pixel runs, each a closed loop (its last pixel beside its first)
        or, where parts of it would sweep no ``uncovered`` floor, the runs that would. Only the edge can sweep
        the reachable floor's outermost strip, which lanes ending at a wall reach only at their ends."""
        import cv2

        gain = self.gain(uncovered)
        out = []
        contours, _ = cv2.findContours(self.space.astype(np.uint8), cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
        for c in contours:
            pix = c[:, 0, ::-1].astype(np.int64)  # (iy, ix)
            if len(pix) < MIN_LOOP_PX:
                continue
            useful = gain[pix[:, 0], pix[:, 1]] >= min_gain
            if useful.all():
                out.append(np.concatenate([pix, pix[:1]]))
                continue
            for a, b in _circular_runs(useful):
                idx = np.arange(a, b + 1) % len(pix)
                if len(idx) >= MIN_LOOP_PX:
                    out.append(pix[idx])
        return out

    def loop_pieces(self, loops: list[np.ndarray]) -> list[np.ndarray]:
        """``loops`` (:meth:`edge_loops`) cut at the corners the robot stops and turns on the spot at anyway (corners of
        the loop as driven, :meth:`rounded`, turning more than STRAIGHT_ON; of two within CUT_GAP_PX, as the raster
        draws a right angle or a corridor's dead end, the first): pieces of the edge pass, each along one side of a
        corridor or an obstacle, that the piece orders (PIECE_ORDERS) may visit apart (a corridor's second side sweeps
        the 6 cm its first left, so it can wait while the floor elsewhere is swept). Neighbouring pieces share their
        corner pixel, so driven one after the other they are one leg again (:meth:`_plan`)."""
        out = []
        for pix in loops:
            closed = len(pix) > 2 and abs(pix[0] - pix[-1]).max() == 0
            idx = self._simplify(pix)
            if closed and idx[-1] != len(pix) - 1:  # approxPolyDP drops a closed run's last point
                idx.append(len(pix) - 1)
            pts = [self.centre(int(iy), int(ix)) for iy, ix in pix[idx]]
            driven = list(self.rounded(pts)) if len(pts) > 2 else pts
            if closed:
                driven = driven[:-1]  # round the ring: its last corner is its first
            at = {q: k for k, q in enumerate(driven)}
            cuts: list[int] = []
            for k in range(0 if closed else 1, len(idx) - 1):
                j = at.get(pts[k])
                if j is None:  # rounded into an arc: driven through
                    continue
                p0, p1, p2 = driven[j - 1], driven[j], driven[(j + 1) % len(driven)]
                turn = math.remainder(math.atan2(p2[1] - p1[1], p2[0] - p1[0])
                                      - math.atan2(p1[1] - p0[1], p1[0] - p0[0]), 2 * math.pi)
                if abs(turn) > STRAIGHT_ON and (not cuts or idx[k] - cuts[-1] > CUT_GAP_PX):
                    cuts.append(idx[k])
            if closed:
                ring = pix[:-1]
                if cuts and cuts[0] + len(ring) - cuts[-1] <= CUT_GAP_PX:
                    cuts.pop()  # the ring's first corner and its last are one
                if not cuts:
                    out.append(pix)
                    continue
                out += [ring[np.arange(a, b + 1) % len(ring)] for a, b in zip(cuts, cuts[1:] + [cuts[0] + len(ring)])]
            else:
                bounds = [0] + cuts + [len(pix) - 1]
                out += [pix[a:b + 1] for a, b in zip(bounds, bounds[1:]) if b > a]
        return out

    def _simplify(self, seq: np.ndarray) -> list[int]:
        """The indices of the pixels of ``seq`` (a run of (iy, ix)) a polyline through them needs to stay within
        LOOP_SIMPLIFY_PX of them (Douglas-Peucker, OpenCV's) and, between them, on the free space."""
        import cv2

        pts = seq[:, ::-1].astype(np.float32).reshape(-1, 1, 2)
        kept = cv2.approxPolyDP(pts, LOOP_SIMPLIFY_PX, False)[:, 0, ::-1]
        # approxPolyDP returns points, not indices: find them along the run, in order.
        idx, k = [], 0
        for iy, ix in kept.astype(np.int64):
            while k < len(seq) and not (seq[k, 0] == iy and seq[k, 1] == ix):
                k += 1
            idx.append(min(k, len(seq) - 1))
        out = [idx[0]]
        for a, b in zip(idx, idx[1:]):
            out += self._split(seq, a, b)
        return out

    def _split(self, seq: np.ndarray, a: int, b: int) -> list[int]:
        """Indices after ``a`` up to ``b`` so that every chord between them stays on the free space."""
        if b - a <= 1 or self._straight(tuple(seq[a]), tuple(seq[b]), clear=False):
            return [b]
        m = (a + b) // 2
        return self._split(seq, a, m) + self._split(seq, m, b)

    def _draw_pixels(self, pix: np.ndarray, into: np.ndarray) -> None:
        into[pix[:, 0], pix[:, 1]] = 1

    def _candidate(self, kind: str, cell):
        """What a loop or a cell's lanes would sweep (the brush along them) and their estimated seconds."""
        key = (kind, cell.tobytes() if kind == "loop" else tuple(cell))
        if key not in self._candidates:
            centres = np.zeros(self.free.shape, dtype=np.uint8)
            if kind == "loop":
                self._draw_pixels(cell, centres)
                seq = cell
                pts = tuple(self.centre(int(iy), int(ix)) for iy, ix in seq[self._simplify(seq)])
                dur = self.leg_time(Leg(self.rounded(pts) if len(pts) > 1 else pts * 2, "loop"), None)
            else:
                dur = 0.0
                for a, b in cell:
                    self.swept_by([self.centre(*a), self.centre(*b)], centres)
                    dur += self.lane_time(max(abs(b[0] - a[0]), abs(b[1] - a[1])))
            self._candidates[key] = (self.sweep(centres), dur)
        return self._candidates[key]

    def _loop_legs(self, pix: np.ndarray, i: int, pred, src: int) -> list[Leg]:
        """The route to pixel ``i`` of a loop (or a run of one, then entered at its nearer end) and the loop from
        there, simplified to the corners that keep it within LOOP_SIMPLIFY_PX of its pixels."""
        closed = len(pix) > 2 and abs(pix[0] - pix[-1]).max() == 0
        if closed:
            ring = pix[:-1]
            seq = np.concatenate([ring[i:], ring[:i], ring[i:i + 1]])
        else:
            seq = pix if i <= len(pix) // 2 else pix[::-1]
        n_x = self.free.shape[1]
        way = self.route(pred, src, int(seq[0, 0] * n_x + seq[0, 1]))
        legs = [Leg(tuple(way), "transit")] if len(way) > 1 else []
        points = tuple(self.centre(int(iy), int(ix)) for iy, ix in seq[self._simplify(seq)])
        legs.append(Leg(self.rounded(points) if len(points) > 1 else points * 2, "loop"))
        return legs

    def rounded(self, points) -> tuple[tuple[float, float], ...]:
        """``points`` with each bend of two corners turning the same way (each by more than STRAIGHT_ON, at most
        ROUND_MAX) within ROUND_PAIR_M of each other replaced by the circular arc tangent to the straight runs either
        side, where that arc keeps to the free space. Such a pair is how the raster draws the boundary's arc round an
        obstacle's corner (a short chord between two corners); the arc lies between that chord and the point where
        the straight runs would meet, away from the obstacle. A differential-drive robot drives an arc at speed,
        where it stops and turns on the spot at each corner."""
        p = [tuple(map(float, q)) for q in points]
        out = [p[0]]
        i = 1
        while i < len(p) - 1:
            arc = self._arc(*p[i - 1:i + 3]) if i + 2 < len(p) else None
            if arc is None:
                out.append(p[i])
                i += 1
            else:
                out += arc
                i += 2
        out.append(p[-1])
        return tuple(out)

    def _arc(self, p0, a, b, p1):
        """The arc replacing the corners a and b between p0 and p1 (:meth:`rounded`), or None where none fits."""
        h0 = math.atan2(a[1] - p0[1], a[0] - p0[0])
        hm = math.atan2(b[1] - a[1], b[0] - a[0])
        h1 = math.atan2(p1[1] - b[1], p1[0] - b[0])
        t1, t2 = math.remainder(hm - h0, 2 * math.pi), math.remainder(h1 - hm, 2 * math.pi)
        if t1 * t2 <= 0 or math.hypot(b[0] - a[0], b[1] - a[1]) > ROUND_PAIR_M or not all(
                STRAIGHT_ON < abs(t) <= ROUND_MAX for t in (t1, t2)):
            return None
        theta = t1 + t2
        # Where the straight runs meet; the arc touches them as far back from there as the nearer of a and b.
        d0, d1 = (math.cos(h0), math.sin(h0)), (math.cos(h1), math.sin(h1))
        s = ((b[0] - a[0]) * d1[1] - (b[1] - a[1]) * d1[0]) / (d0[0] * d1[1] - d0[1] * d1[0])
        x = (a[0] + s * d0[0], a[1] + s * d0[1])
        back = min(math.hypot(x[0] - a[0], x[1] - a[1]), math.hypot(x[0] - b[0], x[1] - b[1]))
        if back > min(math.hypot(x[0] - p0[0], x[1] - p0[1]), math.hypot(p1[0] - x[0], p1[1] - x[1])):
            return None
        rho = back / math.tan(abs(theta) / 2)
        t0 = (x[0] - back * d0[0], x[1] - back * d0[1])
        side = math.copysign(1.0, theta)
        c = (t0[0] - side * rho * d0[1], t0[1] + side * rho * d0[0])
        start = math.atan2(t0[1] - c[1], t0[0] - c[0])
        n = max(2, int(math.ceil(abs(theta) / ARC_STEP)))
        arc = [(c[0] + rho * math.cos(start + theta * k / n), c[1] + rho * math.sin(start + theta * k / n))
               for k in range(n + 1)]
        if not all(self.space[self.pixel(*q)] for q in arc):
            return None
        return arc

    def _cell_legs(self, lanes, floor: np.ndarray) -> list[Leg]:
        """The legs driving a cell's ``lanes`` (((iy, ix), (iy, ix)) ends, in the order and direction driven) over
        ``floor`` (what the lanes are to sweep): neighbouring lanes joined by a U-turn (:meth:`u_turn`) where one
        fits, one "lane" leg through them, driven without stopping; elsewhere a transit (:meth:`_hop`) between."""
        pts = [[self.centre(*a), self.centre(*b)] for a, b in lanes]
        joined = []
        for i in range(len(lanes) - 1 if self.u_turns else 0):
            others = np.zeros(self.free.shape, dtype=np.uint8)
            for k, (a, b) in enumerate(pts):
                if k not in (i, i + 1):
                    self.swept_by([a, b], others)
            turn = self.u_turn(pts[i][0], pts[i][-1], pts[i + 1][0], pts[i + 1][-1], floor & ~self.sweep(others))
            joined.append(turn)
            if turn is not None:
                pts[i][-1], pts[i + 1][0] = turn[0], turn[-1]
        joined += [None] * (len(lanes) - 1 - len(joined))
        legs: list[Leg] = []
        run: list = list(pts[0])
        for i, turn in enumerate(joined):
            if turn is not None:
                run += list(turn[1:-1]) + list(pts[i + 1])
                continue
            legs.append(Leg(tuple(run), "lane"))
            legs.append(self._hop(lanes[i][1], lanes[i + 1][0]))
            run = list(pts[i + 1])
        legs.append(Leg(tuple(run), "lane"))
        return legs

    def u_turn(self, a0, a, b, b1, floor: np.ndarray):
        """The U-turn from a lane (``a0`` to ``a``, metres) into the next (``b`` to ``b1``, the other way): both
        lanes cut back by half their spacing and a half circle between, its apex level with the nearer of the two
        ends, so a differential-drive robot drives from one lane into the next at speed where it would stop, turn on
        the spot, hop across and turn again. Its points from the first lane's new end to the next lane's new start;
        None where it would leave the free space (or come nearer its edge than the lanes' ends and
        TRANSIT_CLEARANCE_M beyond the margin both do), leave more than UTURN_MISS_PX of the ``floor`` the cut-off
        ends would sweep, or cut a lane down to nothing."""
        a0, a, b, b1 = (np.asarray(q, dtype=float) for q in (a0, a, b, b1))
        d = a - a0
        length_a, length_b = float(np.hypot(*d)), float(np.hypot(*(b1 - b)))
        if length_a < 1e-6 or length_b < 1e-6:
            return None
        d /= length_a
        n = np.array([-d[1], d[0]])
        side = float((b - a) @ n)
        radius = 0.5 * abs(side)
        if radius < 0.25 * self.lane_px * self.res or abs(side) > UTURN_MAX_LANES * self.lane_px * self.res:
            return None
        apex = min(float(a @ d), float(b @ d))
        cut_a, cut_b = float(a @ d) - (apex - radius), float(b @ d) - (apex - radius)
        if cut_a >= length_a - NEAR_CUT_M or cut_b >= length_b - NEAR_CUT_M:
            return None
        a_new, b_new = a - cut_a * d, b - cut_b * d
        centre = 0.5 * (a_new + b_new)
        sign = math.copysign(1.0, side)
        k = max(2, int(math.ceil(math.pi / ARC_STEP)))
        # From a_new round through centre + radius d to b_new: the angle from -sign n to +sign n through d.
        arc = [centre + radius * (-sign * math.cos(math.pi * j / k) * n + math.sin(math.pi * j / k) * d)
               for j in range(1, k)]
        points = [tuple(map(float, q)) for q in (a_new, *arc, b_new)]
        need = min(self.clearance[self.pixel(*a)], self.clearance[self.pixel(*b)], self.radius + TRANSIT_CLEARANCE_M)
        for p, q in zip(points, points[1:]):
            for f in np.linspace(0.0, 1.0, 4):
                iy, ix = self.pixel(p[0] + f * (q[0] - p[0]), p[1] + f * (q[1] - p[1]))
                if not self.space[iy, ix] or self.clearance[iy, ix] < need - 1e-9:
                    return None
        gone = self.sweep(self.swept_by([tuple(a_new), tuple(a)]) | self.swept_by([tuple(b), tuple(b_new)]))
        kept = self.sweep(self.swept_by(points))
        if int((floor & gone & ~kept).sum()) > UTURN_MISS_PX:
            return None
        return points

    def _hop(self, a, b) -> Leg:
        """The transit from one lane's end ``a`` to the next lane's start ``b`` (pixels): straight if the free space
        allows, else routed (the chord between two ends of a cell's curved side may cut through its obstacle)."""
        if self._straight(a, b):
            return Leg((self.centre(*a), self.centre(*b)), "transit")
        routes = self.routes_from(*self.centre(*a))
        way = self.route(routes[1], routes[2], b[0] * self.free.shape[1] + b[1]) if routes is not None else []
        return Leg(tuple(way) if len(way) > 1 else (self.centre(*a), self.centre(*b)), "transit")

    def _useful(self, lane, gain, full_gain) -> bool:
        """Whether ``lane`` ((iy, ix) ends) would still sweep enough fresh floor (``gain``) to be driven."""
        pix = _pixels_between(*lane)
        g = sum(gain[p] for p in pix)
        return g >= LANE_MIN_GAIN * sum(full_gain[p] for p in pix) and g >= MIN_GAIN_PX

    def patches(self, pos, uncovered: np.ndarray, centres: np.ndarray, min_gain: int = MIN_GAIN_PX) -> list[Leg]:
        """Legs to the places whose brush sweeps ``uncovered`` floor (at least ``min_gain`` pixels), the most per
        second of getting there first, until none is left (or none can be reached); ``centres`` gets the pixels
        they pass."""
        legs = []
        uncovered = uncovered & self.sweep(self.space)  # what the free space can still reach
        while uncovered.any():
            routes = self.routes_from(*pos)
            if routes is None:
                break
            dist, pred, src = routes
            g = self.gain(uncovered).ravel()
            worth = (g >= min_gain) & np.isfinite(dist) & self.space.ravel()
            if not worth.any():
                break
            # The place that sweeps the most per second of getting there (a stop and a turn included).
            m = self.motion
            rate = np.where(worth, g / (dist / m.speed + 2 * m.stop_s + 0.5 * math.pi / m.turn_rate), -1.0)
            pick = int(np.argmax(rate))
            way = self.route(pred, src, pick)
            if not way:
                break
            legs.append(Leg(tuple(way) if len(way) > 1 else (pos, way[0]), "patch"))
            self.swept_by(legs[-1].points, centres)
            uncovered &= ~self.sweep(centres)
            pos = way[-1]
        return legs

    def duration(self, legs: list[Leg]) -> float:
        """Estimated seconds to drive ``legs``."""
        t, h = 0.0, None
        for leg in legs:
            t += self.leg_time(leg, h)
            p = leg.points
            if len(p) > 1:
                h = math.atan2(p[-1][1] - p[-2][1], p[-1][0] - p[-2][0])
        return t

    def covered_by(self, legs: list[Leg]) -> np.ndarray:
        """The floor the brush sweeps along ``legs`` (rasterised as the plan counts it)."""
        centres = np.zeros(self.free.shape, dtype=np.uint8)
        for leg in legs:
            self.swept_by(leg.points, centres)
        return self.sweep(centres)


def _visit_cost(d: float, rate, motion: Motion, on: float | None = None) -> float:
    """What the next loop or cell is chosen by, least first: the route's length ``d`` (nearest first), or with
    ``rate`` (its fresh floor in pixels, its own seconds) the fresh floor per second of getting there and driving
    it, negated. With ``on`` (the "pieces_on" order), one that begins where the robot is (``d`` within JOIN_M) costs
    no stop and counts ``on`` times."""
    if rate is None:
        return d
    gain, seconds = rate
    if on is not None and d <= JOIN_M:
        return -on * gain / (d / motion.speed + seconds)
    return -gain / (d / motion.speed + motion.stop_s + seconds)


def _evenly(lo: int, hi: int, step: int, narrow: bool = True) -> list[int]:
    """Integers from ``lo`` to ``hi`` (both included) no more than ``step`` apart, spread evenly (with ``narrow``,
    the middle alone when they are less than NARROW_PX apart)."""
    if hi <= lo:
        return [lo]
    if narrow and hi - lo < NARROW_PX:
        return [(lo + hi) // 2]
    n = int(math.ceil((hi - lo) / step))
    return sorted({int(round(lo + (hi - lo) * k / n)) for k in range(n + 1)})


def _pixels_between(a, b) -> list[tuple[int, int]]:
    n = max(abs(b[0] - a[0]), abs(b[1] - a[1])) + 1
    return [(int(round(a[0] + (b[0] - a[0]) * k / max(1, n - 1))), int(round(a[1] + (b[1] - a[1]) * k / max(1, n - 1))))
            for k in range(n)]



def _circular_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """The [a, b] index runs of True round a circular bool array (b may pass the end: indices are taken mod n)."""
    if not mask.any():
        return []
    k = int(np.argmin(mask))  # a False: runs start after it
    rolled = np.roll(mask, -k - 1)
    return [(int(a + k + 1), int(b + k + 1)) for a, b in _runs(rolled)]
