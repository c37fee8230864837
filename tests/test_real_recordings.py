"""The shared real recordings (../shared/demos), learned by rsl, afs and fourier and judged against
periods measured without pcpg (benchmarks/bench_real.py does the same and writes the table)."""

import importlib.util
import os
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_real.py"

if not (SHARED / "demos" / "reference_periods.json").exists():
    if os.environ.get("CI"):
        raise RuntimeError(f"CI must have the shared recordings at {SHARED}")
    pytest.skip("../shared/demos is not beside this checkout", allow_module_level=True)


def _bench():
    spec = importlib.util.spec_from_file_location("bench_real", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def evaluation():
    bench = _bench()
    rows, summary = bench.evaluate(SHARED, methods=("rsl", "afs", "fourier"))
    return bench, rows, summary


def test_every_recording_without_a_usable_rhythm_is_refused_with_a_true_reason(evaluation):
    _, rows, summary = evaluation
    wrong = [(r["recording"], r["methods"]["rsl"].get("reason") or f"learned {r['methods']['rsl']['period']:.3f} s")
             for r in rows if not r["trustworthy"]
             and (r["methods"]["rsl"]["learned"] or not r["methods"]["rsl"]["reason_true"])]
    assert not wrong, wrong


def test_rsl_learns_the_trustworthy_recordings_at_their_period(evaluation):
    _, rows, summary = evaluation
    rsl = summary["methods"]["rsl"]
    missed = [(r["recording"], r["methods"]["rsl"].get("period"), r["reference_period"]) for r in rows
              if r["trustworthy"] and not r["methods"]["rsl"].get("within")]
    # Measured: 24 of 26 within 5 % (9 of 29 recordings were learned at all before round 0 started
    # from the recording's own period estimate); fewer is a regression. The two missed:
    # a02_s08_e02 (the loader keeps 1.4 s of 3.9 s: the shoulders are untracked for up to 1.3 s)
    # and a01_s08_e02 (its repetition holds under 5 % of the retargeted arms' motion).
    assert rsl["learned_within"] >= 24, missed
    for other in ("fourier", "afs"):
        assert rsl["learned_within"] >= summary["methods"][other]["learned_within"], other


def test_refusals_name_the_rhythm_they_found(evaluation):
    _, rows, _ = evaluation
    for r in rows:
        e = r["methods"]["rsl"]
        if not e["learned"] and "at least two are needed" in e["reason"]:
            assert "periods of its strongest repetition (period" in e["reason"], e["reason"]
            held = float(e["reason"].split("holds only ")[1].split(" periods")[0])
            assert held < 2.0, e["reason"]
