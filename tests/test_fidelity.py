"""pcpg.metrics.cycle_fidelity: a pattern judged against a recording cycle by cycle, against the
person's own cycle-to-cycle variation (docs/methods.md, "Cycle-by-cycle fidelity")."""

import numpy as np
import pytest

import pcpg
from pcpg import metrics
from pcpg.errors import LearningError
from pcpg.metrics import cycle_fidelity, waveform_error

HZ = 0.8
W = 2 * np.pi * HZ


def _recording(duration=60.0, rate=100.0, drift=0.0, noise=0.0, phase0=0.0, seed=0):
    """Two joints that carry the rhythm and one held still, the tempo W (1 + drift sin(W t / 12))
    from the phase phase0."""
    t = np.arange(int(round(duration * rate))) / rate
    nu = W / 12
    phi = phase0 + W * t + drift * W / nu * (1 - np.cos(nu * t))
    x = np.stack([0.6 * np.sin(phi) + 0.2 * np.sin(2 * phi + 0.5),
                  0.4 * np.sin(phi + 1.0) + 0.1 * np.sin(3 * phi),
                  np.full(t.size, 0.02)], axis=1)
    x[:, :2] += noise * np.random.default_rng(seed).normal(size=(t.size, 2))
    return t, x


def _pattern(a0=1.0, a2=0.0):
    """The person's own cycle: joint 0's amplitude times a0, the still joint moved by a2."""
    return pcpg.Pattern.from_components(W, {
        "shoulder": (0.0, [(1, 0.6 * a0, 0.0), (2, 0.2 * a0, 0.5)]),
        "elbow": (0.0, [(1, 0.4, 1.0), (3, 0.1, 0.0)]),
        "wrist": (0.02, [(1, a2, 0.0)] if a2 else []),
    })


def _fold_pattern(t, x, bins=128, harmonics=5):
    """A pattern of the recording folded at the mean period, as waveform_error folds it: what a
    learner that copies the smear makes."""
    T = 2 * np.pi / W
    cycles = int(np.floor((t[-1] - t[0]) / T + 1e-9))
    u = (np.arange(bins) + 0.5) / bins
    when = t[-1] - cycles * T + (np.arange(cycles)[:, None] + u[None, :]) * T
    ref = np.stack([np.interp(when, t, x[:, c]).mean(axis=0) for c in range(x.shape[1])], axis=1)
    channels = {}
    for c, name in enumerate(("shoulder", "elbow", "wrist")):
        comps = []
        for k in range(1, harmonics + 1):
            a = 2 / bins * np.sum(ref[:, c] * np.cos(2 * np.pi * k * u))
            b = 2 / bins * np.sum(ref[:, c] * np.sin(2 * np.pi * k * u))
            if np.hypot(a, b) > 1e-9:
                comps.append((k, float(np.hypot(a, b)), float(np.arctan2(a, b))))
        channels[name] = (float(ref[:, c].mean()), comps)
    return pcpg.Pattern.from_components(W, channels)


def test_under_a_drifting_tempo_the_clean_cycle_beats_the_smeared_fold():
    # +-8 % tempo over 12 cycles: the fixed fold averages cycles displaced by up to 0.96 rad.
    t, x = _recording(drift=0.08, noise=0.01)
    clean, smeared = _pattern(), _fold_pattern(t, x)
    # the waveform error prefers the smear ...
    assert waveform_error(smeared, t, x) < 0.05 < 0.3 < waveform_error(clean, t, x)
    good, bad = cycle_fidelity(clean, t, x), cycle_fidelity(smeared, t, x)
    # ... the cycles do not: the clean cycle scores at the person's variation floor
    assert good.drift > 0.5 and good.variation > 0.01
    assert 0.9 <= good.ratio < 1.2 and good.faithful
    assert bad.error > 5 * good.error and bad.ratio > 3 and not bad.faithful
    assert bad.lost == (0, 1) and bad.amplitude_ratio[0] < 0.75
    assert good.period == pytest.approx(1 / HZ, rel=0.01)


def test_a_pattern_that_loses_a_joints_motion_names_it_lost():
    t, x = _recording(30.0)
    f = cycle_fidelity(_pattern(a0=0.5), t, x)
    assert f.lost == (0,) and f.names(f.lost) == ["shoulder"]
    assert f.carriers == (0, 1) and f.overshoot == () and f.invented == ()
    assert f.amplitude_ratio[0] == pytest.approx(0.5, abs=0.01)
    assert not f.faithful
    assert cycle_fidelity(_pattern(a0=1.6), t, x).overshoot == (0,)


def test_a_still_joint_that_the_pattern_moves_is_invented():
    t, x = _recording(30.0)
    f = cycle_fidelity(_pattern(a2=0.1), t, x)
    assert f.invented == (2,) and np.isnan(f.amplitude_ratio[2])
    assert f.pattern_amplitude[2] == pytest.approx(0.2, abs=1e-3)
    assert not f.faithful
    assert cycle_fidelity(_pattern(a2=0.03), t, x).invented == ()  # under 5 degrees


def test_the_figures_are_those_of_a_numpy_reference_of_the_same_alignment():
    # Dense sampling, so that NumPy's linear interpolation and the core's spline agree.
    t, x = _recording(20.0, rate=1000.0, drift=0.08)
    p = _pattern(a0=0.8)
    f = cycle_fidelity(p, t, x, bins=48)
    b = f.boundaries
    assert b.shape == (f.cycles + 1,) and f.cycles >= 14
    u = (np.arange(48) + 0.5) / 48
    when = b[:-1, None] + u[None, :] * np.diff(b)[:, None]  # (N, bins)
    X = np.stack([np.interp(when, t, x[:, c]) for c in range(3)], axis=2)  # (N, bins, C)
    P = p.evaluate(2 * np.pi * u)  # (bins, C)
    rms = np.sqrt(((X - P) ** 2).mean(axis=(0, 1)))
    np.testing.assert_allclose(f.channel_rms, rms, rtol=1e-3, atol=1e-9)
    sigma2 = X.reshape(-1, 3).var(axis=0)[:2]
    np.testing.assert_allclose(f.error, np.sqrt((rms[:2] ** 2).sum() / sigma2.sum()), rtol=1e-3)
    spread = ((X - X.mean(axis=0)) ** 2).sum(axis=(0, 1))[:2] / ((f.cycles - 1) * 48)
    np.testing.assert_allclose(f.variation, np.sqrt(spread.sum() / sigma2.sum()), rtol=1e-2)
    np.testing.assert_allclose(f.person_amplitude[:2], np.ptp(X.mean(axis=0), axis=0)[:2], rtol=1e-3)
    np.testing.assert_allclose(f.pattern_amplitude, np.ptp(P, axis=0), rtol=1e-9, atol=1e-12)
    assert f.period == pytest.approx((b[-1] - b[0]) / f.cycles)


def test_a_steady_recording_and_its_exact_pattern_score_zero():
    # from the phase 1 rad: the cycles start between the candidate boundaries
    t, x = _recording(60.0, phase0=1.0)
    f = cycle_fidelity(_pattern(), t, x)
    assert f.error < 1e-3 and f.variation < 1e-3 and f.faithful
    assert f.cycles == 47 and np.allclose(np.diff(f.boundaries), 1 / HZ, atol=1e-3)
    assert f.boundaries[0] == pytest.approx((2 * np.pi - 1.0) / W, abs=1e-3)
    assert f.drift < 0.01
    np.testing.assert_allclose(f.amplitude_ratio[:2], 1.0, atol=1e-3)
    np.testing.assert_allclose(f.phase_lag[:2], 0.0, atol=0.01)
    assert np.isnan(f.channel_error[2]) and f.periodicity[2] == 0.0


def test_bad_input_is_refused():
    t, x = _recording(10.0)
    with pytest.raises(LearningError, match="channels"):
        cycle_fidelity(_pattern(), t, x[:, :2])
    with pytest.raises(LearningError, match="do not match"):
        cycle_fidelity(_pattern(), t[:-1], x)
    slow = pcpg.Pattern.from_components(W / 10, {n: (0.0, [(1, 0.1, 0.0)]) for n in ("shoulder", "elbow", "wrist")})
    with pytest.raises(LearningError, match="shorter than one period"):
        cycle_fidelity(slow, t, x)
    with pytest.raises(LearningError, match="bins"):
        cycle_fidelity(_pattern(), t, x, bins=3)
    with pytest.raises(LearningError, match="constant"):
        cycle_fidelity(_pattern(), t, np.full_like(x, 0.1))


def test_the_thresholds_are_the_cores():
    from pcpg import _core
    o = _core.FidelityOptions()
    assert metrics.STILL_AMPLITUDE == o.still_amplitude == pytest.approx(np.deg2rad(5.0))
    assert (metrics.LOST_RATIO, metrics.OVERSHOOT_RATIO, metrics.MAX_FIDELITY_RATIO) == (0.75, 1.33, 1.5)
    assert metrics.MIN_PERIODICITY == 0.4 and metrics.FIDELITY_BINS == 64 and metrics.FIDELITY_MAX_CYCLES == 200


def test_every_threshold_is_documented_with_the_cores_default():
    import re
    from pathlib import Path

    from pcpg import _core
    root = Path(__file__).resolve().parents[1]
    header = (root / "cpp" / "include" / "pcpg" / "fidelity.hpp").read_text()
    body = header[header.index("struct FidelityOptions {"):]
    body = body[:body.index("\n};")]
    members = re.findall(r"^\s+(?:int|double)\s+(\w+)\s*=", body, re.M)
    assert len(members) >= 13, members
    doc = (root / "docs" / "methods.md").read_text()
    section = doc[doc.index("## Cycle-by-cycle fidelity"):]
    section = section[:section.index("\n## ", 5)]
    documented = {}
    for row in re.finditer(r"^\|([^|]+)\|\s*([^|]+?)\s*\|[^|]+\|\s*$", section, re.M):
        names = re.findall(r"`(\w+)`", row.group(1))
        values = [v.split(" (")[0] for v in row.group(2).split(", ")]
        if names and len(names) == len(values):
            documented.update(zip(names, values))
    options = _core.FidelityOptions()
    for name in members:
        assert name in documented, f"docs/methods.md has no row for FidelityOptions::{name}"
        assert float(documented[name]) == pytest.approx(getattr(options, name), rel=1e-3), name


def test_the_recordings_noise_does_not_make_the_persons_exact_cycle_look_lost():
    """Sensor noise widens every single cycle's peak-to-peak; the person's amplitude is that of
    their mean aligned cycle, so the exact pattern keeps a ratio of about 1 on a noisy take (by the
    median per-cycle peak-to-peak, 0.1 rad of noise gave 0.91 and 0.87 here)."""
    t, x = _recording(40.0, rate=30.0, noise=0.1)
    f = cycle_fidelity(_pattern(), t, x)
    assert set(f.carriers) == {0, 1} and not f.lost and not f.overshoot
    np.testing.assert_allclose(f.amplitude_ratio[:2], 1.0, atol=0.05)


def test_the_warnings_name_the_joint_the_problem_and_its_cause():
    """pcpg.fidelity words what pcpg learn, the report and learn-batch say of a pattern."""
    from pcpg import fidelity

    t, x = _recording(40.0, rate=30.0)
    names = ("shoulder", "elbow", "wrist")
    assert fidelity.warnings(cycle_fidelity(_pattern(), t, x), names) == []  # the person's own cycle
    f = cycle_fidelity(_pattern(a0=0.5, a2=0.2), t, x)
    said = fidelity.warnings(f, names, cleaning={"at_limit": {"shoulder": 0.3}})
    assert len(said) == 3, said  # the lost joint, the invented motion, and the poor fit they make
    assert said[0].startswith("shoulder keeps 50 % of the person's motion") and "at NAO's limit in 30 %" in said[0]
    assert said[1].startswith("wrist swings 23") and "motion the person did not make" in said[1]
    assert "at NAO's limit" not in said[1]  # the cause is the joint's own
    assert said[2].startswith("a poor fit: the pattern's cycle is") and "at NAO's limit" not in said[2]
    assert f"error {f.error:.3f}" in fidelity.headline(f)
    data = fidelity.summary(f, names)
    assert data["lost"] == ["shoulder"] and data["invented"] == ["wrist"] and data["faithful"] is False
