"""The documentation lists what the code has: every tuning constant of the learning rounds."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _struct_members(header: Path, struct: str) -> list[str]:
    text = header.read_text()
    start = text.index(f"struct {struct} {{")
    body = text[start : text.index("\n};", start)]
    # members: "type name = value;", "type name{...};" or "type name;" (a struct of its own)
    return re.findall(r"^\s+(?:const\s+)?[\w:]+(?:<[^;=]*>)?\s+(\w+)\s*(?:=|\{|;)", body, re.M)


def _documented(doc: str) -> set[str]:
    """Names in the first cell of a table row that gives a default: | `name` (or `a`, `b`) | default | meaning |."""
    named = set()
    for row in re.finditer(r"^\|([^|]+)\|\s*([^|\s][^|]*)\|[^|]+\|\s*$", doc, re.M):
        named.update(re.findall(r"`([\w.]+)`", row.group(1)))
    return named


def test_every_rsl_tuning_constant_is_documented_with_its_default():
    include = ROOT / "cpp" / "include" / "pcpg"
    members = _struct_members(include / "rsl.hpp", "RslTuning")
    assert len(members) >= 30, members  # the parse found the struct's members
    assert "splice" in members  # the splice's own options, a pcpg::SpliceOptions
    members = [m for m in members if m != "splice"]
    members += [f"splice.{m}" for m in _struct_members(include / "metrics.hpp", "SpliceOptions")]
    named = _documented((ROOT / "docs" / "methods.md").read_text())
    missing = [name for name in members if name not in named]
    assert not missing, f"docs/methods.md has no row for RslTuning::{', '.join(missing)}"
