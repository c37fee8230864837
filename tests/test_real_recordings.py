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
    unusable = [r for r in rows if not r["trustworthy"]]
    false_reasons = [(r["recording"], r["methods"]["rsl"]["reason"]) for r in unusable
                     if not r["methods"]["rsl"]["learned"] and not r["methods"]["rsl"]["reason_true"]]
    assert not false_reasons, false_reasons
    # Measured: 12 of 12. The last one refused: a11_s08_e01, three waves of both hands between a
    # raise and a lowering, which the joint angles' estimate takes for a rhythm (52 % alike one
    # period later) but whose hands repeat with 42 % of their motion over the whole take (the
    # reference: 0.41, under its 0.45), so the hand rule (min_hand_repeat) refuses it.
    rsl = summary["methods"]["rsl"]
    assert rsl["learned_unusable"] == 0, [(r["recording"], r["methods"]["rsl"].get("period")) for r in unusable
                                          if r["methods"]["rsl"]["learned"]]
    assert rsl["refused_truly"] == len(unusable)


def test_rsl_learns_the_trustworthy_recordings_at_their_period(evaluation):
    _, rows, summary = evaluation
    rsl = summary["methods"]["rsl"]
    missed = [(r["recording"], r["methods"]["rsl"].get("period"), r["reference_period"]) for r in rows
              if r["trustworthy"] and not r["methods"]["rsl"].get("within")]
    # Measured: 26 of 26 within 5 % (9 of 29 recordings were learned at all before round 0 started
    # from the recording's own period estimate); fewer is a regression. The last two learned:
    # a02_s08_e02, once a shoulder hidden by the waving hand was placed from the other shoulder
    # instead of cutting the recording, and a01_s08_e02, once three waves between a raise and a
    # lowering were enough for the loader to cut those.
    assert rsl["learned_within"] == summary["trustworthy"], missed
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


def test_the_loop_of_a_short_recording_stays_at_the_recordings_period():
    """On two periods of a 15 fps wave (the first 75 % of a16_s08_e02) the loop used to shrink
    by 0.5 % a round: each round spliced it at the period the last splice gave, and the seam's
    preference for a shorter loop compounded (0.613 s -> 0.597 s over six rounds, against a
    reference of 0.631 s). The loop is spliced at the recording's own period now."""
    import numpy as np

    import pcpg

    demo = pcpg.load_demonstration(SHARED / "demos" / "msr_action3d_kinect" / "a16_s08_e02_skeleton3D.txt")
    t, a = np.asarray(demo.time), np.asarray(demo.angles)
    keep = t <= t[0] + 0.75 * (t[-1] - t[0])
    result = pcpg.learn(t[keep] - t[0], a[keep], demo.joint_names)
    rounds = result.pattern.provenance["rounds"]
    estimate = result.pattern.provenance["estimate"]["period"]
    # The final round replays the recording's last whole periods instead of a spliced loop.
    spliced = [r for r in rounds if "final round on" not in r["decision"]]
    assert len(spliced) < len(rounds)
    lengths = [r["loop"][1] for r in spliced]
    assert len(spliced) >= 2
    assert max(lengths[1:]) / min(lengths[1:]) - 1 < 0.002, lengths
    assert abs(result.pattern.period / estimate - 1) < 0.01, (result.pattern.period, estimate)
    assert abs(result.pattern.period / 0.631 - 1) <= 0.05


def test_a_shoulder_hidden_by_the_waving_hand_does_not_cut_the_recording():
    """In a02_s08_e02 (horizontal wave, 3.9 s, reference 1.019 s) the hand passes in front of its
    shoulder twice per cycle and the tracker loses that shoulder for 0.7 s at a time; the loader
    cut the recording to the 1.4 s after the last gap (the arm being lowered), which both rsl and
    fourier refused. The hidden shoulder is placed from the other one now."""
    import pcpg

    demo = pcpg.load_demonstration(SHARED / "demos" / "msr_action3d_kinect" / "a02_s08_e02_skeleton3D.txt")
    assert demo.duration >= 3.5, demo.cleaning["segment"]
    assert demo.cleaning["dropped_gaps"] == 0
    result = pcpg.learn(demo)
    assert abs(result.pattern.period / 1.019 - 1) <= 0.05, result.pattern.period


def test_rsl_waveform_error_against_fourier_at_rsls_period(evaluation):
    """Target 2 of the benchmark: on every trustworthy recording rsl learns, its waveform error is
    at most 1.1x that of the Fourier fit at rsl's own period. The rounds learn a loop of whole
    periods placed where its seam is best, and its cycle is the mean of that window only, while
    the waveform error folds the recording's last whole periods: 11 of 24 met the target
    (a02_s08_e01 0.76 against 0.18, looping two of its 4.06 periods; wave-both-hands_001 0.079
    against 0.035, eight of 10.3). The loop of the most whole periods on short recordings, and
    the final round on the last whole periods, give 25 of 25 (a02_s08_e02 learned too since its
    hidden shoulder is placed; the worst 0.94x, a16_s08_e03), and 26 of 26 once a01_s08_e02's
    three waves are cut out of its raise and lowering."""
    _, rows, summary = evaluation
    ratio = {}
    for r in rows:
        e = r["methods"]["rsl"]
        if r["trustworthy"] and e.get("within"):
            assert e.get("waveform_error") is not None and e.get("fourier_at_rsl_period"), r["recording"]
            ratio[r["recording"]] = e["waveform_error"] / e["fourier_at_rsl_period"]
    assert len(ratio) == summary["trustworthy"]
    over = {name: round(q, 3) for name, q in ratio.items() if q > 1.1}
    assert not over, over
    assert summary["methods"]["rsl"]["within_1_1x_fourier"] == summary["methods"]["rsl"]["learned_within"]


@pytest.mark.parametrize("name", ["bandai_motion_bvh/dataset-2_run_normal_002.bvh",
                                  "msr_action3d_kinect/a01_s08_e01_skeleton3D.txt",
                                  "msr_action3d_kinect/a01_s08_e02_skeleton3D.txt",
                                  "msr_action3d_kinect/a02_s08_e02_skeleton3D.txt"])
def test_still_rest_around_a_take_leaves_its_segment_and_period(name, monkeypatch):
    """The person stands still for 1.5 s before and after the take (benchmarks/bench_variants.py's
    rest1.5). The rest put the raise and the lowering into the recording's middle half, where the
    loader judged the rhythm alone: the segments of a01_s08_e01 and a01_s08_e02 kept 0.53 s more
    at the start, and run_normal_002 and a02_s08_e02 were learned 6.4 % and 6.6 % long. The
    loader judges again against the middle of the segment it found."""
    import json

    import numpy as np

    import pcpg
    from pcpg.loaders import load_points, points_to_demonstration

    monkeypatch.syspath_prepend(str(BENCH.parent))
    import bench_variants

    refs = json.loads((SHARED / "demos" / "reference_periods.json").read_text())["recordings"]
    index = [n for n, r in sorted(refs.items()) if bench_variants.trustworthy(r)].index(name)
    rec = load_points(SHARED / "demos" / name)
    padded, _ = bench_variants.variant(rec, "rest1.5", np.random.default_rng([index, 7]))
    alone, demo = points_to_demonstration(rec), points_to_demonstration(padded)
    rest = padded.time.size - rec.time.size
    P = alone.cleaning["rhythm"]["period"]
    for end in ("trimmed_start_s", "trimmed_end_s"):
        extra = demo.cleaning["rhythm"][end] - alone.cleaning["rhythm"][end] - rest / 2 / alone.cleaning["sample_rate"]
        assert abs(extra) <= P / 2, (end, extra, P)  # judged by the mean over a period
    period = pcpg.learn(demo).pattern.period
    assert abs(period / refs[name]["period_s"] - 1) <= 0.05, period
