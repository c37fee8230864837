"""The documentation lists what the code has: every tuning constant of the learning rounds."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _struct_members(header: Path, struct: str) -> list[str]:
    text = header.read_text()
    start = text.index(f"struct {struct} {{")
    body = text[start : text.index("\n};", start)]
    return re.findall(r"^\s+(?:const\s+)?[\w:]+(?:<[^;=]*>)?\s+(\w+)\s*(?:=|\{)", body, re.M)


def test_every_rsl_tuning_constant_is_documented_with_its_default():
    members = _struct_members(ROOT / "cpp" / "include" / "pcpg" / "rsl.hpp", "RslTuning")
    assert len(members) >= 40, members  # the parse found the struct's members
    doc = (ROOT / "docs" / "methods.md").read_text()
    # rows of a table: | `name` (or `a`, `b`) | default | meaning |, the default not empty
    named = set()
    for row in re.finditer(r"^\|([^|]+)\|\s*([^|\s][^|]*)\|[^|]+\|\s*$", doc, re.M):
        named.update(re.findall(r"`(\w+)`", row.group(1)))
    missing = [name for name in members if name not in named]
    assert not missing, f"docs/methods.md has no row for RslTuning::{', '.join(missing)}"
