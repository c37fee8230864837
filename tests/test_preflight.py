"""The pre-flight check: NAO's limits at the requested speed and amplitude, and self-collision."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from sim_helpers import make_pattern, needs_dart

from pcpg import nao, preflight
from pcpg.testing import crossing_pattern

pytestmark = needs_dart


def test_the_drumming_pattern_passes_at_its_own_speed():
    rep = preflight.check(make_pattern(), 1.0, 1.0)
    assert rep.ok, rep.problems
    assert rep.self_collision["checked"] and not rep.self_collision["any"]
    # about 100 poses a second over one period, at three stages of the amplitude ramp
    period = 1 / 1.7
    assert rep.self_collision["samples_per_period"] >= math.ceil(100 * period)
    assert set(rep.self_collision["amplitude_stages"]) == {"0", "0.5", "1"}
    assert set(rep.position) == set(make_pattern().channel_names)


def test_too_fast_is_refused_by_velocity_and_effort_with_the_joint_named():
    rep = preflight.check(make_pattern(), 1.0, 1.0)
    sv, se = rep.velocity["speed_factor"], rep.effort["speed_factor"]
    fast = preflight.check(make_pattern(), 1.05 * max(sv, se), 1.0)
    kinds = {p.split(":")[0] for p in fast.problems}
    assert kinds == {"velocity", "effort"}
    assert rep.velocity["limiting_joint"] in " ".join(fast.problems)
    # just below the lower factor: fine
    assert preflight.check(make_pattern(), 0.95 * min(sv, se), 1.0).ok


def test_beyond_a_position_limit_is_refused():
    p = make_pattern()
    # LElbowRoll: offset -1.0 rad, swing about 0.3 rad; at amplitude x2.5 it reaches past -1.545
    rep = preflight.check(p, 1.0, 2.5)
    assert not rep.ok
    assert not rep.position["LElbowRoll"]["ok"]
    assert any(s.startswith("position: LElbowRoll") for s in rep.problems)
    assert rep.position["LElbowRoll"]["min"] < nao.joint("LElbowRoll").lower


def test_crossing_sticks_are_found_with_the_pair_and_the_times():
    pat = crossing_pattern()
    rep = preflight.check(pat, 1.0, 1.0)
    assert not rep.ok
    pairs = {tuple(p["bodies"]): p for p in rep.self_collision["pairs"]}
    assert ("LStick", "RStick") in pairs
    p = pairs[("LStick", "RStick")]
    assert p["kind"] == "stick-stick"
    # the elbows bend in during the second half of the cycle: contact there, not in the first
    period = pat.period
    for a, b in p["intervals_s"]:
        assert 0.45 * period <= a <= b < period
    assert any("self-collision: LStick-RStick" in s for s in rep.problems)
    # the start pose (amplitude 0) is clear, and without sticks nothing touches
    assert rep.self_collision["amplitude_stages"]["0"] is False
    assert preflight.check(pat, 1.0, 1.0, drumsticks=False).ok


def test_the_sweep_reports_contact_at_a_known_pose_and_none_apart():
    from pcpg.sim.model import DEFAULT_POSE
    from pcpg.sim.simulate import JOINTS, make_arms

    arms = make_arms(drumsticks=True)
    apart = np.array([DEFAULT_POSE[j] for j in JOINTS])
    # both hands swung in front of the chest until they meet: ShoulderRoll inwards, elbows bent in
    together = apart.copy()
    for j, v in {"LShoulderPitch": 0.0, "LShoulderRoll": 0.0, "LElbowYaw": 0.0, "LElbowRoll": -0.79,
                 "RShoulderPitch": 0.0, "RShoulderRoll": 0.0, "RElbowYaw": 0.0, "RElbowRoll": 0.79}.items():
        together[JOINTS.index(j)] = v
    sweep = preflight.self_collisions(arms, np.array([apart, together, apart]), np.array([0.0, 0.01, 0.02]))
    bodies = {tuple(p["bodies"]) for p in sweep["pairs"]}
    assert ("LHand", "RHand") in bodies
    assert all(p["intervals_s"] == [[0.01, 0.01]] for p in sweep["pairs"])
    # the arms resting at the default pose touch nothing (no false contact at the joints)
    assert not preflight.self_collisions(arms, apart[None], np.zeros(1))["any"]


def test_the_pairs_cover_the_classes_the_check_promises():
    pairs = preflight.collision_pairs(True)
    kinds = {k for _, _, k in pairs}
    assert kinds == {"arm-arm", "stick-stick", "arm-torso", "arm-head"}
    assert ("LShoulder", "torso", "arm-torso") not in pairs  # they meet at their joint
    assert not any(a[0] == b[0] and b not in ("torso", "head") for a, b, _ in pairs)  # no arm against itself
    assert all("Stick" not in a + b for a, b, _ in preflight.collision_pairs(False))


def test_simulate_metrics_hold_the_simulated_runs_self_collision():
    from pcpg.sim import simulate

    m = simulate(crossing_pattern(), 1.3, drumsticks=True, warmup=0.5).metrics
    sc = m["self_collision"]
    assert sc["checked"] and sc["drumsticks"]
    assert ("LStick", "RStick") in {tuple(p["bodies"]) for p in sc["pairs"]}
    assert sc["samples"] == pytest.approx(130, abs=1)  # every 10 ms
    clean = simulate(make_pattern(), 0.5).metrics["self_collision"]
    assert clean["checked"] and not clean["any"]


def test_learn_warns_when_the_learned_pattern_self_collides():
    lines = preflight.feasibility(crossing_pattern()).lines()
    assert lines and lines[0].startswith("warning: pcpg run-nao would refuse this pattern: self-collision")
    assert any(s.startswith("  touching: LStick-RStick") for s in lines)
    assert "  (pairs with a Stick touch only with drumsticks in the hands)" in lines
    passing = preflight.feasibility(make_pattern()).lines()
    assert len(passing) == 1 and passing[0].startswith("robot: passes")


def test_the_report_has_a_self_collision_section(tmp_path):
    from pcpg import report

    sweep = preflight.check(crossing_pattern(), 1.0, 1.0).self_collision
    html = report.write_report(tmp_path, pattern=crossing_pattern(), self_collision=sweep).read_text()
    assert "<h2>Self-collision</h2>" in html and "LStick - RStick" in html and "stick-stick" in html


def test_pcpg_learn_prints_the_warning_for_the_builtin_drumming(tmp_path):
    """The built-in demonstration's learned drumming crosses the sticks in front of the body."""
    from pcpg.builtin_demo import write_default_recording

    rec = tmp_path / "d.kinect.txt"
    write_default_recording(rec, seed=0)
    r = subprocess.run([sys.executable, "-m", "pcpg", "learn", str(rec), "-o", str(tmp_path / "p.json"),
                        "--report", str(tmp_path / "report")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    sweep = preflight.check(__import__("pcpg").Pattern.load(tmp_path / "p.json"), 1.0, 1.0).self_collision
    html = (tmp_path / "report" / "report.html").read_text()
    assert "<h2>Self-collision</h2>" in html
    if sweep["any"]:  # the sticks cross: pcpg learn says run-nao would refuse it, and what passes
        assert "pcpg run-nao would refuse this pattern: self-collision" in r.stderr and "Stick" in r.stderr
        assert "--fit-limits" in r.stderr
        assert "These pairs touch" in html and " - ".join(sweep["pairs"][0]["bodies"]) in html
    else:
        assert "would refuse" not in r.stderr and "No pair touches" in html
        assert "robot: passes pcpg run-nao's pre-flight check as learned" in r.stdout


def test_pcpg_simulate_prints_and_saves_the_preflight_check(tmp_path):
    import json

    path = tmp_path / "drum.json"
    make_pattern().save(path)
    out = tmp_path / "sim"
    r = subprocess.run([sys.executable, "-m", "pcpg", "simulate", str(path), "--scene", "none", "--speed", "3",
                        "--duration", "0.5", "--no-report", "-o", str(out)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert "pre-flight   2 problems: pcpg run-nao would refuse" in r.stdout
    assert "velocity: RElbowRoll" in r.stdout or "velocity: LElbowRoll" in r.stdout
    assert "self-contact none" in r.stdout
    saved = json.loads((out / "metrics.json").read_text())["metrics"]
    assert saved["preflight"]["ok"] is False and len(saved["preflight"]["problems"]) == 2
    assert saved["self_collision"]["checked"] and not saved["self_collision"]["any"]


def _overshooting_pattern(excess_deg: float = 0.7):
    """The drumming pattern with RShoulderRoll's swing reaching past its lower limit by ``excess_deg``."""
    import pcpg

    base = make_pattern()
    lower = nao.joint("RShoulderRoll").lower
    swing = 0.3
    channels = {n: (float(base.offsets[i]), base.components(i)) for i, n in enumerate(base.channel_names)}
    channels["RShoulderRoll"] = (lower + swing - math.radians(excess_deg), [(1, swing, 0.0)])
    return pcpg.Pattern.from_components(base.fundamental, channels, {"method": "test"})


def test_feasibility_gives_the_largest_factors_that_pass():
    f = preflight.feasibility(make_pattern())
    assert f.ok and 1.0 < f.max_amplitude < preflight.MAX_FACTOR and f.max_speed > 1.0
    # the bounds are the edges: just inside passes, just beyond fails
    assert preflight.check(make_pattern(), 1.0, 0.99 * f.max_amplitude).ok
    assert not preflight.check(make_pattern(), 1.0, 1.01 * f.max_amplitude).ok
    assert preflight.check(make_pattern(), 0.99 * f.max_speed, 1.0).ok
    assert not preflight.check(make_pattern(), 1.01 * f.max_speed, 1.0).ok
    assert f.line().startswith("robot: passes pcpg run-nao's pre-flight check as learned")
    assert f"amplitude x{f.max_amplitude:.2f}" in f.line() and f"speed x{f.max_speed:.2f}" in f.line()


def test_a_small_overshoot_reads_as_one_and_is_fitted_on_its_joint_alone():
    p = _overshooting_pattern(0.04)
    rep = preflight.check(p, 1.0, 1.0)
    text = [s for s in rep.problems if s.startswith("position: RShoulderRoll")]
    assert text and "passes NAO's lower limit -76.0 deg by 0.04 deg" in text[0], rep.problems
    f = preflight.feasibility(p)
    assert not f.ok and 0.9 < f.max_amplitude < 1.0 and f.max_speed is None
    assert "RShoulderRoll at its lower position limit" in f.line()
    assert preflight.check(p, 1.0, f.max_amplitude * 0.999).ok  # the factor named passes
    fitted, record = preflight.fit_to_limits(p, f)
    assert set(record["scale"]) == {"RShoulderRoll"} and record["why"]["RShoulderRoll"] == "lower position limit"
    assert preflight.check(fitted, 1.0, 1.0).ok
    assert fitted.provenance["fit_limits"]["scale"] == record["scale"] and fitted.provenance["method"] == "test"
    for i, n in enumerate(p.channel_names):  # the other joints are as learned
        if n != "RShoulderRoll":
            assert fitted.components(i) == pytest.approx(p.components(i))
    assert preflight.fit_to_limits(fitted) == (fitted, None)


def test_crossing_sticks_are_fitted_by_scaling_every_joint():
    pat = crossing_pattern()
    f = preflight.feasibility(pat)
    assert not f.ok and 0 < f.max_amplitude < 1 and "self-collision" in f.line()
    fitted, record = preflight.fit_to_limits(pat, f)
    assert preflight.check(fitted, 1.0, 1.0).ok
    assert len(set(record["scale"].values())) == 1  # one scale for all: the contact is between the arms


def test_pcpg_learn_fits_a_refused_pattern_only_when_asked():
    """The step of pcpg learn behind --fit-limits: the fitted pattern replaces the learned one."""
    from pcpg.cli import _feasible
    from pcpg.learned import LearnHistory, LearnResult

    p = _overshooting_pattern(0.7)
    z = np.zeros((0, 0))
    result = LearnResult(p, LearnHistory(np.zeros(0), z, z, z, z, np.zeros(0, int)))
    kept, feasible, record = _feasible(result, False)
    assert kept is result and not feasible.ok and record is None
    assert "pcpg run-nao would refuse this pattern: position: RShoulderRoll" in feasible.line()
    fitted, feasible, record = _feasible(result, True)
    assert feasible.ok and set(record["scale"]) == {"RShoulderRoll"}
    assert "fit_limits" in fitted.pattern.provenance and preflight.check(fitted.pattern, 1.0, 1.0).ok
