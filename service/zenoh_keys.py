"""The Zenoh key contract of Detour, in one place (the replicas and the robot-side client share it).

With the default prefix ``detour``:

==================================  ==========================================================
``detour/plan``                     queryable on every replica (``complete``): Zenoh routes a
                                    query to one of them — a hot standby, not load spreading
``detour/replicas/<id>/plan``       queryable of one replica; clients spread their queries here
``detour/replicas/<id>``            liveliness token of a live replica
``detour/robots/<robot>/request``   a robot publishes a request (the ``POST /v1/plan`` body)
``detour/robots/<robot>/plan``      the owning replica publishes the answer document
``detour/fleet/plan``               queryable on every replica (``complete``): a fleet request
``detour/fleets/<fleet>/request``   a fleet manager publishes a fleet request
``detour/fleets/<fleet>/plan``      the owning replica publishes the fleet's answer document, and
                                    each robot's plan also on ``detour/robots/<robot>/plan``
==================================  ==========================================================
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Keys"]


@dataclass(frozen=True, slots=True)
class Keys:
    """The keys under one prefix (a plain key expression such as ``detour`` or ``site/detour``)."""

    prefix: str = "detour"

    @property
    def plan(self) -> str:
        return f"{self.prefix}/plan"

    @property
    def replicas(self) -> str:
        """Every replica's liveliness token (a wildcard key for subscribing and querying)."""
        return f"{self.prefix}/replicas/*"

    def replica(self, replica_id: str) -> str:
        return f"{self.prefix}/replicas/{replica_id}"

    def replica_plan(self, replica_id: str) -> str:
        return f"{self.prefix}/replicas/{replica_id}/plan"

    def replica_of(self, token_key: str) -> str | None:
        """The replica id of a liveliness token key, or ``None`` for any other key."""
        return _chunk_after(f"{self.prefix}/replicas/", token_key, "")

    @property
    def robot_requests(self) -> str:
        """Every robot's request key (a wildcard key for subscribing)."""
        return f"{self.prefix}/robots/*/request"

    def robot_request(self, robot_id: str) -> str:
        return f"{self.prefix}/robots/{robot_id}/request"

    def robot_plan(self, robot_id: str) -> str:
        return f"{self.prefix}/robots/{robot_id}/plan"

    def robot_of(self, request_key: str) -> str | None:
        """The robot id of a request key, or ``None`` for any other key."""
        return _chunk_after(f"{self.prefix}/robots/", request_key, "/request")

    @property
    def fleet_plan(self) -> str:
        """The fleet queryable (every replica)."""
        return f"{self.prefix}/fleet/plan"

    @property
    def fleet_requests(self) -> str:
        """Every fleet's request key (a wildcard key for subscribing)."""
        return f"{self.prefix}/fleets/*/request"

    def fleet_request(self, fleet_id: str) -> str:
        return f"{self.prefix}/fleets/{fleet_id}/request"

    def fleet_answer(self, fleet_id: str) -> str:
        return f"{self.prefix}/fleets/{fleet_id}/plan"

    def fleet_of(self, request_key: str) -> str | None:
        """The fleet id of a fleet request key, or ``None`` for any other key."""
        return _chunk_after(f"{self.prefix}/fleets/", request_key, "/request")


def _chunk_after(head: str, key: str, tail: str) -> str | None:
    if not (key.startswith(head) and key.endswith(tail)):
        return None
    chunk = key[len(head) : len(key) - len(tail)]
    return chunk if chunk and "/" not in chunk else None
