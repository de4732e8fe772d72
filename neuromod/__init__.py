"""The paper's model: coverage grid, SARSA(lambda), GRN neuromodulation, evolution."""

from basekit.interrupt import stop_early

stop_early("neuromod")  # a signal while the command line imports is one line, not a traceback

from basekit.version import __version__  # noqa: E402,F401 (the package metadata is its one source)


def _register_envs() -> None:
    # Entry-point strings: registering imports neither environment module.
    from gymnasium.envs.registration import register, registry

    if "neuromod/GridCoverage-v0" not in registry:
        register(id="neuromod/GridCoverage-v0", entry_point="neuromod.env_grid:GridCoverageEnv",
                 max_episode_steps=None)
    if "neuromod/PhysicsCoverage-v0" not in registry:
        register(id="neuromod/PhysicsCoverage-v0", entry_point="discretizer.env_physics:PhysicsCoverageEnv")


_register_envs()
