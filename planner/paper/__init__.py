"""The paper's planner (``algorithm="direction"``): the direction and waiting time concepts.

A reproduction of *"Path planning for a mobile robot in dynamic environments"* (2011), on the
paper's amplified bounding boxes: :mod:`~planner.paper.direction` negotiates the static obstacles
(the box map, :func:`~planner.paper.direction.prepare_direction`), :mod:`~planner.paper.waiting`
times that path among the moving ones and is the planner's entry point
(:func:`~planner.paper.waiting.plan_direction`). The dependency goes one way, waiting on direction.

A family of its own because it shares nothing with the visibility planner (:mod:`planner.shortest`)
but the envelopes and the exact velocity tuning it falls back on (:mod:`planner.timing`): it is the
baseline the other planner is measured against, and it stays as the paper describes it.
"""
