"""Localisation on the known map, in nav2 AMCL's shape: one module per part, one job each.

=====================  =====================================================================
``field``              the map's distance field (:class:`LikelihoodField`), computed once
``motion_model``       sample a pose from an odometry increment (Thrun et al. Table 5.6)
``sensor_model``       weigh a particle by the likelihood field (:class:`LikelihoodFieldModel`), bumpers too
``particle_filter``    the particles: resample, recover, estimate (:class:`ParticleFilter`)
``localiser``          the update gate and the map -> odom pose carry (:class:`MonteCarloLocaliser`)
``config``             the parameters all of them read (:class:`MCLConfig`)
``odometry``           the fused odometry the motion model is given (:class:`FusedOdometry`)
``estimators``         the control loop's pose sources on a driver (:class:`MCLEstimator`, ...)
``scan_fit``           how far one scan says the estimate is off: the shift laying it on the map (:func:`fit_scan`)
``reference``          slow, obvious plain-Python versions of the numba kernels (tests, bench)
=====================  =====================================================================

The public names below are importable from the package; each is loaded
from its module on first use, so naming the package (a command line's
choices) costs no numba import.
"""

from __future__ import annotations

import importlib

_OWNERS = {
    "LikelihoodField": "field",
    "MCLConfig": "config",
    "motion_increment": "motion_model",
    "sample_motion": "motion_model",
    "LikelihoodFieldModel": "sensor_model",
    "log_likelihood": "sensor_model",
    "ParticleFilter": "particle_filter",
    "cluster_mean": "particle_filter",
    "low_variance_resample": "particle_filter",
    "MonteCarloLocaliser": "localiser",
    "FusedOdometry": "odometry",
    "ESTIMATORS": "estimators",
    "MCLEstimator": "estimators",
    "OdometryEstimator": "estimators",
    "OracleEstimator": "estimators",
    "ScanFit": "scan_fit",
    "fit_scan": "scan_fit",
}

__all__ = sorted(_OWNERS)


def __getattr__(name: str):
    module = _OWNERS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
