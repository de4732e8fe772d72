"""Named random streams: the keys that set one use of a run's seed apart from every other use.

A run has one integer seed. A use that is not a child of a ``SeedSequence`` already split for it
draws from ``SeedSequence([seed, KEY, ...])`` (an entropy word) or ``SeedSequence(seed, spawn_key=(KEY, ...))``
(a spawn-key slot) with its KEY from this table, so two uses never share a stream and adding a use
moves no other's numbers. A new use takes a new name here; changing a value changes every result drawn
from it (the pins in tests/pins would say so).

Not here because they take no key: a simulator's or localiser's own children (``ss.spawn(n)``, in the
order their owner documents), and a fleet's robot i > 0, seeded from ``SeedSequence([seed, i])``
(``discretizer.physics_fleet.robot_seed``; robot indices are below every entropy word of this table).
"""

# Spawn-key slots.
REGROWTH_KEY = 1
"""neuromod.changes: dirt regrowth events of a changing grid, a child of ``SeedSequence(seed)``."""
MOVERS_KEY = 2
"""neuromod.changes: the wandering movers' cells (``(MOVERS_KEY, episode, mover)``)."""
ARRANGEMENT_KEY = 3
"""neuromod.changes: the displaced arrangements of a room that changes every K episodes."""
TEAM_KEY = 4
"""neuromod.changes: the teammates' starts and choices on the grid."""
TASK_DRAW_KEY = 1
"""neuromod.evolve_run: the task draws of evolution run r, ``spawn_key=(r, TASK_DRAW_KEY, generation)``
(under the run's own slot, so it meets none of the keys above)."""
RADIO_KEY = 0x4AD10
"""discretizer.physics_fleet: a fleet radio's losses and latencies, a slot under the room's seed."""

# Entropy words after the seed.
MAP_DRAW = 0x4D4150
"""neuromod.maps: random obstacle maps, ``[MAP_DRAW, map_seed]`` ("MAP")."""
UNIFORMS = 0x7A5
"""The exploration uniforms of a transfer's agent: ``[seed, UNIFORMS]``, robot i of a fleet ``[seed, UNIFORMS, i]``."""
CONTROLLER = 0xC7
"""Robot i's classic controller in a room of several: ``[seed, CONTROLLER, i]``."""
KIDNAP = 0xC1D
"""Where a kidnapped robot is carried: ``[seed, KIDNAP]``."""
FLEET_WORLD = 0xF1EE7
"""The room of a fleet whose robot 0 is a classic controller (no environment of its own to seed the room): ``[seed, FLEET_WORLD]``."""
