"""C3D, the binary file of optical motion capture: the three processor types, float and integer
storage, lost markers, analog channels skipped, and broken files named with their problem."""

from __future__ import annotations

import numpy as np
import pytest

import pcpg
from pcpg.errors import DemonstrationError
from pcpg.loaders import FORMATS, detect_format, load_demonstration, load_points
from pcpg.testing.recordings import write_c3d

from test_loaders import _plug_in_gait, assert_close_deg, raw
from test_loaders_mocap import body, waving


@pytest.mark.parametrize("processor", ["intel", "dec", "mips"])
@pytest.mark.parametrize("scale", [-0.1, 0.05])
def test_c3d_markers_are_read_on_every_processor_and_storage(tmp_path, processor, scale):
    """Plug-in Gait markers with a subject prefix, in mm, Z up, with four analog channels after
    the markers: the coordinates are the body's (to the integer scale's step), the retargeted
    angles its arms'."""
    t, left, right, P = body(240, 120.0)
    M = {f"Subject1:{k}": v for k, v in _plug_in_gait(P, len(t)).items()}
    f = tmp_path / "take.c3d"
    write_c3d(f, 120.0, M, processor=processor, scale=scale, analog=4)
    assert detect_format(f) == "c3d"
    rec = load_points(f)
    step = 1e-3 if scale < 0 else scale
    assert rec.units == "mm" and rec.source["format"] == "c3d" and rec.source["frame_rate"] == 120.0
    assert rec.source["storage"] == ("float" if scale < 0 else "integer")
    assert rec.source["processor"] == {"intel": "Intel", "dec": "DEC", "mips": "MIPS"}[processor]
    assert np.allclose(rec.time, t, atol=1e-12)
    assert np.allclose(rec.points["LShoulder"], P["LShoulder"] * 1000, atol=step)
    assert np.allclose(rec.points["RWrist"], P["RWrist"] * 1000, atol=step)  # the WRA/WRB mean
    d = load_demonstration(f, **raw())
    assert d.source["format"] == "c3d"
    assert_close_deg(d, "L", left, 1.0)
    assert_close_deg(d, "R", right, 1.0)


def test_c3d_lost_markers_are_gaps_that_are_filled(tmp_path):
    """A negative residual marks a marker the cameras lost (its coordinates say nothing), as does
    0 0 0 in older files: not tracked there, filled by the cleaning."""
    t, left, right, P = body(240, 120.0)
    f = tmp_path / "gaps.c3d"
    M = _plug_in_gait(P, len(t))
    M["RSHO"] = M["RSHO"].copy()
    M["RSHO"][120:125] = 0.0
    write_c3d(f, 120.0, M, lost={"LELB": range(50, 60)})
    rec = load_points(f)
    assert np.all(rec.confidence["LElbow"][50:60] == 0) and rec.confidence["LElbow"][:50].min() == 1
    assert np.all(rec.confidence["RShoulder"][120:125] == 0) and rec.confidence["RShoulder"][:120].min() == 1
    d = load_demonstration(f, **raw())
    assert d.cleaning["filled"]["LElbow"] == 10
    assert_close_deg(d, "L", left, 1.5)


def test_c3d_is_told_by_its_bytes_and_options_override_it(tmp_path):
    """Without the .c3d extension the first bytes tell it; frame_rate= and units= override the
    file's, and a C3D file read as text is named for what it is."""
    t, _, _, P = body(60, 60.0)
    f = tmp_path / "take.dat"
    write_c3d(f, 60.0, _plug_in_gait(P, len(t)), unit="m", frames_param=False)
    assert detect_format(f) == "c3d"
    rec = load_points(f)
    assert rec.units == "m" and len(rec.time) == 60
    rec = load_points(f, frame_rate=30.0, units="cm")
    assert rec.units == "cm" and rec.time[1] == pytest.approx(1 / 30)
    with pytest.raises(DemonstrationError, match=r"this is a C3D file \(binary\), not positions text"):
        load_points(f, format="positions")


def test_a_rhythm_in_a_c3d_file_is_learned(tmp_path):
    """End to end: a 480 Hz C3D take of both arms waving at 1.6 Hz for 6 s is learned at its period."""
    hz = 1.6
    t, P = waving(480.0, hz, 6.0, "+z")
    f = tmp_path / "wave.c3d"
    write_c3d(f, 480.0, _plug_in_gait(P, len(t)), analog=2)
    r = pcpg.learn(load_demonstration(f))
    assert r.pattern.period == pytest.approx(1 / hz, rel=0.01)


def _c3d(tmp_path, mutate, **kw):
    t, _, _, P = body(40, 60.0)
    f = tmp_path / "bad.c3d"
    write_c3d(f, 60.0, _plug_in_gait(P, len(t)), **kw)
    f.write_bytes(mutate(bytearray(f.read_bytes())))
    return f


def _set(offset, value):
    def mutate(b):
        b[offset:offset + len(value)] = value
        return bytes(b)
    return mutate


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda b: bytes(b[:-100]), "the file is cut short: the header and POINT:FRAMES promise 40 frames, the data holds"),
        (lambda b: bytes(b[:300]), "not a C3D file"),
        (_set(512 + 3, b"\x57"), "unknown processor type 87"),
        (_set(0, b"\x1f"), "the header points to a parameter section at block 31, past the end of the file"),
        (_set(16, b"\x00\x00"), "no frame data"),
    ],
)
def test_broken_c3d_files_name_the_problem(tmp_path, mutate, message):
    f = _c3d(tmp_path, mutate)
    with pytest.raises(DemonstrationError) as e:
        load_demonstration(f)
    assert str(f) in str(e.value) and message in str(e.value), str(e.value)


def test_a_c3d_file_without_markers_or_labels_says_so(tmp_path):
    t, _, _, P = body(40, 60.0)
    M = _plug_in_gait(P, len(t))
    f = tmp_path / "short.c3d"
    write_c3d(f, 60.0, M, labels=list(M)[:-1] + [list(M)[0]])
    with pytest.raises(DemonstrationError, match="marker 'LFHD' appears twice|appears twice"):
        load_points(f)
    few = {k: v[:5] for k, v in M.items()}
    write_c3d(f, 60.0, few)
    with pytest.raises(DemonstrationError, match="too few frames"):
        load_points(f)


def test_c3d_is_a_format_of_the_cli_and_the_docs():
    from pathlib import Path

    from pcpg.batch import RECORDING_SUFFIXES

    assert "c3d" in FORMATS and ".c3d" in RECORDING_SUFFIXES
    doc = (Path(__file__).resolve().parents[1] / "docs" / "formats.md").read_text()
    assert "## `c3d`" in doc
