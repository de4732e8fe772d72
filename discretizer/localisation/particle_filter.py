"""The particle filter: the particles and their weights; resample, recover, estimate (nav2 ``pf/``).

It knows nothing of odometry frames or gates: the localiser
(:mod:`discretizer.localisation.localiser`) tells it to move by an increment
and to weigh by beams. It resamples by the low-variance method, tracks the
short- and long-term average likelihood per beam (Thrun et al., Table 8.3)
and, when the first collapses below the second (a kidnapped robot), injects
particles drawn smartly: a large batch of random poses in the free
configuration space is scored on the current scan and the best are kept
(sensor resetting, Lenser & Veloso 2000). Its estimate is AMCL's: the
weighted mean of the heaviest particle's cluster, taken after each weighting.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from discretizer.localisation.motion_model import OdometryMotionModel
from robotsim.noise import wrap_angle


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


NEAR = 1e-9
"""A margin (relative in the squared distance, rad in heading) far beyond the exact neighbourhood tests' rounding
(about 1e-15): pairs farther than this inside or outside are decided without them (:func:`_heaviest_neighbourhood`)."""


@numba.njit(cache=True)
def _heaviest_neighbourhood(particles, weights, radius, angle):  # pragma: no cover
    """The particle whose neighbourhood (the particles within ``radius`` and ``angle`` of it, itself too) holds the
    most weight (the first of equals; only particles of non-zero weight are centres)."""
    n = particles.shape[0]
    two_pi = 2.0 * math.pi
    # Pairs inside (or outside) by a margin far beyond the exact tests' rounding skip the hypot and the heading's wrap,
    # which cost most of the kernel in a converged cloud; every pair is decided as the exact tests decide it.
    r2_in = radius * radius * (1.0 - NEAR)
    plain = math.pi - NEAR  # within this the wrap leaves a heading difference as it is, to far below NEAR
    a_in, a_out = angle - NEAR, angle + NEAR
    best, top = 0, -1.0
    for i in range(n):
        if weights[i] <= 0.0:
            continue
        xi, yi, thi = particles[i, 0], particles[i, 1], particles[i, 2]
        m = 0.0
        for k in range(n):
            dx, dy = particles[k, 0] - xi, particles[k, 1] - yi
            if abs(dx) > radius or abs(dy) > radius:  # beyond the radius already (the hypot is at least either)
                continue
            if not dx * dx + dy * dy < r2_in and not math.hypot(dx, dy) <= radius:
                continue
            d = particles[k, 2] - thi
            ad = abs(d)
            if ad < plain and ad <= a_in:
                m += weights[k]
            elif ad < plain and ad > a_out:
                continue
            elif abs((d + math.pi) % two_pi - math.pi) <= angle:
                m += weights[k]
        if m > top:
            best, top = i, m
    return best


@numba.njit(cache=True)
def _cluster_mean(particles, weights, radius, angle, by_mass):  # pragma: no cover
    """The weighted mean (circular in heading) of the particles within ``radius`` and ``angle`` of the
    heaviest one (the first of equals), or with ``by_mass`` of the one whose neighbourhood is heaviest
    (:func:`_heaviest_neighbourhood`): (x, y, theta), theta not wrapped."""
    best = _heaviest_neighbourhood(particles, weights, radius, angle) if by_mass else np.argmax(weights)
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


@numba.njit(cache=True)
def _kld_bound(k, n_min, n_max, err, z):  # pragma: no cover
    """Fox (2003): the sample size for which the KL divergence of a sampled distribution over k bins from the
    true one stays below ``err`` with probability 1 - delta (``z`` its upper normal quantile), within
    [n_min, n_max]: (k - 1) / (2 err) (1 - 2 / (9 (k - 1)) + sqrt(2 / (9 (k - 1))) z)^3."""
    if k <= 1:
        return n_min
    a = 2.0 / (9.0 * (k - 1))
    x = 1.0 - a + math.sqrt(a) * z
    n = math.ceil((k - 1) / (2.0 * err) * x * x * x)
    return int(min(max(n, n_min), n_max))


@numba.njit(cache=True)
def _count_bins(particles, idx, n, bin_xy, bin_theta, table):  # pragma: no cover
    """How many distinct (x, y, theta) histogram bins the particles idx[:n] fill; ``table`` is scratch, a power
    of two in size, more than twice n (an open-addressing set of the bins)."""
    mask = table.shape[0] - 1
    for i in range(table.shape[0]):
        table[i] = -1
    k = 0
    two_pi = 2.0 * math.pi
    for m in range(n):
        p = idx[m]
        kx = int(math.floor(particles[p, 0] / bin_xy)) + 1048576
        ky = int(math.floor(particles[p, 1] / bin_xy)) + 1048576
        kt = int(math.floor(((particles[p, 2] + math.pi) % two_pi) / bin_theta))
        key = (kx << 42) | (ky << 21) | kt
        h = (key * 6364136223846793005) & mask
        while table[h] != -1 and table[h] != key:
            h = (h + 1) & mask
        if table[h] == -1:
            table[h] = key
            k += 1
    return k


@numba.njit(cache=True)
def _kld_low_variance(weights, u, particles, n_min, n_max, err, z, bin_xy, bin_theta, table, out):  # pragma: no cover
    """KLD sampling by low-variance draws: resample n particles (n_min first), count the bins they fill, and
    while Fox's bound for that many bins asks for more, draw again with that many (at most n_max); the indices
    go to out[:n]; returns n."""
    n = n_min
    while True:
        _low_variance(weights, u, out[:n])
        need = _kld_bound(_count_bins(particles, out, n, bin_xy, bin_theta, table), n_min, n_max, err, z)
        if need <= n:
            return n
        n = need


def kld_sample_size(k: int, n_min: int, n_max: int, err: float, z: float) -> int:
    """Fox's KLD-sampling bound for ``k`` histogram bins, clipped to [n_min, n_max] (n_min for one bin)."""
    if not (err > 0 and z > 0 and 1 <= n_min <= n_max and k >= 0):
        raise ValueError("need err > 0, z > 0, 1 <= n_min <= n_max and k >= 0")
    return int(_kld_bound(int(k), int(n_min), int(n_max), float(err), float(z)))


def kld_resample(weights: np.ndarray, u: float, particles: np.ndarray, n_min: int, n_max: int, err: float, z: float,
                 bin_xy: float, bin_theta: float) -> np.ndarray:
    """KLD sampling's indices from normalised ``weights`` with one uniform ``u`` (see :func:`_kld_low_variance`)."""
    weights = np.ascontiguousarray(weights, dtype=np.float64)
    particles = np.ascontiguousarray(particles, dtype=np.float64)
    if weights.shape != (particles.shape[0],) or abs(weights.sum() - 1.0) > 1e-9 or not 0.0 <= u < 1.0:
        raise ValueError("need normalised weights, one per particle, and u in [0, 1)")
    kld_sample_size(0, n_min, n_max, err, z)  # validates the bounds
    out = np.empty(n_max, dtype=np.int64)
    table = np.empty(1 << max(4, int(2 * n_max).bit_length()), dtype=np.int64)
    n = _kld_low_variance(weights, float(u), particles, int(n_min), int(n_max), float(err), float(z),
                          float(bin_xy), float(bin_theta), table, out)
    return out[:n].copy()


@numba.njit(cache=True)
def _converged(particles, distance):  # pragma: no cover
    """Every particle within ``distance`` of the particles' mean in x and in y (nav2's pf_update_converged:
    the plain mean, as there, where the weights are uniform after each resampling)."""
    mx = my = 0.0
    n = particles.shape[0]
    for i in range(n):
        mx += particles[i, 0]
        my += particles[i, 1]
    mx /= n
    my /= n
    for i in range(particles.shape[0]):
        if abs(particles[i, 0] - mx) > distance or abs(particles[i, 1] - my) > distance:
            return False
    return True


@numba.njit(cache=True)
def _posterior(prior, loglik, particles, radius, angle, by_mass, out, estimate):  # pragma: no cover
    """Bayes' rule: out = prior * exp(loglik), normalised; estimate[:] = the cluster mean of the result
    (:func:`_cluster_mean`, theta not wrapped). Returns the log of the likelihood's average under the prior."""
    n = out.shape[0]
    top = -math.inf
    for i in range(n):
        out[i] = math.log(prior[i]) + loglik[i]
        top = max(top, out[i])
    total = 0.0
    for i in range(n):
        out[i] = math.exp(out[i] - top)
        total += out[i]
    for i in range(n):
        out[i] /= total
    x, y, th = _cluster_mean(particles, out, radius, angle, by_mass)
    estimate[0] = x
    estimate[1] = y
    estimate[2] = th
    return top + math.log(total)


def cluster_mean(particles: np.ndarray, weights: np.ndarray, radius: float, angle: float,
                 by_mass: bool = False) -> tuple[float, float, float]:
    """The estimate, from the heaviest cluster: the weighted mean (circular in heading) of the particles within
    ``radius`` (m) and ``angle`` (rad) of the heaviest one, or with ``by_mass`` of the one whose neighbourhood holds
    the most weight (AMCL reports the cluster of the largest total weight); theta wrapped."""
    particles = np.ascontiguousarray(particles, dtype=np.float64)
    weights = np.ascontiguousarray(weights, dtype=np.float64)
    if particles.ndim != 2 or particles.shape[1] != 3 or weights.shape != (particles.shape[0],):
        raise ValueError(f"need (n, 3) particles and n weights, got {particles.shape} and {weights.shape}")
    if weights.size == 0 or not np.isfinite(weights).all() or (weights < 0).any() or not weights.max() > 0:
        raise ValueError("weights must be finite, >= 0 and not all 0")
    if not (np.isfinite(particles).all() and radius >= 0 and angle >= 0):
        raise ValueError("particles must be finite and radius, angle >= 0")
    x, y, th = _cluster_mean(particles, weights, float(radius), float(angle), bool(by_mass))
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


def _uniform(n: int) -> np.ndarray:
    """n equal weights 1 / n (``np.full``'s numbers, without its Python layer: once per resampling)."""
    w = np.empty(n)
    w.fill(1.0 / n)
    return w


def _writeable_particles(particles) -> np.ndarray:
    """``particles`` as the kernels take them (C-contiguous float64), a copy only when it is not already."""
    p = np.ascontiguousarray(particles, dtype=np.float64)
    return p if p.flags.writeable else p.copy()


class ParticleFilter:
    """Particles (n, 3) in the map frame and their normalised weights, on one sensor model.

    ``sensor`` is a :class:`~discretizer.localisation.sensor_model.LikelihoodFieldModel`;
    ``radius`` bounds where a robot can stand (random poses keep its disc clear
    of the map); ``config`` an :class:`~discretizer.localisation.config.MCLConfig`;
    ``seed`` an int or ``SeedSequence``, split into one stream per use (so a
    recovery does not shift the motion noise's numbers).
    """

    def __init__(self, sensor, radius: float, config, seed=0):
        self.sensor = sensor
        self.config = config
        self.motion = OdometryMotionModel(config.alpha1, config.alpha2, config.alpha3, config.alpha4)
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        s_motion, s_resample, s_recovery, s_prior = ss.spawn(4)
        self._rng_motion = np.random.default_rng(s_motion)
        self._rng_resample = np.random.default_rng(s_resample)
        self._rng_recovery = np.random.default_rng(s_recovery)
        self._rng_prior = np.random.default_rng(s_prior)
        self._free = sensor.field.free_pixels(radius)
        if len(self._free) == 0:
            raise ValueError(f"the map has no free pose for a robot of radius {radius} m")
        n = config.n_particles
        self.particles = np.zeros((n, 3))
        self.weights = _uniform(n)
        self._loglik = np.empty(n)
        self._kld_table = np.empty(1 << max(4, int(2 * config.max_particles).bit_length()), dtype=np.int64)
        self._kld_out = np.empty(config.max_particles, dtype=np.int64)
        self._estimate_buf = np.empty(3)
        self.recoveries = 0
        """Updates at which particles were injected because the likelihood collapsed (a kidnap takes a few)."""
        self.updates = 0
        """Sensor updates done."""
        self.estimate = (0.0, 0.0, 0.0)
        """The weighted cloud's pose at the last weighting (heaviest cluster's mean, heading wrapped)."""
        self._w_slow = 0.0
        self._w_fast = 0.0
        self._global = False
        self._updates_since_resample = 0
        self._moved_since_resample = False

    # ---------------------------------------------------------------- priors

    def _random_free_poses(self, n: int, rng: np.random.Generator) -> np.ndarray:
        pix = self._free[rng.integers(len(self._free), size=n)]
        res = self.sensor.field.resolution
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

        The next update keeps the ``n_particles`` best of ``recovery_candidates``
        such poses scored on its scan: a uniform prior of that many particles,
        as AMCL's KLD sampling holds thousands while the robot is lost, without
        carrying them through every update.
        """
        self.particles = self._random_free_poses(self.config.n_particles, self._rng_prior)
        self._after_reset()
        self._global = True

    def _after_reset(self) -> None:
        n = self.config.n_particles
        self.weights = _uniform(n)
        self._remember_estimate()
        self._w_slow = self._w_fast = 0.0
        self._global = False
        self._updates_since_resample = 0
        self._moved_since_resample = False

    # ---------------------------------------------------------------- motion and sensing

    def move(self, inc: tuple[float, float, float]) -> None:
        """The motion model: every particle moved by the odometry increment (rot1, trans, rot2) with its noise."""
        self.particles = _writeable_particles(self.particles)
        self.motion.apply(self.particles, inc, self._rng_motion)
        self._moved_since_resample = True

    def converged(self) -> bool:
        """Every particle within ``converged_distance`` of the mean in x and in y (nav2's pf)."""
        return bool(_converged(self.particles, self.config.converged_distance))

    def observe(self, angles: np.ndarray, ranges: np.ndarray, range_max: float, mask=None) -> bool:
        """One sensor update on the beams (at least one; from the sensor model's ``beams``; ``mask``: beams to
        leave out): weigh, estimate, track the likelihood's averages, resample when due, inject on a collapse.
        Returns False, changing nothing, when the mask leaves no beam."""
        c = self.config
        if mask is not None:
            mask = np.asarray(mask, dtype=bool)
            if mask.all():
                return False
            if not mask.any():
                mask = None
        if not (mask is None and self.sensor.legacy):
            self.weights = np.ascontiguousarray(self.weights, dtype=np.float64)
        if self._global:
            self._global = False
            self._inject(len(self.particles), *self._kept(angles, ranges, mask), range_max)
        self.particles = _writeable_particles(self.particles)
        if len(self._loglik) != len(self.particles):
            self._loglik = np.empty(len(self.particles))
        if mask is None and self.sensor.legacy:
            self.weights, log_norm = self.sensor.weigh(self.particles, self.weights, angles, ranges, range_max,
                                                       self._loglik)
            used = len(ranges)
            self._remember_estimate()
        else:
            converged = c.beam_skip and bool(_converged(self.particles, c.converged_distance))
            used = self.sensor.log_likelihoods(self.particles, angles, ranges, range_max, self._loglik, mask,
                                               converged)
            if used == 0:
                return False
            w = np.empty(len(self.particles))
            log_norm = _posterior(np.ascontiguousarray(self.weights, dtype=np.float64), self._loglik,
                                  self.particles, c.cluster_radius, c.cluster_angle, bool(c.cluster_by_mass), w,
                                  self._estimate_buf)
            self.weights = w
            self.estimate = (float(self._estimate_buf[0]), float(self._estimate_buf[1]),
                             wrap_angle(float(self._estimate_buf[2])))
        # Average likelihood under the prior weights, per beam (a geometric mean), so the recovery's
        # averages do not depend on how many beams echoed and cannot underflow.
        per_beam = math.exp(log_norm / used)
        self._w_slow = per_beam if self._w_slow == 0.0 else self._w_slow + c.alpha_slow * (per_beam - self._w_slow)
        self._w_fast = per_beam if self._w_fast == 0.0 else self._w_fast + c.alpha_fast * (per_beam - self._w_fast)
        self.updates += 1
        self._updates_since_resample += 1
        # At rest (no motion since the last resampling) the weights accumulate instead: resampling without
        # motion noise would only thin out the cloud into copies.
        if (self._updates_since_resample >= c.resample_interval and self._moved_since_resample) or (
                self._collapsed() and used >= c.recovery_min_beams):
            # A collapse at rest is a kidnapped robot too: it must not wait for the next move to look.
            self._resample(*self._kept(angles, ranges, mask), range_max)
        return True

    @staticmethod
    def _kept(angles, ranges, mask):
        """The beams a mask keeps (all without one): what injection scores candidates on."""
        return (angles, ranges) if mask is None else (angles[~mask], ranges[~mask])

    def bump(self, explained: np.ndarray) -> bool:
        """Down-weight the particles whose map does not explain a pressed bumper (``explained`` False) by
        ``bump_unexplained_weight``; returns whether any weight changed (then the estimate is taken again)."""
        if explained.all():
            return False
        w = self.weights * np.where(explained, 1.0, self.config.bump_unexplained_weight)
        self.weights = w / w.sum()
        self._remember_estimate()
        return True

    # ---------------------------------------------------------------- resampling and recovery

    def _collapsed(self) -> bool:
        return self._w_slow > 0.0 and self._w_fast / self._w_slow < self.config.recovery_collapse

    def _resample(self, angles, ranges, range_max: float) -> None:
        c = self.config
        if c.kld_err > 0:
            # KLD sampling: as many low-variance draws as the histogram bins they fill call for.
            idx = self._kld_out
            n = _kld_low_variance(np.ascontiguousarray(self.weights, dtype=np.float64),
                                  float(self._rng_resample.random()), self.particles, c.min_particles,
                                  c.max_particles, c.kld_err, c.kld_z, c.kld_bin_xy, c.kld_bin_theta,
                                  self._kld_table, idx)
            idx = idx[:n]
        else:
            idx = np.empty(c.n_particles, dtype=np.int64)
            # The weights are normalised by construction: the kernel, without its wrapper's checks.
            _low_variance(np.ascontiguousarray(self.weights, dtype=np.float64), float(self._rng_resample.random()),
                          idx)
        n = len(idx)
        self.particles = self.particles[idx]
        self.weights = _uniform(n)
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
        if c.kld_err > 0:
            self._grow_for_injected(p_inject, angles, ranges, range_max)
        self.recoveries += 1
        # The short-term average restarts at the next update: high if the injected particles found the
        # robot (injection stops), low if not (it goes on). AMCL restarts both, which leaves a filter
        # that converged on a wrong place after one injection with a low long-term average, never to retry.
        self._w_fast = 0.0

    def _grow_for_injected(self, p_inject: float, angles, ranges, range_max: float) -> None:
        """KLD sampling when lost: AMCL draws its random poses inside the sampling loop, so they fill bins and
        the bound asks for more particles. Here the injected set's bins are counted and, while the bound asks
        for more than there are, that many more are added the same way (copies of the resampled cloud, each
        replaced with probability ``p_inject`` by the next best of one more batch of random free poses scored
        on this scan), up to ``max_particles``."""
        c = self.config
        order = None
        for _ in range(8):
            n = len(self.particles)
            k_bins = _count_bins(self.particles, np.arange(n), n, c.kld_bin_xy, c.kld_bin_theta, self._kld_table)
            need = int(_kld_bound(k_bins, c.min_particles, c.max_particles, c.kld_err, c.kld_z))
            if need <= n:
                return
            extra = self.particles[self._rng_recovery.integers(n, size=need - n)]
            k = int(self._rng_recovery.binomial(need - n, p_inject))
            if k:
                if order is None:
                    candidates = self._random_free_poses(max(c.recovery_candidates, c.max_particles),
                                                         self._rng_recovery)
                    order = candidates[np.argsort(-self.sensor.score(candidates, angles, ranges, range_max),
                                                  kind="stable")]
                take, order = order[:k], order[k:]
                extra[self._rng_recovery.choice(need - n, size=len(take), replace=False)] = take
            self.particles = np.concatenate((self.particles, extra))
            self.weights = _uniform(need)

    def _inject(self, k: int, angles, ranges, range_max: float) -> None:
        """Sensor resetting: replace k random particles by the best of many random free poses, scored on
        this scan by the same sensor model."""
        n = len(self.particles)
        m = max(self.config.recovery_candidates, k)
        candidates = self._random_free_poses(m, self._rng_recovery)
        score = self.sensor.score(candidates, angles, ranges, range_max)
        best = np.argpartition(-score, k - 1)[:k]
        slots = self._rng_recovery.choice(n, size=k, replace=False) if k < n else np.arange(n)
        self.particles[slots] = candidates[best]
        self.weights = _uniform(n)

    # ---------------------------------------------------------------- read-outs

    def _remember_estimate(self) -> None:
        """The pose the weighted cloud says now (before resampling or injection blur the weights)."""
        c = self.config
        x, y, th = _cluster_mean(self.particles, np.ascontiguousarray(self.weights, dtype=np.float64),
                                 c.cluster_radius, c.cluster_angle, bool(c.cluster_by_mass))
        self.estimate = (x, y, wrap_angle(th))

    def spread(self) -> tuple[float, float]:
        """(position std in m, heading std in rad) of the weighted particle cloud."""
        w = self.weights
        mx, my = w @ self.particles[:, 0], w @ self.particles[:, 1]
        pos = math.sqrt(float(w @ ((self.particles[:, 0] - mx) ** 2 + (self.particles[:, 1] - my) ** 2)))
        rbar = math.hypot(float(w @ np.sin(self.particles[:, 2])), float(w @ np.cos(self.particles[:, 2])))
        heading = math.sqrt(max(0.0, -2.0 * math.log(max(rbar, 1e-300))))  # rbar may round above 1
        return pos, heading
