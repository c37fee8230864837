"""Optical motion capture exports: TRC marker files and Qualisys TSV, read as the markers they name."""

from __future__ import annotations

import numpy as np
import pytest

import pcpg
from pcpg.errors import DemonstrationError
from pcpg.loaders import FORMATS, detect_format, load_demonstration, load_points
from pcpg.testing.recordings import body_points, write_qualisys_tsv, write_trc

from test_loaders import _plug_in_gait, assert_close_deg, raw, smooth_arms


def isb_markers(P):
    """ISB-style markers (Qualisys' naming) of the body points P: the epicondyle and styloid pairs
    2 cm either side of the elbow and wrist."""
    M = {}
    across = np.array([0.0, 0.02, 0.0])
    for s in "LR":
        M[f"{s}_SAE"] = P[s + "Shoulder"]
        M[f"{s}_HLE"], M[f"{s}_HME"] = P[s + "Elbow"] + across, P[s + "Elbow"] - across
        M[f"{s}_USP"], M[f"{s}_RSP"] = P[s + "Wrist"] + across, P[s + "Wrist"] - across
        M[f"{s}_HM2"] = P[s + "Hand"]
        M[f"{s}_IAS"] = P["Hips"] + [0.1, 0.12 if s == "L" else -0.12, 0.0]
        M[f"{s}_IPS"] = P["Hips"] + [-0.1, 0.05 if s == "L" else -0.05, 0.0]
    M["CV7"], M["SXS"] = P["Neck"], P["Spine"]
    return M


def body(n, rate, seed=3, up="+z"):
    t = np.arange(n) / rate
    left, right = smooth_arms(t, seed=seed)
    return t, left, right, body_points(left, right, up_axis=up, unit="m")


def test_trc_with_plug_in_gait_markers_gives_the_arm_angles(tmp_path):
    """A Vicon-style TRC (Z up, millimetres, Plug-in Gait markers, subject prefix) is detected,
    its markers read at their coordinates in mm, and the retargeted angles are the body's."""
    t, left, right, P = body(240, 120.0)
    M = {f"Subject1:{k}": v for k, v in _plug_in_gait(P, len(t)).items()}
    f = tmp_path / "take.trc"
    write_trc(f, t, M, unit="mm")
    assert detect_format(f) == "trc"
    rec = load_points(f)
    assert rec.units == "mm" and rec.source["format"] == "trc" and rec.source["frame_rate"] == pytest.approx(120.0)
    assert np.allclose(rec.time, t, atol=1e-6)
    assert np.allclose(rec.points["LShoulder"], P["LShoulder"] * 1000, atol=1e-3)
    assert np.allclose(rec.points["RWrist"], P["RWrist"] * 1000, atol=1e-3)  # the WRA/WRB mean
    d = load_demonstration(f, **raw())
    assert d.source["format"] == "trc"
    assert_close_deg(d, "L", left, 1.0)
    assert_close_deg(d, "R", right, 1.0)


@pytest.mark.parametrize("missing", ["", "NaN"])
def test_trc_lost_markers_are_gaps_that_are_filled(tmp_path, missing):
    """Empty fields (OpenSim) or NaN mark a lost marker: not tracked there, filled by the cleaning;
    a lost last marker whose trailing fields are dropped from the row reads the same."""
    t, left, right, P = body(240, 120.0, up="+y")
    M = _plug_in_gait(P, len(t))
    last = list(M)[-1]
    f = tmp_path / "gaps.trc"
    write_trc(f, t, M, unit="m", lost={"LELB": range(50, 60), last: range(100, 104)}, missing=missing)
    rec = load_points(f)
    assert np.all(rec.confidence["LElbow"][50:60] == 0) and rec.confidence["LElbow"][:50].min() == 1
    d = load_demonstration(f, **raw())
    assert d.cleaning["filled"]["LElbow"] in (10, 11)  # on the resampled grid (times to 1 us)
    assert_close_deg(d, "L", left, 1.5)


@pytest.mark.parametrize("columns", [True, False])
def test_qualisys_tsv_with_isb_markers(tmp_path, columns):
    """Qualisys TSV, with the Frame/Time column row of current QTM or the bare rows of older
    exports: ISB marker pairs are averaged, millimetres assumed, 0 0 0 is a lost marker, and
    without a time column the frames are 1 / FREQUENCY apart."""
    t, left, right, P = body(480, 480.0)
    M = isb_markers(P)
    f = tmp_path / "jump.tsv"
    write_qualisys_tsv(f, 480.0, M, columns=columns, lost={"R_SAE": range(200, 210)})
    assert detect_format(f) == "qualisys"
    rec = load_points(f)
    assert rec.units == "mm" and rec.source["frame_rate"] == 480.0
    assert np.allclose(rec.time, t, atol=1e-5)
    assert np.allclose(rec.points["LElbow"], P["LElbow"] * 1000, atol=1e-3)
    assert np.all(rec.confidence["RShoulder"][200:210] == 0)
    d = load_demonstration(f, **raw())
    assert d.sample_rate == pytest.approx(480.0)
    assert_close_deg(d, "L", left, 1.0)
    assert_close_deg(d, "R", right, 1.5)


def test_export_times_are_frames_over_the_rate_unless_they_say_otherwise(tmp_path):
    """QTM writes its times to 3 decimals: at 480 Hz every interval reads 2 or 3 ms, and the
    median would make the rate 500 Hz; the frames over FREQUENCY are the times. A TRC that skips
    a frame number keeps the gap; a Time column that disagrees with DataRate by more than half a
    frame is taken as written, and the source says which was used."""
    t, _, _, P = body(480, 480.0)
    q = tmp_path / "q.tsv"
    write_qualisys_tsv(q, 480.0, isb_markers(P), time_decimals=3)
    rec = load_points(q)
    assert np.allclose(rec.time, t, atol=1e-9) and rec.source["times"] == "frames / FREQUENCY"
    assert load_demonstration(q, **raw()).sample_rate == pytest.approx(480.0)
    t, _, _, P = body(60, 60.0)
    M = _plug_in_gait(P, len(t))
    skip = tmp_path / "skip.trc"
    frames = [i + 1 + (i >= 30) for i in range(len(t))]
    write_trc(skip, np.array(frames, float) / 60.0 - 1 / 60.0, M, rate=60.0, frames=frames)
    rec = load_points(skip)
    assert rec.time[30] - rec.time[29] == pytest.approx(2 / 60.0) and rec.source["times"] == "Frame# / DataRate"
    own = tmp_path / "own.trc"
    write_trc(own, t * 60.0 / 50.0, M, rate=60.0)  # the Time column says 50 Hz
    rec = load_points(own)
    assert rec.source["times"] == "the Time column" and np.allclose(np.diff(rec.time), 1 / 50.0, atol=1e-6)


def waving(rate, hz, seconds, up_axis):
    """Both arms waving at ``hz`` for ``seconds``: sample times and body points."""
    t = np.arange(int(seconds * rate)) / rate
    s = np.sin(2 * np.pi * hz * t)[:, None]
    left = np.array([0.3, 0.5, -0.4, -1.0]) + s * [0.4, 0.2, 0.0, 0.4]
    right = np.array([0.3, -0.5, 0.4, 1.0]) + s * [0.4, -0.2, 0.0, 0.4]
    return t, body_points(left, right, up_axis=up_axis)


def test_a_rhythm_in_a_trc_file_is_learned(tmp_path):
    """End to end: a 100 Hz TRC take of both arms waving at 1.25 Hz for 8 s is learned at its period."""
    hz = 1.25
    t, P = waving(100.0, hz, 8.0, "+y")
    f = tmp_path / "wave.trc"
    write_trc(f, t, _plug_in_gait(P, len(t)), unit="mm")
    r = pcpg.learn(load_demonstration(f))
    assert r.pattern.period == pytest.approx(1 / hz, rel=0.01)


def _trc(tmp_path, mutate):
    t, _, _, P = body(40, 60.0)
    f = tmp_path / "bad.trc"
    write_trc(f, t, _plug_in_gait(P, len(t)))
    lines = f.read_text().split("\n")
    f.write_text("\n".join(mutate(lines)))
    return f


@pytest.mark.parametrize(
    "mutate, message, line",
    [
        (lambda L: L[:2] + ["abc\t" + L[2].split("\t", 1)[1]] + L[3:], "DataRate 'abc' is not a number", 3),
        (lambda L: L[:2] + ["\t".join(L[2].split("\t")[:3] + ["5"] + L[2].split("\t")[4:])] + L[3:],
         "NumMarkers is 5 but 16 marker names follow", 4),
        (lambda L: L[:2] + ["\t".join(L[2].split("\t")[:4] + ["furlongs"] + L[2].split("\t")[5:])] + L[3:],
         "unknown unit 'furlongs'", 3),
        (lambda L: L[:3] + ["Frame\tWhen" + L[3][len("Frame#\tTime"):]] + L[4:], "must start with Frame# and Time", 4),
        (lambda L: L[:10] + ["\t".join(L[10].split("\t")[:2] + ["x7"] + L[10].split("\t")[3:])] + L[11:],
         "text 'x7' in numeric field (column 3)", 11),
        (lambda L: L[:12] + [L[12] + "\t1.0\t2.0"] + L[13:], "expected at most 50 columns", 13),
        (lambda L: L[:14] + [L[14].replace(L[14].split("\t")[3], "1e99", 1)] + L[15:], "out of range", 15),
        (lambda L: L[:20] + [L[19]] + L[21:], "timestamps must increase", 21),
        (lambda L: L[:12], "too few frames (6)", None),
    ],
)
def test_broken_trc_files_name_the_line_and_the_problem(tmp_path, mutate, message, line):
    f = _trc(tmp_path, mutate)
    with pytest.raises(DemonstrationError) as e:
        load_demonstration(f)
    text = str(e.value)
    assert str(f) in text and message in text, text
    if line is not None:
        assert f"line {line}" in text, text


def test_broken_qualisys_files_name_the_problem(tmp_path):
    t, _, _, P = body(40, 100.0)
    f = tmp_path / "q.tsv"
    write_qualisys_tsv(f, 100.0, isb_markers(P), columns=False)
    lines = f.read_text().split("\n")
    f.write_text("\n".join(line for line in lines if not line.startswith("MARKER_NAMES")))
    with pytest.raises(DemonstrationError, match="no MARKER_NAMES header line"):
        load_demonstration(f)
    f.write_text("\n".join(lines[:11] + [lines[11] + "\t5.0"] + lines[12:]))
    with pytest.raises(DemonstrationError, match=r"a row of 55 fields does not hold X Y Z for the 18 markers") as e:
        load_demonstration(f)
    assert "line 12" in str(e.value)
    f.write_text("\n".join(line.replace("FREQUENCY\t100", "FREQUENCY\t-3") for line in lines))
    with pytest.raises(DemonstrationError, match="FREQUENCY '-3' must be a positive number"):
        load_demonstration(f)


def test_the_new_formats_are_named_in_the_cli_and_the_docs():
    from pathlib import Path

    assert {"trc", "qualisys"} <= set(FORMATS)
    doc = (Path(__file__).resolve().parents[1] / "docs" / "formats.md").read_text()
    assert "## `trc`" in doc and "## `qualisys`" in doc
