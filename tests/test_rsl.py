"""Repeated suggestion learning on generated signals (issue: RSL and multi-joint patterns)."""

from __future__ import annotations

import numpy as np
import pytest

import pcpg
from pcpg.metrics import waveform_error
from pcpg.testing import harmonic_signal, phase_of_fundamental, signal_error

RNG_SEEDS = range(6)


def _sampled(f, duration, rate):
    t = np.arange(0.0, duration, 1.0 / rate)
    return t, f(t)


@pytest.mark.parametrize("harmonics", [(2, 3), (3, 4, 5)])
@pytest.mark.parametrize("f_hz", [0.3, 0.8, 1.7, 3.1, 4.6])
def test_missing_fundamental_is_found(harmonics, f_hz):
    w = 2 * np.pi * f_hz
    rng = np.random.default_rng(int(f_hz * 100) + len(harmonics))
    sig = harmonic_signal(w, harmonics, rng.uniform(0.4, 1.0, len(harmonics)), rng.uniform(0, 2 * np.pi, len(harmonics)))
    rate = max(30.0, 8 * max(harmonics) * f_hz)
    t, x = _sampled(sig, max(20.0, 12 / f_hz), rate)
    result = pcpg.learn(t, x)
    assert abs(result.pattern.fundamental / w - 1) < 0.005, result.rounds
    assert signal_error(result.pattern, 0, sig, w) < 0.02
    # a steady beat is learned as recorded, never resampled to a "constant tempo"
    assert not any(r["tempo_warped"] for r in result.rounds)


def test_fixed_pool_misses_what_rsl_finds():
    """The value RSL adds: a fixed pool started at the same spread does not find the fundamental."""
    w = 2 * np.pi * 1.2
    sig = harmonic_signal(w, (2, 3), (1.0, 0.7), (0.0, 1.0))
    t, x = _sampled(sig, 20.0, 50.0)
    pool = pcpg.learn(t, x, method="pool", options=dict(oscillators=8, learn_time=400.0))
    rsl = pcpg.learn(t, x)
    assert abs(rsl.pattern.fundamental / w - 1) < 0.005
    assert abs(pool.pattern.fundamental / w - 1) > 0.05


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_many_harmonics_with_noise(seed):
    rng = np.random.default_rng(seed)
    f_hz = rng.uniform(0.5, 2.5)
    w = 2 * np.pi * f_hz
    n = int(rng.integers(3, 7))
    sig = harmonic_signal(w, range(1, n + 1), rng.uniform(0.2, 1.0, n), rng.uniform(0, 2 * np.pi, n))
    rate = max(30.0, 10 * n * f_hz)
    t, clean = _sampled(sig, 25.0, rate)
    noisy = clean + 0.05 * np.std(clean) * rng.normal(size=t.size)
    result = pcpg.learn(t, noisy, options=dict(seed=seed))
    assert abs(result.pattern.fundamental / w - 1) < 0.005
    assert signal_error(result.pattern, 0, sig, w) <= 0.05


def test_noisy_signals_are_learned_about_as_well_as_a_fit_given_the_true_period():
    # The pattern is read over one whole pass of the loop, so every sample weighs the same, as
    # in a least-squares fit of the whole recording; read over the last few periods instead,
    # the median was 2.3 times the fit's error on these signals (1.1 now).
    ratios = []
    for seed in range(6):
        rng = np.random.default_rng(100 + seed)
        f_hz = rng.uniform(0.3, 3.0)
        w = 2 * np.pi * f_hz
        ks = tuple(range(1, int(rng.integers(2, 5)) + 1))
        sig = harmonic_signal(w, ks, rng.uniform(0.3, 1.0, len(ks)), rng.uniform(0, 2 * np.pi, len(ks)))
        t, clean = _sampled(sig, max(20.0, 15 / f_hz), max(30.0, 8 * max(ks) * f_hz))
        noisy = clean + 0.05 * np.std(clean) * rng.normal(size=t.size)
        rsl = pcpg.learn(t, noisy)
        fit = pcpg.learn(t, noisy, options=pcpg.FourierOptions(period=2 * np.pi / w,
                                                                harmonics=rsl.pattern.max_harmonic))
        ratios.append(signal_error(rsl.pattern, 0, sig, w) / signal_error(fit.pattern, 0, sig, w))
    assert np.median(ratios) <= 1.5 and max(ratios) <= 2.5, np.round(ratios, 2)


def test_the_kept_round_has_the_lowest_error_over_the_whole_loop():
    # 20 dB SNR: round 0's pattern, read over its last three periods, compares best with the last
    # five (it learned their noise); over every period of the loop the later round is better, and
    # it is the one kept.
    rng = np.random.default_rng(2026)
    w = 2 * np.pi * 1.1
    sig = harmonic_signal(w, (1, 2, 3), rng.uniform(0.3, 1.0, 3), rng.uniform(0, 2 * np.pi, 3), 0.2)
    t, clean = _sampled(sig, 20.0, 30.0)
    noisy = clean + np.sqrt(np.var(clean) / 100) * rng.normal(size=t.size)
    result = pcpg.learn(t, noisy)
    best = [r for r in result.rounds if r["best"]]
    assert len(best) == 1
    confirmed = [r for r, n in zip(result.rounds, result.rounds[1:])
                 if abs(r["fundamental"] / n["fundamental"] - 1) < 0.005] + [result.rounds[-1]]
    assert best[0]["loop_error"] <= min(r["loop_error"] for r in confirmed) * 1.02
    assert all(0 < r["loop_error"] < 1 for r in result.rounds)


def test_phase_relations_between_channels_survive_playback():
    w = 2 * np.pi * 1.3
    t = np.arange(0.0, 20.0, 1 / 30)
    base = np.sin(w * t) + 0.3 * np.sin(2 * w * t + 0.4)
    x = np.stack([base, -base, 0.6 * np.sin(w * t - np.pi / 2)], axis=1)
    result = pcpg.learn(t, x, ["left", "right", "lag"])
    p = result.pattern
    anti = np.angle(np.exp(1j * (phase_of_fundamental(p, 1) - phase_of_fundamental(p, 0))))
    lag = np.angle(np.exp(1j * (phase_of_fundamental(p, 2) - phase_of_fundamental(p, 0))))
    assert abs(abs(anti) - np.pi) < np.radians(2)
    assert abs(lag + np.pi / 2) < np.radians(2)
    # And in playback: the generator output keeps them.
    gen = pcpg.PatternGenerator(p, dt=1e-3)
    traj = gen.run(5000)
    q = traj.position - traj.position.mean(axis=0)
    corr = np.corrcoef(q[:, 0], q[:, 1])[0, 1]
    assert corr < -0.999


def test_drifting_frequency_gives_the_mean_frequency():
    f0 = 1.2
    t = np.arange(0.0, 30.0, 1 / 30)
    f = f0 * (1 + 0.1 * np.sin(2 * np.pi * t / t[-1]))  # +-10 % over the recording
    phase = 2 * np.pi * np.cumsum(f) / 30
    x = np.sin(phase) + 0.3 * np.sin(2 * phase)
    result = pcpg.learn(t, x)
    mean_w = phase[-1] / t[-1]
    assert abs(result.pattern.fundamental / mean_w - 1) < 0.03
    assert result.rounds[-1]["error"] < 0.5


def _drifting(seed):
    """+-10 % over a 20 s recording, three or four harmonics: the phase strays up to f D / 10 rad
    (several radians) from a steady beat, so no fixed-frequency fit of the raw recording works."""
    rng = np.random.default_rng(seed)
    f0 = rng.uniform(0.6, 2.5)
    ks = tuple(range(1, int(rng.integers(3, 5)) + 1))
    amps, phases = rng.uniform(0.3, 1.0, len(ks)), rng.uniform(0, 2 * np.pi, len(ks))
    rate = max(30.0, 8 * max(ks) * f0)
    t = np.arange(0.0, 20.0, 1 / rate)
    inst = 2 * np.pi * f0 * (1 + 0.1 * np.sin(2 * np.pi * t / t[-1]))
    phase = np.concatenate([[0.0], np.cumsum(0.5 * (inst[1:] + inst[:-1]) * np.diff(t))])
    x = sum(a * np.sin(k * phase + p) for k, a, p in zip(ks, amps, phases))
    mean_w = phase[-1] / t[-1]
    return t, x, mean_w, harmonic_signal(mean_w, ks, amps, phases)  # the shape of one cycle


def test_a_drifting_tempo_is_learned_at_its_mean_with_the_shape_of_one_cycle():
    # Not every drifting signal is learned: over seeds 0-139, 119 (85 %) end within 0.5 % of the
    # mean tempo with a waveform error under 0.15; the others learn a copy resampled with a poor
    # cycle. Twenty seeds, of which 17 pass today (11, 16 and 18 do not); fewer is a regression.
    learned = []
    for seed in range(20):
        t, x, mean_w, shape = _drifting(seed)
        try:
            result = pcpg.learn(t, x)
        except pcpg.PcpgError:
            continue
        if abs(result.pattern.fundamental / mean_w - 1) < 0.005 and signal_error(result.pattern, 0, shape,
                                                                                    mean_w) < 0.15:
            learned.append(seed)
            warped = [r for r in result.rounds if r["tempo_warped"]]
            assert warped and all(r["tempo_deviation"] > 1.0 for r in warped), seed
            assert any("resampled to its mean tempo" in r["decision"] for r in result.rounds), seed
    assert len(learned) >= 17, f"learned {len(learned)} of 20: {learned}"


@pytest.mark.parametrize("wobble", [0.15, 0.0])
def test_a_long_slow_take_whose_tempo_wanders_is_learned_with_its_amplitudes(wobble):
    """Ten cycles in 45 s (0.22 Hz, three harmonics) whose phase wanders +-0.15 rad at 0.1 Hz,
    about the rate at which adapting oscillators follow a tempo with the most overshoot. Round 0's
    fast frequency gain (eps 2) threw the oscillators of such a take off to 0.03-0.37 Hz and it was
    refused as having no periodic component; with that fixed, a final round that adapted its
    frequencies learned it with waveform error 0.31 (only the fundamental kept), the fit at the
    same period 0.009. Now round 0 adapts no faster than half the rhythm, and the final round
    holds the frequencies and learns the mean cycle."""
    t = np.arange(0.0, 45.0, 1 / 30)
    phase = 2 * np.pi * 0.22 * t + wobble * np.sin(2 * np.pi * 0.1 * t)
    x = np.column_stack([np.sin(phase) + 0.3 * np.sin(2 * phase + 1.0) + 0.15 * np.sin(3 * phase + 2.0),
                         0.5 * np.cos(phase)])
    result = pcpg.learn(t, x)
    fit = pcpg.learn(t, x, method="fourier", options=dict(period=result.pattern.period))
    assert abs(result.pattern.frequency_hz / 0.22 - 1) < 0.01
    final = result.rounds[-1]
    assert final["frequency_held"] and final["best"], final["decision"]
    assert not any(r["frequency_held"] for r in result.rounds[:-1])
    rsl_error = waveform_error(result.pattern, t, x)
    assert rsl_error <= 1.1 * waveform_error(fit.pattern, t, x) + 1e-3, rsl_error
    # the mean cycle's fundamental: J0(wobble) of the unit amplitude (0.994 at 0.15 rad)
    amplitude = dict((k, a) for k, a, _ in result.pattern.components(0))[1]
    assert amplitude == pytest.approx(1 - wobble**2 / 4 + wobble**4 / 64, abs=0.01)


def test_the_final_round_follows_a_tempo_that_strays_from_a_steady_beat():
    """A +5 % linear drift over 30 s strays about 0.7 rad from a steady beat: the mean cycle of its
    last periods is smeared, and a final round holding its frequencies learns that smear (on
    benchmarks/compare.py's drift, waveform error 0.15 against the cycle at the mean tempo, 0.073
    adapting). Beyond hold_deviation the final round adapts, as the rounds did."""
    t = np.arange(0.0, 30.0, 1 / 30)
    f = 1.0 + 0.05 * t / t[-1]
    phase = 2 * np.pi * np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))])
    ks, amps, phases = (1, 2, 3), (1.0, 0.5, 0.3), (0.0, 1.0, 2.0)
    x = sum(a * np.sin(k * phase + p) for k, a, p in zip(ks, amps, phases))
    result = pcpg.learn(t, x)
    mean_w = phase[-1] / t[-1]
    final = result.rounds[-1]
    assert "final round" in final["decision"] and result.rounds[-2]["tempo_deviation"] > 0.5, final["decision"]
    assert not any(r["frequency_held"] for r in result.rounds)
    assert abs(result.pattern.fundamental / mean_w - 1) < 0.005


@pytest.mark.parametrize("kind", ["constant", "noise", "ramp"])
def test_signals_without_rhythm_are_rejected(kind):
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 20.0, 1 / 30)
    x = {"constant": np.full_like(t, 0.4), "noise": rng.normal(size=t.size), "ramp": 0.1 * t}[kind]
    with pytest.raises(pcpg.NoRhythmError, match="no periodic component found"):
        pcpg.learn(t, x)


@pytest.mark.parametrize("amplitude, learned", [(0.1, False), (0.3, True)])
def test_a_rhythm_must_hold_a_share_of_the_motion(amplitude, learned):
    # A 115 deg raise and lowering of one joint, a steady 1 Hz wave of another: 0.1 rad of wave
    # holds 0.6 % of the motion (refused, saying so), 0.3 rad 4.8 % (learned; min_share is 2 %).
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 10.0, 1 / 30)
    raised = np.clip((t - 2) / 0.8, 0, 1) * np.clip((8 - t) / 0.8, 0, 1)
    x = np.column_stack([2.0 * raised, amplitude * np.sin(2 * np.pi * t)]) + rng.normal(0, 0.005, (t.size, 2))
    if learned:
        assert pcpg.learn(t, x).pattern.period == pytest.approx(1.0, rel=0.01)
    else:
        with pytest.raises(pcpg.NoRhythmError, match=r"holds only 0\.\d+ % of the motion \(at least 2 % needed\)"):
            pcpg.learn(t, x)


def test_too_short_recording_says_so():
    t = np.arange(0.0, 1.5, 1 / 50)
    with pytest.raises(pcpg.LearningError, match="at least two are needed|shorter than two periods"):
        pcpg.learn(t, np.sin(2 * np.pi * 1.0 * t))


def test_rounds_are_logged_and_stored_in_the_pattern():
    w = 2 * np.pi * 0.9
    t = np.arange(0.0, 20.0, 1 / 30)
    result = pcpg.learn(t, np.sin(2 * w * t) + 0.5 * np.sin(3 * w * t))
    assert len(result.rounds) >= 2
    for r in result.rounds:
        assert {"oscillators", "frequencies", "amplitudes", "error", "fundamental", "decision"} <= set(r)
    assert result.rounds[-1]["decision"].startswith("stop")
    assert all(r["decision"].startswith("next round") for r in result.rounds[:-1])
    stored = result.pattern.provenance["rounds"]
    assert [r["round"] for r in stored] == [r["round"] for r in result.rounds]
    assert stored[0]["error"] == pytest.approx(result.rounds[0]["error"])
    assert [r["integrator"] for r in stored] == [r["integrator"] for r in result.rounds]
    assert all(r["integrator"] == "rk4" for r in result.rounds)  # the default
    assert all(r["tempo_warped"] is False for r in stored)


def test_the_logged_round_error_is_the_waveform_error():
    # six harmonics of 2.9 Hz: a best shift quantised to a grid of the cycle would cost up to
    # k pi / bins of each harmonic and read several times the true error
    w = 2 * np.pi * 2.9
    rng = np.random.default_rng(11)
    sig = harmonic_signal(w, range(1, 7), rng.uniform(0.3, 1.0, 6), rng.uniform(0, 2 * np.pi, 6))
    t, x = _sampled(sig, 20.0, 140.0)
    result = pcpg.learn(t, x)
    kept = next(r for r in result.rounds if r["best"])
    true_error = signal_error(result.pattern, 0, sig, w)
    assert true_error < 0.02
    assert kept["error"] == pytest.approx(true_error, abs=0.003)


def test_auto_integrator_takes_rk4_only_for_rounds_with_fast_oscillators():
    t = np.arange(0.0, 20.0, 1 / 30)
    auto = pcpg.RslOptions(integrator="auto")
    slow = pcpg.learn(t, np.sin(2 * np.pi * 0.7 * t) + 0.3 * np.sin(2 * np.pi * 1.4 * t), options=auto)
    # round 0 spreads up to a quarter of 30 Hz (47 rad/s: 0.047 rad a step at 1 ms); the later
    # rounds hold 0.7 and 1.4 Hz only
    assert [r["integrator"] for r in slow.rounds] == ["euler"] * len(slow.rounds)
    rate = 200.0
    t = np.arange(0.0, 20.0, 1 / rate)
    six = sum(np.sin(2 * np.pi * 2.5 * k * t + k) / k for k in range(1, 7))
    fast = pcpg.learn(t, six, options=auto)
    assert fast.rounds[0]["integrator"] == "rk4"  # spread up to 50 Hz
    assert fast.rounds[-1]["integrator"] == "rk4"  # 6 x 2.5 Hz: 0.094 rad a step
    euler = pcpg.learn(t, six, options=dict(integrator="euler"))
    assert {r["integrator"] for r in euler.rounds} == {"euler"}
    pool = pcpg.learn(t, np.sin(2 * np.pi * 1.0 * t),
                      options=pcpg.PoolOptions(initial_frequencies=[6.0, 60.0], integrator="auto", learn_time=20.0))
    assert pool.options["integrator"] == "rk4"


def test_deterministic_for_a_seed_and_progress_reported():
    t = np.arange(0.0, 15.0, 1 / 30)
    x = np.sin(2 * np.pi * 1.1 * t) + 0.2 * np.sin(2 * np.pi * 3.3 * t)
    seen = []
    a = pcpg.learn(t, x, options=dict(seed=4), progress=seen.append)
    b = pcpg.learn(t, x, options=dict(seed=4))
    assert a.pattern == b.pattern
    assert seen and seen[-1]["overall"] > seen[0]["overall"]
    assert {r["round"] for r in seen} == {r["round"] for r in a.rounds}


def test_ten_channels_learn_one_fundamental():
    rng = np.random.default_rng(9)
    w = 2 * np.pi * 1.6
    t = np.arange(0.0, 30.0, 1 / 30)
    cols = [a * np.sin(w * t + p) + b * np.sin(2 * w * t + q)
            for a, p, b, q in zip(rng.uniform(0.1, 0.8, 10), rng.uniform(0, 6, 10), rng.uniform(0, 0.3, 10),
                                  rng.uniform(0, 6, 10))]
    result = pcpg.learn(t, np.stack(cols, axis=1))
    assert result.pattern.n_channels == 10
    assert abs(result.pattern.fundamental / w - 1) < 0.005
    for c, col in enumerate(cols):
        fit = result.pattern.sample(t)[:, c]
        assert np.std(fit) == pytest.approx(np.std(col), rel=0.05)


@pytest.mark.parametrize("channels", [1, 30, 80])
def test_the_result_does_not_depend_on_the_number_of_channels(channels):
    # A full-body recording has many joints: with 25 or more, no single peak held 5 % of the
    # total energy and no fundamental was taken (NoRhythmError on clean sines).
    rng = np.random.default_rng(channels)
    t = np.arange(0.0, 20.0, 1 / 30)
    x = np.column_stack([rng.uniform(0.5, 2.0) * np.sin(2 * np.pi * 1.2 * t + rng.uniform(0, 6))
                         + 0.3 * np.sin(2 * np.pi * 2.4 * t + rng.uniform(0, 6)) for _ in range(channels)])
    result = pcpg.learn(t, x)
    assert result.pattern.frequency_hz == pytest.approx(1.2, rel=1e-3)


def test_a_round_confirmed_by_the_recordings_own_period_is_kept_over_a_later_harmonic():
    """0.8 sin 1.5t + cos 3t - 1.4 sin 4.5t over 20 s (4.8 periods): the rounds wander between
    the fundamental and the third harmonic, whose component is the largest. The round whose
    fundamental the recording's own estimate confirms, with the lowest error, is kept; before,
    only the next round could confirm one, and the last round (at 4.5 rad/s) was kept."""
    t = np.arange(0.0, 20.0, 0.01)
    x = 0.8 * np.sin(1.5 * t) + np.cos(3 * t) - 1.4 * np.sin(4.5 * t)
    result = pcpg.learn(t, x)
    assert abs(result.pattern.fundamental / 1.5 - 1) < 0.005, result.pattern.fundamental
    kept = [r for r in result.rounds if r["best"]]
    assert len(kept) == 1 and kept[0]["round"] == result.pattern.provenance["best_round"]


def test_the_kept_round_is_read_in_one_place():
    """pcpg.learned.kept_round: the round the core marked best; the last when none is marked (a
    free-form provenance), None without rounds."""
    from pcpg.learned import kept_round

    rounds = [{"round": 0, "error": 0.3}, {"round": 1, "error": 0.1, "best": True}, {"round": 2, "error": 0.2}]
    assert kept_round(rounds)["round"] == 1
    assert kept_round([{"round": 0}, "junk", {"round": 1, "best": "yes"}])["round"] == 1  # only True marks
    assert kept_round([]) is None and kept_round("rounds") is None


def _arm_swing_take(kind, rate, seconds, hz):
    """Body points of a person jumping in place (the arms swing forward with each jump, the body
    bounces 8 cm) or turning a jump rope (the hands circle beside the hips), in mm with y up and
    1 mm of marker noise: the optical mocap and position tables the shared recordings lack."""
    from pcpg.testing.recordings import body_points

    t = np.arange(0.0, seconds, 1.0 / rate)
    ph = 2 * np.pi * hz * t
    c = np.ones_like(t)
    if kind == "jump":
        left = np.column_stack([1.3 - 0.25 * np.sin(ph), 0.15 + 0.08 * np.sin(ph + 0.5), -1.2 * c, -0.4 - 0.1 * np.sin(ph)])
        bounce = 80.0 * np.maximum(np.sin(ph), 0.0) ** 2
    else:
        left = np.column_stack([0.9 + 0.25 * np.sin(ph), 0.35 + 0.25 * np.cos(ph), -1.0 * c, -1.1 * c])
        bounce = 50.0 * np.abs(np.sin(ph))
    right = left * [1.0, -1.0, -1.0, -1.0]
    rng = np.random.default_rng(int(rate))
    P = body_points(left, right, up_axis="+y", unit="mm")
    return t, {k: v + np.outer(bounce, [0.0, 1.0, 0.0]) + rng.normal(0.0, 1.0, v.shape) for k, v in P.items()}


@pytest.mark.parametrize("kind, rate, seconds, hz", [("jump", 480.0, 6.0, 2.2), ("rope", 120.0, 8.0, 2.6)])
def test_a_mocap_table_at_a_high_frame_rate_is_learned_at_its_period(tmp_path, kind, rate, seconds, hz):
    """Loaded as a file (resampled, low-passed, retargeted at its own rate, trimmed) and learned:
    the period within 0.5 % and the pattern within 2 % of the motion over the recording."""
    from pcpg.testing.recordings import write_positions

    from pcpg.loaders import load_demonstration

    t, P = _arm_swing_take(kind, rate, seconds, hz)
    names = {"LeftArm": "LShoulder", "RightArm": "RShoulder", "LeftForeArm": "LElbow", "RightForeArm": "RElbow",
             "LeftHand": "LWrist", "RightHand": "RWrist", "Hips": "Hips", "Spine": "Spine"}  # fmt: skip
    path = tmp_path / f"{kind}.csv"
    write_positions(path, t, P, names)
    demo = load_demonstration(path)
    assert demo.sample_rate == pytest.approx(rate) and demo.source["units"] == "mm"
    result = pcpg.learn(demo)
    assert abs(result.pattern.frequency_hz / hz - 1) < 0.005, result.rounds[-1]["decision"]
    assert waveform_error(result.pattern, demo.time, demo.angles) < 0.02
