"""The sensor model: weigh particles by a likelihood field (nav2 ``sensors/laser/likelihood_field_model``).

A beam's likelihood is z_hit N(d; 0, sigma_hit) + z_rand / range_max, d the
map's distance (:class:`~discretizer.localisation.field.LikelihoodField`) at
the beam's endpoint placed through the particle; a scan's is the product
over at most ``max_beams`` of its echoing beams, spread evenly (beams without
an echo are skipped). The per-pixel term is a table computed once per
parameter set, so a beam is one look-up. Bumper switches are evidence too: a
pressed side is explained by a particle whose map has an obstacle at that
half of the bumper arc.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from discretizer.localisation.field import LikelihoodField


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


class LikelihoodFieldModel:
    """The sensor model of one map and one parameter set (``config``: an
    :class:`~discretizer.localisation.config.MCLConfig`; ``spec``: the robot's data sheet, for its bumper)."""

    def __init__(self, field: LikelihoodField, spec, config):
        self.field = field
        self.spec = spec
        self.config = config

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

    def weigh(self, particles: np.ndarray, prior: np.ndarray, angles: np.ndarray, ranges: np.ndarray,
              range_max: float, loglik: np.ndarray) -> tuple[np.ndarray, float]:
        """(the prior times the beams' likelihood, normalised; the log of the beams' average likelihood under the
        prior). ``particles`` C-contiguous float64; ``loglik`` receives each particle's log-likelihood."""
        c = self.config
        f = self.field
        table, far = f.log_beam_table(c.z_hit, c.z_rand / float(range_max), c.sigma_hit)
        prior = np.ascontiguousarray(prior, dtype=np.float64)
        w = np.empty(particles.shape[0])
        top = _weigh(particles, np.cos(angles), np.sin(angles), ranges, table, far, f.inv_resolution,
                     float(f.margin), prior, loglik, w)
        # numpy's (pairwise) sum, not the kernel's running one: the weights stay the numbers they were.
        s = w.sum()
        return w / s, top + math.log(s)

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
