"""Where a planner run's simulated time goes: ``python tools/planner_time.py ROOM SEED [SECONDS] [--pace P] [--json]``.

Runs ``discretizer.planner.run_planner(ROOM, SECONDS, SEED, noise="realistic", pace=P)`` (ROOM a map file, or a
shipped room's name; 480 s and the default pace by default) with a recording copy of its follower (a subclass of
``PlannedCoverage`` that only watches: every wheel command and every leg's start and end are noted, nothing it does is
changed, so the run is the command's own, bit for bit) and prints, up to the run's 90 % of the reachable floor and
over the whole run:

- each control period by what the robot was doing: turning on the spot (wheels opposite), backing off (reverse),
  standing for the localiser (``resting``), standing watching something seen (``watching``), standing otherwise,
  and driving: at 0.88 of the motors' top wheel speed or more, or slower, and then why (``_why_slow``: a stop
  within RAMP_M along the path, braking into it or accelerating out; a bend, the path's curvature above 0.5 /m;
  neither, the steering's pull back onto the path); for each the seconds, the reachable floor swept first in them
  and the mean true speed over ground;
- the turns on the spot: how many, their mean angle and seconds;
- each kind of leg (loop, lane, transit, patch), of those begun by then: the plan's estimated seconds
  (``CoveragePlanner.leg_time`` from the heading the robot had when the leg began; a leg the bumper stopped counts
  its whole estimate, the rest of it, driven next, none) against the seconds it took, and the floor it swept first;
- while driving a loop (the edge pass), the estimate's and the truth's signed distance from the loop's path (left
  of it positive), in cm.

The truth (the true pose and the floor swept) is read for these figures only, after each control period, as the
coverage record reads it; the robot drives on its estimate as always.
"""

from __future__ import annotations

import json
import math
import sys


def _categories() -> tuple[str, ...]:
    return ("spin", "reverse", "resting", "watching", "standing", "drive >=0.88 max", "drive slow: ramp",
            "drive slow: bend", "drive slow: other")


def _offset(motion, x: float, y: float) -> float:
    """The signed distance of (x, y) from the motion's path (left of it positive)."""
    import numpy as np

    a, d = motion.pts[:-1], np.diff(motion.pts, axis=0)
    L2 = np.maximum((d * d).sum(1), 1e-12)
    t = np.clip(((x - a[:, 0]) * d[:, 0] + (y - a[:, 1]) * d[:, 1]) / L2, 0.0, 1.0)
    dist = np.hypot(x - a[:, 0] - t * d[:, 0], y - a[:, 1] - t * d[:, 1])
    k = int(np.argmin(dist))
    return float(math.copysign(dist[k], d[k, 0] * (y - a[k, 1]) - d[k, 1] * (x - a[k, 0])))


def _why_slow(motion, x: float, y: float) -> str:
    """Why a FollowPath drives below the motors' top speed here: a stop within RAMP_M along the path (braking into
    it, or accelerating out of it), a bend (the path's curvature), or neither (steering back onto the path)."""
    import numpy as np

    pts, s_arc = motion.pts, motion.s
    a, d = pts[:-1], np.diff(pts, axis=0)
    L2 = np.maximum((d * d).sum(1), 1e-12)
    t = np.clip(((x - a[:, 0]) * d[:, 0] + (y - a[:, 1]) * d[:, 1]) / L2, 0.0, 1.0)
    k = int(np.argmin(np.hypot(x - a[:, 0] - t * d[:, 0], y - a[:, 1] - t * d[:, 1])))
    along = s_arc[k] + t[k] * math.sqrt(L2[k])
    stops = s_arc[motion.stop | (np.arange(len(pts)) == 0)]
    if np.min(np.abs(stops - along)) < RAMP_M:
        return "ramp"
    kappa = max(abs(motion.kappa[k]), abs(motion.kappa[k + 1]))
    return "bend" if kappa > 0.5 else "other"


RAMP_M = 0.12
"""Driving this close (along the path) to a stop is the ramp into or out of it."""


def measure(room: str, seed: int, seconds: float = 480.0, noise: str = "realistic", pace: str = "cautious") -> dict:
    import discretizer.planner as planner_mod
    from basekit.assets import map_path

    path = room if room.endswith(".yaml") else str(map_path(room + ".yaml"))
    state = {"cmd": (0.0, 0.0), "motion": None, "leg": None}
    periods: list[tuple] = []  # (time, category, fresh floor fraction, true speed)
    legs: list[dict] = []
    resumed: set[int] = set()  # the rests of legs the bumper stopped (their estimate is in the stopped leg's)
    spins: list[list[float]] = []  # [seconds, angle turned]
    offsets: list[tuple] = []  # (time, estimate's and truth's signed distance from a loop's path) while driving
    base = planner_mod.PlannedCoverage

    class Recording(base):
        def __init__(self, env, *a, **k):
            super().__init__(env, *a, **k)
            driver = env.driver
            command = driver.command

            def noted(left, right):
                state["cmd"] = (left, right)
                command(left, right)
            driver.command = noted

        def _drive(self, motion):
            state["motion"] = motion
            result = yield from super()._drive(motion)
            state["motion"] = None
            return result

        def _leg_ticks(self, leg):
            env = self.env
            heading = env.est.pose()[2]
            rec = {"kind": leg.kind, "t0": env.driver.time, "estimated_s": self.planner.leg_time(leg, heading),
                   "length_m": leg.length(), "f0": env.score.recorder.floor(), "resumed": id(leg) in resumed}
            state["leg"] = leg
            result = yield from super()._leg_ticks(leg)
            state["leg"] = None
            if self._resume is not None:
                resumed.add(id(self._resume))
            rec.update(t1=env.driver.time, f1=env.score.recorder.floor(),
                       outcome=None if result is None else result.reason)
            legs.append(rec)
            return result

    last = {"floor": None, "pose": None}

    def on_tick(env):
        truth, t = env.truth, env.driver.time
        floor = env.score.recorder.floor()
        p = truth.pose()
        if last["pose"] is None:
            last.update(floor=floor, pose=p, t=t)
            return
        dt = t - last["t"]
        speed = math.hypot(p[0] - last["pose"][0], p[1] - last["pose"][1]) / dt if dt > 0 else 0.0
        left, right = state["cmd"]
        v, w = 0.5 * (left + right), 0.5 * (right - left)
        motion = state["motion"]
        if abs(v) < 1e-9 and abs(w) > 1e-9:
            cat = "spin"
            if periods and periods[-1][1] == "spin":
                spins[-1][0] += dt
                spins[-1][1] += abs(math.remainder(p[2] - last["pose"][2], 2 * math.pi))
            else:
                spins.append([dt, abs(math.remainder(p[2] - last["pose"][2], 2 * math.pi))])
        elif v < -1e-9:
            cat = "reverse"
        elif abs(v) <= 1e-9:
            cat = ("resting" if motion is not None and motion.resting else
                   "watching" if motion is not None and motion.watching else "standing")
        elif v >= 0.88 * env.hardware_spec.max_wheel_speed or not isinstance(motion, planner_mod.FollowPath):
            cat = "drive >=0.88 max"
        else:
            cat = "drive slow: " + _why_slow(motion, *env.est.pose()[:2])
        periods.append((t, cat, floor - last["floor"], speed, dt))
        leg = state["leg"]
        if leg is not None and leg.kind == "loop" and isinstance(motion, planner_mod.FollowPath) and cat.startswith(
                "drive") and len(motion.pts) >= 2:
            e = env.est.pose()
            offsets.append((t, _offset(motion, e[0], e[1]), _offset(motion, p[0], p[1])))
        last.update(floor=floor, pose=p, t=t)

    planner_mod.PlannedCoverage = Recording
    try:
        r = planner_mod.run_planner(path, seconds, seed, noise=noise, options={"on_tick": on_tick}, pace=pace)
    finally:
        planner_mod.PlannedCoverage = base
    t90 = r["time_to_90_s"]

    def budget(until):
        out = {}
        for c in _categories():
            rows = [p for p in periods if p[1] == c and (until is None or p[0] <= until + 1e-9)]
            secs = sum(p[4] for p in rows)
            out[c] = {"s": round(secs, 1), "fresh_floor": round(sum(p[2] for p in rows), 3),
                      "true_speed": round(sum(p[3] * p[4] for p in rows) / secs, 3) if secs else None}
        return out

    def by_kind(until):
        out = {}
        for leg in legs:
            if until is not None and leg["t0"] > until:
                continue
            k = out.setdefault(leg["kind"], {"n": 0, "estimated_s": 0.0, "driven_s": 0.0, "length_m": 0.0,
                                             "fresh_floor": 0.0})
            k["n"] += 1
            k["estimated_s"] += 0.0 if leg["resumed"] else leg["estimated_s"]
            k["driven_s"] += leg["t1"] - leg["t0"]
            k["length_m"] += leg["length_m"]
            k["fresh_floor"] += leg["f1"] - leg["f0"]
        return {kind: {a: round(b, 3) for a, b in v.items()} for kind, v in out.items()}

    def spin_stats(until):
        ends = [p[0] for p, q in zip(periods, periods[1:] + [(math.inf, "")]) if p[1] == "spin" and q[1] != "spin"]
        rows = [s for s, end in zip(spins, ends) if until is None or end <= until + 1e-9]
        if not rows:
            return {"n": 0}
        return {"n": len(rows), "mean_s": round(sum(s[0] for s in rows) / len(rows), 2),
                "mean_deg": round(math.degrees(sum(s[1] for s in rows) / len(rows)), 1),
                "total_s": round(sum(s[0] for s in rows), 1)}

    summary = r["record"]

    def offset_stats(until):
        import numpy as np

        rows = np.array([o[1:] for o in offsets if until is None or o[0] <= until + 1e-9]).reshape(-1, 2)
        if not len(rows):
            return {}
        out = {}
        for name, col in (("estimate_cm", 0), ("truth_cm", 1)):
            v = rows[:, col] * 100
            out[name] = {"mean": round(float(v.mean()), 2), "p10": round(float(np.percentile(v, 10)), 2),
                         "p50": round(float(np.percentile(v, 50)), 2), "p90": round(float(np.percentile(v, 90)), 2)}
        return out

    return {"room": room, "seed": seed, "pace": pace, "seconds": seconds, "floor": r["floor_coverage"],
            "time_to_90_s": t90,
            "time_to_90_over_t_min": summary.get("time_to_90_over_t_min"), "t_min_s": summary.get("t_min_s"),
            "plan_estimated_s": r["plan"]["estimated_s"], "plan": r["plan"],
            "to_90": {"budget": budget(t90), "spins": spin_stats(t90), "legs": by_kind(t90),
                      "loop_offset": offset_stats(t90)},
            "whole": {"budget": budget(None), "spins": spin_stats(None), "legs": by_kind(None),
                      "loop_offset": offset_stats(None)},
            "legs": [{k: (round(v, 3) if isinstance(v, float) else v) for k, v in leg.items()} for leg in legs]}


def _print(m: dict) -> None:
    print(f"{m['room']} seed {m['seed']}, pace {m['pace']}: floor {m['floor']:.3f}, 90 % at {m['time_to_90_s']} s "
          f"({m['time_to_90_over_t_min']} T_min, T_min {m['t_min_s']} s), plan estimated {m['plan_estimated_s']:.0f} s")
    for part in ("to_90", "whole"):
        d = m[part]
        if part == "to_90" and m["time_to_90_s"] is None:
            continue  # 90 % never reached: the whole run is all there is
        print(f"  {'up to 90 %' if part == 'to_90' else 'whole run'}:")
        for c, v in d["budget"].items():
            if v["s"]:
                print(f"    {c:22s} {v['s']:7.1f} s  fresh floor {v['fresh_floor']:.3f}  true speed {v['true_speed']}")
        print(f"    spins: {d['spins']}")
        print(f"    loops' path, signed offset (left +): {d['loop_offset']}")
        for kind, v in d["legs"].items():
            print(f"    {kind:8s} n={v['n']:3d} estimated {v['estimated_s']:7.1f} s  driven {v['driven_s']:7.1f} s  "
                  f"{v['length_m']:6.1f} m  fresh floor {v['fresh_floor']:.3f}")


if __name__ == "__main__":
    argv = sys.argv[1:]
    pace = "cautious"
    if "--pace" in argv:
        k = argv.index("--pace")
        pace = argv[k + 1]
        del argv[k:k + 2]
    args = [a for a in argv if a != "--json"]
    if len(args) < 2:
        sys.exit("usage: python tools/planner_time.py ROOM SEED [SECONDS] [--pace P] [--json]")
    import discretizer  # noqa: F401  (basekit turns NumPy's AVX-512 kernels off before NumPy loads)

    result = measure(args[0], int(args[1]), float(args[2]) if len(args) > 2 else 480.0, pace=pace)
    if "--json" in sys.argv:
        print(json.dumps(result))
    else:
        _print(result)
