"""The localiser's parameters: one record that the motion model, the sensor model, the filter and the gate read.

Each field's reason, against the AMCL / nav2 defaults, is in docs/BRIDGE.md ("Localisation").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields


@dataclass(frozen=True)
class MCLConfig:
    """Parameters of the localiser (see the package docstring for which part reads which)."""

    n_particles: int = 300
    """Particles: the fixed count, or with KLD sampling the count a known start pose begins with."""
    kld_err: float = 0.0
    """KLD sampling's bound epsilon on the sampled distribution's error (Fox 2003; AMCL's pf_err, 0.01-0.05):
    > 0 adapts the count at each resampling between ``min_particles`` and ``max_particles``; 0 keeps it fixed."""
    kld_z: float = 2.326
    """The upper standard normal quantile z_(1-delta) of that bound (2.326: delta = 0.01)."""
    min_particles: int = 200
    """Fewest particles KLD sampling keeps (nav2 500; 100 set off spurious recoveries in the converged bench)."""
    max_particles: int = 2000
    """Most particles KLD sampling draws (nav2 2000)."""
    kld_bin_xy: float = 0.25
    """KLD sampling's histogram bins: this (m) in x and y ... (AMCL 0.5)."""
    kld_bin_theta: float = 0.1745
    """... and this (rad) in heading (AMCL 10 degrees)."""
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
    """The update gate: odometry distance (m) since the last filter update that calls for the next."""
    update_min_a: float = 0.5
    """The update gate: odometry rotation (rad) since the last filter update that calls for the next."""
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
    cluster_by_mass: bool = False
    """The estimate's cluster is centred on the particle whose neighbourhood (``cluster_radius``, ``cluster_angle``)
    holds the most weight, as AMCL reports the cluster of the largest total weight (False: on the heaviest particle,
    which after an injection may be one lone random pose that scored a little better than the robot's cloud, the
    estimate jumping metres for a scan or two; the planner's robot sets it, ``discretizer.planner.planner_mcl``)."""
    bump_tolerance: float = 0.03
    """A pressed bumper is explained when the map has an obstacle within this (m) of the bumper's arc."""
    bump_unexplained_weight: float = 0.05
    """Weight factor of a particle whose map has nothing at a pressed bumper's arc."""
    bump_onset: bool = False
    """A pressed bumper weighs the particles once, when a switch closes, and leaves the scans' update gate where the
    last scan put it (False: every control period it stays pressed, each period a filter event that restarts the
    gate, so a bumper held pressed against something starves the filter of scans while the weights collapse onto the
    particles whose map has an obstacle there, docs/COVERAGE.md; the planner's robot sets it,
    ``discretizer.planner.planner_mcl``)."""
    z_short: float = 0.0
    """Weight of the beam model's short-reading term for beams ending off the map's surfaces (0: off; Thrun et
    al. Table 6.1; nav2's beam model 0.05)."""
    lambda_short: float = 0.1
    """Rate (1/m) of the short-reading term's exponential (nav2 0.1)."""
    short_min_distance: float = 0.05
    """A beam is judged by the beam model when its endpoint lies this far (m) or more from every mapped surface."""
    beam_skip: bool = False
    """nav2's beam skip: once converged, leave out the beams most particles cannot explain (nav2: off)."""
    beam_skip_distance: float = 0.15
    """A particle explains a beam when its endpoint lies within this (m) of the map (nav2 0.5, a distance that
    in a 4 m room explains a person too: measured, it leaves the estimate lost where 0.15 keeps it)."""
    beam_skip_threshold: float = 0.5
    """A beam counts when more than this fraction of the particles explain it (nav2 0.3)."""
    beam_skip_error_threshold: float = 0.9
    """If this fraction of the beams or more would be left out, all count: a wrong pose, not a crowd (nav2 0.9)."""
    converged_distance: float = 0.5
    """The filter has converged when every particle lies within this (m) of the particles' mean in x and y
    (nav2's ``pf`` dist_threshold 0.5)."""

    def validate(self) -> MCLConfig:
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"MCLConfig.{f.name} must be a finite number >= 0, got {v!r}")
        for name in ("n_particles", "max_beams", "resample_interval", "recovery_candidates", "recovery_min_beams",
                     "min_particles", "max_particles"):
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
        if self.kld_err > 0:
            if not self.min_particles <= self.n_particles <= self.max_particles:
                raise ValueError("MCLConfig: KLD sampling needs min_particles <= n_particles <= max_particles")
            if not (self.kld_z > 0 and self.kld_bin_xy > 0 and self.kld_bin_theta > 0):
                raise ValueError("MCLConfig.kld_z, kld_bin_xy and kld_bin_theta must be > 0")
        if self.beam_skip_threshold > 1 or self.beam_skip_error_threshold > 1:
            raise ValueError("MCLConfig.beam_skip_threshold and beam_skip_error_threshold are fractions in [0, 1]")
        return self


SHORT_READING_WEIGHT = 0.05
"""``z_short`` when the short-reading term is switched on (``--short-readings``; nav2's beam model z_short)."""

LEGACY_CONFIG = MCLConfig()
"""The localiser with none of KLD sampling, beam skip and the short-reading term (a fixed 300 particles, the
one-kernel likelihood field): the benchmark's same-run reference and the lone robot's bit-for-bit pin."""
