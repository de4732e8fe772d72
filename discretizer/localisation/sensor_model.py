"""The sensor model: weigh particles by a likelihood field (nav2 ``sensors/laser/likelihood_field_model``).

A beam's likelihood is z_hit N(d; 0, sigma_hit) + z_rand / range_max, d the
map's distance (:class:`~discretizer.localisation.field.LikelihoodField`) at
the beam's endpoint placed through the particle; a scan's is the product
over at most ``max_beams`` of its echoing beams, spread evenly (beams without
an echo are skipped). The per-pixel term is a table computed once per
parameter set (held as an index into its few thousand distinct values), so
a beam is a look-up. Bumper switches are evidence too: a
pressed side is explained by a particle whose map has an obstacle at that
half of the bumper arc.

What the map does not hold (people, pets, teammates, moved chairs) is met
three ways, each off unless configured:

- **Beam skip** (nav2 ``likelihood_field_model_prob.cpp``, ``do_beamskip``):
  once the filter has converged, a beam is left out for every particle when
  no more than ``beam_skip_threshold`` of the particles put its endpoint
  within ``beam_skip_distance`` of the map; if that would leave out
  ``beam_skip_error_threshold`` of the beams or more, the filter probably
  converged to a wrong pose, and every beam counts. nav2 counts every
  particle; here the fraction is estimated on at most
  ``AGREEMENT_PARTICLES`` of them, evenly strided.
- **The short-reading term** of the beam model (Thrun, Burgard & Fox,
  *Probabilistic Robotics*, Table 6.1, eq. 6.7; nav2's ``beam_model.cpp``,
  unnormalised as there): a beam whose endpoint lies ``short_min_distance``
  or more from every mapped surface is judged as the beam model judges it.
  The expected range z* is sphere-traced through the map's distance field
  from the particle along the beam; if the map's first surface lies beyond
  the reading (z < z*), something unmapped stood in the way, and the beam's
  likelihood is z_hit N(z - z*; 0, sigma_hit) + z_short lambda e^(-lambda z)
  + z_rand / range_max, the same for every particle that sees the map's
  surface behind it, instead of rewarding the particles that put the
  endpoint near some other piece of furniture. Beams ending on a mapped
  surface (nearly all, once converged) keep the field's one look-up.
- **A mask** from outside: beams the caller knows end on something else (a
  teammate's body, :mod:`discretizer.localisation.teammates`) are left out
  for every particle.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from discretizer.localisation.field import LikelihoodField


@numba.njit(cache=True)
def _log_likelihood(particles, cos_a, sin_a, ranges, index, values, far, inv_res, margin, out):  # pragma: no cover
    """out[i] = sum over beams of log(z_hit exp(-d^2 / 2 sigma^2) + z_rand / range_max), d the field at the endpoint.

    The term is looked up as ``values[index[row, column]]`` (the padded raster's table,
    ``LikelihoodField.log_beam_index``: the same expression per pixel); past its margin it is ``far``
    (d = max_distance). The endpoint's padded pixel is floor(coordinate / res + margin), taken as int() once it
    is known to be >= 0 (a floor call per beam costs a third of the kernel).
    """
    n_y, n_x = index.shape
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
                total += values[index[int(fy), int(fx)]]
            else:
                total += far
        out[i] = total


@numba.njit(cache=True)
def _pairwise_block(a, lo, n):  # pragma: no cover
    """NumPy's pairwise sum of a block of at most 128: a running sum below 8, else eight running sums combined
    in pairs, then the rest added one by one."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = lo + 8
    end = lo + n - n % 8
    while i < end:
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < lo + n:
        res += a[i]
        i += 1
    return res


@numba.njit(cache=True)
def _pairwise_sum(a, lo, n):  # pragma: no cover
    """a[lo:lo + n] summed as NumPy sums a contiguous float64 array, so the total is NumPy's to the last bit:
    blocks of up to 128 (:func:`_pairwise_block`), a longer span split in two halves (the first a multiple of
    8) whose sums are added. The halving is walked with a stack, not by recursion (numba's cache cannot
    hold a recursive kernel)."""
    span_lo = np.empty(64, dtype=np.int64)
    span_n = np.empty(64, dtype=np.int64)
    stage = np.empty(64, dtype=np.int64)  # 0: split it, 1: its second half is due, 2: add its halves
    sums = np.empty(64)
    top = 0
    span_lo[0], span_n[0], stage[0] = lo, n, 0
    k = 0  # sums held
    while top >= 0:
        lo_t, n_t = span_lo[top], span_n[top]
        if n_t <= 128:
            sums[k] = _pairwise_block(a, lo_t, n_t)
            k += 1
            top -= 1
            continue
        half = n_t // 2
        half -= half % 8
        if stage[top] == 0:
            stage[top] = 1
            top += 1
            span_lo[top], span_n[top], stage[top] = lo_t, half, 0
        elif stage[top] == 1:
            stage[top] = 2
            top += 1
            span_lo[top], span_n[top], stage[top] = lo_t + half, n_t - half, 0
        else:
            k -= 1
            sums[k - 1] = sums[k - 1] + sums[k]
            top -= 1
    return sums[0]


@numba.njit(cache=True)
def _weigh(particles, angles, ranges, index, values, far, inv_res, margin, prior, loglik, out):  # pragma: no cover
    """The sensor update: loglik by :func:`_log_likelihood`, out = prior * likelihood, normalised; returns the
    log of the likelihood's average under the prior. The products are divided by the largest before they are
    summed (NumPy's summation, :func:`_pairwise_sum`), so nothing underflows."""
    m = angles.shape[0]
    cos_a = np.empty(m)
    sin_a = np.empty(m)
    for j in range(m):
        cos_a[j] = math.cos(angles[j])
        sin_a[j] = math.sin(angles[j])
    _log_likelihood(particles, cos_a, sin_a, ranges, index, values, far, inv_res, margin, loglik)
    n = out.shape[0]
    top = -math.inf
    for i in range(n):
        out[i] = math.log(prior[i]) + loglik[i]
        top = max(top, out[i])
    for i in range(n):
        out[i] = math.exp(out[i] - top)
    total = _pairwise_sum(out, 0, n)
    for i in range(n):
        out[i] = out[i] / total
    return top + math.log(total)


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
def _expected_range(x, y, bx, by, limit, march, inv_res):  # pragma: no cover
    """Distance along the unit direction (bx, by) from (x, y) to the first occupied pixel of the room or its
    edge, at most ``limit``: sphere tracing on ``march`` (``LikelihoodField.march_steps``)."""
    n = march.shape[0]
    t = 0.0
    while t < limit:
        px = x + t * bx
        py = y + t * by
        if px < 0.0 or py < 0.0:
            return t
        ix = int(px * inv_res)
        iy = int(py * inv_res)
        if ix >= n or iy >= n:
            return t
        step = march[iy, ix]
        if step < 0.0:
            return t
        t += step
    return limit


@numba.njit(cache=True)
def _beam_terms(particles, cos_a, sin_a, ranges, log_table, far, inv_res, margin, march, fast_above, z_hit, z_short,
                lam, z_rand_density, inv_2s2, trace_past, terms):  # pragma: no cover
    """terms[i, j]: beam j's log-likelihood for particle i: the field's look-up, or, where that is at most
    ``fast_above`` (the endpoint off the map's surfaces), the beam model's with its short-reading term when
    the map's surface along the beam lies beyond the reading (sphere-traced up to ``trace_past`` past it)."""
    n_y, n_x = log_table.shape
    for i in range(particles.shape[0]):
        x = particles[i, 0]
        y = particles[i, 1]
        c = math.cos(particles[i, 2])
        s = math.sin(particles[i, 2])
        for j in range(ranges.shape[0]):
            bx = c * cos_a[j] - s * sin_a[j]
            by = s * cos_a[j] + c * sin_a[j]
            z = ranges[j]
            fx = (x + z * bx) * inv_res + margin
            fy = (y + z * by) * inv_res + margin
            if 0.0 <= fx < n_x and 0.0 <= fy < n_y:
                term = log_table[int(fy), int(fx)]
            else:
                term = far
            if term <= fast_above:
                expected = _expected_range(x, y, bx, by, z + trace_past, march, inv_res)
                if expected > z:
                    dz = z - expected
                    term = math.log(z_hit * math.exp(-dz * dz * inv_2s2) + z_short * lam * math.exp(-lam * z)
                                    + z_rand_density)
            terms[i, j] = term


@numba.njit(cache=True)
def _skip_beams(particles, stride, cos_a, sin_a, ranges, log_table, far, inv_res, margin, above, threshold,
                error_threshold, use):  # pragma: no cover
    """nav2's beam skip, in place on ``use``: a kept beam is left out when no more than ``threshold`` of the
    particles 0, stride, 2 stride, ... put its endpoint near the map (its field term above ``above``), unless
    that would leave out ``error_threshold`` of the kept beams or more (then none is)."""
    n_y, n_x = log_table.shape
    m = ranges.shape[0]
    counts = np.zeros(m, dtype=np.int64)
    looked = 0
    for i in range(0, particles.shape[0], stride):
        looked += 1
        x = particles[i, 0]
        y = particles[i, 1]
        c = math.cos(particles[i, 2])
        s = math.sin(particles[i, 2])
        for j in range(m):
            if not use[j]:
                continue
            fx = (x + ranges[j] * (c * cos_a[j] - s * sin_a[j])) * inv_res + margin
            fy = (y + ranges[j] * (s * cos_a[j] + c * sin_a[j])) * inv_res + margin
            term = log_table[int(fy), int(fx)] if 0.0 <= fx < n_x and 0.0 <= fy < n_y else far
            if term > above:
                counts[j] += 1
    kept = 0
    skipped = 0
    for j in range(m):
        if use[j]:
            kept += 1
            if counts[j] <= threshold * looked:
                skipped += 1
    if skipped >= error_threshold * kept:
        return
    for j in range(m):
        if use[j] and counts[j] <= threshold * looked:
            use[j] = False


@numba.njit(cache=True, fastmath=True)
def _loglik_kept(particles, angles, ranges, masked, log_table, far, inv_res, margin, skip, stride, above,
                 threshold, error_threshold, out):  # pragma: no cover
    """out[i]: the beams' summed log term (as :func:`_log_likelihood`) over the beams not ``masked`` (and,
    with ``skip``, not left out by :func:`_skip_beams`); returns how many beams counted.

    The beams are kept compacted and pre-scaled to pixels (each endpoint is the particle's pixel plus the
    beam's vector turned by its heading), and the arithmetic may be reordered (``fastmath``): a quarter
    faster than the one-kernel field, whose numbers it gives to rounding."""
    n_y, n_x = log_table.shape
    m = ranges.shape[0]
    cos_a = np.cos(angles)
    sin_a = np.sin(angles)
    use = np.empty(m, dtype=np.bool_)
    for j in range(m):
        use[j] = not masked[j]
    if skip:
        _skip_beams(particles, stride, cos_a, sin_a, ranges, log_table, far, inv_res, margin, above, threshold,
                    error_threshold, use)
    used = 0
    for j in range(m):
        if use[j]:
            used += 1
    bx = np.empty(used)
    by = np.empty(used)
    k = 0
    for j in range(m):
        if use[j]:
            bx[k] = cos_a[j] * ranges[j] * inv_res
            by[k] = sin_a[j] * ranges[j] * inv_res
            k += 1
    lim_x = float(n_x)
    lim_y = float(n_y)
    for i in range(particles.shape[0]):
        x = particles[i, 0] * inv_res + margin
        y = particles[i, 1] * inv_res + margin
        c = math.cos(particles[i, 2])
        s = math.sin(particles[i, 2])
        total = 0.0
        for j in range(used):
            fx = x + (c * bx[j] - s * by[j])
            fy = y + (s * bx[j] + c * by[j])
            if 0.0 <= fx < lim_x and 0.0 <= fy < lim_y:
                total += log_table[int(fy), int(fx)]
            else:
                total += far
        out[i] = total
    return used


@numba.njit(cache=True)
def _sum_kept(terms, use, out):  # pragma: no cover
    """out[i]: the sum of terms[i, j] over the beams with ``use`` True; returns how many they are."""
    used = 0
    for j in range(terms.shape[1]):
        if use[j]:
            used += 1
    for i in range(terms.shape[0]):
        total = 0.0
        for j in range(terms.shape[1]):
            if use[j]:
                total += terms[i, j]
        out[i] = total
    return used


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
    index, values, far = field.log_beam_index(z_hit, float(z_rand) / float(range_max), sigma_hit)
    _log_likelihood(particles, np.cos(angles), np.sin(angles), ranges, index, values, far, field.inv_resolution,
                    float(field.margin), out)
    return out


class LikelihoodFieldModel:
    """The sensor model of one map and one parameter set (``config``: an
    :class:`~discretizer.localisation.config.MCLConfig`; ``spec``: the robot's data sheet, for its bumper)."""

    AGREEMENT_PARTICLES = 20
    """Beam skip estimates the fraction of particles that explain a beam on at most this many of them."""

    def __init__(self, field: LikelihoodField, spec, config):
        self.field = field
        self.spec = spec
        self.config = config
        self._terms: dict[tuple[float, float], float] = {}
        self._no_mask = np.zeros(config.max_beams, dtype=np.bool_)

    def beams(self, scan) -> tuple[np.ndarray, np.ndarray]:
        """At most ``max_beams`` of the scan's echoing beams, spread evenly: (angles, ranges)."""
        angles = np.ascontiguousarray(scan.angles, dtype=np.float64)
        ranges = np.ascontiguousarray(scan.ranges, dtype=np.float64)
        if angles.shape != ranges.shape or angles.ndim != 1:
            raise ValueError(f"scan {scan.sensor!r}: angles and ranges differ in shape")
        k = self.config.max_beams
        out_a, out_r = np.empty(k), np.empty(k)
        m = _even_beams(angles, ranges, float(scan.range_min), float(scan.range_max), k, out_a, out_r)
        return out_a[:m], out_r[:m]

    def score(self, particles: np.ndarray, angles, ranges, range_max: float, out=None) -> np.ndarray:
        """Each particle's log-likelihood of the beams."""
        c = self.config
        return log_likelihood(particles, angles, ranges, self.field, c.z_hit, c.z_rand, c.sigma_hit, range_max, out)

    @property
    def legacy(self) -> bool:
        """Neither the short-reading term nor beam skip: :meth:`weigh`'s one kernel serves (with no mask)."""
        return self.config.z_short <= 0 and not self.config.beam_skip

    def weigh(self, particles: np.ndarray, prior: np.ndarray, angles: np.ndarray, ranges: np.ndarray,
              range_max: float, loglik: np.ndarray) -> tuple[np.ndarray, float]:
        """The one-kernel likelihood field on every beam: (the prior times the beams' likelihood, normalised;
        the log of the beams' average likelihood under the prior). ``particles`` C-contiguous float64;
        ``loglik`` receives each particle's log-likelihood."""
        c = self.config
        f = self.field
        index, values, far = f.log_beam_index(c.z_hit, c.z_rand / float(range_max), c.sigma_hit)
        w = np.empty(particles.shape[0])
        log_norm = _weigh(particles, angles, ranges, index, values, far, f.inv_resolution, float(f.margin),
                          np.ascontiguousarray(prior, dtype=np.float64), loglik, w)
        return w, log_norm

    def log_likelihoods(self, particles: np.ndarray, angles: np.ndarray, ranges: np.ndarray, range_max: float,
                        out: np.ndarray, mask: np.ndarray | None = None, converged: bool = False) -> int:
        """Each particle's log-likelihood of the beams that count, into ``out``; returns how many counted (0:
        none). ``mask``: beams to leave out (True); ``converged``: the filter has converged, so beam skip
        applies (when configured). The short-reading term applies when configured."""
        c = self.config
        f = self.field
        density = c.z_rand / float(range_max)
        table, far = f.log_beam_table(c.z_hit, density, c.sigma_hit)
        m = len(ranges)
        masked = self._no_mask[:m] if mask is None else np.ascontiguousarray(mask, dtype=np.bool_)
        skip = bool(c.beam_skip and converged)
        stride = max(1, -(-particles.shape[0] // self.AGREEMENT_PARTICLES))
        above = self._term(c.beam_skip_distance, density) if skip else 0.0
        if c.z_short <= 0:
            return int(_loglik_kept(particles, angles, ranges, masked, table, far, f.inv_resolution,
                                    float(f.margin), skip, stride, above, c.beam_skip_threshold,
                                    c.beam_skip_error_threshold, out))
        cos_a, sin_a = np.cos(angles), np.sin(angles)
        use = ~masked
        if skip:
            _skip_beams(particles, stride, cos_a, sin_a, ranges, table, far, f.inv_resolution, float(f.margin), above,
                        c.beam_skip_threshold, c.beam_skip_error_threshold, use)
        terms = np.empty((particles.shape[0], m))
        _beam_terms(particles, cos_a, sin_a, ranges, table, far, f.inv_resolution, float(f.margin), f.march_steps(),
                    self._term(c.short_min_distance, density), c.z_hit, c.z_short, c.lambda_short, density,
                    1.0 / (2.0 * c.sigma_hit * c.sigma_hit), 4.0 * c.sigma_hit, terms)
        return int(_sum_kept(terms, use, out))

    def _term(self, d: float, density: float) -> float:
        """The field's log term at distance d (cached: a threshold on the table's values)."""
        key = (d, density)
        got = self._terms.get(key)
        if got is None:
            c = self.config
            got = self._terms[key] = self.field.log_term(d, c.z_hit, density, c.sigma_hit)
        return got

    def bump_explained(self, particles: np.ndarray, left: bool, right: bool) -> np.ndarray:
        """(n,) bool: the particle's map has an obstacle within ``bump_tolerance`` of every pressed side's half
        of the bumper arc (at the body radius)."""
        half = self.spec.bumper_arc / 2.0
        r = self.spec.radius
        explained = np.ones(particles.shape[0], dtype=bool)
        for pressed, lo, hi in ((left, 0.0, half), (right, -half, 0.0)):
            if not pressed:
                continue
            # Points every ~2 cm along the half arc.
            k = max(3, int(math.ceil(r * (hi - lo) / 0.02)) + 1)
            a = particles[:, 2:3] + np.linspace(lo, hi, k)[None, :]
            d = self.field.at(particles[:, 0:1] + r * np.cos(a), particles[:, 1:2] + r * np.sin(a))
            explained &= d.min(axis=1) <= self.config.bump_tolerance
        return explained
