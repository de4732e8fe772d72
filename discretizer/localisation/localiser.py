"""Monte Carlo localisation on the known map, in the manner of ROS AMCL / nav2_amcl.

Three parts, one job each (as nav2's ``motion_model/``, ``sensors/laser/`` and
``pf/``): the odometry motion model moves every particle by the measured
increment with the alpha1..alpha4 noise (Thrun et al., Table 5.6, the standard
deviation being the square root of the alpha-weighted variance, as nav2's
``DifferentialMotionModel`` and ROS 1's ``diff-corrected``); the likelihood-field
sensor model weighs every particle by the map's distance at its beam
endpoints; the filter resamples (low variance), tracks the short- and long-term
average likelihood (Thrun et al., Table 8.3) and, when the first collapses
below the second (a kidnapped robot), injects particles drawn smartly: a large
batch of random poses in the free configuration space is scored on the current
scan and the best are kept (sensor resetting, Lenser & Veloso 2000).

As in AMCL the motion model is applied to the odometry accumulated since it
was last applied once that passes ``update_min_d`` or ``update_min_a`` (so the
alphas mean "per update-sized step", whatever rate odometry arrives at), and
the sensor model only runs after such a step (or when forced, e.g. at rest).
Between steps :meth:`MonteCarloLocaliser.estimate` adds the pending odometry
to the filter's mean, as AMCL's map -> odom transform does.

Only interface types come in (:class:`robotsim.interface.Scan`,
:class:`~robotsim.interface.Odometry`, :class:`~robotsim.interface.HardwareSpec`)
and plain arrays: nothing here reads the simulator or its truth.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, fields

import numba
import numpy as np

from discretizer.likelihood import LikelihoodField
from robotsim.interface import HardwareSpec, Odometry, Scan
from robotsim.noise import compose_increment, odometry_increment, wrap_angle

MIN_TRANS_FOR_ROT1 = 0.01
"""Metres. Below this the direction of travel is noise (a turn in place wobbles the centre by a
millimetre), so rot1 is taken as 0, as nav2's DifferentialMotionModel does."""


@dataclass(frozen=True)
class MCLConfig:
    """Parameters of the localiser; see the module docstring and the defaults' reasons in docs."""

    n_particles: int = 300
    """Particles (fixed count; AMCL adapts between min/max with KLD sampling, nav2 500-2000)."""
    alpha1: float = 0.1
    """Rotation noise from rotation (variance per rad^2 turned), per update-sized step."""
    alpha2: float = 0.05
    """Rotation noise from translation (rad^2 per m^2)."""
    alpha3: float = 0.1
    """Translation noise from translation (variance per m^2 driven)."""
    alpha4: float = 0.05
    """Translation noise from rotation (m^2 per rad^2)."""
    z_hit: float = 0.95
    """Weight of the Gaussian around the map's surfaces in a beam's likelihood."""
    z_rand: float = 0.05
    """Weight of the uniform term (z_rand / range_max): unexplained readings, dropouts, furniture not in the map."""
    sigma_hit: float = 0.1
    """Std of the Gaussian on the endpoint's map distance (m)."""
    max_beams: int = 30
    """Beams used per update, spread evenly over the scan's beams that have an echo."""
    update_min_d: float = 0.1
    """Odometry distance (m) that triggers a motion step and allows a sensor update."""
    update_min_a: float = 0.5
    """Odometry rotation (rad) that triggers a motion step and allows a sensor update."""
    resample_interval: int = 1
    """Sensor updates between resamplings; there is none until the particles have moved since the last."""
    alpha_slow: float = 0.001
    """Rate of the long-term average of the per-beam likelihood (recovery; 0 with alpha_fast 0 disables)."""
    alpha_fast: float = 0.1
    """Rate of the short-term average of the per-beam likelihood (recovery)."""
    recovery_collapse: float = 0.85
    """Inject only when the short-term average falls below this fraction of the long-term one: a collapse,
    not the ordinary ebb and flow of the likelihood between a feature-rich and a bare view (tracking in the
    shipped rooms under realistic noise keeps the ratio above 0.94)."""
    recovery_min_beams: int = 12
    """Updates with fewer echoing beams never inject: a handful of short beams fits too many wrong poses."""
    recovery_candidates: int = 20000
    """Random free poses scored on the scan when particles are injected; the best are injected."""
    cluster_radius: float = 0.3
    """The estimate averages the particles within this (m) of the heaviest one (AMCL reports its heaviest cluster)."""
    cluster_angle: float = 0.5
    """... and within this heading (rad) of it."""
    bump_tolerance: float = 0.03
    """A pressed bumper is explained when the map has an obstacle within this (m) of the bumper's arc."""
    bump_unexplained_weight: float = 0.05
    """Weight factor of a particle whose map has nothing at a pressed bumper's arc."""

    def validate(self) -> MCLConfig:
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"MCLConfig.{f.name} must be a finite number >= 0, got {v!r}")
        for name in ("n_particles", "max_beams", "resample_interval", "recovery_candidates", "recovery_min_beams"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) >= 1):
                raise ValueError(f"MCLConfig.{name} must be a positive integer, got {getattr(self, name)!r}")
        if self.sigma_hit <= 0:
            raise ValueError("MCLConfig.sigma_hit must be > 0")
        if self.z_hit + self.z_rand <= 0 or self.z_rand <= 0:
            raise ValueError("MCLConfig.z_rand must be > 0 (it keeps a bad beam from zeroing a particle)")
        if not (self.alpha_slow <= 1 and self.alpha_fast <= 1):
            raise ValueError("MCLConfig.alpha_slow and alpha_fast are rates in [0, 1]")
        if self.bump_unexplained_weight > 1 or self.recovery_collapse > 1:
            raise ValueError("MCLConfig.bump_unexplained_weight and recovery_collapse are fractions in [0, 1]")
        return self


# --------------------------------------------------------------------------- kernels


@numba.njit(cache=True)
def _log_likelihood(particles, cos_a, sin_a, ranges, log_table, far, inv_res, margin, out):  # pragma: no cover
    """out[i] = sum over beams of log(z_hit exp(-d^2 / 2 sigma^2) + z_rand / range_max), d the field at the endpoint.

    The term is looked up in ``log_table`` (the padded raster: the same expression per pixel); past its
    margin it is ``far`` (d = max_distance). The endpoint's padded pixel is floor(coordinate / res + margin),
    taken as int() once it is known to be >= 0 (a floor call per beam costs a third of the kernel).
    """
    n_y, n_x = log_table.shape
    for i in range(particles.shape[0]):
        x = particles[i, 0]
        y = particles[i, 1]
        c = math.cos(particles[i, 2])
        s = math.sin(particles[i, 2])
        total = 0.0
        for j in range(ranges.shape[0]):
            # The beam direction, rotated into the map frame.
            bx = c * cos_a[j] - s * sin_a[j]
            by = s * cos_a[j] + c * sin_a[j]
            fx = (x + ranges[j] * bx) * inv_res + margin
            fy = (y + ranges[j] * by) * inv_res + margin
            if 0.0 <= fx < n_x and 0.0 <= fy < n_y:
                total += log_table[int(fy), int(fx)]
            else:
                total += far
        out[i] = total


@numba.njit(cache=True)
def _weigh(particles, cos_a, sin_a, ranges, log_table, far, inv_res, margin, prior, loglik, out):  # pragma: no cover
    """The sensor update before normalisation: loglik by :func:`_log_likelihood`, out = prior * likelihood
    divided by the largest such product; returns the log of that largest product."""
    _log_likelihood(particles, cos_a, sin_a, ranges, log_table, far, inv_res, margin, loglik)
    n = out.shape[0]
    top = -math.inf
    for i in range(n):
        out[i] = math.log(prior[i]) + loglik[i]
        top = max(top, out[i])
    for i in range(n):
        out[i] = math.exp(out[i] - top)
    return top


@numba.njit(cache=True)
def _even_beams(angles, ranges, range_min, range_max, k, out_angles, out_ranges):  # pragma: no cover
    """Copy at most k of the beams with an echo in [range_min, range_max], spread evenly (the beam of rank
    (i * m) // k among the m echoes, i < k), into the outputs; returns how many were copied."""
    m = 0
    for j in range(ranges.shape[0]):
        r = ranges[j]
        if math.isfinite(r) and math.isfinite(angles[j]) and range_min <= r <= range_max:
            m += 1
    take = min(m, k)
    rank = 0
    i = 0
    for j in range(ranges.shape[0]):
        if i == take:
            break
        r = ranges[j]
        if math.isfinite(r) and math.isfinite(angles[j]) and range_min <= r <= range_max:
            if rank == (i * m) // take:
                out_angles[i] = angles[j]
                out_ranges[i] = r
                i += 1
            rank += 1
    return take


@numba.njit(cache=True)
def _sample_motion(particles, e, rot1, trans, rot2, sd_r1, sd_tr, sd_r2):  # pragma: no cover
    """Move particle i by (rot1, trans, rot2) less e[i] times the standard deviations, heading wrapped."""
    two_pi = 2.0 * math.pi
    for i in range(particles.shape[0]):
        heading = particles[i, 2] + (rot1 - e[i, 0] * sd_r1)
        tr = trans - e[i, 1] * sd_tr
        particles[i, 0] += tr * math.cos(heading)
        particles[i, 1] += tr * math.sin(heading)
        particles[i, 2] = (heading + (rot2 - e[i, 2] * sd_r2) + math.pi) % two_pi - math.pi


@numba.njit(cache=True)
def _low_variance(weights, u, out):  # pragma: no cover
    """Low-variance (systematic) resampling: out[m] = index whose cumulative weight covers (u + m) / n."""
    n = out.shape[0]
    step = 1.0 / n
    r = u * step
    c = weights[0]
    i = 0
    last = weights.shape[0] - 1
    for m in range(n):
        target = r + m * step
        while target > c and i < last:
            i += 1
            c += weights[i]
        out[m] = i


@numba.njit(cache=True)
def _cluster_mean(particles, weights, radius, angle):  # pragma: no cover
    """The weighted mean (circular in heading) of the particles within ``radius`` and ``angle`` of the
    heaviest one (the first of equals): (x, y, theta), theta not wrapped."""
    best = np.argmax(weights)
    bx, by, bth = particles[best, 0], particles[best, 1], particles[best, 2]
    two_pi = 2.0 * math.pi
    sw = sx = sy = ss = sc = 0.0
    for i in range(particles.shape[0]):
        dth = (particles[i, 2] - bth + math.pi) % two_pi - math.pi
        if math.hypot(particles[i, 0] - bx, particles[i, 1] - by) <= radius and abs(dth) <= angle:
            w = weights[i]
            sw += w
            sx += w * particles[i, 0]
            sy += w * particles[i, 1]
            ss += w * math.sin(dth)
            sc += w * math.cos(dth)
    return sx / sw, sy / sw, bth + math.atan2(ss, sc)


def log_likelihood(particles: np.ndarray, angles: np.ndarray, ranges: np.ndarray, field: LikelihoodField,
                   z_hit: float, z_rand: float, sigma_hit: float, range_max: float,
                   out: np.ndarray | None = None) -> np.ndarray:
    """Log-likelihood of a set of beams (finite ranges) for every particle (n, 3), by the numba kernel."""
    particles = np.ascontiguousarray(particles, dtype=np.float64)
    angles = np.ascontiguousarray(angles, dtype=np.float64)
    ranges = np.ascontiguousarray(ranges, dtype=np.float64)
    if particles.ndim != 2 or particles.shape[1] != 3:
        raise ValueError(f"particles must be (n, 3), got {particles.shape}")
    if angles.shape != ranges.shape or angles.ndim != 1:
        raise ValueError(f"angles and ranges must be equal-length 1-D arrays, got {angles.shape} and {ranges.shape}")
    if not (np.isfinite(ranges).all() and np.isfinite(angles).all()):
        raise ValueError("beams passed to the sensor model must have finite angles and ranges")
    if not (sigma_hit > 0 and z_rand > 0 and z_hit >= 0 and range_max > 0):
        raise ValueError("need sigma_hit > 0, z_rand > 0, z_hit >= 0, range_max > 0")
    if out is None:
        out = np.empty(particles.shape[0])
    elif out.shape != (particles.shape[0],) or out.dtype != np.float64:
        raise ValueError("out must be a float64 array with one entry per particle")
    table, far = field.log_beam_table(z_hit, float(z_rand) / float(range_max), sigma_hit)
    _log_likelihood(particles, np.cos(angles), np.sin(angles), ranges, table, far, field.inv_resolution,
                    float(field.margin), out)
    return out


def cluster_mean(particles: np.ndarray, weights: np.ndarray, radius: float, angle: float) -> tuple[float, float, float]:
    """The estimate AMCL reports, from its heaviest cluster: the weighted mean (circular in heading) of the
    particles within ``radius`` (m) and ``angle`` (rad) of the heaviest one; theta wrapped."""
    particles = np.ascontiguousarray(particles, dtype=np.float64)
    weights = np.ascontiguousarray(weights, dtype=np.float64)
    if particles.ndim != 2 or particles.shape[1] != 3 or weights.shape != (particles.shape[0],):
        raise ValueError(f"need (n, 3) particles and n weights, got {particles.shape} and {weights.shape}")
    if weights.size == 0 or not np.isfinite(weights).all() or (weights < 0).any() or not weights.max() > 0:
        raise ValueError("weights must be finite, >= 0 and not all 0")
    if not (np.isfinite(particles).all() and radius >= 0 and angle >= 0):
        raise ValueError("particles must be finite and radius, angle >= 0")
    x, y, th = _cluster_mean(particles, weights, float(radius), float(angle))
    return x, y, wrap_angle(th)


def low_variance_resample(weights: np.ndarray, u: float, n: int | None = None) -> np.ndarray:
    """Indices drawn by low-variance resampling from normalised ``weights`` with one uniform ``u`` in [0, 1)."""
    weights = np.ascontiguousarray(weights, dtype=np.float64)
    if weights.ndim != 1 or weights.size == 0 or not np.isfinite(weights).all() or (weights < 0).any():
        raise ValueError("weights must be a non-empty 1-D array of finite numbers >= 0")
    if abs(weights.sum() - 1.0) > 1e-9:
        raise ValueError(f"weights must sum to 1, got {weights.sum()!r}")
    if not 0.0 <= u < 1.0:
        raise ValueError(f"u must be in [0, 1), got {u!r}")
    out = np.empty(weights.size if n is None else int(n), dtype=np.int64)
    _low_variance(weights, float(u), out)
    return out


# --------------------------------------------------------------------------- the filter


def sample_motion(particles: np.ndarray, inc: tuple[float, float, float], alphas: tuple[float, float, float, float],
                  rng: np.random.Generator) -> None:
    """Move every particle (n, 3), in place, by the increment (rot1, trans, rot2) with alpha1..alpha4 noise.

    Thrun et al. Table 5.6 with standard deviations (square roots of the
    alpha-weighted variances); the same convention as
    :func:`robotsim.noise.sample_odometry`, which samples one pose. The
    normal draws, (n, 3) in one call, come from ``rng`` here; the numba
    kernel only moves the particles, so a seed gives the numbers of the
    plain-Python :func:`discretizer.mcl_reference.sample_motion_reference`.
    """
    if not (isinstance(particles, np.ndarray) and particles.dtype == np.float64 and particles.ndim == 2
            and particles.shape[1] == 3 and particles.flags.c_contiguous and particles.flags.writeable):
        raise ValueError("particles must be a writeable C-contiguous float64 (n, 3) array (moved in place)")
    rot1, trans, rot2 = (float(v) for v in inc)
    a1, a2, a3, a4 = (float(v) for v in alphas)
    if not all(math.isfinite(v) for v in (rot1, trans, rot2)) or not all(
            math.isfinite(a) and a >= 0 for a in (a1, a2, a3, a4)):
        raise ValueError(f"need a finite increment and finite alphas >= 0, got {inc!r} and {alphas!r}")
    e = rng.standard_normal((particles.shape[0], 3))
    sd_r1 = math.sqrt(a1 * rot1 * rot1 + a2 * trans * trans)
    sd_tr = math.sqrt(a3 * trans * trans + a4 * (rot1 * rot1 + rot2 * rot2))
    sd_r2 = math.sqrt(a1 * rot2 * rot2 + a2 * trans * trans)
    _sample_motion(particles, e, rot1, trans, rot2, sd_r1, sd_tr, sd_r2)


def _writeable_particles(particles) -> np.ndarray:
    """``particles`` as the kernels take them (C-contiguous float64), a copy only when it is not already."""
    p = np.ascontiguousarray(particles, dtype=np.float64)
    return p if p.flags.writeable else p.copy()


def motion_increment(p0: tuple[float, float, float], p1: tuple[float, float, float]) -> tuple[float, float, float]:
    """(rot1, trans, rot2) from odometry pose p0 to p1: reverse kept as negative trans, rot1 = 0 for tiny moves."""
    rot1, trans, rot2 = odometry_increment(p0, p1)
    if abs(trans) < MIN_TRANS_FOR_ROT1:
        return 0.0, trans, wrap_angle(p1[2] - p0[2])
    return rot1, trans, rot2


class MonteCarloLocaliser:
    """A particle filter on the known map's likelihood field; feed it odometry, scans and bumpers.

    ``field`` is the map (:class:`~discretizer.likelihood.LikelihoodField`),
    ``spec`` the robot's data sheet (its radius bounds where a robot can
    stand and places the bumpers). ``initial_pose`` None means a global prior
    (uniform over the free configuration space); otherwise a Gaussian of
    ``initial_sigma`` (sx, sy, stheta) around it. Particles live in the map
    frame; the odometry frame's origin is irrelevant (only increments are used).
    """

    def __init__(self, field: LikelihoodField, spec: HardwareSpec, config: MCLConfig | None = None, seed=0,
                 initial_pose: tuple[float, float, float] | None = None,
                 initial_sigma: tuple[float, float, float] = (0.05, 0.05, math.radians(5.0))):
        self.field = field
        self.spec = spec
        self.config = (config or MCLConfig()).validate()
        if spec.radius >= field.max_distance:
            raise ValueError(f"robot radius {spec.radius} m must be below the field's max_distance")
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        # One stream per use, so e.g. a recovery does not shift the motion noise's numbers.
        s_motion, s_resample, s_recovery, s_prior = ss.spawn(4)
        self._rng_motion = np.random.default_rng(s_motion)
        self._rng_resample = np.random.default_rng(s_resample)
        self._rng_recovery = np.random.default_rng(s_recovery)
        self._rng_prior = np.random.default_rng(s_prior)
        self._free = field.free_pixels(spec.radius)
        if len(self._free) == 0:
            raise ValueError(f"the map has no free pose for a robot of radius {spec.radius} m")
        n = self.config.n_particles
        self.particles = np.zeros((n, 3))
        self.weights = np.full(n, 1.0 / n)
        self._loglik = np.empty(n)
        self.recoveries = 0
        """Updates at which particles were injected because the likelihood collapsed (a kidnap takes a few)."""
        self.updates = 0
        """Sensor updates done."""
        self._w_slow = 0.0
        self._w_fast = 0.0
        self._odom_applied: tuple[float, float, float] | None = None
        self._odom_latest: tuple[float, float, float] | None = None
        self._estimate_pose = (0.0, 0.0, 0.0)
        self._estimate_odom: tuple[float, float, float] | None = None
        self._moved = False
        if initial_pose is None:
            self.reset_global()
        else:
            self.reset(initial_pose, initial_sigma)

    # ---------------------------------------------------------------- priors

    def _random_free_poses(self, n: int, rng: np.random.Generator) -> np.ndarray:
        pix = self._free[rng.integers(len(self._free), size=n)]
        res = self.field.resolution
        jitter = rng.random((n, 2))
        return np.column_stack(((pix[:, 1] + jitter[:, 0]) * res, (pix[:, 0] + jitter[:, 1]) * res,
                                rng.uniform(-math.pi, math.pi, size=n)))

    def reset(self, pose: tuple[float, float, float], sigma: tuple[float, float, float]) -> None:
        """Particles drawn from a Gaussian of std ``sigma`` (sx, sy, stheta) around ``pose``."""
        if len(pose) != 3 or len(sigma) != 3 or not all(math.isfinite(v) for v in (*pose, *sigma)):
            raise ValueError("pose and sigma must be three finite numbers each")
        if any(s < 0 for s in sigma):
            raise ValueError("sigma must be >= 0")
        n = self.config.n_particles
        e = self._rng_prior.standard_normal((n, 3))
        self.particles = np.column_stack((pose[0] + sigma[0] * e[:, 0], pose[1] + sigma[1] * e[:, 1],
                                          np.mod(pose[2] + sigma[2] * e[:, 2] + math.pi, 2 * math.pi) - math.pi))
        self._after_reset()

    def reset_global(self) -> None:
        """Particles uniform over the free configuration space (where the robot's disc fits), any heading.

        The next update (it runs without motion) keeps the ``n_particles`` best of
        ``recovery_candidates`` such poses scored on its scan: a uniform prior of
        that many particles, as AMCL's KLD sampling holds thousands while the
        robot is lost, without carrying them through every update.
        """
        self.particles = self._random_free_poses(self.config.n_particles, self._rng_prior)
        self._after_reset()
        self._global = True

    def _after_reset(self) -> None:
        n = self.config.n_particles
        self.weights = np.full(n, 1.0 / n)
        # The new particles say where the robot is now: odometry not yet applied is dropped.
        self._odom_applied = self._odom_latest
        self._remember_estimate()
        self._w_slow = self._w_fast = 0.0
        self._moved = False
        self._global = False
        self._updates_since_resample = 0
        self._moved_since_resample = False

    # ---------------------------------------------------------------- motion

    def predict(self, odom: Odometry) -> bool:
        """Take the odometry now; apply the motion model once the motion since it was last applied passes
        ``update_min_d`` or ``update_min_a``. Returns whether it was applied."""
        pose = (float(odom.x), float(odom.y), float(odom.theta))
        if not all(math.isfinite(v) for v in pose):
            raise ValueError(f"odometry must be finite, got {pose}")
        self._odom_latest = pose
        if self._odom_applied is None:
            self._odom_applied = self._estimate_odom = pose
            return False
        inc = motion_increment(self._odom_applied, pose)
        if abs(inc[1]) < self.config.update_min_d and abs(pose[2] - self._odom_applied[2]) < self.config.update_min_a:
            return False
        self._apply_motion()
        return True

    def _apply_motion(self) -> None:
        if self._odom_applied is None or self._odom_latest == self._odom_applied:
            return
        c = self.config
        inc = motion_increment(self._odom_applied, self._odom_latest)
        self.particles = _writeable_particles(self.particles)
        sample_motion(self.particles, inc, (c.alpha1, c.alpha2, c.alpha3, c.alpha4), self._rng_motion)
        self._odom_applied = self._odom_latest
        self._moved = True
        self._moved_since_resample = True

    # ---------------------------------------------------------------- sensing

    def _beams(self, scan: Scan) -> tuple[np.ndarray, np.ndarray]:
        """At most ``max_beams`` of the scan's echoing beams, spread evenly: (angles, ranges)."""
        angles = np.ascontiguousarray(scan.angles, dtype=np.float64)
        ranges = np.ascontiguousarray(scan.ranges, dtype=np.float64)
        if angles.shape != ranges.shape or angles.ndim != 1:
            raise ValueError(f"scan {scan.sensor!r}: angles and ranges differ in shape")
        k = self.config.max_beams
        out_a, out_r = np.empty(k), np.empty(k)
        m = _even_beams(angles, ranges, float(scan.range_min), float(scan.range_max), k, out_a, out_r)
        return out_a[:m], out_r[:m]

    def _score(self, particles: np.ndarray, angles, ranges, range_max: float, out=None) -> np.ndarray:
        c = self.config
        return log_likelihood(particles, angles, ranges, self.field, c.z_hit, c.z_rand, c.sigma_hit, range_max, out)

    def _weigh(self, angles: np.ndarray, ranges: np.ndarray, range_max: float) -> float:
        """Weights times the scan's likelihood, normalised (the beams come from :meth:`_beams`); returns the
        log of the scan's average likelihood under the old weights."""
        c = self.config
        f = self.field
        table, far = f.log_beam_table(c.z_hit, c.z_rand / float(range_max), c.sigma_hit)
        self.particles = _writeable_particles(self.particles)
        prior = np.ascontiguousarray(self.weights, dtype=np.float64)
        w = np.empty(c.n_particles)
        top = _weigh(self.particles, np.cos(angles), np.sin(angles), ranges, table, far, f.inv_resolution,
                     float(f.margin), prior, self._loglik, w)
        # numpy's (pairwise) sum, not the kernel's running one: the weights stay the numbers they were.
        s = w.sum()
        self.weights = w / s
        return top + math.log(s)

    def update(self, scan: Scan, force: bool = False) -> bool:
        """Weigh the particles by ``scan`` if the motion gates were passed since the last update (or ``force``).

        A scan that carries its odometry is first given to :meth:`predict`.
        A forced update first applies whatever motion is pending. Returns
        whether the sensor model ran (a scan with no echo at all is skipped).
        """
        if scan.odometry is not None:
            self.predict(scan.odometry)
        if force:
            self._apply_motion()
        if not (self._moved or force or self._global):
            return False
        angles, ranges = self._beams(scan)
        if len(ranges) == 0:
            return False
        self._moved = False
        if self._global:
            self._global = False
            self._inject(self.config.n_particles, angles, ranges, scan.range_max)
        log_norm = self._weigh(angles, ranges, scan.range_max)
        self._remember_estimate()
        # Average likelihood under the prior weights, per beam (a geometric mean), so the recovery's
        # averages do not depend on how many beams echoed and cannot underflow.
        per_beam = math.exp(log_norm / len(ranges))
        c = self.config
        self._w_slow = per_beam if self._w_slow == 0.0 else self._w_slow + c.alpha_slow * (per_beam - self._w_slow)
        self._w_fast = per_beam if self._w_fast == 0.0 else self._w_fast + c.alpha_fast * (per_beam - self._w_fast)
        self.updates += 1
        self._updates_since_resample += 1
        # At rest (forced updates, no motion since the last resampling) the weights accumulate instead:
        # resampling without motion noise would only thin out the cloud into copies.
        if (self._updates_since_resample >= c.resample_interval and self._moved_since_resample) or (
                self._collapsed() and len(ranges) >= c.recovery_min_beams):
            # A collapse at rest is a kidnapped robot too: it must not wait for the next move to look.
            self._resample(angles, ranges, scan.range_max)
        return True

    def _collapsed(self) -> bool:
        return self._w_slow > 0.0 and self._w_fast / self._w_slow < self.config.recovery_collapse

    def _resample(self, angles, ranges, range_max: float) -> None:
        c = self.config
        n = c.n_particles
        idx = np.empty(n, dtype=np.int64)
        # The weights are normalised by construction: the kernel, without its wrapper's checks.
        _low_variance(np.ascontiguousarray(self.weights, dtype=np.float64), float(self._rng_resample.random()), idx)
        self.particles = self.particles[idx]
        self.weights = np.full(n, 1.0 / n)
        self._updates_since_resample = 0
        self._moved_since_resample = False
        ratio = 1.0 if self._w_slow <= 0.0 else self._w_fast / self._w_slow
        p_inject = 1.0 - ratio if ratio < c.recovery_collapse else 0.0
        if p_inject <= 0.0 or c.alpha_slow == c.alpha_fast == 0.0 or len(ranges) < c.recovery_min_beams:
            return
        k = int(self._rng_recovery.binomial(n, p_inject))
        if k == 0:
            return
        self._inject(k, angles, ranges, range_max)
        self.recoveries += 1
        # The short-term average restarts at the next update: high if the injected particles found the
        # robot (injection stops), low if not (it goes on). AMCL restarts both, which leaves a filter
        # that converged on a wrong place after one injection with a low long-term average, never to retry.
        self._w_fast = 0.0

    def _inject(self, k: int, angles, ranges, range_max: float) -> None:
        """Sensor resetting: replace k random particles by the best of many random free poses, scored on
        this scan by the same sensor model."""
        n = self.config.n_particles
        m = max(self.config.recovery_candidates, k)
        candidates = self._random_free_poses(m, self._rng_recovery)
        score = self._score(candidates, angles, ranges, range_max)
        best = np.argpartition(-score, k - 1)[:k]
        slots = self._rng_recovery.choice(n, size=k, replace=False) if k < n else np.arange(n)
        self.particles[slots] = candidates[best]
        self.weights = np.full(n, 1.0 / n)

    def bump(self, left: bool, right: bool) -> None:
        """Bumper switches as evidence: a pressed side means an obstacle touches that half of the front arc.

        Particles whose map has nothing within ``bump_tolerance`` of a pressed
        side's arc (at the body radius) are down-weighted by
        ``bump_unexplained_weight``. An unpressed bumper is ignored: the switch
        may have missed (bump_miss), and "nothing touching" is true of almost
        every pose the filter holds, so it would carry next to no information.
        """
        half = self.spec.bumper_arc / 2.0
        r = self.spec.radius
        explained = np.ones(self.particles.shape[0], dtype=bool)
        for pressed, lo, hi in ((left, 0.0, half), (right, -half, 0.0)):
            if not pressed:
                continue
            # Points every ~2 cm along the half arc.
            k = max(3, int(math.ceil(r * (hi - lo) / 0.02)) + 1)
            a = self.particles[:, 2:3] + np.linspace(lo, hi, k)[None, :]
            d = self.field.at(self.particles[:, 0:1] + r * np.cos(a), self.particles[:, 1:2] + r * np.sin(a))
            explained &= d.min(axis=1) <= self.config.bump_tolerance
        if explained.all():
            return
        w = self.weights * np.where(explained, 1.0, self.config.bump_unexplained_weight)
        self.weights = w / w.sum()
        self._remember_estimate()

    # ---------------------------------------------------------------- read-outs

    def _remember_estimate(self) -> None:
        """Keep the pose the weighted cloud says now (before resampling or injection blur the weights),
        with the odometry the particles stand at."""
        c = self.config
        x, y, th = _cluster_mean(self.particles, np.ascontiguousarray(self.weights, dtype=np.float64),
                                 c.cluster_radius, c.cluster_angle)
        self._estimate_pose = (x, y, wrap_angle(th))
        self._estimate_odom = self._odom_applied

    def estimate(self) -> tuple[float, float, float]:
        """The pose: the weighted mean (circular in heading) of the heaviest particle's cluster at the last
        update, moved on by the odometry since, as AMCL publishes its map -> odom correction."""
        pose = self._estimate_pose
        if self._estimate_odom is not None and self._odom_latest != self._estimate_odom:
            pose = compose_increment(pose, odometry_increment(self._estimate_odom, self._odom_latest))
        return pose[0], pose[1], wrap_angle(pose[2])

    def spread(self) -> tuple[float, float]:
        """(position std in m, heading std in rad) of the weighted particle cloud."""
        w = self.weights
        mx, my = w @ self.particles[:, 0], w @ self.particles[:, 1]
        pos = math.sqrt(float(w @ ((self.particles[:, 0] - mx) ** 2 + (self.particles[:, 1] - my) ** 2)))
        rbar = math.hypot(float(w @ np.sin(self.particles[:, 2])), float(w @ np.cos(self.particles[:, 2])))
        heading = math.sqrt(-2.0 * math.log(max(rbar, 1e-300)))
        return pos, heading


# --------------------------------------------------------------------------- benchmark


def bench_weighting(n_particles: int = 500, n_beams: int = 60, min_time: float = 1.0, seed: int = 0) -> dict:
    """Time the weighting kernel against the plain-Python reference in this run.

    The case is tracking in the furnished room: a 360-beam scan ray-cast on
    the map from a pose, ``n_beams`` of it used, particles a 5 cm / 3 degree
    cloud around the pose. Returns ``localiser_updates_per_s`` (weighings of
    ``n_particles`` x ``n_beams`` per second), the reference's rate and the ratio.
    """
    from discretizer.mcl_reference import log_likelihood_reference
    from robotsim.raycast import RayCaster
    from robotsim.room import load_room

    room = load_room("assets/maps/furnished.yaml")
    field = LikelihoodField.from_room(room)
    pose = (2.0, 0.8, 0.3)
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False)[:: max(1, 360 // n_beams)][:n_beams]
    ranges = RayCaster(room).cast(pose[0], pose[1], pose[2], angles, 6.0)
    rng = np.random.default_rng(seed)
    particles = np.column_stack((rng.normal(pose[0], 0.05, n_particles), rng.normal(pose[1], 0.05, n_particles),
                                 rng.normal(pose[2], math.radians(3.0), n_particles)))
    args = (0.95, 0.05, 0.05, 6.0)
    out = np.empty(n_particles)

    def rate(fn) -> float:
        best = 0.0
        deadline = time.perf_counter() + min_time
        while True:
            t0 = time.perf_counter()
            fn()
            best = max(best, 1.0 / (time.perf_counter() - t0))
            if time.perf_counter() > deadline:
                return best

    log_likelihood(particles, angles, ranges, field, *args, out=out)  # compile / load the cache
    kernel = rate(lambda: log_likelihood(particles, angles, ranges, field, *args, out=out))
    as_lists = (particles.tolist(), angles.tolist(), ranges.tolist(), field.distance.tolist())
    reference = rate(lambda: log_likelihood_reference(*as_lists, field.resolution, field.max_distance, *args))
    return {"localiser_updates_per_s": kernel, "localiser_reference_updates_per_s": reference,
            "localiser_speedup": kernel / reference, "localiser_particles": n_particles, "localiser_beams": n_beams}
