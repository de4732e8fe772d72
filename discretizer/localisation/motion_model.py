"""The motion model: sample a pose from an odometry increment (nav2 ``motion_model/differential_motion_model``).

The odometry model of Thrun et al., Probabilistic Robotics, Table 5.6: the
measured increment (rot1, trans, rot2) less Gaussian noise whose standard
deviation is the square root of the alpha1..alpha4-weighted variance (as
nav2's ``DifferentialMotionModel`` and ROS 1's ``diff-corrected``), reversing
kept as a negative translation. The same convention as
:func:`robotsim.noise.sample_odometry`, which samples one pose.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from robotsim.noise import odometry_increment, wrap_angle

MIN_TRANS_FOR_ROT1 = 0.01
"""Metres. Below this the direction of travel is noise (a turn in place wobbles the centre by a
millimetre), so rot1 is taken as 0, as nav2's DifferentialMotionModel does."""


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


def motion_increment(p0: tuple[float, float, float], p1: tuple[float, float, float]) -> tuple[float, float, float]:
    """(rot1, trans, rot2) from odometry pose p0 to p1: reverse kept as negative trans, rot1 = 0 for tiny moves."""
    rot1, trans, rot2 = odometry_increment(p0, p1)
    if abs(trans) < MIN_TRANS_FOR_ROT1:
        return 0.0, trans, wrap_angle(p1[2] - p0[2])
    return rot1, trans, rot2


def sample_motion(particles: np.ndarray, inc: tuple[float, float, float], alphas: tuple[float, float, float, float],
                  rng: np.random.Generator) -> None:
    """Move every particle (n, 3), in place, by the increment (rot1, trans, rot2) with alpha1..alpha4 noise.

    The normal draws, (n, 3) in one call, come from ``rng`` here; the numba
    kernel only moves the particles, so a seed gives the numbers of the
    plain-Python :func:`discretizer.localisation.reference.sample_motion_reference`.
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


class OdometryMotionModel:
    """The model with its alpha1..alpha4 (validated once): :meth:`apply` is :func:`sample_motion` without the
    per-call checks, for the filter's own particle array, with the same draws and arithmetic."""

    def __init__(self, alpha1: float, alpha2: float, alpha3: float, alpha4: float):
        alphas = tuple(float(a) for a in (alpha1, alpha2, alpha3, alpha4))
        if not all(math.isfinite(a) and a >= 0 for a in alphas):
            raise ValueError(f"alphas must be finite and >= 0, got {alphas!r}")
        self.alphas = alphas

    def apply(self, particles: np.ndarray, inc: tuple[float, float, float], rng: np.random.Generator) -> None:
        """Move the (n, 3) C-contiguous float64 ``particles`` in place by the finite increment ``inc``."""
        rot1, trans, rot2 = inc
        a1, a2, a3, a4 = self.alphas
        e = rng.standard_normal((particles.shape[0], 3))
        sd_r1 = math.sqrt(a1 * rot1 * rot1 + a2 * trans * trans)
        sd_tr = math.sqrt(a3 * trans * trans + a4 * (rot1 * rot1 + rot2 * rot2))
        sd_r2 = math.sqrt(a1 * rot2 * rot2 + a2 * trans * trans)
        _sample_motion(particles, e, rot1, trans, rot2, sd_r1, sd_tr, sd_r2)
