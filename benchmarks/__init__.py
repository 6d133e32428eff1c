"""Benchmarks: separate commands, never part of the test run (``python -m benchmarks.<name>``)."""
