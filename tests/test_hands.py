"""The hands' repetition: a point recording is learned only when the hands, relative to the
shoulders, repeat at the learned period over the whole recording (``min_hand_repeat``)."""

from __future__ import annotations

import re

import numpy as np
import pytest

import pcpg
from pcpg.cleaning import repetition_peaks
from pcpg.demonstration import Demonstration
from pcpg.errors import NoRhythmError
from pcpg.learning import hand_repetition
from pcpg.options import MIN_HAND_REPEAT


@pytest.mark.parametrize("periods", [2.0, 3.0, 4.0, 8.0])
def test_a_perfect_repetition_of_n_periods_reads_one_minus_one_over_n(periods):
    rate, period = 30.0, 1.0
    t = np.arange(int(periods * period * rate)) / rate
    x = np.sin(2 * np.pi * t / period) + 0.4 * np.sin(4 * np.pi * t / period + 1.0)
    peaks = repetition_peaks(x, rate)
    lag, value = max((p for p in peaks if abs(p[0] - period) < 0.1), key=lambda p: p[1])
    assert lag == pytest.approx(period, abs=0.01)
    assert value == pytest.approx(1 - 1 / periods, abs=0.01)


def test_what_does_not_repeat_lowers_the_repetition():
    """Three waves between a raise and a lowering of the same size repeat less over the whole take
    than the waves alone, and noise lowers it further."""
    rate = 30.0
    t = np.arange(int(5 * rate)) / rate
    waves = np.sin(2 * np.pi * t)
    raised = np.clip(np.minimum(t, 5 - t), 0, 1)  # a raise over 1 s, held, a lowering over 1 s
    alone = max(v for lag, v in repetition_peaks(waves[30:120], rate) if abs(lag - 1) < 0.1)
    framed = np.where((t > 1) & (t < 4), waves, 0) + 2 * raised
    whole = [v for lag, v in repetition_peaks(framed, rate) if abs(lag - 1) < 0.15]
    assert (max(whole) if whole else 0.0) < alone - 0.1
    noisy = waves + np.random.default_rng(0).normal(0, 1.0, t.size)
    assert max(v for lag, v in repetition_peaks(noisy, rate) if abs(lag - 1) < 0.15) < 0.6


def test_a_constant_or_tiny_signal_has_no_peaks():
    assert repetition_peaks(np.ones(100), 30.0) == []
    assert repetition_peaks(np.zeros(3), 30.0) == []


def _waving(path, periods, period=1.0, rate=30.0, untracked=()):
    """A generated Kinect take: both arms raised sideways, the elbows waving ``periods`` times."""
    from pcpg.testing.recordings import body_points, write_kinect

    t = np.arange(int(round(periods * period * rate))) / rate
    s = np.sin(2 * np.pi * t / period)
    left = np.column_stack([0.3 + 0 * s, 0.9 + 0.2 * s, -0.6 + 0 * s, -0.9 + 0.45 * s])
    P = body_points(left, left * [1, -1, -1, -1], up_axis="+y")
    P = {k: v + [0.1, 0.9, 2.4] for k, v in P.items()}
    write_kinect(path, t, P, untracked=untracked)
    return pcpg.load_demonstration(path, trim=False)


def test_the_loader_measures_the_hands_and_the_learner_keeps_the_figure(tmp_path):
    demo = _waving(tmp_path / "wave.txt", 4)
    hands = hand_repetition(demo.cleaning, 1.0)
    assert hands["repeat"] == pytest.approx(0.75, abs=0.03)  # four periods: 1 - 1/4
    assert hands["coordinate"].split()[0] in ("LHand", "RHand", "LWrist", "RWrist")
    assert hands["duration_s"] == pytest.approx(demo.cleaning["recorded_s"], abs=0.05)
    result = pcpg.learn(demo)
    assert result.pattern.period == pytest.approx(1.0, rel=0.01)
    assert result.options["hand_repeat"]["repeat"] == pytest.approx(hands["repeat"], abs=0.01)


def test_the_wrists_stand_in_for_hands_the_camera_lost(tmp_path):
    """A depth camera loses the hands more often than the wrists: hands tracked in under half the
    frames are dropped by the cleaning, and the wrists still give the hands' figure."""
    lost = [(f, j) for f in range(120) if f % 45 < 30 for j in ("HandLeft", "HandRight")]  # 1 s of every 1.5 s
    demo = _waving(tmp_path / "lost.txt", 4, untracked=lost)
    assert sorted({name.split()[0] for name in demo.cleaning["hands"]["peaks"]}) == ["LWrist", "RWrist"]
    assert hand_repetition(demo.cleaning, 1.0)["repeat"] == pytest.approx(0.75, abs=0.03)


def _demonstration(peaks):
    t = np.arange(300) / 30.0
    x = np.column_stack([0.4 * np.sin(2 * np.pi * t), 0.3 * np.cos(2 * np.pi * t)])
    cleaning = {"hands": {"duration_s": 9.967, "peaks": peaks}}
    return Demonstration(t, x, ("LShoulderPitch", "LElbowRoll"), {"path": "wave.txt"}, cleaning)


@pytest.mark.parametrize("method", ["rsl", "fourier"])
def test_hands_that_repeat_too_weakly_refuse_the_demonstration_with_their_figure(method):
    demo = _demonstration({"RHand x": [[0.5, 0.6], [1.01, 0.41], [2.0, 0.3]], "RHand y": [[1.2, 0.44]]})
    with pytest.raises(NoRhythmError) as info:
        pcpg.learn(demo, method=method)
    message = str(info.value)
    assert message.startswith("wave.txt: the hands repeat too weakly to be a rhythm")
    assert ("41 % of the motion of RHand x (relative to the shoulder) recurs one period (1.01 s) later over the "
            "whole recording (9.97 s)") in message  # 1.2 s is 20 % off
    assert f"under the {100 * MIN_HAND_REPEAT:.0f} %" in message and "min_hand_repeat=0.45" in message
    assert info.value.hand_repeat["repeat"] == pytest.approx(0.41)
    assert pcpg.learn(demo, method=method, options={"min_hand_repeat": 0.4}).pattern.period == pytest.approx(1.0, rel=0.01)
    assert "hand_repeat" not in pcpg.learn(demo, method=method, options={"min_hand_repeat": 0}).options


def test_hands_without_a_repetition_near_the_period_are_named_so():
    demo = _demonstration({"LWrist z": [[0.5, 0.9], [2.0, 0.8]]})
    with pytest.raises(NoRhythmError, match=r"no hand or wrist path relative to its shoulder repeats near the "
                                            r"period \(1 s\) over the whole recording \(9.97 s\)"):
        pcpg.learn(demo)


def test_an_angle_table_is_not_judged_by_hands_it_does_not_have(tmp_path):
    from pcpg.testing.recordings import write_angles

    t = np.arange(240) / 30.0
    write_angles(tmp_path / "a.csv", t, np.column_stack([0.4 * np.sin(2 * np.pi * t)]), ["LShoulderPitch"])
    demo = pcpg.load_demonstration(tmp_path / "a.csv")
    assert hand_repetition(demo.cleaning, 1.0) is None
    assert "hand_repeat" not in pcpg.learn(demo).options


def test_min_hand_repeat_is_checked():
    with pytest.raises(pcpg.LearningError, match="min_hand_repeat must be >= 0 and <= 1"):
        pcpg.RslOptions(min_hand_repeat=1.5)
    with pytest.raises(pcpg.LearningError, match="min_hand_repeat"):
        pcpg.FourierOptions(min_hand_repeat=-0.1)


def _framed_waves(path, amplitude, rate=15.0):
    """A generated depth-camera take: both arms raised over 1 s, three 1 s waves of the elbows
    (``amplitude`` rad), lowered over 1 s."""
    from pcpg.testing.recordings import body_points, write_kinect

    t = np.arange(int(5 * rate)) / rate
    u = t - 1.0
    s = np.where((u > 0) & (u < 3), np.sin(2 * np.pi * u), 0.0)
    lift = np.clip(np.minimum(t, t[-1] - t), 0, 1)
    left = np.column_stack([1.5 - 1.2 * lift, 0.15 + 0.75 * lift + 0.45 * amplitude * s, -0.6 + 0 * s,
                            -0.1 - 0.8 * lift + amplitude * s])
    P = body_points(left, left * [1, -1, -1, -1], up_axis="+y")
    write_kinect(path, t, {k: v + [0.1, 0.9, 2.4] for k, v in P.items()})
    return pcpg.load_demonstration(path)


def test_small_waves_between_a_large_raise_and_lowering_are_refused_by_the_hands(tmp_path):
    """The trade-off of the rule, measured: three waves of 0.45 rad between a raise and a
    lowering read about 0.54 and are learned; of 0.2 rad, about 0.30 and are refused (the raise
    and the lowering are most of the hands' motion), though the joint angles of the segment hold
    them, and min_hand_repeat=0 learns them."""
    large = pcpg.learn(_framed_waves(tmp_path / "large.txt", 0.45))
    assert large.pattern.period == pytest.approx(1.0, rel=0.02)
    assert 0.5 < large.options["hand_repeat"]["repeat"] < 0.6
    small = _framed_waves(tmp_path / "small.txt", 0.2)
    with pytest.raises(NoRhythmError, match=r": 3\d % of the motion of .* recurs one period .*, under the 45 %.*The joint angles of the "
                                            r"kept segment \(\d\.\d\d-\d\.\d\d s\) were learned at (0\.9[89]\d|1|1\.0\d) s: "
                                            r"min_hand_repeat=0 keeps that pattern"):
        pcpg.learn(small)
    assert pcpg.learn(small, options={"min_hand_repeat": 0}).pattern.period == pytest.approx(1.0, rel=0.02)


def test_the_command_line_names_its_flag_and_writes_the_report_with_the_figure(tmp_path, capsys):
    import json

    from pcpg import cli

    _framed_waves(tmp_path / "small.txt", 0.2)
    out, rep = tmp_path / "small.json", tmp_path / "report"
    code = cli.main(["learn", str(tmp_path / "small.txt"), "-o", str(out), "--report", str(rep)])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert code == 1 and not out.exists()
    assert "the hands repeat too weakly" in err and err.endswith("(on the command line: --min-hand-repeat 0)")
    assert "--method afs" not in err  # the Fourier fit applies the same rule
    summary = json.loads((rep / "report.json").read_text())
    assert summary["failed"] is True and summary["period estimate: hands repeat"] < MIN_HAND_REPEAT
    assert cli.main(["learn", str(tmp_path / "small.txt"), "-o", str(out), "--min-hand-repeat", "0", "--quiet"]) == 0
    assert out.exists()
    _framed_waves(tmp_path / "large.txt", 0.45)
    assert cli.main(["learn", str(tmp_path / "large.txt"), "-o", str(tmp_path / "large.json")]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("hands: "))
    assert re.match(r"hands: 5\d % of the motion of [LR](Hand|Wrist) [xyz] \(relative to the shoulder\) recurs one "
                    r"period \((0\.9[89]\d|1|1\.0\d) s\) later over the whole recording \(4\.93 s\); at least 45 % is asked", line), line


@pytest.mark.parametrize("mirror", [False, True])
def test_selecting_an_arm_keeps_the_hand_it_follows(tmp_path, mirror):
    from pcpg.testing.recordings import body_points, write_kinect

    t = np.arange(120) / 30.0
    s = np.sin(2 * np.pi * t)
    still = np.column_stack([0.3 + 0 * s, 0.9 + 0 * s, -0.6 + 0 * s, -0.9 + 0 * s])
    waving = still + np.column_stack([0 * s, 0.2 * s, 0 * s, 0.45 * s])
    P = body_points(waving, still * [1, -1, -1, -1], up_axis="+y")  # one hand waves, the other is still
    write_kinect(tmp_path / "one.txt", t, {k: v + [0.1, 0.9, 2.4] for k, v in P.items()})
    demo = pcpg.load_demonstration(tmp_path / "one.txt", trim=False, mirror=mirror)
    person = hand_repetition(demo.cleaning, 1.0)["coordinate"][0]  # the person's side that waves
    robot = person if not mirror else {"L": "R", "R": "L"}[person]  # the robot's arm that follows it
    arm = {"L": "left", "R": "right"}
    follows = demo.select(arm[robot]).cleaning["hands"]["peaks"]
    assert follows and all(k[0] == person for k in follows)
    assert hand_repetition(demo.select(arm[robot]).cleaning, 1.0)["repeat"] > 0.7
    other = demo.select(arm[{"L": "R", "R": "L"}[robot]])
    assert other.cleaning["hands"]["peaks"] and all(k[0] != person for k in other.cleaning["hands"]["peaks"])
    assert hand_repetition(other.cleaning, 1.0)["repeat"] < 0.45  # the still hand does not repeat


def _restless(path, seed, window):
    from pcpg.testing.recordings import restless_points, write_kinect

    write_kinect(path, *restless_points(seed, window))
    return pcpg.load_demonstration(path)


def test_arms_that_move_without_a_rhythm_are_refused_by_the_hands(tmp_path):
    """Smooth random motion can repeat by chance in the joint angles: of these 20 takes the
    Fourier fit learns several when the rule is off (measured: 9), none with it (their hands read
    0.11-0.44 at the period the fit found). rsl, whose own checks are stricter, learned 2 of 60
    such 20 s takes without the rule and none with it (docs/methods.md)."""
    learned, refused = 0, 0
    for seed in range(10):
        for window in (30, 60):
            demo = _restless(tmp_path / f"r{seed}_{window}.txt", seed, window)
            try:
                pcpg.learn(demo, method="fourier", options={"min_hand_repeat": 0})
            except pcpg.PcpgError:
                continue
            learned += 1
            with pytest.raises(NoRhythmError, match="the hands repeat too weakly"):
                pcpg.learn(demo, method="fourier")
            refused += 1
    assert learned >= 5 and refused == learned, learned


def test_a_rhythm_slower_than_the_lags_kept_is_not_judged_by_the_hands():
    demo = _demonstration({"RHand x": [[1.0, 0.3]]})
    demo.cleaning["hands"]["max_lag_s"] = 1.1
    assert hand_repetition(demo.cleaning, 1.0) is None  # 1.15 s would be needed
    demo.cleaning["hands"]["max_lag_s"] = 1.2
    assert hand_repetition(demo.cleaning, 1.0)["repeat"] == pytest.approx(0.3)
    assert repetition_peaks(np.sin(np.arange(3000) / 30.0 * 2 * np.pi), 30.0, max_lag_s=10.0)[-1][0] <= 10.0
