"""Hostile input, second round: work bounded by the request (periods, workers, one-line files,
evaluations), errors that are pcpg's own (deep JSON, huge offsets, the public API's arguments),
silent acceptance of nonsense, and what a killed writer leaves behind.

Every case that used to allocate without bound is checked under :mod:`tracemalloc` (a bound of a
few MiB to a few tens of MiB), so that a regression fails here instead of exhausting the machine.
"""

from __future__ import annotations

import errno
import json
import math
import os
import signal
import stat
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from cli_helpers import assert_one_line_error, cli, wave_csv
from sim_helpers import needs_dart

import pcpg
from pcpg import _files
from pcpg.cli import main
from pcpg.errors import OptionError, OutputFileError, PatternError, PatternFileError, PcpgError, SimulationError

ROOT = os.geteuid() == 0 if hasattr(os, "geteuid") else False


class _Peak:
    """Peak of the memory Python allocated in the block (tracemalloc), in bytes."""

    def __enter__(self):
        tracemalloc.start()
        return self

    def __exit__(self, *exc):
        self.bytes = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return False


MiB = 2**20


def _arm_pattern(fundamental=8.0, offset=0.1, amplitude=0.3, provenance=None):
    return pcpg.Pattern.from_components(fundamental, {"LShoulderPitch": (offset, [(1, amplitude, 0.0)]),
                                                      "RShoulderPitch": (offset, [(1, amplitude, math.pi)])},
                                        provenance)


# ---------------------------------------------------------------------------------------------
# work bounded by the request: the played period
# ---------------------------------------------------------------------------------------------
@needs_dart
@pytest.mark.parametrize("fundamental, speed", [(1e-6, 1.0), (6.3e-6, 1.0), (1e-300, 1.0), (8.0, 1e-9),
                                                (2 * math.pi / 61, 1.0), (2 * math.pi / 30, 0.49)])
def test_simulate_refuses_a_cycle_too_slow_to_play_before_allocating(fundamental, speed):
    from pcpg.sim.simulate import MAX_PERIOD

    p = _arm_pattern(fundamental)
    assert p.period / speed > MAX_PERIOD
    with _Peak() as peak, pytest.raises(SimulationError, match="played cycle"):
        pcpg.simulate(p, 0.05, speed=speed, scene="drum")
    assert peak.bytes < 20 * MiB


@needs_dart
@pytest.mark.parametrize("args", [["--scene", "none"], ["--scene", "drum", "--speed", "1e-9"]])
@pytest.mark.parametrize("fundamental", [1e-6, 6.3e-6, 1e-300])
def test_cli_simulate_of_a_very_slow_pattern_is_one_line(fundamental, args, tmp_path, capsys):
    p = _arm_pattern(fundamental if "1e-9" not in args else 8.0).save(tmp_path / "p.json")
    with _Peak() as peak:
        code, _, err = cli(capsys, "simulate", p, "--duration", "0.05", "-o", tmp_path / "o", *args)
    assert_one_line_error(code, err, "played cycle")
    assert peak.bytes < 20 * MiB
    assert not (tmp_path / "o").exists()


@needs_dart
@settings(max_examples=40, deadline=None)
@given(log_w=st.floats(-300.0, 1.0), log_speed=st.floats(-9.0, 2.0))
def test_simulate_plays_only_cycles_within_the_bound(log_w, log_speed):
    """Periods and speeds over many orders of magnitude: a cycle beyond the bound is refused
    up front; one within it passes the period check (any later refusal is another argument's)."""
    from pcpg.sim.simulate import MAX_PERIOD

    p = _arm_pattern(10.0**log_w)
    speed = 10.0**log_speed
    played = p.period / speed
    if played > MAX_PERIOD:
        with _Peak() as peak, pytest.raises(SimulationError, match="played cycle"):
            pcpg.simulate(p, 0.02, speed=speed, scene="drum")
        assert peak.bytes < 20 * MiB
    elif p.fundamental * speed * 0.001 <= 1.0:  # not too fast for dt: then it runs (a tiny run)
        r = pcpg.simulate(p, 0.02, speed=speed, scene=None, warmup=0.0)
        assert r.time.size == 20


# ---------------------------------------------------------------------------------------------
# work bounded by the request: learn-batch workers
# ---------------------------------------------------------------------------------------------
@pytest.fixture
def one_recording(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    wave_csv(d / "a.csv")
    return d


@pytest.fixture
def no_cluster(monkeypatch):
    """A cluster started by a test that should have been refused fails the test at once (and
    does not start 100,000 worker processes)."""
    from pcpg import batch

    def refuse(*args, **kwargs):
        raise AssertionError(f"a Dask cluster was started with {args} {kwargs}")

    monkeypatch.setattr(batch, "_client", refuse)


@pytest.mark.parametrize("workers", [100000, 10**9, os.cpu_count() + 1, 0, -3])
def test_learn_batch_workers_are_bounded_by_the_cpus(workers, one_recording, tmp_path, no_cluster):
    with pytest.raises(PcpgError, match=rf"workers must be from 1 to {os.cpu_count()}.*got {workers}"):
        pcpg.learn_batch(one_recording, tmp_path / "o", workers=workers, progress=False, method="fourier")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("workers", [2.5, "4", True])
def test_learn_batch_workers_of_the_wrong_type(workers, one_recording, tmp_path, no_cluster):
    with pytest.raises(TypeError, match="workers"):
        pcpg.learn_batch(one_recording, tmp_path / "o", workers=workers, progress=False, method="fourier")


def test_cli_learn_batch_with_100000_workers_is_one_line(one_recording, tmp_path, capsys, no_cluster):
    code, out, err = cli(capsys, "learn-batch", one_recording, "-o", tmp_path / "o", "--workers", "100000")
    assert_one_line_error(code, err, "workers", "100000")
    assert not (tmp_path / "o").exists()


def test_learn_batch_progress_of_the_wrong_type(one_recording, tmp_path, no_cluster):
    with pytest.raises(TypeError, match="progress"):
        pcpg.learn_batch(one_recording, tmp_path / "o", progress=5, method="fourier")


# ---------------------------------------------------------------------------------------------
# work bounded by the request: format detection reads a bounded prefix
# ---------------------------------------------------------------------------------------------
def _one_line_file(path: Path, unit: bytes, size: int) -> Path:
    with open(path, "wb") as fh:
        chunk = unit * max(1, (4 * MiB) // len(unit))
        written = 0
        while written < size:
            fh.write(chunk[: size - written])
            written += min(len(chunk), size - written)
    return path


def _warm_up_loading(d: Path) -> None:
    """Load a tiny recording once, so that the loaders' own imports are not measured."""
    with pytest.raises(pcpg.DemonstrationError):
        pcpg.load_demonstration(_one_line_file(d / "tiny.csv", b"1 ", 10))


def test_a_256_mib_file_of_one_line_is_refused_from_its_beginning(tmp_path):
    _warm_up_loading(tmp_path)
    p = _one_line_file(tmp_path / "one-line.csv", b"1.5,", 256 * MiB)
    started = time.perf_counter()
    with _Peak() as peak, pytest.raises(pcpg.DemonstrationError, match=r"line 1: cannot tell the format.*64 KiB"):
        pcpg.load_demonstration(p)
    assert peak.bytes < 8 * MiB
    assert time.perf_counter() - started < 10.0
    with pytest.raises(pcpg.PatternFileError, match="larger than"):  # a pattern is read whole only up to 64 MiB
        pcpg.Pattern.load(p)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(unit=st.sampled_from([b"1.5,", b"1 ", b"a", b"x,y,z,", b"LShoulderPitch,", b"\t-2e3", b"\xc3\xa9"]),
       size=st.integers(2 * MiB, 12 * MiB), ending=st.sampled_from([b"", b"\n", b"\n1,2,3\n"]))
def test_detection_of_any_long_first_line_is_bounded(unit, size, ending, tmp_path_factory):
    d = tmp_path_factory.mktemp("oneline")
    _warm_up_loading(d)
    p = _one_line_file(d / "r.csv", unit, size)
    with open(p, "ab") as fh:
        fh.write(ending)
    with _Peak() as peak, pytest.raises(pcpg.DemonstrationError, match=r"line 1: cannot tell the format"):
        pcpg.load_demonstration(p)
    assert peak.bytes < 8 * MiB


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(size=st.integers(1 * MiB + 1, 8 * MiB), rows=st.integers(0, 30), fmt=st.sampled_from([None, "angles", "csv"]),
       end=st.sampled_from([b"\n", b"\r\n", b"\r"]))
def test_a_long_line_after_a_good_header_is_refused_before_it_is_split(size, rows, fmt, end, tmp_path_factory):
    d = tmp_path_factory.mktemp("longline")
    _warm_up_loading(d)
    p = d / "r.csv"
    with open(p, "wb") as fh:
        fh.write(b"time,LShoulderPitch,LElbowRoll" + end)
        for k in range(rows):
            fh.write(f"{0.03 * k:.2f},0.1,-0.5".encode() + end)
    with open(p, "ab") as fh:
        fh.write((b"0.5," * (size // 4 + 1))[:size])
    with _Peak() as peak, pytest.raises(pcpg.DemonstrationError, match=rf"line {rows + 2}: a line longer than 1024 KiB"):
        pcpg.load_demonstration(p, format=fmt)
    assert peak.bytes < size + 24 * MiB  # the file's bytes, read once, and the check's chunks


def test_a_long_line_in_a_bvh_file_is_refused_before_it_is_split(tmp_path):
    from pcpg.testing.recordings import write_bvh

    ang = np.zeros((60, 4)) + 0.3 * np.sin(np.linspace(0, 12, 60))[:, None]
    p = tmp_path / "take.bvh"
    write_bvh(p, ang, ang)
    lines = p.read_text().splitlines()
    lines[-1] = " ".join([lines[-1]] * (2 * MiB // len(lines[-1])))  # a frame line of 2 MiB
    p.write_text("\n".join(lines) + "\n")
    _warm_up_loading(tmp_path)
    with _Peak() as peak, pytest.raises(pcpg.DemonstrationError, match=rf"line {len(lines)}: a line longer than"):
        pcpg.load_demonstration(p)
    assert peak.bytes < 3 * MiB + 24 * MiB


def test_the_256_mib_line_with_a_format_given_costs_its_bytes_only(tmp_path):
    p = tmp_path / "one.csv"
    p.write_bytes(b"time,LShoulderPitch\n")
    with open(p, "ab") as fh:
        _one_line_file(tmp_path / "body", b"1.5,", 256 * MiB)
        with open(tmp_path / "body", "rb") as body:
            while chunk := body.read(4 * MiB):
                fh.write(chunk)
    (tmp_path / "body").unlink()
    _warm_up_loading(tmp_path)
    started = time.perf_counter()
    with _Peak() as peak, pytest.raises(pcpg.DemonstrationError, match="line 2: a line longer than"):
        pcpg.load_demonstration(p, format="angles")
    assert peak.bytes < 256 * MiB + 24 * MiB
    assert time.perf_counter() - started < 20.0


def test_a_first_line_just_within_the_bound_is_still_read(tmp_path):
    from pcpg.loaders import detect_format
    from pcpg.loaders._common import MAX_HEADER_CHARS

    names = ",".join(f"P{k}.x,P{k}.y,P{k}.z" for k in range(MAX_HEADER_CHARS // 24))
    assert len(names) < MAX_HEADER_CHARS
    p = tmp_path / "wide.csv"
    p.write_text("# a comment first\n\ntime," + names + "\n" + "0," * 10 + "\n")
    assert detect_format(p) == "positions"


def test_cli_learn_and_learn_batch_of_a_one_line_file_are_bounded(tmp_path, capsys):
    d = tmp_path / "in"
    d.mkdir()
    p = _one_line_file(d / "one.csv", b"1.5,", 4 * MiB)
    (d / "short.csv").write_text("1.5," * 100 + "\n")
    cli(capsys, "learn", d / "short.csv", "-o", tmp_path / "p.json")  # the command's imports, not measured
    with _Peak() as peak:
        code, _, err = cli(capsys, "learn", p, "-o", tmp_path / "p.json")
    assert_one_line_error(code, err, str(p), "--format")
    assert peak.bytes < 8 * MiB
    from pcpg.batch import learn_recording  # what a learn-batch worker runs on the recording's bytes

    with _Peak() as peak:
        out = learn_recording("one.csv", p.read_bytes(), {}, {"method": "fourier"}, {})
    assert out["status"] == "failed" and not out["retry"] and "64 KiB" in out["reason"]
    assert peak.bytes < 4 * MiB + 8 * MiB  # the recording's bytes, sent to the worker, and the detection


# ---------------------------------------------------------------------------------------------
# work bounded by the request: Pattern.evaluate
# ---------------------------------------------------------------------------------------------
def _wide_pattern(channels=10):
    return pcpg.Pattern.from_components(2.0, {f"c{k}": (0.0, [(1, 1.0, 0.1 * k)]) for k in range(channels)})


@pytest.mark.parametrize("shape", [(10**8,), (10**4, 10**4), (3 * 10**7,)])
def test_evaluate_refuses_an_output_too_large_before_allocating(shape):
    p = _wide_pattern(10)
    phases = np.broadcast_to(0.5, shape)  # no memory of its own
    with _Peak() as peak, pytest.raises(PatternError, match="GiB"):
        p.evaluate(phases)
    assert peak.bytes < 4 * MiB
    with _Peak() as peak, pytest.raises(PatternError, match="times: .* GiB"):
        p.sample(np.broadcast_to(1.0, shape))
    assert peak.bytes < 4 * MiB


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 10**12), channels=st.integers(1, 12))
def test_evaluate_is_bounded_for_any_size(n, channels):
    from pcpg.pattern import MAX_OUTPUT_VALUES

    p = _wide_pattern(channels)
    if n * channels > MAX_OUTPUT_VALUES:
        with pytest.raises(PatternError, match="evaluate in slices"):
            p.evaluate(np.broadcast_to(0.25, (n,)))
    elif n <= 10**5:
        out = p.evaluate(np.broadcast_to(0.25, (n,)))
        assert out.shape == (n, channels) and np.all(np.isfinite(out))


# ---------------------------------------------------------------------------------------------
# pcpg's own errors: JSON nested deeply
# ---------------------------------------------------------------------------------------------
def _nested(depth: int, kind: str = "[") -> str:
    if kind == "[":
        return "[" * depth + "]" * depth
    return '{"a":' * depth + "1" + "}" * depth


def _deep_pattern_text(depth: int, where: str, kind: str = "[") -> str:
    doc = json.loads(_arm_pattern().to_json())
    deep = "__DEEP__"
    if where == "provenance":
        doc["provenance"] = {"x": deep}
    elif where == "source":
        doc["provenance"] = {"source": {"path": deep}}
    elif where == "unknown":
        doc["extra"] = deep
    elif where == "channel":
        doc["channels"][0]["note"] = deep
    return json.dumps(doc).replace('"__DEEP__"', _nested(depth, kind))


@pytest.mark.parametrize("where", ["provenance", "source"])  # elsewhere: the family test below
@pytest.mark.parametrize("depth", [200000, 5000])
def test_deep_json_in_a_pattern_file_is_a_pattern_error(where, depth, tmp_path, capsys):
    p = tmp_path / "deep.json"
    p.write_text(_deep_pattern_text(depth, where))
    try:
        pattern = pcpg.Pattern.load(p)
    except PatternFileError as exc:
        assert str(p) in str(exc)
    else:
        json.dumps(pattern.provenance)  # what was accepted can be read back
    try:
        pcpg.Pattern.from_json(p.read_text())
    except PatternFileError:
        pass
    for args in (["inspect", p], ["inspect", p, "--json", "--full"], ["play", p, "--duration", "0.1", "-o",
                                                                       tmp_path / "t.csv"],
                 ["run-nao", p, "--dry-run", tmp_path / "plan.json"]):
        code, _, err = cli(capsys, *args)
        assert code in (0, 1), err
        if code == 1:
            assert_one_line_error(code, err)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(depth=st.integers(1, 300000), where=st.sampled_from(["provenance", "source", "unknown", "channel"]),
       kind=st.sampled_from(["[", "{"]))
def test_any_depth_anywhere_loads_or_is_refused_cleanly(depth, where, kind, tmp_path_factory):
    d = tmp_path_factory.mktemp("deep")
    p = d / "deep.json"
    p.write_text(_deep_pattern_text(depth, where, kind))
    try:
        pattern = pcpg.Pattern.load(p)
    except PatternFileError as exc:
        assert str(p) in str(exc)
    else:
        json.dumps(pattern.provenance)
    with pytest.raises(pcpg.DemonstrationError):  # given as a recording: refused, never a RecursionError
        pcpg.load_demonstration(p)


@pytest.mark.parametrize("depth", [600, 200000])
def test_deep_provenance_given_to_from_components_is_a_pattern_error(depth):
    deep: list = []
    inner = deep
    for _ in range(depth):
        inner.append([])
        inner = inner[0]
    with pytest.raises(PatternError, match="provenance"):
        _arm_pattern(provenance={"source": deep})


def test_a_joint_map_file_that_is_deep_json_or_a_fifo_is_a_usage_error(tmp_path, capsys):
    rec = wave_csv(tmp_path / "w.csv")
    deep = tmp_path / "map.json"
    deep.write_text(_nested(200000))
    with pytest.raises(SystemExit) as info:
        main(["learn", str(rec), "-o", str(tmp_path / "p.json"), "--joint-map", str(deep)])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "--joint-map" in err and "nested too deeply" in err and "Traceback" not in err
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    code = (f"import sys; from pcpg.cli import main\n"
            f"sys.exit(main(['learn', {str(rec)!r}, '-o', {str(tmp_path / 'q.json')!r}, '--joint-map', {str(fifo)!r}]))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)  # would block
    assert r.returncode == 2 and "FIFO" in r.stderr, r.stderr


def test_a_deep_manifest_is_not_a_manifest(one_recording, tmp_path, no_cluster):
    out = tmp_path / "o"
    out.mkdir()
    (out / "manifest.json").write_text('{"version": 1, "recordings": ' + _nested(200000) + "}")
    with pytest.raises(pcpg.BatchError, match="manifest"):
        pcpg.learn_batch(one_recording, out, progress=False, method="fourier")
    from pcpg.batch import _pattern_up_to_date  # an earlier pattern whose provenance is deep JSON text

    stale = out / "a.pattern.json"
    stale.write_text(json.dumps({"provenance": _nested(200000)}))
    assert _pattern_up_to_date(stale, "0" * 64, "key") is None


# ---------------------------------------------------------------------------------------------
# pcpg's own errors: simulate of a pattern with huge offsets or amplitudes
# ---------------------------------------------------------------------------------------------
@needs_dart
@pytest.mark.parametrize("offset, amplitude", [(1e308, 0.3), (0.1, 1e308), (-1e308, 1e308), (1e5, 0.3), (0.1, 7.0)])
def test_cli_simulate_of_huge_offsets_or_amplitudes_is_one_line(offset, amplitude, tmp_path, capsys):
    p = _arm_pattern(4.0, offset, amplitude).save(tmp_path / "p.json")
    code, _, err = cli(capsys, "simulate", p, "--duration", "0.05", "--scene", "none", "-o", tmp_path / "o")
    assert_one_line_error(code, err, "LShoulderPitch", "rad")
    assert not (tmp_path / "o").exists()


@needs_dart
@settings(max_examples=30, deadline=None)
@given(log_offset=st.floats(0.0, 308.0), log_amplitude=st.floats(-3.0, 308.0), scale=st.floats(0.0, 100.0))
def test_simulate_refuses_any_path_it_cannot_play(log_offset, log_amplitude, scale):
    from pcpg.sim.simulate import MAX_ANGLE

    offset, amplitude = 10.0**log_offset, 10.0**log_amplitude
    p = _arm_pattern(4.0, offset, amplitude)
    with np.errstate(over="ignore"):
        reach = abs(offset) + scale * amplitude
    if not reach <= MAX_ANGLE:
        with pytest.raises(SimulationError, match="LShoulderPitch"):
            pcpg.simulate(p, 0.02, amplitude=scale, scene=None, warmup=0.0)


# ---------------------------------------------------------------------------------------------
# pcpg's own errors: the public API (TypeError for a wrong type; a PcpgError naming the argument
# for a value the user can fix)
# ---------------------------------------------------------------------------------------------
@pytest.fixture
def generator():
    return pcpg.PatternGenerator(_arm_pattern(), 0.001)


@pytest.mark.parametrize("call, error, needle", [
    (lambda g: g.perturb(float("nan"), 0), OptionError, "phase"),
    (lambda g: g.perturb(0, float("inf")), OptionError, "radius"),
    (lambda g: g.reset(0, -1), OptionError, "radius"),
    (lambda g: g.reset(float("nan"), 1), OptionError, "phase"),
    (lambda g: g.perturb("x", 0), TypeError, "phase"),
    (lambda g: g.run(-1), OptionError, "n_steps"),
    (lambda g: g.run(10**12), OptionError, "n_steps"),
    (lambda g: g.run(10.7), OptionError, "whole number"),
    (lambda g: g.run(float("nan")), OptionError, "whole number"),
    (lambda g: g.run("10"), TypeError, "n_steps"),
    (lambda g: g.set_offset(np.ones(3)), OptionError, "offset"),
    (lambda g: g.set_offset([[1.0, 2.0]]), OptionError, "offset"),
])
def test_generator_arguments(call, error, needle, generator):
    before = (generator.phase, generator.radius, generator.time)
    with pytest.raises(error, match=needle) as info:
        call(generator)
    assert not isinstance(info.value, pcpg._core.CoreError)
    assert (generator.phase, generator.radius, generator.time) == before  # nothing changed


def test_generator_run_counts_whole_steps_only(generator):
    with pytest.raises(OptionError, match="whole number"):
        generator.run(10.7)  # ran 10 steps
    assert generator.run(10.0).time.size == 10
    assert generator.run(np.int64(3)).time.size == 3


@pytest.mark.parametrize("call, error, needle", [
    (lambda p: p.components("nope"), PatternError, "nope"),
    (lambda p: p.components(99), PatternError, "99"),
    (lambda p: p.components(-3), PatternError, "-3"),
    (lambda p: p.amplitudes("nope"), PatternError, "nope"),
    (lambda p: p.components(1.5), TypeError, "channel"),
    (lambda p: p.components(None), TypeError, "channel"),
    (lambda p: p.evaluate([0.0, float("nan")]), PatternError, "index 1"),
    (lambda p: p.evaluate(float("inf")), PatternError, "finite"),
    (lambda p: p.evaluate([[0.0, 1.0], [2.0, float("nan")]]), PatternError, r"\(1, 1\)"),
    (lambda p: p.sample([0.0, 1e308]), PatternError, "times"),
    (lambda p: p.evaluate("abc"), TypeError, "phase"),
])
def test_pattern_arguments(call, error, needle):
    with pytest.raises(error, match=needle):
        call(_arm_pattern())


@pytest.mark.parametrize("name, needle", [("\ud800", "surrogate"), ("L\udcffx", "surrogate")])
def test_channel_names_the_core_cannot_store_are_pattern_errors(name, needle):
    with pytest.raises(PatternError, match=needle):
        pcpg.Pattern.from_components(1.0, {name: (0.0, [(1, 1.0, 0.0)])})


@pytest.mark.parametrize("path", [None, 123, 4.5, object()])
def test_paths_of_the_wrong_type_are_type_errors_naming_the_call(path):
    with pytest.raises(TypeError, match="Pattern.load: the path"):
        pcpg.Pattern.load(path)
    with pytest.raises(TypeError, match="load_demonstration: the path"):
        pcpg.load_demonstration(path)


def test_bytes_paths_are_file_names(tmp_path):
    rec = wave_csv(tmp_path / "wave.csv")
    demo = pcpg.load_demonstration(os.fsencode(rec))
    assert demo.n_frames > 100
    p = _arm_pattern().save(tmp_path / "p.json")
    assert pcpg.Pattern.load(os.fsencode(p)) == pcpg.Pattern.load(p)


@needs_dart
@pytest.mark.parametrize("kwargs, needle", [
    ({"perturbation": {"bogus": 1}}, "bogus"),
    ({"perturbation": {"force": (0, 0, 1), "strength": 2}}, "strength"),
    ({"gains": {"natural_frequency": 6.0, "stiffness": 3}}, "stiffness"),
    ({"gains": "stiff"}, "gains"),
])
def test_simulate_arguments_of_the_wrong_shape_are_simulation_errors(kwargs, needle):
    with pytest.raises(SimulationError, match=needle):
        pcpg.simulate(_arm_pattern(), 0.3, scene=None, **kwargs)


# ---------------------------------------------------------------------------------------------
# silent or wrong
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("field, value", [("natural_frequency", -1.0), ("natural_frequency", 0.0),
                                          ("natural_frequency", float("nan")), ("natural_frequency", 1e9),
                                          ("damping", -0.5), ("damping", float("inf"))])
def test_servo_gains_out_of_range_are_refused(field, value):
    from pcpg.sim import ServoGains

    with pytest.raises(SimulationError, match=field):
        ServoGains(**{field: value})
    with pytest.raises(TypeError, match=field):
        ServoGains(**{field: "6"})


@needs_dart
def test_simulate_with_a_negative_servo_frequency_does_not_run():
    from pcpg.sim import ServoGains

    with pytest.raises(SimulationError, match="natural_frequency"):
        pcpg.simulate(_arm_pattern(), 0.3, scene=None, gains=ServoGains(natural_frequency=-1))
    with pytest.raises(SimulationError, match="natural_frequency"):
        pcpg.simulate(_arm_pattern(), 0.3, scene=None, gains={"natural_frequency": -1})


@pytest.mark.parametrize("value", [True, False])
def test_min_confidence_is_a_number_not_a_bool(value, tmp_path):
    with pytest.raises(pcpg.DemonstrationError, match="min_confidence"):
        pcpg.load_demonstration(wave_csv(tmp_path / "w.csv"), min_confidence=value)


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_learn_batch_lists_fifos_devices_and_broken_links(tmp_path, no_cluster):
    d = tmp_path / "in"
    d.mkdir()
    os.mkfifo(d / "pipe.csv")
    (d / "zero.csv").symlink_to("/dev/zero")
    (d / "gone.csv").symlink_to(d / "nowhere.csv")
    os.mkfifo(d / "other-pipe")  # not named as a recording: listed as ignored
    started = time.perf_counter()
    report = pcpg.learn_batch(d, tmp_path / "o", progress=False, method="fourier")
    assert time.perf_counter() - started < 30  # the FIFO was not opened (it would block)
    reasons = {i.recording: (i.status, i.reason) for i in report.items}
    assert reasons["pipe.csv"][0] == "failed" and "FIFO" in reasons["pipe.csv"][1]
    assert reasons["zero.csv"][0] == "failed" and "character device" in reasons["zero.csv"][1]
    assert reasons["gone.csv"][0] == "failed" and "symbolic link to a missing file" in reasons["gone.csv"][1]
    assert report.ignored == ["other-pipe"]
    assert report.totals()["recordings"] == 3 and report.totals()["failed"] == 3 and not report.ok


def test_cli_learn_batch_on_a_file_says_it_is_not_a_folder(tmp_path, capsys):
    f = wave_csv(tmp_path / "wave.csv")
    code, _, err = cli(capsys, "learn-batch", f, "-o", tmp_path / "o")
    assert_one_line_error(code, err, str(f), "regular file, not a folder")
    assert "no such directory" not in err
    code, _, err = cli(capsys, "learn-batch", tmp_path / "missing", "-o", tmp_path / "o")
    assert_one_line_error(code, err, "no such directory")


# ---------------------------------------------------------------------------------------------
# what a killed writer leaves behind; a full disk names the output
# ---------------------------------------------------------------------------------------------
def _parts(d: Path) -> list[str]:
    return sorted(n for n in os.listdir(d) if ".part" in n or n.endswith(".old"))


def test_kill_9_during_play_then_a_later_run_cleans_up(tmp_path):
    p = _arm_pattern().save(tmp_path / "p.json")
    out = tmp_path / "long.csv"
    proc = subprocess.Popen([sys.executable, "-m", "pcpg", "-q", "play", str(p), "--duration", "2000", "-o", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(1200):  # a guard against a hang, not a timing assertion
            if _parts(tmp_path) or proc.poll() is not None:
                break
            time.sleep(0.05)
        time.sleep(0.2)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    left = _parts(tmp_path)
    assert left, "the play ended before the kill: nothing was tested"
    assert not out.exists()
    assert main(["-q", "play", str(p), "--duration", "1", "-o", str(out)]) == 0
    assert out.is_file() and _parts(tmp_path) == []


def test_leftovers_of_a_writer_that_still_runs_are_kept(tmp_path):
    target = tmp_path / "t.csv"
    dead = tmp_path / f".t.csv.{_dead_pid()}-0123abcd.part.csv"
    live = tmp_path / f".t.csv.{os.getppid()}-89abcdef.part.csv"
    other = tmp_path / f".u.csv.{_dead_pid()}-0123abcd.part.csv"  # another target's
    for f in (dead, live, other):
        f.write_text("half")
    _files.write_text(target, "whole\n")
    assert target.read_text() == "whole\n"
    assert not dead.exists() and live.exists() and other.exists()


def test_a_killed_directory_writer_leaves_nothing_after_the_next_run(tmp_path):
    out = tmp_path / "sim"
    pid = _dead_pid()
    for suffix in ("part", "old"):
        left = tmp_path / f".sim.{pid}-abcd_123.{suffix}"
        left.mkdir()
        (left / "metrics.json").write_text("{}")
    running = tmp_path / f".sim.{os.getppid()}-zzzz_999.part"
    running.mkdir()
    with _files.atomic_directory(out) as tmp:
        (tmp / "metrics.json").write_text("{}")
    assert (out / "metrics.json").is_file()
    assert _parts(tmp_path) == [running.name]


def test_a_full_disk_in_a_directory_output_names_the_output(tmp_path):
    out = tmp_path / "sim"

    def full(fh):
        fh.write(b"x" * 1000)
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OutputFileError) as info:
        with _files.atomic_directory(out) as tmp:
            _files.write_with(tmp / "trajectories.npz", full)
    assert str(info.value) == f"the disk is full writing {out / 'trajectories.npz'}"
    assert Path(info.value.path) == out / "trajectories.npz"
    with pytest.raises(OutputFileError, match=f"the disk is full writing {out / 'plot.png'}$"):
        with _files.atomic_directory(out) as tmp:
            raise OSError(errno.ENOSPC, "No space left on device", str(tmp / "plot.png"))
    assert not out.exists() and _parts(tmp_path) == []


@needs_dart
def test_cli_simulate_on_a_full_disk_names_the_output(tmp_path, capsys, monkeypatch):
    p = _arm_pattern().save(tmp_path / "p.json")

    def full(fh, **arrays):
        fh.write(b"PK" * 1000)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savez_compressed", full)
    out = tmp_path / "o"
    code, _, err = cli(capsys, "simulate", p, "--duration", "0.05", "--scene", "none", "--quick", "-o", out)
    assert_one_line_error(code, err, f"the disk is full writing {out / 'trajectories.npz'}")
    assert ".part" not in err
    assert sorted(os.listdir(tmp_path)) == ["p.json"]


def test_cli_learn_report_on_a_full_disk_names_the_report(tmp_path, capsys, monkeypatch):
    import matplotlib.figure

    rec = wave_csv(tmp_path / "wave.csv")

    def full(self, fname, *args, **kwargs):
        with open(fname, "wb") as fh:
            fh.write(b"\x89PNG" * 100)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full)
    code, _, err = cli(capsys, "learn", rec, "--method", "fourier", "-o", tmp_path / "p.json",
                       "--report", tmp_path / "report")
    assert_one_line_error(code, err, "the disk is full writing", str(tmp_path / "report"))
    assert ".part" not in err
    assert sorted(os.listdir(tmp_path)) == ["wave.csv"]


@pytest.mark.parametrize("kwargs, error, needle", [
    ({"names": ["\ud800"]}, "LearningError", "lone surrogate"),
    ({"names": [""]}, "LearningError", "channel name is empty"),
    ({"progress": 5}, "TypeError", "progress must be a callable"),
    ({"source": {"a": object()}}, "TypeError", "source must be a dict of JSON values"),
])
def test_learn_refuses_names_progress_and_source_it_cannot_use_before_learning(kwargs, error, needle, monkeypatch):
    import pcpg
    import pcpg.learning as learning
    from pcpg.errors import LearningError

    def no_learning(*args, **kw):
        raise AssertionError("learning ran before the argument was checked")

    monkeypatch.setattr(learning, "_learn_rsl", no_learning)
    t = np.arange(0.0, 10.0, 0.01)
    with pytest.raises(LearningError if error == "LearningError" else TypeError, match=needle):
        pcpg.learn(t, np.sin(2 * np.pi * t), **kwargs)
