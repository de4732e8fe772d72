"""Slow, obvious plain-Python versions of the localiser's numba kernels: the yardstick for tests and the benchmark.

Same contracts as :func:`discretizer.mcl.log_likelihood`,
:func:`discretizer.mcl.low_variance_resample`, :func:`discretizer.mcl.sample_motion`
and the filter's beam subsample, written as loops over lists; from the same
inputs (and the same random draws) they give the same weights and poses, to
float rounding, and the same indices and beams.
"""

from __future__ import annotations

import math


def field_distance(dist, res: float, max_d: float, x: float, y: float) -> float:
    """The likelihood field at (x, y): the pixel's value, or outside the room the distance to the room."""
    n_y, n_x = len(dist), len(dist[0])
    ix, iy = math.floor(x / res), math.floor(y / res)
    if 0 <= ix < n_x and 0 <= iy < n_y:
        return float(dist[iy][ix])
    size = n_x * res
    ox = max(0.0, -x, x - size)
    oy = max(0.0, -y, y - size)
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

