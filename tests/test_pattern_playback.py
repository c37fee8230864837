"""Pattern files and real-time playback through the Python API."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pcpg


@pytest.fixture(scope="module")
def learned():
    w = 2 * np.pi * 1.1
    t = np.linspace(0.0, 20.0, 1001)  # 22 whole periods: a fixed pool replays it with no seam
    x = 0.4 + 0.8 * np.sin(w * t) + 0.3 * np.sin(2 * w * t + 0.7)
    options = pcpg.PoolOptions(oscillators=2, initial_frequencies=[0.9 * w, 2.1 * w], learn_time=300.0)
    return t, x, w, pcpg.learn(t, x, options=options)


def test_pool_playback_reproduces_the_signal(learned):
    t, x, w, result = learned
    pattern = result.pattern
    assert abs(pattern.fundamental / w - 1) < 2e-3
    assert pattern.offsets[0] == pytest.approx(0.4, abs=0.02)
    gen = pcpg.PatternGenerator(pattern, dt=1e-3)
    periods = 10
    traj = gen.run(int(round(periods * pattern.period / 1e-3)))
    ref = 0.4 + 0.8 * np.sin(w * traj.time) + 0.3 * np.sin(2 * w * traj.time + 0.7)
    # Align the phase of the playback with the signal (playback starts at phase 0).
    best = min(np.sqrt(np.mean((traj.position[:, 0] - np.roll(ref, s)) ** 2))
               for s in range(0, int(pattern.period / 1e-3), 2))
    assert best / np.std(ref) < 0.02


def test_generator_matches_pattern_on_the_cycle_and_derivatives_are_consistent(learned):
    pattern = learned[3].pattern
    gen = pcpg.PatternGenerator(pattern, dt=1e-3)
    traj = gen.run(3000)
    np.testing.assert_allclose(traj.position, pattern.evaluate(traj.phase), atol=1e-12)
    fd_v = np.gradient(traj.position[:, 0], 1e-3)
    fd_a = np.gradient(traj.velocity[:, 0], 1e-3)
    assert np.max(np.abs(fd_v[5:-5] - traj.velocity[5:-5, 0])) < 1e-3 * np.max(np.abs(traj.velocity))
    assert np.max(np.abs(fd_a[5:-5] - traj.acceleration[5:-5, 0])) < 1e-2 * np.max(np.abs(traj.acceleration))


def test_perturbed_generator_returns_to_the_cycle(learned):
    pattern = learned[3].pattern
    gen = pcpg.PatternGenerator(pattern, dt=1e-3)
    gen.run(500)
    gen.perturb(radius=-0.7)
    assert gen.radius == pytest.approx(0.3)
    traj = gen.run(2000)
    assert abs(gen.radius - 1) < 1e-3
    np.testing.assert_allclose(traj.position[-1], pattern.evaluate(traj.phase[-1]), atol=1e-3)


def test_commands_take_effect_smoothly(learned):
    pattern = learned[3].pattern
    dt = 1e-3
    gen = pcpg.PatternGenerator(pattern, dt=dt)
    gen.run(1000)
    gen.set_frequency_scale(1.5)
    gen.set_amplitude_scale(0.5)
    traj = gen.run(4000)
    assert gen.frequency == pytest.approx(1.5 * pattern.fundamental, rel=1e-3)
    jumps = np.abs(np.diff(traj.position[:, 0]))
    assert jumps.max() < 2.0 * np.max(np.abs(traj.velocity)) * dt  # no step in position
    assert np.max(np.abs(np.diff(traj.velocity[:, 0]))) < 2.0 * np.max(np.abs(traj.acceleration)) * dt
    late = traj.position[-1500:, 0]
    amplitude = 0.5 * (late.max() - late.min())
    full = 0.5 * np.ptp(pattern.evaluate(np.linspace(0, 2 * np.pi, 400))[:, 0])
    assert amplitude == pytest.approx(0.5 * full, rel=0.03)
    gen.set_offset(0.2)
    gen.run(3000)
    mid = gen.run(int(pattern.period / 1.5 / dt)).position[:, 0]
    assert 0.5 * (mid.max() + mid.min()) == pytest.approx(0.2 + 0.5 * (late.max() + late.min()), abs=0.02)


def test_round_trip_through_a_file(tmp_path, learned):
    pattern = learned[3].pattern
    path = pattern.save(tmp_path / "p.json")
    again = pcpg.Pattern.load(path)
    assert again == pattern
    assert again.provenance["method"] == "pool"
    assert not list(tmp_path.glob("*.tmp"))


def test_from_components_and_evaluate():
    p = pcpg.Pattern.from_components(2.0, {"a": (0.5, [(1, 1.0, 0.0), (3, 0.2, 1.0)]), "b": (0.0, [])})
    phi = np.array([0.3, 1.7])
    np.testing.assert_allclose(p.evaluate(phi)[:, 0], 0.5 + np.sin(phi) + 0.2 * np.sin(3 * phi + 1.0))
    np.testing.assert_allclose(p.evaluate(phi)[:, 1], 0.0)
    assert p.period == pytest.approx(np.pi)
    assert "Pattern(" in repr(p)


@pytest.mark.parametrize("text, message", [
    ("", "empty"),
    ('{"format": "pcpg.pattern", "version": 1, "fundamental": 2.0, "channels": [{"name": "a"', "not valid JSON"),
    ('{"format": "pcpg.pattern", "version": 99, "fundamental": 2.0, "channels": []}', "version 99"),
    ('{"format": "pcpg.pattern", "version": 1, "fundamental": "x", "channels": []}', "fundamental"),
    ('{"format": "pcpg.pattern", "version": 1, "fundamental": 2.0, "channels": [{"name": "a", "offset": 0,'
     ' "components": [{"harmonic": 1.5, "amplitude": 1, "phase": 0}]}]}', r"channels\[0\].components\[0\].harmonic"),
    ('{"format": "other"}', "format"),
])
def test_malformed_pattern_files_name_the_problem(tmp_path, text, message):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(pcpg.PatternFileError, match=message) as info:
        pcpg.Pattern.load(path)
    assert str(path) in str(info.value)


def test_missing_pattern_file(tmp_path):
    with pytest.raises(pcpg.PatternFileError, match="no such pattern file"):
        pcpg.Pattern.load(tmp_path / "none.json")


@pytest.mark.parametrize("bad", [
    dict(time=[0, 1, 2, 3], signals=[0, 1, np.nan, 1]),
    dict(time=[0, 1, 2, 3], signals=[0, 1, 0]),
    dict(time=[0, 1, 1, 3], signals=[0, 1, 0, 1]),
    dict(time=[0, 1, 2, 3], signals=[0, np.inf, 0, 1]),
])
def test_bad_learning_input_is_rejected_clearly(bad):
    with pytest.raises(pcpg.LearningError):
        pcpg.learn(bad["time"], bad["signals"], method="pool")


def test_dt_too_large_for_the_highest_frequency():
    t = np.linspace(0, 10, 500)
    with pytest.raises(pcpg.LearningError, match="too large"):
        pcpg.learn(t, np.sin(t), method="pool", options=dict(initial_frequencies=[300.0], dt=0.01))
    with pytest.raises(ValueError, match="dt"):
        pcpg.PatternGenerator(pcpg.Pattern.from_components(1.0, {"a": (0, [(1, 1, 0)])}), dt=0.0)


def test_import_does_not_load_dartpy():
    import subprocess
    import sys
    code = "import sys, pcpg; print('dartpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_provenance_is_plain_json(learned):
    prov = learned[3].pattern.provenance
    json.dumps(prov)
    assert prov["options"]["oscillators"] == 2


def test_commands_that_would_overflow_the_outputs_are_refused():
    pattern = pcpg.Pattern.from_components(2 * np.pi, {"a": (0.0, [(1, 1.0, 0.0)]), "b": (0.0, [(2, 0.5, 0.0)])})
    gen = pcpg.PatternGenerator(pattern, dt=0.001)
    for bad in (1e308, [1.0, 1e7]):
        with pytest.raises(pcpg.PcpgError, match="1e[+]?0?6"):
            gen.set_amplitude_scale(bad)
    with pytest.raises(pcpg.PcpgError, match="1e[+]?0?6"):
        gen.set_offset([0.0, -1e300])
    gen.set_amplitude_scale([0.5, 2.0])
    with pytest.raises(pcpg.PcpgError, match="channel 'b'.*nothing changed"):
        gen.set_amplitude_scale([3.0, -1.0])  # channel a is not changed either
    gen.run(3000)
    assert gen.position[0] == pytest.approx(0.5 * np.sin(gen.phase), abs=0.02)
    gen.set_amplitude_scale(1e6)  # the bound itself is accepted, and the outputs stay finite
    trajectory = gen.run(2000)
    assert np.all(np.isfinite(trajectory.acceleration))
