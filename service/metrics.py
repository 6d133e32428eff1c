"""Prometheus metrics of one app: requests and their durations (HTTP and Zenoh), planning time,
in-flight requests, and the ``process_*`` metrics of the process; no ``_created`` series.

Each app gets its own registry, so tests can build many apps in one process. Under
``detour serve --workers N`` (N > 1) the CLI sets ``PROMETHEUS_MULTIPROC_DIR`` before the workers
start; each worker then writes its values to files there and ``/metrics`` (whichever worker answers)
reports the sum over all of them through prometheus-client's multiprocess collector.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

from prometheus_client import (
    CONTENT_TYPE_LATEST,
    CollectorRegistry,
    Counter,
    Gauge,
    Histogram,
    ProcessCollector,
    disable_created_metrics,
    generate_latest,
)
from prometheus_client.multiprocess import MultiProcessCollector, mark_process_dead

__all__ = ["Metrics", "CONTENT_TYPE"]

CONTENT_TYPE = CONTENT_TYPE_LATEST

# Planning takes ~1 ms for a small scene and up to the budget (default 1 s, at most 10 s).
# HTTP requests: from a health check (~0.1 ms) to a plan at its budget.
_REQUEST_BUCKETS = (0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0)

# The `_created` series of counters and histograms (a timestamp per label set) only double what a
# scrape holds; Prometheus does not need them. Process-wide in prometheus-client.
disable_created_metrics()  # type: ignore[no-untyped-call]

_PLAN_BUCKETS = (0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0)


class Metrics:
    """The service's metrics; also the :class:`service.core.PlanObserver` of the HTTP transport."""

    def __init__(self) -> None:
        self.multiprocess_dir = os.environ.get("PROMETHEUS_MULTIPROC_DIR") or None
        self.registry = CollectorRegistry(auto_describe=True)
        self.requests = Counter(
            "detour_http_requests",
            "HTTP requests by route template and status",
            ["endpoint", "status"],
            registry=self.registry,
        )
        self.request_seconds = Histogram(
            "detour_http_request_duration_seconds",
            "HTTP request duration by route template and status, from the first byte of the body",
            ["endpoint", "status"],
            buckets=_REQUEST_BUCKETS,
            registry=self.registry,
        )
        self.in_flight = Gauge(
            "detour_http_in_flight",
            "HTTP requests being handled",
            registry=self.registry,
            multiprocess_mode="livesum",
        )
        self.plan_seconds = Histogram(
            "detour_plan_seconds",
            "wall time of planner calls by algorithm",
            ["algorithm"],
            buckets=_PLAN_BUCKETS,
            registry=self.registry,
        )
        self.plans = Counter(
            "detour_plans",
            "planner calls by algorithm and outcome code ('ok' or the error code)",
            ["algorithm", "code"],
            registry=self.registry,
        )
        self.zenoh_requests = Counter(
            "detour_zenoh_requests",
            "Zenoh requests by path ('query' or 'pubsub') and the HTTP status of their answer",
            ["path", "status"],
            registry=self.registry,
        )
        if self.multiprocess_dir is None:
            self._exposition = self.registry
        else:
            self._exposition = CollectorRegistry()
            # prometheus-client's multiprocess module has no annotations
            MultiProcessCollector(self._exposition, path=self.multiprocess_dir)  # type: ignore[no-untyped-call]
        # process_* (CPU, resident memory, open files, start time) of the process that answers the
        # scrape: under several workers, of the worker that answered
        ProcessCollector(registry=self._exposition)
        # Each metric's children by label values, looked up once: prometheus-client's labels()
        # validates and locks on every call (5-7 us, against 2 us for the increment itself). The
        # label values are bounded sets (route templates, statuses, algorithms, error codes).
        self._children: dict[tuple[Any, ...], tuple[Any, ...]] = {}

    def _kids(self, key: tuple[Any, ...], make: Callable[[], tuple[Any, ...]]) -> tuple[Any, ...]:
        """The children kept for ``key``, made by ``make`` the first time."""
        children = self._children.get(key)
        if children is None:
            children = self._children[key] = make()
        return children

    def planned(self, algorithm: str, seconds: float, code: str) -> None:
        """Record one planner call."""
        timer, count = self._kids(
            ("plan", algorithm, code),
            lambda: (self.plan_seconds.labels(algorithm), self.plans.labels(algorithm, code)),
        )
        timer.observe(seconds)
        count.inc()

    def http_request(self, endpoint: str, status: int, seconds: float) -> None:
        """Record one HTTP request: its count and duration by route template and status."""
        labels = (endpoint, str(status))
        count, timer = self._kids(
            ("http", endpoint, status),
            lambda: (self.requests.labels(*labels), self.request_seconds.labels(*labels)),
        )
        count.inc()
        timer.observe(seconds)

    def zenoh_request(self, path: str, status: int) -> None:
        """Record one Zenoh request by path (``query`` or ``pubsub``) and its answer's status."""
        (count,) = self._kids(
            ("zenoh", path, status), lambda: (self.zenoh_requests.labels(path, str(status)),)
        )
        count.inc()

    def render(self) -> bytes:
        """The Prometheus text exposition of every worker's metrics."""
        return generate_latest(self._exposition)

    def close(self) -> None:
        """Drop this process's live gauges from the shared directory (on worker shutdown)."""
        if self.multiprocess_dir is not None:
            mark_process_dead(os.getpid(), self.multiprocess_dir)  # type: ignore[no-untyped-call]
