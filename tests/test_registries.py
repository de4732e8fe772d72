"""One owner per name: every command line's controller, noise and pace choices come from the registries.

robotsim owns the classic controllers (``robotsim.controllers.CONTROLLERS``) and the noise presets
(``robotsim.noise.NOISE_PRESETS``); the bridge's registry (``discretizer.controller_registry``) adds its own. A name
registered there is accepted by every command line that takes one, and a name taken out is refused by all.
"""

import pytest

from basekit.errors import InputError
from discretizer.app.cli import build_parser as discretizer_parser
from robotsim.cli import build_parser as robotsim_parser
from tests.support import map_path

MAP = map_path("empty_room")
TRANSFER = ["transfer", "--map", MAP, "--alpha", "1", "--gamma", "1", "--lam", "1", "--out", "x"]


def _controller_flags(name: str) -> list[tuple]:
    """(parser, argv) for every flag of every command line that takes a controller's name."""
    return [(robotsim_parser, ["run", "--map", MAP, "--controller", name, "--out", "x"]),
            (robotsim_parser, ["render", "--map", MAP, "--controller", name, "--out", "x.mp4"]),
            (discretizer_parser, [*TRANSFER, "--controllers", name]),
            (discretizer_parser, [*TRANSFER, "--robots", f"agent,{name}"]),
            (discretizer_parser, ["demo", "--controllers", name])]


def _noise_flags(name: str) -> list[tuple]:
    return [(robotsim_parser, ["run", "--map", MAP, "--controller", "bounce", "--noise", name, "--out", "x"]),
            (robotsim_parser, ["drift", "--noise", name]),
            (discretizer_parser, [*TRANSFER, "--noise", name]),
            (discretizer_parser, ["demo", "--noise", name]),
            (discretizer_parser, ["kidnap-table", "--noise", name, "--out", "x"]),
            (discretizer_parser, ["transfer-table", "--noises", name, "--out", "x"]),
            (discretizer_parser, ["study", "--noise", name, "--out", "x"])]


def _pace_flags(name: str) -> list[tuple]:
    return [(discretizer_parser, [*TRANSFER, "--pace", name]), (discretizer_parser, ["demo", "--pace", name]),
            (discretizer_parser, ["study", "--pace", name, "--out", "x"])]


def _accepted(parser, argv) -> bool:
    try:
        parser().parse_args(argv)
    except InputError:
        return False
    return True


def test_a_classic_controller_registered_in_robotsim_is_accepted_everywhere(monkeypatch):
    from robotsim import controllers

    monkeypatch.setitem(controllers.CONTROLLERS, "zigzag", controllers.RandomBounce)
    assert all(_accepted(p, argv) for p, argv in _controller_flags("zigzag"))
    monkeypatch.delitem(controllers.CONTROLLERS, "spiral")
    assert not any(_accepted(p, argv) for p, argv in _controller_flags("spiral"))
    assert all(_accepted(p, argv) for p, argv in _controller_flags("wall"))


def test_a_noise_preset_registered_in_robotsim_is_accepted_everywhere(monkeypatch):
    from robotsim import noise

    monkeypatch.setitem(noise.NOISE_PRESETS, "carpet", noise.NOISE_PRESETS["realistic"])
    assert all(_accepted(p, argv) for p, argv in _noise_flags("carpet"))
    monkeypatch.delitem(noise.NOISE_PRESETS, "mild")
    assert not any(_accepted(p, argv) for p, argv in _noise_flags("mild"))


def test_the_default_noises_and_controllers_are_the_registries(monkeypatch):
    from robotsim import controllers, noise

    monkeypatch.setitem(noise.NOISE_PRESETS, "carpet", noise.NOISE_PRESETS["realistic"])
    monkeypatch.setitem(controllers.CONTROLLERS, "zigzag", controllers.RandomBounce)
    from discretizer.app.cli import _noises_of

    assert _noises_of(discretizer_parser().parse_args(["transfer-table", "--out", "x"]))[-1] == "carpet"
    args = discretizer_parser().parse_args(TRANSFER)
    from basekit.flags import config_from_args
    from discretizer.transfer_config import TransferConfig

    assert config_from_args(TransferConfig, args).resolved().controllers[-1] == "zigzag"


def _disguised_bounce(setting):
    """A bridge controller for the test: robotsim's bounce, made from what the bridge hands a controller."""
    from robotsim.controllers import make_controller

    assert setting.obstacles.shape == (setting.room.n_cells, setting.room.n_cells) and setting.hardware == "lidar"
    return make_controller("bounce", setting.robot)


def test_a_bridge_controller_is_one_registration(monkeypatch):
    from discretizer import controller_registry
    from discretizer.app.transfer import transfer
    from discretizer.transfer_config import TransferConfig

    monkeypatch.setitem(controller_registry.BRIDGE_CONTROLLERS, "disguised", f"{__name__}:_disguised_bounce")
    assert all(_accepted(p, argv) for p, argv in _controller_flags("disguised")[2:])
    assert not any(_accepted(p, argv) for p, argv in _controller_flags("disguised")[:2])  # robotsim runs its own
    r = transfer(TransferConfig(map=MAP, alpha=1.0, gamma=0.1, lam=1.0, episodes=2, steps=4,
                                controllers=("bounce", "disguised")))
    assert r["controllers"]["disguised"] == r["controllers"]["bounce"]
    with pytest.raises(InputError, match="disguised"):
        controller_registry.make_bridge_controller("roomba", None)


def test_a_name_has_one_owner(monkeypatch):
    from discretizer import controller_registry

    assert set(controller_registry.controller_names()) >= set(controller_registry.classic_names())
    monkeypatch.setitem(controller_registry.BRIDGE_CONTROLLERS, "bounce", f"{__name__}:_disguised_bounce")
    with pytest.raises(ValueError, match="registered twice"):
        controller_registry.controller_names()


def test_a_pace_registered_for_the_planner_is_accepted_everywhere(monkeypatch):
    from discretizer import pace

    monkeypatch.setitem(pace.PACES, "gentle", pace.CAUTIOUS)
    assert all(_accepted(p, argv) for p, argv in _pace_flags("gentle"))
    monkeypatch.delitem(pace.PACES, "motors")
    assert not any(_accepted(p, argv) for p, argv in _pace_flags("motors"))
    assert discretizer_parser().parse_args(TRANSFER).pace == pace.DEFAULT_PACE


def test_a_classic_controller_registered_in_robotsim_has_its_column_in_the_transfer_table(monkeypatch):
    from discretizer.app.cli import table_jobs
    from discretizer.app.report import table_markdown
    from discretizer.transfer_config import TransferConfig
    from robotsim import controllers

    monkeypatch.setitem(controllers.CONTROLLERS, "zigzag", controllers.RandomBounce)
    (job, *_) = table_jobs([MAP], ["none"], ["lidar"], TransferConfig(alpha=1.0, gamma=0.1, lam=1.0))
    assert job.controllers[-1] == "zigzag"  # the table runs it ...
    row = {"map": MAP, "noise": "none", "sensing": "lidar", "estimator": "mcl", "learn_online": False,
           "grid_cell_coverage": 0.5, "physics_cell_coverage": 0.4, "transfer_ratio": 0.8,
           "primitive_success_rate": 0.9, "localisation_error_mean_m": 0.01,
           "localisation_error_p95_m": 0.02, "belief_accuracy": 1.0, "recoveries": 0, "steps_in_wrong_cell": 0,
           "returns_to_grid": 0,
           "controllers_cell_coverage": {name: 0.125 * (k + 1) for k, name in enumerate(job.controllers)}}
    header, rule, line = table_markdown([row]).splitlines()
    # ... and shows it, in the order they ran, saying which score the column holds
    assert header.endswith(" | ".join(f"{name} cells cleaned" for name in job.controllers) + " |")
    assert line.endswith(" | ".join(f"{v:.3f}" for v in row["controllers_cell_coverage"].values()) + " |")
    assert header.count("|") == rule.count("|") == line.count("|")


@pytest.mark.parametrize("owner, name, flags", [
    ("neuromod.maps:PLACEMENTS", "ring", [("neuromod", ["train", "--obstacles", "3", "--placement", "{}", "--alpha",
                                                        "1", "--gamma", "0", "--lam", "0", "--out", "x"]),
                                          ("neuromod", ["ablation", "--placement", "{}", "--out", "x"])]),
    ("neuromod.table2:BASELINES", "fancy", [("neuromod", ["table2", "--baseline", "{}", "--out", "x"])]),
    ("robotsim.dirt:DIRT_LAYOUTS", "dots", [("robotsim", ["run", "--map", MAP, "--controller", "bounce",
                                                          "--dirt-layout", "{}", "--out", "x"])]),
])
def test_the_other_named_choices_come_from_their_owners(monkeypatch, owner, name, flags):
    import importlib

    from neuromod.cli import build_parser as neuromod_parser

    parsers = {"neuromod": neuromod_parser, "robotsim": robotsim_parser}
    module, attr = owner.split(":")
    names = getattr(importlib.import_module(module), attr)
    for pkg, argv in flags:
        assert all(_accepted(parsers[pkg], [a.format(n) for a in argv]) for n in names)
        assert not _accepted(parsers[pkg], [a.format(name) for a in argv])
    monkeypatch.setattr(importlib.import_module(module), attr, (*names, name))
    for pkg, argv in flags:
        assert _accepted(parsers[pkg], [a.format(name) for a in argv])
