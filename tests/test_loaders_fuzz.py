"""Random and mutated text (and mutated C3D bytes) fed to every parser: nothing but
DemonstrationError escapes."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pcpg.errors import DemonstrationError
from pcpg.loaders import load_demonstration
from pcpg.testing.recordings import (body_points, write_angles, write_bvh, write_c3d, write_kinect, write_msr,
                                     write_positions, write_qualisys_tsv, write_trc)

FORMATS = ["msr3d", "kinect", "positions", "bvh", "angles", "trc", "qualisys"]
SETTINGS = settings(max_examples=100, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])


def _base_texts():
    n = 14
    t = np.arange(n) / 15
    left = np.zeros((n, 4)) + [0.5, 0.3, -0.2, -0.8] + 0.3 * np.sin(3 * t)[:, None]
    right = np.zeros((n, 4)) + [0.5, -0.3, 0.2, 0.8] + 0.3 * np.cos(3 * t)[:, None]
    P = body_points(left, right, up_axis="+y")
    P = {k: Rotation.from_euler("y", 90, degrees=True).apply(v) + [0, 0.9, 2.5] for k, v in P.items()}
    out = {}
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        write_msr(d / "m", P)
        write_kinect(d / "k", t * 1000, P, untracked=[(3, None), (5, "ElbowLeft")])
        names = {"ShoulderLeft": "LShoulder", "ElbowLeft": "LElbow", "WristLeft": "LWrist", "ShoulderRight": "RShoulder",
                 "ElbowRight": "RElbow", "WristRight": "RWrist", "HipCenter": "Hips"}  # fmt: skip
        write_positions(d / "p", t, P, names)
        write_bvh(d / "b", left, right)
        write_angles(d / "a", t, np.column_stack([left, right]), [s + j for s in "LR" for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")])
        markers = {"LSHO": P["LShoulder"], "LELB": P["LElbow"], "LWRA": P["LWrist"], "RSHO": P["RShoulder"],
                   "RELB": P["RElbow"], "RWRA": P["RWrist"], "LASI": P["Hips"], "C7": P["Neck"]}
        write_trc(d / "t", t, markers, lost={"LELB": [4], "C7": [6, 7]})
        write_qualisys_tsv(d / "q", 15.0, markers, lost={"RELB": [2]})
        for fmt, name in zip(FORMATS, "mkpbatq"):
            out[fmt] = (d / name).read_text()
        for processor in ("intel", "dec", "mips"):
            for scale in (-0.1, 0.01):
                write_c3d(d / "c", 15.0, markers, processor=processor, scale=scale, analog=2, lost={"LELB": [4]})
                out[("c3d", processor, scale)] = (d / "c").read_bytes()
    return out


BASE = _base_texts()
C3D = [k for k in BASE if isinstance(k, tuple)]
TOKENS = ["nan", "inf", "-inf", "1e999", "1e308", "-0", "0", "", " ", ",", "\n", "{", "}", "JOINT", "ROOT", "End Site",
          "CHANNELS 7", "CHANNELS 3", "OFFSET", "MOTION", "Frames: 3", "Frame Time: 0", "time", "LShoulderPitch",
          "x", ".x", "1e-300", "-1", "abc", "\t", "HIERARCHY", "#", "\x00", "é"]  # fmt: skip


@st.composite
def mutated(draw, fmt):
    text = BASE[fmt]
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["delete", "insert", "token", "dup_line", "drop_line", "truncate", "swap_lines"]))
        lines = text.split("\n")
        if kind == "delete" and text:
            i = draw(st.integers(0, len(text) - 1))
            j = draw(st.integers(i, min(len(text), i + 40)))
            text = text[:i] + text[j:]
        elif kind == "insert":
            i = draw(st.integers(0, len(text)))
            text = text[:i] + draw(st.text(max_size=12)) + text[i:]
        elif kind == "token":
            words = text.split(" ")
            k = draw(st.integers(0, len(words) - 1))
            words[k] = draw(st.sampled_from(TOKENS))
            text = " ".join(words)
        elif kind == "dup_line":
            k = draw(st.integers(0, len(lines) - 1))
            lines.insert(k, lines[k])
            text = "\n".join(lines)
        elif kind == "drop_line":
            k = draw(st.integers(0, len(lines) - 1))
            del lines[k]
            text = "\n".join(lines)
        elif kind == "swap_lines" and len(lines) > 1:
            a = draw(st.integers(0, len(lines) - 1))
            b = draw(st.integers(0, len(lines) - 1))
            lines[a], lines[b] = lines[b], lines[a]
            text = "\n".join(lines)
        elif kind == "truncate":
            text = text[: draw(st.integers(0, len(text)))]
    return text


@pytest.fixture(scope="module")
def workdir():
    with tempfile.TemporaryDirectory(prefix="pcpg-fuzz-") as d:
        yield Path(d)


def _feed(workdir, text, fmt, **kw):
    path = workdir / f"case.{fmt}"
    path.write_bytes(text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text)
    try:
        d = load_demonstration(path, format=fmt, **kw)
    except DemonstrationError as e:
        assert str(path) in str(e)
        return None
    assert np.all(np.isfinite(d.angles))
    return d


def test_base_texts_load(workdir):
    for fmt in FORMATS:
        assert _feed(workdir, BASE[fmt], fmt) is not None, fmt
    for key in C3D:
        assert _feed(workdir, BASE[key], "c3d") is not None, key
        assert _feed(workdir, BASE[key], None) is not None, key  # told by its bytes


@st.composite
def mutated_bytes(draw, key):
    """A C3D file with bytes set, inserted, deleted or cut; most changes land in the header and
    the parameter section, where one byte decides how the rest is read."""
    b = bytearray(BASE[key])
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["set", "set", "set", "insert", "delete", "truncate"]))
        where = draw(st.one_of(st.integers(0, min(len(b), 1024)), st.integers(0, len(b))))
        if kind == "set" and where < len(b):
            value = draw(st.one_of(st.integers(0, 255), st.sampled_from([0, 1, 2, 0x50, 0x7F, 0x80, 0xFF])))
            b[where] = value
        elif kind == "insert":
            b[where:where] = draw(st.binary(min_size=1, max_size=8))
        elif kind == "delete":
            del b[where:where + draw(st.integers(1, 16))]
        elif kind == "truncate":
            del b[where:]
    return bytes(b)


@pytest.mark.parametrize("key", C3D, ids=lambda k: f"{k[1]}{k[2]}")
@SETTINGS
@given(data=st.data())
def test_mutated_c3d_raises_only_demonstration_error(workdir, key, data):
    raw = data.draw(mutated_bytes(key))
    _feed(workdir, raw, "c3d")
    _feed(workdir, raw, None)


@pytest.mark.parametrize("fmt", FORMATS)
@SETTINGS
@given(data=st.data())
def test_mutated_text_raises_only_demonstration_error(workdir, fmt, data):
    _feed(workdir, data.draw(mutated(fmt)), fmt)


@pytest.mark.parametrize("fmt", FORMATS + ["c3d", None])
@SETTINGS
@given(text=st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=300))
def test_random_text_raises_only_demonstration_error(workdir, fmt, text):
    _feed(workdir, text, fmt)


@SETTINGS
@given(
    rows=st.lists(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=4, max_size=4), min_size=0, max_size=80)
)
def test_random_numbers_in_msr_layout(workdir, rows):
    text = "\n".join(" ".join(repr(v) for v in r) for r in rows)
    _feed(workdir, text, "msr3d")


@SETTINGS
@given(
    seed=st.integers(0, 2**32 - 1),
    scale=st.sampled_from([0.0, 1e-9, 1.0, 1e3, 1e6]),
    zero_rows=st.sets(st.integers(0, 11), max_size=12),
    dt=st.sampled_from([1e-7, 1e-3, 0.033, 33.0, 1e5]),
)
def test_random_kinect_tables(workdir, seed, scale, zero_rows, dt):
    rng = np.random.default_rng(seed)
    a = scale * rng.normal(size=(12, 81))
    a[:, 0] = np.cumsum(dt * (0.5 + rng.random(12)))
    for r in zero_rows:
        a[r, 1:] = 0.0
    text = "\n".join(" ".join(repr(float(v)) for v in row) for row in a)
    _feed(workdir, text, "kinect")
