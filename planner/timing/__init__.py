"""The timing layer: earliest arrival among moving obstacles, exact in continuous time.

All three modules are Python faces of the compiled kernel (``kernel/moving``, ``kernel/timing``,
``kernel/safe_interval``):

- :mod:`~planner.timing.movers`: the moving obstacles' exact envelopes as one kernel object;
- :mod:`~planner.timing.velocity`: velocity tuning, the earliest stop-and-go timing along a fixed
  path (the paper's planner falls back on it too);
- :mod:`~planner.timing.sipp`: the safe-interval search over the static map's graph
  (:mod:`planner.shortest`), the better of the two layers, and the visibility planner itself
  (:func:`~planner.timing.sipp.plan_visibility`: the static path, timed when obstacles move).

A family of its own because time is a layer over a path or a graph that both planners share; the
static search itself does not need it.
"""
