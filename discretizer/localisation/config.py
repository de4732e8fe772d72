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
