"""Fleets: many robots in one environment, planned and checked together.

- :mod:`~planner.fleet.prioritised`: the fleet values (:class:`~planner.Fleet`,
  :class:`~planner.FleetRobot`, :class:`~planner.FleetPlan`), :func:`~planner.check_fleet` and
  :func:`~planner.plan_fleet`, prioritised planning on the single-robot planner;
- :mod:`~planner.fleet.refuges`: places beside a robot's way where it can stand aside;
- :mod:`~planner.fleet.verify`: :func:`~planner.verify_fleet`, the exact checker of every pair of
  robots, on top of :func:`planner.verify` for each.

A family of its own because it sits above both planners and uses them only through
:func:`planner.plan` and :func:`planner.prepare`: nothing below it knows that other robots exist.
"""
