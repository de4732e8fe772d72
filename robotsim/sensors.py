"""Sensor models that a simulated driver reads: the gyro's error and scheduled, lazily cast range scans.

Both are deterministic whatever a consumer asks for and when: the gyro's
error at tick k and the noise of scan k are functions of the seed and k
alone. A log recorder that reads every scan and a localiser that reads a
few see the same numbers.
"""

from __future__ import annotations

import math
from typing import Callable

import numba
import numpy as np

from robotsim.interface import RangeSensorSpec, Scan
from robotsim.noise import NoiseConfig
from robotsim.raycast import RayCaster

_EPS = 1e-9  # tick arithmetic: k / rate in ticks is often 12.000000000000002


@numba.njit(cache=True, nogil=True)
def _read_ranges(r, normals, uniforms, sigma, dropout, range_min, range_max):  # pragma: no cover
    """In place, true distances (``range_max`` where nothing was hit) to readings: plus ``sigma`` times the
    normals, and inf where nothing was hit, the beam dropped out (its uniform < ``dropout``) or the reading
    left [range_min, range_max]. With sigma or dropout 0 their draws are not read (they may be empty)."""
    for j in range(r.shape[0]):
        v = r[j]
        if v >= range_max:
            r[j] = math.inf
            continue
        if sigma > 0.0:
            v += normals[j] * sigma
        if (dropout > 0.0 and uniforms[j] < dropout) or v < range_min or v > range_max:
            v = math.inf
        r[j] = v


class GyroError:
    """Additive error of a yaw-rate gyro: white noise plus a bias that random-walks from a seeded start.

    ``error(k)`` is the error of the reading over tick k (k >= 1). The random
    numbers come in blocks drawn in order from one stream, so the error at
    tick k does not depend on which earlier ticks were asked for.
    """

    BLOCK = 4096

    def __init__(self, noise: NoiseConfig, dt: float, seed: np.random.SeedSequence):
        self.sigma = noise.gyro_sigma
        self.walk_step = noise.gyro_bias_walk * math.sqrt(dt)
        self.on = noise.gyro_sigma > 0 or noise.gyro_bias_sigma > 0 or noise.gyro_bias_walk > 0
        start_ss, self._stream_ss = seed.spawn(2)
        self.initial_bias = float(np.random.default_rng(start_ss).standard_normal()) * noise.gyro_bias_sigma
        """The bias at time 0 (rad/s)."""
        self._restart()

    def _restart(self) -> None:
        self._rng = np.random.default_rng(self._stream_ss)
        self._block = -1
        self._first = 1 << 62  # the tick whose error is the loaded block's first (none loaded: no tick's)
        self._carry = self.initial_bias  # bias at the end of the previous block
        self._bias: list[float] = []
        self._errors: list[float] = []

    def _load(self, block: int) -> None:
        if block < self._block:
            self._restart()
        while self._block < block:
            if self._block >= 0:
                self._carry = self._bias[-1]
            z = self._rng.standard_normal((2, self.BLOCK))
            bias = self._carry + np.cumsum(z[1]) * self.walk_step
            # Lists of Python floats: read once a tick, where numpy scalar indexing costs more than the sum. The
            # error is bias + white noise, added here as the tick would add them (the same IEEE sums).
            self._bias = bias.tolist()
            self._errors = (bias + z[0] * self.sigma).tolist()
            self._block += 1
        self._first = self._block * self.BLOCK + 1

    def bias(self, k: int) -> float:
        """The bias (rad/s) during tick k (k >= 1; k = 0 gives the initial bias)."""
        if k <= 0 or not self.on:
            return self.initial_bias
        self._load((k - 1) // self.BLOCK)
        return self._bias[(k - 1) % self.BLOCK]

    def error(self, k: int) -> float:
        """Reading minus true yaw rate over tick k (rad/s)."""
        i = k - self._first
        if 0 <= i < self.BLOCK:  # read once a tick: a tick of the loaded block (so the error is on, k >= 1)
            return self._errors[i]
        if k <= 0 or not self.on:
            return self.initial_bias
        block, i = divmod(k - 1, self.BLOCK)
        self._load(block)
        return self._errors[i]


class RangeSensor:
    """One range sensor on a simulated robot: its scan schedule, the poses it was taken at, its noise.

    Scan k is taken at the first tick at or after ``k / rate_hz`` seconds.
    The simulation calls :meth:`fire` at that tick (a tick hook), which only
    stores the true pose and what ``snapshot()`` returns (the driver's
    odometry then); the rays are cast when :meth:`take` is asked for the
    scan. Range noise and dropouts of scan k are drawn from the sensor's own
    stream (from seed and sensor index) jumped ahead by k times 2^40 draws, so
    scan k reads the same whether or not earlier scans were cast. (A jump costs
    a few microseconds; a SeedSequence per scan cost a third of a scan's time.)
    """

    SCAN_STRIDE = 1 << 40
    """Draws between the starts of consecutive scans' noise: far more than a scan takes."""

    def __init__(self, spec: RangeSensorSpec, index: int, caster: RayCaster, noise: NoiseConfig, dt: float,
                 seed: np.random.SeedSequence, snapshot: Callable[[], object] = lambda: None):
        self.spec = spec
        self.index = index
        self.angles = np.asarray(spec.angles, dtype=np.float64)
        self._caster = caster
        self._ticks_per_scan = 1.0 / (spec.rate_hz * dt)
        self._dt = dt
        self._sigma = noise.range_sigma
        self._dropout = noise.range_dropout
        self._bits = np.random.PCG64(np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, index)))
        self._bits_start = self._bits.state
        self._rng = np.random.Generator(self._bits)
        self._normals, self._uniforms = np.zeros(len(self.angles)), np.zeros(len(self.angles))
        self._snapshot = snapshot
        self.next_tick = 0
        """The tick of the next scan (the simulation's tick-hook schedule)."""
        self._k = -1
        self._taken = -1
        self._pose = None
        self._moving = None
        self._extra = None
        self._tick = 0

    def tick_of(self, k: int) -> int:
        """The tick at which scan k is taken."""
        return int(math.ceil(k * self._ticks_per_scan - _EPS))

    def fire(self, sim) -> int:
        """Record the scan due at this tick; returns the tick of the next one."""
        t = sim.tick
        k = int(math.floor(t / self._ticks_per_scan + _EPS))
        self._k, self._tick = k, t
        self._pose = sim.pose()
        self._moving = sim.rays.moving_geometry()  # what moves is cast where it stood when the scan was taken
        self._extra = self._snapshot()
        return self.tick_of(k + 1)

    @property
    def latest(self) -> int:
        """Index of the newest scan taken (-1 before the first)."""
        return self._k

    def take(self) -> Scan | None:
        """The newest scan not yet returned (cast now, from the pose it was taken at), or None."""
        if self._k < 0 or self._k == self._taken:
            return None
        self._taken = self._k
        return Scan(self.spec.name, self._tick * self._dt, self.angles.copy(),
                    self.ranges(self._pose, self._k, self._moving), self.spec.range_min, self.spec.range_max,
                    odometry=self._extra)

    def ranges(self, pose, k: int, moving=None) -> np.ndarray:
        """Readings of scan k taken at true ``pose`` (``moving``: geometry that moves, as it stood then):
        noise, dropouts and [range_min, range_max] applied (REP 117)."""
        sp = self.spec
        r = self._caster.cast(pose[0], pose[1], pose[2], self.angles, sp.range_max, moving)  # a fresh array
        normals, uniforms = self._normals, self._uniforms
        if self._sigma > 0 or self._dropout > 0:
            self._bits.state = self._bits_start
            self._bits.advance(k * self.SCAN_STRIDE)
            self._rng.standard_normal(out=normals)
            self._rng.random(out=uniforms)
        _read_ranges(r, normals, uniforms, self._sigma, self._dropout, sp.range_min, sp.range_max)
        return r
