"""Direct chipmunk calls for the simulator's per-tick loop: the same C functions pymunk's properties call.

pymunk's ``Body.position = ...`` goes through a Python ``__setattr__``, a
property, an ``assert`` and a tuple-to-struct conversion before it reaches
``cpBodySetPosition``; ``Space.step`` does a page of bookkeeping around
``cpSpaceStep``. In the tick loop (every 1/60 s, per robot) that Python
layer cost more than the physics. These helpers call the same chipmunk
functions with the same doubles, so every result is bit for bit what the
pymunk API gives; they are used only on the bodies and spaces the simulator
made itself.
"""

from __future__ import annotations

from pymunk._chipmunk_cffi import ffi, lib

body_get_position = lib.cpBodyGetPosition
body_set_position = lib.cpBodySetPosition
body_get_angle = lib.cpBodyGetAngle
body_set_velocity = lib.cpBodySetVelocity
body_set_angular_velocity = lib.cpBodySetAngularVelocity
body_world_to_local = lib.cpBodyWorldToLocal
arbiter_contact_points = lib.cpArbiterGetContactPointSet


def nearest_distance(space, x: float, y: float, max_distance: float, shape_filter) -> float | None:
    """``space.point_query_nearest((x, y), max_distance, shape_filter).distance``, None where that is None."""
    info = ffi.new("cpPointQueryInfo *")
    if lib.cpSpacePointQueryNearest(space._space, (x, y), max_distance, shape_filter, info) == ffi.NULL:
        return None
    return info.distance


def space_stepper(space, h: float, substeps: int):
    """A function that steps ``space`` ``substeps`` times by ``h``, as ``substeps`` calls of ``space.step(h)``.

    Whenever pymunk has bookkeeping to do around a step (bodies to check
    after an add, objects added or removed from a callback, post-step
    callbacks, a threaded space) the step goes through ``space.step``;
    otherwise straight to ``cpSpaceStep``, with the space locked during it
    as pymunk locks it.
    """
    cp_space = space._space
    step = lib.cpSpaceStep
    add_later, remove_later = space._add_later, space._remove_later
    post, check, removed = space._post_step_callbacks, space._bodies_to_check, space._removed_shapes
    threaded = space.threaded

    def run() -> None:
        for _ in range(substeps):
            if threaded or check or add_later or remove_later or post:
                space.step(h)
                continue
            space._locked = True
            try:
                step(cp_space, h)
                if removed:
                    removed.clear()
            finally:
                space._locked = False
            if add_later or remove_later or post:
                # A callback changed the space during the step: pymunk's own step did the rest.
                _finish_step(space)

    return run


def _finish_step(space) -> None:
    """The part of ``pymunk.Space.step`` after ``cpSpaceStep`` (pymunk 7): deferred adds, removes, post-steps."""
    space.add(*space._add_later)
    space._add_later.clear()
    done = set()
    while space._remove_later:
        obj, _ = space._remove_later.popitem()
        if obj not in done:
            done.add(obj)
            space._remove(obj)
    for key in space._post_step_callbacks:
        space._post_step_callbacks[key](space)
    space._post_step_callbacks.clear()
