"""The HTML report (pcpg.report) and the period estimate it draws (pcpg.metrics.estimate_period).

The report functions are called in-process on the built-in (generated) demonstration and on
small synthetic demonstrations; what ``pcpg learn --report`` does with them is in test_cli.py.
The figures are checked through the matplotlib figures the report draws (captured), not pixels.
"""

from __future__ import annotations

import base64
import html
import json
import re

import numpy as np
import pytest

import pcpg
from pcpg import report
from pcpg.builtin_demo import default_demonstration
from pcpg.demonstration import Demonstration
from pcpg.metrics import estimate_period

LEFT = ("LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw")


def _demo(time, angles, names=LEFT, **cleaning):
    return Demonstration(np.asarray(time, float), np.asarray(angles, float), tuple(names),
                         {"format": "angles", "path": "synthetic.csv"}, dict(cleaning))


def single_raise(duration=6.0, rate=30.0):
    """The left arm raised once (1.5 to 3.5 s) and held up: motion without a rhythm."""
    t = np.arange(0.0, duration, 1.0 / rate)
    s = np.clip((t - 1.5) / 2.0, 0.0, 1.0)
    s = s * s * (3 - 2 * s)
    a = np.zeros((t.size, 5))
    a[:, 0] = 1.4 - 1.6 * s
    a[:, 1] = 0.2 + 0.3 * s
    a[:, 2] = -0.5  # ElbowYaw not moving: held
    a[:, 3] = -1.0 + 0.4 * s
    return t, a


def waving(duration, period=1.1, rate=30.0):
    t = np.arange(0.0, duration, 1.0 / rate)
    a = np.zeros((t.size, 5))
    a[:, 0] = 0.8 + 0.4 * np.sin(2 * np.pi * t / period)
    a[:, 1] = 0.3 + 0.05 * np.sin(2 * np.pi * t / period)
    a[:, 2] = -0.5
    a[:, 3] = -1.0 + 0.3 * np.cos(2 * np.pi * t / period)
    return t, a


@pytest.fixture
def figures(monkeypatch):
    """Every matplotlib figure the report draws, in order."""
    drawn = []
    original = report._figure

    def capture(*args, **kwargs):
        fig = original(*args, **kwargs)
        drawn.append(fig)
        return fig

    monkeypatch.setattr(report, "_figure", capture)
    return drawn


def _titles(fig) -> list[str]:
    return [ax.get_title() for ax in fig.axes if ax.get_visible()]


def _vertical_lines(ax) -> list[float]:
    """x of the axes' vertical lines (axvline)."""
    out = []
    for line in ax.get_lines():
        x = np.asarray(line.get_xdata(), float)
        if x.size == 2 and x[0] == x[1]:
            out.append(float(x[0]))
    return out


def _embedded_pngs(page: str) -> list[bytes]:
    return [base64.b64decode(m) for m in re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)]


# -- pcpg.metrics.estimate_period ------------------------------------------------------------------
def test_estimate_period_of_a_rhythm_names_the_joints_that_carry_it():
    t, a = waving(12.0, period=0.8)
    e = estimate_period(t, a)
    assert e.found and e.reason == ""
    assert e.period == pytest.approx(0.8, rel=0.01)
    assert e.cycles == pytest.approx(e.duration / e.period)
    assert e.strength > 0.9 and e.share > 0.9
    assert e.channel_weight[2] == 0.0 and e.channel_weight[4] == 0.0  # constant channels
    assert e.carriers(LEFT)[:2] in (["LShoulderPitch", "LElbowRoll"], ["LElbowRoll", "LShoulderPitch"])
    assert e.lags.shape == e.acf.shape and e.acf[0] == pytest.approx(1.0)
    assert e.lags[-1] >= e.period


def test_estimate_period_without_a_rhythm_still_gives_the_autocorrelation():
    t, a = single_raise()
    e = estimate_period(t, a)
    assert not e.found and e.period is None
    assert "repeats" in e.reason
    # the curve that shows why (a report plots it), up to three quarters of the recording
    assert e.acf.size > 10 and e.lags.shape == e.acf.shape
    assert e.acf[0] == pytest.approx(1.0)
    assert 0.5 * e.duration < e.lags[-1] <= 0.76 * e.duration
    assert np.all(np.diff(e.acf[: e.acf.size // 2]) < 0)  # decays without returning


def test_estimate_period_of_a_short_recording_finds_fewer_than_two_periods():
    t, a = waving(1.9, period=1.1)
    e = estimate_period(t, a)
    assert e.found and e.period == pytest.approx(1.1, rel=0.03)
    assert 1.5 < e.cycles < 2.0
    assert e.period > 0.5 * e.duration  # beyond the two-periods limit


def test_estimate_period_refuses_bad_input():
    t, a = waving(4.0)
    with pytest.raises(pcpg.LearningError, match="band"):
        estimate_period(t, a, band=(3.0, 1.0))
    with pytest.raises(pcpg.LearningError, match="do not match"):
        estimate_period(t[:-1], a)


# -- held joints -----------------------------------------------------------------------------------
def test_wrist_yaw_of_the_builtin_demonstration_is_held():
    demo = default_demonstration()
    assert report.held_joints(demo) == ["LWristYaw", "RWristYaw"]
    t, a = single_raise()
    assert report.held_joints(_demo(t, a)) == ["LElbowYaw", "LWristYaw"]


# -- the report of a learned demonstration ---------------------------------------------------------
@pytest.fixture(scope="module")
def learned():
    """Two moving joints and a held one of the built-in demonstration, learned (RSL)."""
    demo = default_demonstration().select(["LShoulderPitch", "LElbowRoll", "LWristYaw"])
    result = pcpg.learn(demo, method="rsl")
    return demo, result


def test_the_report_explains_round_zero_with_the_period_estimate(tmp_path, learned, figures):
    demo, result = learned
    out = report.write_report(tmp_path / "r", demonstration=demo, learn_result=result)
    page = out.read_text(encoding="utf-8")
    assert (tmp_path / "r" / "fig_period.png").is_file()
    assert "The rhythm in the recording" in page and "Round 0 of repeated suggestion learning" in page
    assert (tmp_path / "r" / "fig_period.png").read_bytes() in _embedded_pngs(page)
    # the figure marks the estimate round 0 started from and the learned period
    estimate = result.pattern.provenance["estimate"]
    fig = figures[2]  # demonstration, cycles, period, learning
    assert fig.axes[0].get_xlabel() == "lag (s)"
    lines = _vertical_lines(fig.axes[0])
    assert any(x == pytest.approx(estimate["period"], rel=1e-9) for x in lines)
    assert any(x == pytest.approx(result.pattern.period, rel=1e-9) for x in lines)
    assert any(x == pytest.approx(demo.duration / 2, rel=0.01) for x in lines)  # the two-periods limit
    # the joints that carry it, the held one left out
    assert sorted(t.get_text() for t in fig.axes[1].get_yticklabels()) == ["LElbowRoll", "LShoulderPitch"]
    numbers = json.loads((tmp_path / "r" / "report.json").read_text())
    assert numbers["learning: first period estimate"] == pytest.approx(estimate["period"])
    assert numbers["demonstration: held joints"] == ["LWristYaw"]


def test_the_report_does_not_plot_held_joints(tmp_path, learned, figures):
    demo, result = learned
    assert "LWristYaw" in result.pattern.channel_names  # learned as a constant channel
    out = report.write_report(tmp_path / "r", demonstration=demo, learn_result=result)
    demo_fig = figures[0]
    titles = _titles(demo_fig)
    assert len(titles) == 2 and all("WristYaw" not in t for t in titles), titles
    assert any(t.startswith("LShoulderPitch") for t in titles) and any(t.startswith("LElbowRoll") for t in titles)
    page = html.unescape(out.read_text(encoding="utf-8"))
    assert "Held (constant in the demonstration, not shown): LWristYaw." in page
    assert "LWristYaw 0.000" not in page  # its error of 0 says nothing


def test_the_report_shows_one_set_of_numbers_the_cycle_fidelity(tmp_path, learned, figures):
    """The table, the titles of both joint figures and pcpg.metrics.cycle_fidelity agree."""
    import re

    from pcpg.fidelity import judge

    demo, result = learned
    out = report.write_report(tmp_path / "r", demonstration=demo, learn_result=result)
    fid = judge(result.pattern, demo)
    numbers = json.loads((tmp_path / "r" / "report.json").read_text())
    assert numbers["fidelity: cycle by cycle"] == pytest.approx(fid.error)
    assert "learning: waveform error" not in numbers  # one headline, not a second measure beside it
    joints = numbers["fidelity: error per joint"]
    demo_titles, cycle_titles = _titles(figures[0]), _titles(figures[1])
    assert (tmp_path / "r" / "fig_cycles.png").read_bytes() in _embedded_pngs(out.read_text(encoding="utf-8"))
    for name in ("LShoulderPitch", "LElbowRoll"):
        c = result.pattern.channel_names.index(name)
        rms_deg = float(re.search(rf"{name}\s+RMS difference ([\d.]+) deg", " ".join(demo_titles)).group(1))
        assert rms_deg == pytest.approx(np.degrees(joints[name]["rms_rad"]), abs=0.006)
        assert joints[name]["rms_rad"] == pytest.approx(fid.channel_rms[c])
        error = float(re.search(rf"{name}\s+cycle error ([\d.]+)", " ".join(cycle_titles)).group(1))
        assert error == pytest.approx(joints[name]["error"], abs=6e-4) and error == pytest.approx(fid.channel_error[c], abs=6e-4)
    text = html.unescape(out.read_text(encoding="utf-8"))
    assert f"error {fid.error:.3f}" in text


# -- the report of a failure -----------------------------------------------------------------------
def test_a_failure_report_explains_a_demonstration_without_rhythm(tmp_path, figures):
    t, a = single_raise()
    demo = _demo(t, a, segment=(0.0, float(t[-1])), clipped={"LShoulderPitch": 3},
                 rhythm={"period": None, "trimmed_start_s": 0.0, "trimmed_end_s": 0.0, "reason": "no clear period"})
    reason = "no periodic component found: no joint's motion repeats itself within the band"
    out = report.write_failure_report(tmp_path / "f", demonstration=demo, reason=reason, method="rsl")
    page = out.read_text(encoding="utf-8")
    text = html.unescape(page)
    # the reason first, prominently
    assert text.index(reason) < text.index("Key numbers")
    assert "class='failure'" in page and "no pattern was written" in text
    # the autocorrelation and the demonstration, embedded
    pngs = _embedded_pngs(page)
    assert {p.name for p in (tmp_path / "f").iterdir()} == {"report.html", "report.json", "fig_period.png",
                                                            "fig_recording.png"}
    assert (tmp_path / "f" / "fig_period.png").read_bytes() in pngs
    assert (tmp_path / "f" / "fig_recording.png").read_bytes() in pngs
    period_fig, recording_fig = figures
    assert period_fig.axes[0].get_xlabel() == "lag (s)"
    assert max(len(ln.get_xdata()) for ln in period_fig.axes[0].get_lines()) > 10  # the autocorrelation curve
    assert any(x == pytest.approx(demo.duration / 2) for x in _vertical_lines(period_fig.axes[0]))
    # the moving joints over time, the held ones listed instead
    titles = _titles(recording_fig)
    assert [t.split()[0] for t in titles] == ["LShoulderPitch", "LShoulderRoll", "LElbowRoll"]
    assert "3 samples clipped" in titles[0]
    assert "Held (constant in the demonstration, not shown): LElbowYaw, LWristYaw." in text
    assert "no prominent peak" in text
    numbers = json.loads((tmp_path / "f" / "report.json").read_text())
    assert numbers["failed"] is True and numbers["reason"] == reason
    assert numbers["period estimate: period"] is None
    assert numbers["demonstration: clipped to NAO's limits"] == {"LShoulderPitch": 3}


def test_a_failure_report_of_a_short_recording_shows_the_period_beyond_two_periods(tmp_path, figures):
    t, a = waving(1.9, period=1.1)
    demo = _demo(t, a)
    out = report.write_failure_report(tmp_path / "f", demonstration=demo, reason="holds only 1.7 periods")
    text = html.unescape(out.read_text(encoding="utf-8"))
    assert "holds only 1.7 periods" in text and "learning needs at least two" in text
    lines = _vertical_lines(figures[0].axes[0])
    estimate = estimate_period(t, a)
    assert any(x == pytest.approx(estimate.period) for x in lines)
    assert estimate.period > demo.duration / 2
    numbers = json.loads((tmp_path / "f" / "report.json").read_text())
    assert numbers["period estimate: period"] == pytest.approx(estimate.period)
    assert numbers["period estimate: carried by"][0] in ("LShoulderPitch", "LElbowRoll")


def test_a_failure_report_of_a_rhythm_slower_than_the_band_draws_it(tmp_path, figures):
    """Both arms lifted every 8 s, slower than the default band's longest period (6.67 s): the
    autocorrelation is drawn below the band, to 13.3 s, with the repetition at 8 s, and the key
    numbers name it."""
    t, a = waving(44.0, period=8.0)
    demo = _demo(t, a)
    lo = pcpg.options.DEFAULT_BAND_HZ[0]
    out = report.write_failure_report(tmp_path / "f", demonstration=demo, reason="the motion repeats at 8 s")
    text = html.unescape(out.read_text(encoding="utf-8"))
    assert "because the motion repeats slower than the band's longest period (6.67 s" in text
    ax = figures[0].axes[0]
    assert ax.get_xlim()[1] > 1 / lo * 1.5  # the curve goes on below the band
    assert any(x == pytest.approx(8.0, rel=0.02) for x in _vertical_lines(ax))
    numbers = json.loads((tmp_path / "f" / "report.json").read_text())
    assert numbers["period estimate: slower than the band"] == pytest.approx(8.0, rel=0.02)
    assert numbers["period estimate: period"] is None  # within the band: none


def test_a_failure_report_of_the_builtin_demonstration_shades_what_the_loader_trimmed(tmp_path, figures):
    demo = default_demonstration(arms="left")
    report.write_failure_report(tmp_path / "f", demonstration=demo, reason="a reason")
    recording_fig = figures[1]
    ax = recording_fig.axes[0]
    start, end = demo.cleaning["segment"]
    trimmed = [p for p in ax.patches]  # axvspan: the trimmed start and end
    assert len(trimmed) == 2
    assert ax.get_xlim()[0] == pytest.approx(start - demo.cleaning["rhythm"]["trimmed_start_s"])
    assert ax.get_lines()[0].get_xdata()[0] == pytest.approx(start)
    assert all("WristYaw" not in t for t in _titles(recording_fig))


def test_a_failure_report_of_a_still_demonstration_draws_no_flat_lines(tmp_path):
    t = np.arange(0.0, 10.0, 1.0 / 30)
    demo = _demo(t, np.tile([1.0, -1.0], (t.size, 1)), names=("LShoulderPitch", "LElbowRoll"))
    out = report.write_failure_report(tmp_path / "f", demonstration=demo, reason="every channel is constant")
    text = html.unescape(out.read_text(encoding="utf-8"))
    assert not (tmp_path / "f" / "fig_recording.png").exists()
    assert "No joint moves" in text and "every channel is constant" in text


def test_the_report_states_what_retargeting_left():
    demo = default_demonstration()
    rows = [r for r in report.key_numbers(demonstration=demo) if r[1] == "retargeting"]
    assert len(rows) == 1
    assert rows[0][2].startswith("elbow error ") and "at a limit:" in rows[0][2]
    assert set(rows[0][3]["at_limit"]) == set(demo.joint_names)
