"""pcpg.testing is part of the installed package: importable without pytest or qi, and the fake
robot says what is missing when qi is absent."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

MODULES = ("pcpg.testing", "pcpg.testing.recordings", "pcpg.testing.reference", "pcpg.testing.fake_nao")


def test_the_testing_modules_import_neither_pytest_nor_qi(tmp_path):
    code = ("import sys\n"
            f"for m in {MODULES!r}: __import__(m)\n"
            "print(sorted(m for m in ('pytest', '_pytest', 'qi') if m in sys.modules))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


def test_the_fake_robot_without_qi_says_what_is_missing(tmp_path, monkeypatch):
    from pcpg.testing.fake_nao import FakeRobot

    monkeypatch.setitem(sys.modules, "qi", None)  # what an absent package looks like to the import system
    with pytest.raises(ModuleNotFoundError, match=r"needs the 'qi' package .*pip install 'pcpg\[nao\]'") as info:
        FakeRobot(tmp_path / "calls.jsonl")
    assert info.value.name == "qi"
    assert not (tmp_path / "calls.jsonl").exists() and not (tmp_path / "calls.stderr").exists()


def test_the_fake_robot_process_without_qi_exits_with_the_reason(tmp_path):
    blocker = tmp_path / "blocker"
    blocker.mkdir()
    (blocker / "qi.py").write_text("raise ImportError('no qi here')\n")
    r = subprocess.run([sys.executable, "-m", "pcpg.testing.fake_nao", str(tmp_path / "calls.jsonl")],
                       capture_output=True, text=True, cwd=tmp_path, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(blocker)})
    assert r.returncode == 2
    assert "needs the 'qi' package" in r.stderr and "Traceback" not in r.stderr
    assert r.stdout == "" and not (tmp_path / "calls.jsonl").exists()
