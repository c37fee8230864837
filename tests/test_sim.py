"""Playing patterns on the simulated NAO arms: tracking, limits, drum hits, recovery, pictures.

Patterns are built with the real ``pcpg.Pattern.from_components`` and played by the real
``pcpg.PatternGenerator``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("dartpy")

from sim_helpers import make_pattern  # noqa: E402

from pcpg.sim import HitDetector, Impulse, make_arms, simulate  # noqa: E402
from pcpg.sim.model import STICK_LENGTH, STICK_TIP_RADIUS  # noqa: E402


@pytest.fixture(scope="module")
def drum_pattern():
    return make_pattern()


@pytest.fixture(scope="module")
def normal_run(drum_pattern):
    return simulate(drum_pattern, 3.0)


def test_tracking_a_drumming_pattern_at_normal_speed(normal_run):
    m = normal_run.metrics
    assert set(m["rms_error_deg"]) == set(normal_run.joint_names)
    for name, rms in m["rms_error_deg"].items():
        assert rms < 2.0, name
    assert m["saturation_share_any"] < 0.01
    assert m["max_speed_factor"] > 1.0
    assert not m["beyond_max_speed"]
    # the arm really moved: shoulder pitch and elbow roll swing by tens of degrees
    swing = np.degrees(np.ptp(normal_run.actual, axis=0))
    names = list(normal_run.joint_names)
    assert swing[names.index("LShoulderPitch")] > 20
    assert swing[names.index("RElbowRoll")] > 20
    assert m["real_time_factor"] > 1.0


def test_beyond_the_max_speed_factor_errors_grow_and_saturation_shows(drum_pattern, normal_run):
    msf = normal_run.metrics["max_speed_factor"]
    speed = max(2.0, 1.25 * msf)
    fast = simulate(drum_pattern, 2.0, speed=speed).metrics
    slow = normal_run.metrics
    assert fast["beyond_max_speed"]
    assert fast["rms_error_deg_worst"] > 2.0
    assert fast["rms_error_deg_worst"] > 5 * slow["rms_error_deg_worst"]
    assert fast["saturation_share_any"] > 0.05
    assert max(fast["saturation_share"].values()) > 0.05


def test_below_the_max_speed_factor_the_torques_stay_inside_the_limits(drum_pattern, normal_run):
    msf = normal_run.metrics["max_speed_factor"]
    m = simulate(drum_pattern, 2.0, speed=0.9 * msf).metrics
    assert m["saturation_share_any"] < 0.01
    assert m["rms_error_deg_worst"] < 2.0


def _tip_bottom_z(pitch):
    """Analytic stick-tip bead bottom height for a straight arm (all other joints 0); the stick
    lies on the wrist axis, starting 0.05775 m beyond the wrist."""
    vx = 0.105 + 0.05595 + 0.05775 + STICK_LENGTH - STICK_TIP_RADIUS
    vz = 0.0
    return 0.100 - math.sin(pitch) * vx + math.cos(pitch) * vz - STICK_TIP_RADIUS


def _crossings(f, t0, t1, n=20000):
    """Times in [t0, t1] at which f goes from > 0 to <= 0 (bisection to 1e-9 s)."""
    ts = np.linspace(t0, t1, n)
    v = np.array([f(t) for t in ts])
    out = []
    for i in np.nonzero((v[:-1] > 0) & (v[1:] <= 0))[0]:
        a, b = ts[i], ts[i + 1]
        for _ in range(60):
            c = 0.5 * (a + b)
            a, b = (c, b) if f(c) > 0 else (a, c)
        out.append(b)
    return np.array(out)


def test_scripted_stick_motion_through_the_pad_gives_the_expected_hits():
    dt = 0.001
    arms = make_arms(dt=dt, drumsticks=True)
    top = -0.300
    arms.add_pad(center=(0.14, 0.0, top - 0.01), size=(0.14, 0.40, 0.02))
    hz, mid, amp = 2.0, 0.9, 0.35
    names = list(arms.joint_names)
    iL, iR = names.index("LShoulderPitch"), names.index("RShoulderPitch")

    def pitch(t, side):
        return mid + (1 if side == 0 else -1) * amp * math.sin(2 * math.pi * hz * t)

    duration = 2.0
    detectors = (HitDetector(0.04), HitDetector(0.04))
    q = np.zeros(len(names))
    for i in range(int(round(duration / dt)) + 1):
        t = i * dt
        q[iL], q[iR] = pitch(t, 0), pitch(t, 1)
        arms.set_state(q)
        left, right, other = arms.contacts(check=True)
        assert not other
        detectors[0].update(t, left)
        detectors[1].update(t, right)
    for side in (0, 1):
        expected = _crossings(lambda t: _tip_bottom_z(pitch(t, side)) - top, 0.0, duration)
        hits = np.array(detectors[side].times)
        assert len(expected) == 4  # 2 Hz for 2 s
        assert hits.size == expected.size, (side, hits, expected)
        # first control step in contact: at or after the crossing, at most one step later
        assert np.all(hits - expected >= -1e-9), (hits, expected)
        assert np.all(hits - expected <= dt + 1e-9), (hits, expected)


def test_hit_detector_counts_rising_edges_and_debounces_chatter():
    det = HitDetector(debounce=0.04)
    dt = 0.001
    flags = np.zeros(400, bool)
    flags[50:60] = True  # a hit ...
    flags[62:64] = True  # ... chattering 2 ms later: the same hit
    flags[70:75] = True  # a rebound 10 ms after release: still the same hit
    flags[200:230] = True  # a new hit, 136 ms later
    flags[300] = True  # a one-step touch, long after: a hit
    for i, f in enumerate(flags):
        det.update(i * dt, bool(f))
    np.testing.assert_allclose(det.times, [0.050, 0.200, 0.300])


def test_drum_scene_hits_once_per_cycle_in_time(drum_pattern):
    r = simulate(drum_pattern, 3.0, scene="drum")
    d = r.metrics["drum"]
    period = drum_pattern.period
    top = d["pad_top_m"]
    assert r.pad is not None and r.pad.top == pytest.approx(top)
    for side in ("left", "right"):
        s = d[side]
        assert s["expected_hits"] >= 4
        assert s["missed"] == 0 and s["extra"] == 0, s
        assert s["expected_hits_per_cycle"] == 1
        assert s["hits"] == s["expected_hits"]
        assert s["hits_per_cycle"] == pytest.approx(1.0, abs=0.1)
        assert s["timing_jitter_s"] < 0.005
        assert abs(s["timing_offset_s"]) < 0.05 * period
    # anti-phase arms: the right stick hits half a cycle after the left
    left, right = np.array(d["left"]["hit_times_s"]), np.array(d["right"]["hit_times_s"])
    lag = np.mod(right[0] - left[0], period)
    assert abs(lag - 0.5 * period) < 0.05 * period
    assert d["other_body_contacts"] == 0
    assert r.contacts[:, :2].any(axis=0).all()
    # the strokes disturb the arms, but the light wrists are not twisted by the pad
    assert r.metrics["rms_error_deg_worst"] < 2.0


def test_an_impulse_on_the_arm_is_recovered_and_the_recovery_time_reported(drum_pattern):
    push = Impulse(body="LForeArm", force=(0.0, 0.0, 30.0), start=1.0, duration=0.02)
    r = simulate(drum_pattern, 3.0, perturbation=push)
    p = r.metrics["perturbation"]
    assert p["peak_error_deg"] > 3.0  # the push really moved the arm
    assert p["recovered"]
    rec = r.metrics["recovery_time_s"]
    assert rec is not None and push.duration < rec < 1.0
    # back on the pattern: the last second tracks as well as without the push
    late = r.time > r.time[-1] - 1.0
    err = np.degrees(np.abs(r.actual[late] - r.desired[late]))
    assert err.max() < 0.5
    # and the push moved the pushed arm, not the other one
    names = list(r.joint_names)
    during = (r.time > push.start) & (r.time < push.start + 0.3)
    e = np.degrees(np.abs(r.actual[during] - r.desired[during])).max(axis=0)
    assert e[: 5].max() > 3.0
    assert e[names.index("RShoulderPitch")] < 0.5


def test_gif_and_pngs_are_written_and_not_blank(drum_pattern, tmp_path):
    from PIL import Image

    r = simulate(drum_pattern, 1.2, scene="drum", fps=20)
    out = r.save(tmp_path, stills=2)
    for key in ("metrics", "npz", "csv", "tracking", "torques", "gif"):
        assert out[key].exists() and out[key].stat().st_size > 0, key
    assert len(out["stills"]) == 2
    import json

    saved = json.loads(out["metrics"].read_text())
    assert saved["metrics"]["drum"]["hits"] == r.metrics["drum"]["hits"]
    with Image.open(out["gif"]) as gif:
        n = gif.n_frames
        assert n >= 15
        frames = []
        for k in (0, n // 3, 2 * n // 3):
            gif.seek(k)
            frames.append(np.asarray(gif.convert("L"), dtype=float))
    for f in frames:
        assert f.std() > 5  # not blank
    assert np.abs(frames[0] - frames[1]).mean() > 0.1  # the robot moves between frames
    assert np.abs(frames[1] - frames[2]).mean() > 0.1
    stills = []
    for p in [out["tracking"], *out["stills"]]:
        with Image.open(p) as im:
            a = np.asarray(im.convert("L"), dtype=float)
        assert a.std() > 5, p
        stills.append(a)
    assert np.abs(stills[1] - stills[2]).mean() > 0.1


def test_tracking_a_learned_drumming_pattern():
    """The whole pipeline: built-in drumming demonstration -> pcpg.learn -> NAO in DART."""
    import pcpg

    demo = pcpg.default_demonstration()
    pattern = pcpg.learn(demo).pattern
    m = simulate(pattern, 3.0).metrics
    for name, rms in m["rms_error_deg"].items():
        assert rms < 2.0, name
    assert m["max_speed_factor"] > 1.0
    # on the drum: every stroke of the learned cycle lands, once, in time. The impacts push the
    # arms off their path: the joints the pattern moves stay within 3 deg RMS, and the wrists it
    # holds (yaw, which the stick's friction on the pad twists) within 5 deg; the wrists' figure
    # moves between 2.3 and 3.5 deg for learned patterns whose components differ by < 0.2 deg.
    drum = simulate(pattern, 3.0, scene="drum").metrics
    for c, name in enumerate(pattern.channel_names):
        limit = 3.0 if len(pattern.components(c)) else 5.0
        assert drum["rms_error_deg"][name] < limit, name
    d = drum["drum"]
    assert d["expected_hits"] >= 4
    assert d["missed"] == 0 and d["extra"] == 0, d
    assert d["timing_jitter_s"] < 0.005


def test_joints_outside_the_pattern_hold_the_default_pose_and_runs_are_deterministic():
    from pcpg.sim import DEFAULT_POSE

    comps = {"LShoulderPitch": (0.9, [(1, 0.2, 0.0)]), "LElbowRoll": (-1.0, [(1, 0.2, 0.3)])}
    pattern = make_pattern(comps)
    a = simulate(pattern, 0.8)
    b = simulate(pattern, 0.8)
    np.testing.assert_array_equal(a.actual, b.actual)
    np.testing.assert_array_equal(a.torque, b.torque)
    names = list(a.joint_names)
    for name in ("RShoulderPitch", "RElbowRoll", "LWristYaw"):
        j = names.index(name)
        np.testing.assert_allclose(a.desired[:, j], DEFAULT_POSE[name])
        assert np.abs(a.actual[:, j] - DEFAULT_POSE[name]).max() < math.radians(0.2)
    j = names.index("LShoulderPitch")
    assert np.ptp(a.desired[:, j]) > 0.3
    assert a.metrics["pattern_joints"] == ["LShoulderPitch", "LElbowRoll"]


def test_a_push_on_an_unknown_body_is_refused_before_running(drum_pattern):
    from pcpg.errors import SimulationError

    with pytest.raises(SimulationError, match="LForeArm"):
        simulate(drum_pattern, 1.0, perturbation={"body": "LFoot"})
    with pytest.raises(SimulationError, match="hold"):
        simulate(drum_pattern, 1.0, hold={"HeadYaw": 0.0})
    # a pattern that only turns the wrists moves no stick tip up and down: nothing to drum on
    wrists = make_pattern({"LWristYaw": (0.0, [(1, 0.5, 0.0)]), "RWristYaw": (0.0, [(1, 0.5, 0.0)])})
    with pytest.raises(SimulationError, match="no stick tip moves"):
        simulate(wrists, 1.0, scene="drum")


def test_one_arm_drums_while_the_other_is_held(drum_pattern):
    from sim_helpers import drum_components

    left = {k: v for k, v in drum_components().items() if k.startswith("L")}
    pattern = make_pattern(left)
    r = simulate(pattern, 2.0, scene="drum", hold={"RShoulderPitch": 0.2})
    d = r.metrics["drum"]
    assert d["left"]["expected_hits"] >= 3
    assert d["left"]["missed"] == 0 and d["left"]["extra"] == 0
    assert d["right"]["expected_hits"] == 0 and d["right"]["hits"] == 0
    j = list(r.joint_names).index("RShoulderPitch")
    assert abs(r.actual[-1, j] - 0.2) < math.radians(0.5)


def test_an_asymmetric_pattern_gets_a_turned_pad_that_both_sticks_strike_alike():
    from sim_helpers import drum_components

    comps = drum_components()
    off, parts = comps["RShoulderPitch"]
    comps["RShoulderPitch"] = (off + 0.08, parts)  # the right stick reaches lower
    r = simulate(make_pattern(comps), 2.5, scene="drum")
    d = r.metrics["drum"]
    assert abs(d["pad_roll_deg"]) > 1.0
    for side in ("left", "right"):
        assert d[side]["expected_hits"] >= 3
        assert d[side]["missed"] == 0 and d[side]["extra"] == 0, d[side]
    assert r.metrics["rms_error_deg_worst"] < 2.0


def test_the_gif_shows_every_recorded_frame_in_real_time_and_a_hit_in_orange(drum_pattern, tmp_path):
    from PIL import Image

    from pcpg.sim import render

    r = simulate(drum_pattern, 2.0, scene="drum")  # frames recorded at 25 frames/s
    n = len(r.frame_times)
    assert n == 50
    path = render.animate(r, tmp_path / "all.gif")
    with Image.open(path) as gif:
        assert gif.n_frames == n  # every frame, none skipped
        assert gif.info["duration"] == 40  # 25 frames/s: real time
        hit = int(np.nonzero(r.frame_contacts[:, :2].any(axis=1))[0][0])
        gif.seek(hit)
        rgb = np.asarray(gif.convert("RGB"), dtype=int)
    orange = (np.abs(rgb - np.array([0xFF, 0x7F, 0x0E])).sum(axis=2) < 40).sum()
    assert orange > 20  # the tip on the pad keeps its colour through the GIF's palette
    window = render.animate(r, tmp_path / "window.gif", max_frames=20)
    with Image.open(window) as gif:
        assert gif.n_frames == 20 and gif.info["duration"] == 40  # the last 20 frames, not a subsample
        gif.seek(19)
        last = np.asarray(gif.convert("L"), dtype=float)
    with Image.open(path) as gif:
        gif.seek(n - 1)
        assert np.abs(np.asarray(gif.convert("L"), dtype=float) - last).mean() < 1.0  # the same last frame


def test_torque_plot_has_labelled_axes_with_units(drum_pattern, tmp_path, monkeypatch):
    from pcpg.sim import render

    r = simulate(drum_pattern, 0.5)
    saved = []
    monkeypatch.setattr(render, "_save_figure", lambda fig, path: saved.append(fig))
    render.plot_torques(r, tmp_path / "torques.png")
    axes = [a for a in saved[0].axes if a.get_visible()]
    assert len(axes) == 10
    assert all(a.get_ylabel() == "torque (N m)" for a in axes)
    assert {a.get_xlabel() for a in axes[-2:]} | {a.get_xlabel() for a in axes} >= {"simulated time (s)"}
    assert all("N m" in a.get_title() for a in axes)
