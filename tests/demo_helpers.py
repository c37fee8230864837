"""Where the real recordings live beside this checkout (the generators are in pcpg.testing.recordings)."""

from __future__ import annotations

from pathlib import Path

SHARED_DEMOS = Path(__file__).resolve().parents[2] / "shared" / "demos"
