"""The bridge's application layer: command lines, transfer and study runs, tables, report, plots, video, benches.

What runs experiments and talks to users lives here; the library it composes is the rest of
``discretizer`` (rasterising, sensing, belief, primitives, localisation, the physics environments,
the coverage plan and its controller, fleets). Library modules never import this subpackage
(tests/test_layering.py). ``python -m discretizer`` is :mod:`discretizer.app.cli`.
"""
