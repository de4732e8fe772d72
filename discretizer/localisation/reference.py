"""Slow, obvious plain-Python versions of the localiser's numba kernels: the yardstick for tests and the benchmark.

Same contracts as :func:`discretizer.localisation.sensor_model.log_likelihood`,
:func:`discretizer.localisation.particle_filter.low_variance_resample`,
:func:`discretizer.localisation.motion_model.sample_motion`, the sensor model's
beam subsample, beam skip and short-reading term, the filter's cluster mean
and KLD sampling, written as loops over lists; from the same inputs (and the
same random draws) they give the same weights and poses, to float rounding,
and the same indices and beams.
"""

from __future__ import annotations

import math


def field_distance(dist, res: float, max_d: float, x: float, y: float) -> float:
    """The likelihood field at (x, y): the room pixel's value; outside the room the distance from the centre
    of the pixel holding the point to the room, for pixels within max_d of it, and max_d past them."""
    n_y, n_x = len(dist), len(dist[0])
    margin = math.ceil(max_d / res)
    # The pixel convention of discretizer.localisation.field: floor(coordinate / res + margin) - margin.
    ix = math.floor(x * (1.0 / res) + margin) - margin
    iy = math.floor(y * (1.0 / res) + margin) - margin
    if 0 <= ix < n_x and 0 <= iy < n_y:
        return float(dist[iy][ix])
    if not (-margin <= ix < n_x + margin and -margin <= iy < n_y + margin):
        return max_d
    cx, cy = (ix + 0.5) * res, (iy + 0.5) * res
    size = n_x * res
    ox = max(0.0, -cx, cx - size)
    oy = max(0.0, -cy, cy - size)
    return min(math.sqrt(ox * ox + oy * oy), max_d)


def log_likelihood_reference(particles, angles, ranges, dist, res, max_d, z_hit, z_rand, sigma_hit, range_max):
    """Per particle: the sum over beams of log(z_hit * exp(-d^2 / (2 sigma^2)) + z_rand / range_max)."""
    out = []
    for x, y, th in particles:
        total = 0.0
        for a, r in zip(angles, ranges):
            # The same arithmetic as the kernel: the body-frame beam rotated by the heading.
            ca, sa = math.cos(a), math.sin(a)
            c, s = math.cos(th), math.sin(th)
            ex = x + r * (c * ca - s * sa)
            ey = y + r * (s * ca + c * sa)
            d = field_distance(dist, res, max_d, ex, ey)
            total += math.log(z_hit * math.exp(-d * d / (2.0 * sigma_hit * sigma_hit)) + z_rand / range_max)
        out.append(total)
    return out


def low_variance_reference(weights, u: float, n: int):
    """Thrun et al. Table 4.4: one draw r = u / n, then n equally spaced pointers along the cumulative weights."""
    step = 1.0 / n
    r = u * step
    c = weights[0]
    i = 0
    out = []
    for m in range(n):
        target = r + m * step
        while target > c and i < len(weights) - 1:
            i += 1
            c += weights[i]
        out.append(i)
    return out


def even_beams_reference(angles, ranges, range_min: float, range_max: float, k: int):
    """The beams with an echo in [range_min, range_max], then at most k of them: those of rank (i * m) // k."""
    echoes = [(a, r) for a, r in zip(angles, ranges)
              if math.isfinite(a) and math.isfinite(r) and range_min <= r <= range_max]
    m = len(echoes)
    picked = echoes if m <= k else [echoes[(i * m) // k] for i in range(k)]
    return [a for a, _ in picked], [r for _, r in picked]


def sample_motion_reference(particles, normals, inc, alphas):
    """Thrun et al. Table 5.6, one particle at a time: each (x, y, theta) moved by (rot1, trans, rot2) less its
    three standard normals times the square roots of the alpha-weighted variances; heading wrapped."""
    rot1, trans, rot2 = inc
    a1, a2, a3, a4 = alphas
    sd_r1 = math.sqrt(a1 * rot1 ** 2 + a2 * trans ** 2)
    sd_tr = math.sqrt(a3 * trans ** 2 + a4 * (rot1 ** 2 + rot2 ** 2))
    sd_r2 = math.sqrt(a1 * rot2 ** 2 + a2 * trans ** 2)
    out = []
    for (x, y, th), (e1, e2, e3) in zip(particles, normals):
        r1, tr, r2 = rot1 - e1 * sd_r1, trans - e2 * sd_tr, rot2 - e3 * sd_r2
        out.append([x + tr * math.cos(th + r1), y + tr * math.sin(th + r1),
                    (th + r1 + r2 + math.pi) % (2 * math.pi) - math.pi])
    return out


def _neighbours(particles, weights, centre, radius: float, angle: float):
    """(weight, x, y, heading difference) of the particles within radius and angle of particle ``centre``."""
    bx, by, bth = particles[centre]
    members = []
    for (x, y, th), w in zip(particles, weights):
        dth = (th - bth + math.pi) % (2 * math.pi) - math.pi
        if math.hypot(x - bx, y - by) <= radius and abs(dth) <= angle:
            members.append((w, x, y, dth))
    return members


def cluster_mean_reference(particles, weights, radius: float, angle: float, by_mass: bool = False):
    """The heaviest particle (the first of equals), or with ``by_mass`` the particle of non-zero weight whose
    neighbours (within radius and angle, itself too) weigh the most (the first of equals), the particles within
    radius and angle of it, and their weighted mean: position by weight, heading as the centre's plus the angle of
    the weighted mean of the unit vectors of the headings' differences from it (wrapped to [-pi, pi))."""
    if by_mass:
        mass = [sum(m[0] for m in _neighbours(particles, weights, i, radius, angle)) if weights[i] > 0 else -1.0
                for i in range(len(weights))]
        best = max(range(len(weights)), key=lambda i: (mass[i], -i))
    else:
        best = max(range(len(weights)), key=lambda i: (weights[i], -i))
    bth = particles[best][2]
    members = _neighbours(particles, weights, best, radius, angle)
    total = sum(w for w, _, _, _ in members)
    mx = sum(w * x for w, x, _, _ in members) / total
    my = sum(w * y for w, _, y, _ in members) / total
    sin_sum = sum(w * math.sin(d) for w, _, _, d in members)
    cos_sum = sum(w * math.cos(d) for w, _, _, d in members)
    th = bth + math.atan2(sin_sum, cos_sum)
    return mx, my, (th + math.pi) % (2 * math.pi) - math.pi


def _beam_term(d: float, z_hit: float, z_rand_density: float, sigma_hit: float) -> float:
    return math.log(z_hit * math.exp(-d * d / (2.0 * sigma_hit * sigma_hit)) + z_rand_density)


def _endpoint(x, y, th, a, r):
    ca, sa = math.cos(a), math.sin(a)
    c, s = math.cos(th), math.sin(th)
    return x + r * (c * ca - s * sa), y + r * (s * ca + c * sa)


def beam_skip_reference(particles, angles, ranges, masked, dist, res, max_d, skip_distance: float,
                        threshold: float, error_threshold: float, stride: int = 1):
    """nav2 AMCL's beam skip (``likelihood_field_model_prob.cpp``), as a list of kept beams: a beam not
    ``masked`` counts when more than ``threshold`` of the particles 0, stride, 2 stride, ... put its endpoint
    closer than ``skip_distance`` to the map; if ``error_threshold`` of the unmasked beams or more would be
    left out, every unmasked beam counts (the filter converged to a wrong pose)."""
    looked = particles[::stride]
    use = [not m for m in masked]
    counts = [0] * len(ranges)
    for x, y, th in looked:
        for j, (a, r) in enumerate(zip(angles, ranges)):
            if use[j] and field_distance(dist, res, max_d, *_endpoint(x, y, th, a, r)) < skip_distance:
                counts[j] += 1
    kept = [j for j in range(len(ranges)) if use[j]]
    skipped = [j for j in kept if counts[j] <= threshold * len(looked)]
    if len(skipped) >= error_threshold * len(kept):
        return kept
    return [j for j in kept if j not in skipped]


def expected_range_reference(occupied, res: float, x: float, y: float, bx: float, by: float, limit: float,
                             step: float = 1e-4) -> float:
    """Distance along the unit direction (bx, by) from (x, y) to the first occupied pixel or the room's edge,
    at most ``limit``, by small steps (the exact first crossing, to ``step``)."""
    n_y, n_x = len(occupied), len(occupied[0])
    t = 0.0
    while t < limit:
        px, py = x + t * bx, y + t * by
        ix, iy = math.floor(px / res), math.floor(py / res)
        if not (0 <= ix < n_x and 0 <= iy < n_y) or occupied[iy][ix]:
            return t
        t += step
    return limit


def short_reading_reference(particles, angles, ranges, dist, res, max_d, expected, z_hit, z_short, lambda_short,
                            z_rand_density, sigma_hit, short_min_distance):
    """Per particle and beam, the beam's log-likelihood with the beam model's short-reading term (Thrun et al.,
    Table 6.1; unnormalised as nav2's ``beam_model.cpp``): the likelihood field's term where the endpoint lies
    closer than ``short_min_distance`` to the map; else, when the map's surface along the beam lies beyond
    the reading (``expected(x, y, bx, by, z)`` > z), log(z_hit N(z - z*) + z_short lambda e^(-lambda z) +
    z_rand / range_max), and the field's term when it does not."""
    out = []
    for x, y, th in particles:
        row = []
        for a, z in zip(angles, ranges):
            ex, ey = _endpoint(x, y, th, a, z)
            d = field_distance(dist, res, max_d, ex, ey)
            term = _beam_term(d, z_hit, z_rand_density, sigma_hit)
            if d >= short_min_distance:
                c, s, ca, sa = math.cos(th), math.sin(th), math.cos(a), math.sin(a)
                star = expected(x, y, c * ca - s * sa, s * ca + c * sa, z)
                if star > z:
                    dz = z - star
                    term = math.log(z_hit * math.exp(-dz * dz / (2.0 * sigma_hit * sigma_hit))
                                    + z_short * lambda_short * math.exp(-lambda_short * z) + z_rand_density)
            row.append(term)
        out.append(row)
    return out


def kld_bound_reference(k: int, n_min: int, n_max: int, err: float, z: float) -> int:
    """Fox (2003), eq. 8 (AMCL's ``pf_resample_limit``): (k - 1) / (2 err) (1 - 2/(9(k-1)) + sqrt(2/(9(k-1))) z)^3,
    rounded up, within [n_min, n_max]; n_min for one bin or none (AMCL: n_max, as it draws one by one)."""
    if k <= 1:
        return n_min
    b = 2.0 / (9.0 * (k - 1))
    n = math.ceil((k - 1) / (2.0 * err) * (1.0 - b + math.sqrt(b) * z) ** 3)
    return min(max(n, n_min), n_max)


def kld_resample_reference(weights, u: float, particles, n_min: int, n_max: int, err: float, z: float,
                           bin_xy: float, bin_theta: float):
    """KLD sampling by low-variance draws: draw n = n_min, count the (x, y, theta) histogram bins the drawn
    particles fill, and while the bound for that many bins asks for more, draw again with that many."""
    n = n_min
    while True:
        idx = low_variance_reference(weights, u, n)
        bins = {(math.floor(particles[i][0] / bin_xy), math.floor(particles[i][1] / bin_xy),
                 math.floor(((particles[i][2] + math.pi) % (2 * math.pi)) / bin_theta)) for i in idx}
        need = kld_bound_reference(len(bins), n_min, n_max, err, z)
        if need <= n:
            return idx
        n = need
