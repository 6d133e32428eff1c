"""The static search of the visibility planner: exact shortest paths around rounded obstacles.

:mod:`~planner.shortest.visibility` is the Python face of the compiled kernel's map
(``planner._kernel``, sources in ``kernel/``): :func:`~planner.shortest.visibility.prepare` builds an
immutable :class:`~planner.shortest.visibility.StaticMap` of the static obstacles once, and
:func:`~planner.shortest.visibility.shortest_path` answers (start, goal) queries on it, from many
threads at once.

A family of its own because the static map outlives a query and knows nothing of time: built once,
it is what the timing layer (:mod:`planner.timing`, which imports it, never the other way round)
searches over when obstacles move, what a cache of prepared maps keeps, what a fleet shares.
"""
