"""The kernel's type stub (``planner/_kernel.pyi``, what mypy checks the facades against) names
exactly what the compiled module has: a binding added or renamed without its stub fails here."""

from __future__ import annotations

import ast
from pathlib import Path

from planner import _kernel

STUB = Path(__file__).resolve().parents[2] / "planner" / "_kernel.pyi"


def _stub_members() -> dict[str, set[str]]:
    tree = ast.parse(STUB.read_text())
    out: dict[str, set[str]] = {"": set()}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            out[node.name] = {n.name for n in node.body if isinstance(n, ast.FunctionDef)}
            out[""].add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[""].add(node.target.id)
        elif isinstance(node, ast.FunctionDef):
            out[""].add(node.name)
    return out


def test_the_stub_names_every_class_and_method_of_the_kernel() -> None:
    stub = _stub_members()
    public = {n for n in dir(_kernel) if not n.startswith("_")}
    assert stub[""] == public
    for cls in ("StaticMap", "Movers"):
        have = {n for n in dir(getattr(_kernel, cls)) if not n.startswith("_")}
        assert stub[cls] == have, cls
