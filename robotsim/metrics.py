"""Per-episode coverage metrics, of one robot (in a shared room: that robot's own brush).

Definitions (areas in m^2, measured on the dirt raster):

- coverage: fraction of the *reachable* floor (floor the brush can reach from
  the start pose, see ``robotsim.sim.reachable_floor``) that the brush has
  passed over at least once.
- time_to_90_s: first simulated time at which coverage >= 0.9, or None.
- path_length_m: length of the robot centre's path (chords at the control rate).
- swept_area_m2: floor swept by the brush counting repeats (brush width x path
  length, plus the starting disc, rasterised).
- unique_area_m2: floor swept at least once (any floor, reachable or not).
- redundancy: swept / unique - 1 (0 means no floor was swept twice).
- bumps: number of bumper contact onsets after at least 0.1 s without contact (ground truth,
  before missed-bump noise).
- dirt_removed: fraction of all dirt that was present (initial plus deposited) removed.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field


@dataclass
class EpisodeResult:
    """The metrics of one episode."""

    seconds: float
    """Simulated duration."""
    coverage: float
    """Final fraction of reachable floor covered."""
    time_to_90_s: float | None
    """First time coverage reached 0.9 (None if never)."""
    path_length_m: float
    """Robot centre path length."""
    swept_area_m2: float
    """Brush-swept floor area with repeats."""
    unique_area_m2: float
    """Brush-swept floor area without repeats."""
    redundancy: float
    """swept / unique - 1."""
    bumps: int
    """Bumper contact onsets."""
    dirt_removed: float
    """Fraction of the dirt present during the episode that was removed."""
    dirt_removed_m2: float
    """Dirt removed, as an area of fully dirty floor."""
    reachable_area_m2: float
    """Area of the coverage denominator."""
    coverage_curve: list[tuple[float, float]] = field(default_factory=list)
    """(time s, coverage) sampled once per simulated second."""
    max_penetration_m: float = 0.0
    """Deepest overlap of the robot's body with a wall or obstacle seen after any control step."""

    def to_dict(self) -> dict:
        return asdict(self)

    def summary(self) -> str:
        t90 = "never" if self.time_to_90_s is None else f"{self.time_to_90_s:.1f} s"
        return (
            f"coverage {self.coverage:.3f}  time to 90% {t90}  path {self.path_length_m:.1f} m  "
            f"redundancy {self.redundancy:.2f}  bumps {self.bumps}  dirt removed {self.dirt_removed:.3f}"
        )


class CoverageTracker:
    """Samples coverage during an episode and turns a simulation's counters into an EpisodeResult."""

    def __init__(self, sim, sample_every_s: float = 1.0):
        self.sim = sim
        self.every = sample_every_s
        self.next_t = 0.0
        self.curve: list[tuple[float, float]] = []
        self.t90: float | None = None
        self.max_penetration = 0.0

    def update(self) -> None:
        """Call after every control step (cheap: coverage is a running count, penetration one point query)."""
        sim = self.sim
        self.max_penetration = max(self.max_penetration, sim.penetration())
        c = sim.coverage()
        if self.t90 is None and c >= 0.9:
            self.t90 = sim.time
        if sim.time + 1e-9 >= self.next_t:
            self.curve.append((round(sim.time, 6), c))
            self.next_t += self.every

    def result(self) -> EpisodeResult:
        sim = self.sim
        c = sim.coverage()
        if self.t90 is None and c >= 0.9:
            self.t90 = sim.time
        if not self.curve or self.curve[-1][0] < sim.time - 1e-9:
            self.curve.append((round(sim.time, 6), c))
        d = sim.dirt
        pa = d.pixel_area
        unique = sim.visited_count * pa
        swept = sim.swept_count * pa
        return EpisodeResult(
            seconds=sim.time,
            coverage=c,
            time_to_90_s=self.t90,
            path_length_m=sim.path_length,
            swept_area_m2=swept,
            unique_area_m2=unique,
            redundancy=(swept / unique - 1.0) if unique > 0 else 0.0,
            bumps=sim.bump_count,
            dirt_removed=(sim.removed / d.deposited) if d.deposited > 0 else 0.0,
            dirt_removed_m2=sim.removed * pa,
            reachable_area_m2=sim.n_reachable * pa,
            coverage_curve=self.curve,
            max_penetration_m=self.max_penetration,
        )
