"""Hostile input (issue 17): outputs that are devices, symlinks or FIFOs; folders of other files;
a batch killed with kill -9; unbounded work; non-regular inputs; tracebacks; non-finite outputs.

Every device, FIFO and symlink is made under pytest's temporary directory; the real /dev is
never written to.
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
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import assert_one_line_error, cli, wave_csv
from sim_helpers import needs_dart
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pcpg
from pcpg import _files
from pcpg.cli import main
from pcpg.errors import OutputFileError, PcpgError

ROOT = os.geteuid() == 0 if hasattr(os, "geteuid") else False


def _pattern(fundamental=2.0, harmonics=((1, 0.3, 0.0), (2, 0.1, 0.5)), provenance=None, name="LShoulderPitch"):
    return pcpg.Pattern.from_components(fundamental, {name: (0.1, list(harmonics))}, provenance)


# ---------------------------------------------------------------------------------------------
# 1, 16: outputs that are not regular files; the file mode follows the umask
# ---------------------------------------------------------------------------------------------
def _make_target(kind: str, d: Path) -> Path:
    """A non-regular file of ``kind`` under ``d`` (skips the device case unless root)."""
    p = d / f"target-{kind}"
    if kind == "symlink":
        real = d / "real.txt"
        real.write_text("precious\n")
        p.symlink_to(real)
    elif kind == "dangling-symlink":
        p.symlink_to(d / "nowhere")
    elif kind == "fifo":
        os.mkfifo(p)
    elif kind == "directory":
        p.mkdir()
    elif kind == "device":
        if not ROOT:
            pytest.skip("making a character device needs root")
        os.mknod(p, 0o600 | stat.S_IFCHR, os.makedev(1, 3))  # a private "null" device
    return p


def _kind_of(p: Path) -> int:
    return stat.S_IFMT(os.lstat(p).st_mode)


KINDS = ["symlink", "dangling-symlink", "fifo", "directory", "device"]


@pytest.mark.parametrize("kind", KINDS)
def test_atomic_write_refuses_what_is_not_a_regular_file(kind, tmp_path):
    target = _make_target(kind, tmp_path)
    before = _kind_of(target)
    with pytest.raises(OutputFileError, match=str(target)):
        _files.write_text(target, "x")
    assert _kind_of(target) == before
    if kind == "symlink":
        assert (tmp_path / "real.txt").read_text() == "precious\n"
    assert not [p for p in os.listdir(tmp_path) if ".part" in p]


@pytest.mark.parametrize("kind", KINDS)
def test_pattern_save_and_csv_refuse_non_regular_targets(kind, tmp_path):
    target = _make_target(kind, tmp_path)
    before = _kind_of(target)
    with pytest.raises(OutputFileError, match="not a regular file"):
        _pattern().save(target)
    gen = pcpg.PatternGenerator(_pattern(), 0.01)
    with pytest.raises(OutputFileError, match="not a regular file"):
        gen.run(10).save_csv(target)
    assert _kind_of(target) == before


@pytest.mark.parametrize("kind", KINDS)
def test_cli_learn_and_play_refuse_non_regular_outputs(kind, tmp_path, capsys):
    target = _make_target(kind, tmp_path)
    before = _kind_of(target)
    pattern = _pattern().save(tmp_path / "p.json")
    recording = wave_csv(tmp_path / "wave.csv")
    code, _, err = cli(capsys, "play", pattern, "--duration", "1", "-o", target)
    assert_one_line_error(code, err, str(target))
    code, _, err = cli(capsys, "learn", recording, "--method", "fourier", "-o", target)
    assert_one_line_error(code, err, str(target))
    assert _kind_of(target) == before


@pytest.mark.parametrize("command", ["simulate", "demo"])
def test_cli_directory_outputs_refuse_symlinks_and_files(command, tmp_path, capsys):
    pattern = _pattern().save(tmp_path / "p.json")
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "link").symlink_to(real)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for out in (tmp_path / "link", fifo):
        args = ("simulate", pattern, "--duration", "0.1", "-o", out) if command == "simulate" else ("demo", "-o", out)
        code, _, err = cli(capsys, *args)
        assert_one_line_error(code, err, str(out))
    assert (tmp_path / "link").is_symlink() and stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_written_files_follow_the_umask(tmp_path):
    from pcpg.batch import _write_atomic

    old = os.umask(0o027)
    try:
        _pattern().save(tmp_path / "p.json")
        _write_atomic(tmp_path / "summary.json", "{}")
        pcpg.PatternGenerator(_pattern(), 0.01).run(5).save_csv(tmp_path / "t.csv")
    finally:
        os.umask(old)
    for name in ("p.json", "summary.json", "t.csv"):
        assert stat.S_IMODE(os.stat(tmp_path / name).st_mode) == 0o640, name


def test_cli_learn_and_learn_batch_write_the_same_mode(tmp_path, capsys):
    old = os.umask(0o022)
    try:
        code, _, err = cli(capsys, "learn", wave_csv(tmp_path / "wave.csv"), "--method", "fourier",
                           "-o", tmp_path / "p.json")
        from pcpg.batch import _write_atomic

        _write_atomic(tmp_path / "out" / "x.pattern.json", "{}")
    finally:
        os.umask(old)
    assert code == 0, err
    assert stat.S_IMODE(os.stat(tmp_path / "p.json").st_mode) == 0o644
    assert stat.S_IMODE(os.stat(tmp_path / "out" / "x.pattern.json").st_mode) == 0o644


# ---------------------------------------------------------------------------------------------
# 4: a failure in the middle of a write leaves no temporary file; a full disk is named as such
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("failure", [KeyboardInterrupt, RuntimeError, "ENOSPC"])
def test_an_interrupted_write_leaves_nothing_behind(failure, tmp_path):
    target = tmp_path / "out.csv"
    target.write_text("old\n")

    def writer(fh):
        fh.write(b"x" * 100_000)
        if failure == "ENOSPC":
            raise OSError(errno.ENOSPC, "No space left on device")
        raise failure()

    if failure == "ENOSPC":
        with pytest.raises(OutputFileError, match=f"^the disk is full writing {target}$"):
            _files.write_with(target, writer)
    else:
        with pytest.raises(failure):
            _files.write_with(target, writer)
    assert sorted(os.listdir(tmp_path)) == ["out.csv"]
    assert target.read_text() == "old\n"


def test_cli_play_on_a_full_disk_names_the_output(tmp_path, capsys, monkeypatch):
    pattern = _pattern().save(tmp_path / "p.json")

    def full(fh, *args, **kwargs):
        fh.write(b"1,2,3\n" * 1000)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savetxt", full)
    code, _, err = cli(capsys, "play", pattern, "--duration", "1", "-o", tmp_path / "t.csv")
    assert_one_line_error(code, err, f"the disk is full writing {tmp_path / 't.csv'}")
    assert sorted(os.listdir(tmp_path)) == ["p.json"]


def test_cli_play_interrupted_leaves_no_part_file(tmp_path, monkeypatch):
    pattern = _pattern().save(tmp_path / "p.json")

    def interrupted(fh, *args, **kwargs):
        fh.write(b"1,2,3\n" * 1000)
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savetxt", interrupted)
    assert main(["-q", "play", str(pattern), "--duration", "1", "-o", str(tmp_path / "t.csv")]) == 130
    assert sorted(os.listdir(tmp_path)) == ["p.json"]


# ---------------------------------------------------------------------------------------------
# 2: learn-batch output folders
# ---------------------------------------------------------------------------------------------
@pytest.fixture
def recordings(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    wave_csv(d / "a.csv")
    return d


def test_learn_batch_refuses_a_folder_of_other_files(recordings, tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "summary.json").write_text('{"my": "results"}')
    code, _, err = cli(capsys, "learn-batch", recordings, "-o", out, "--method", "fourier")
    assert_one_line_error(code, err, str(out), "did not write")
    assert (out / "summary.json").read_text() == '{"my": "results"}'
    assert sorted(os.listdir(out)) == ["summary.json"]


@pytest.mark.parametrize("where", ["same", "parent"])
def test_learn_batch_refuses_overlapping_folders(where, recordings, capsys):
    out = recordings if where == "same" else recordings.parent
    code, _, err = cli(capsys, "learn-batch", recordings, "-o", out, "--method", "fourier")
    assert_one_line_error(code, err, "input folder")
    assert sorted(os.listdir(recordings)) == ["a.csv"]


def test_learn_batch_with_nothing_to_learn_is_an_error(recordings, tmp_path, capsys):
    code, _, err = cli(capsys, "learn-batch", recordings, "-o", tmp_path / "o", "--pattern", "*.bvh")
    assert_one_line_error(code, err, "no file matches --pattern")
    empty = tmp_path / "empty"
    empty.mkdir()
    code, _, err = cli(capsys, "learn-batch", empty, "-o", tmp_path / "o")
    assert_one_line_error(code, err, "no recordings")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("manifest", ['{"version": 1, "recordings": []}', "[1, 2]", '"text"', "{not json"])
def test_learn_batch_on_a_manifest_of_the_wrong_shape(manifest, recordings, tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "manifest.json").write_text(manifest)
    code, _, err = cli(capsys, "learn-batch", recordings, "-o", out, "--method", "fourier")
    assert_one_line_error(code, err, "manifest")


def test_learn_batch_resumes_with_bad_entries_and_free_form_provenance(recordings, tmp_path):
    """Entries of the wrong types and a pattern with free-form provenance neither crash nor leak."""
    out = tmp_path / "o"
    out.mkdir()
    (out / "manifest.json").write_text(json.dumps({"version": 1, "recordings": {
        "a.csv": {"status": "failed", "fundamental_hz": "fast", "joints": [], "retry": "maybe"}, "b.csv": 3}}))
    _pattern(provenance={"source": "recorded by hand", "rounds": 3}).save(out / "a.pattern.json")
    report = pcpg.learn_batch(recordings, out, progress=False, scheduler=None, workers=1, method="fourier")
    assert report.ok and report.items[0].status == "learned"
    assert report.items[0].fundamental_hz == pytest.approx(1.1, rel=0.02)


# ---------------------------------------------------------------------------------------------
# 3: kill -9 during a batch, then resume: the summary has every figure
# ---------------------------------------------------------------------------------------------
_BATCH_SCRIPT = textwrap.dedent("""
    import sys
    import pcpg
    if __name__ == "__main__":
        pcpg.learn_batch(sys.argv[1], sys.argv[2], workers=1, progress=False, method="rsl", options={"max_rounds": 2})
""")


def test_a_batch_killed_with_sigkill_resumes_with_complete_figures(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    for k, f in enumerate((0.8, 1.0, 1.2, 1.4, 1.6, 1.8)):
        wave_csv(d / f"w{k}.csv", f_hz=f)
    out = tmp_path / "out"
    script = tmp_path / "batch.py"
    script.write_text(_BATCH_SCRIPT)
    proc = subprocess.Popen([sys.executable, str(script), str(d), str(out)], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(2400):  # a guard against a hang, not a timing assertion
            if list(out.glob("*.pattern.json")) or proc.poll() is not None:
                break
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)  # the batch and its worker processes
    finally:
        proc.wait()
    finished = sorted(p.name for p in out.glob("*.pattern.json"))
    assert finished, "no pattern appeared before the kill"
    assert not (out / "summary.json").exists(), "the batch ended before the kill: nothing was tested"
    report = pcpg.learn_batch(d, out, workers=1, progress=False, method="rsl", options={"max_rounds": 2})
    summary = json.loads((out / "summary.json").read_text())
    reused = [i for i in summary["items"] if i["status"] == "up to date"]
    assert reused, "the pattern finished before the kill was learned again"
    for item in summary["items"]:
        assert item["status"] in ("learned", "up to date"), item
        for key in ("fundamental_hz", "joints", "components"):
            assert item[key] is not None, (item["recording"], key)
    assert report.ok
    rows = (out / "summary.csv").read_text().splitlines()
    head = rows[0].split(",")
    k = head.index("fundamental_hz")
    assert all(r.split(",")[k] for r in rows[1:])


# ---------------------------------------------------------------------------------------------
# 7: a per-recording time limit
# ---------------------------------------------------------------------------------------------
def test_learn_batch_reports_a_recording_over_its_time_limit(recordings, tmp_path):
    import distributed
    import logging

    out = tmp_path / "o"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0",
                                  scheduler_kwargs={"dashboard": False}, silence_logs=logging.ERROR) as cluster:
        addr = cluster.scheduler_address
        r = pcpg.learn_batch(recordings, out, scheduler=addr, progress=False, timeout=1e-6, method="rsl")
        (item,) = r.items
        assert item.status == "failed" and "timed out" in item.reason and not r.ok
        again = pcpg.learn_batch(recordings, out, scheduler=addr, progress=False, timeout=1e-6, method="rsl")
        assert again.computed == 0 and again.items[0].status == "failed"  # same limit: not tried again
        longer = pcpg.learn_batch(recordings, out, scheduler=addr, progress=False, timeout=None, method="rsl",
                                  options={"max_rounds": 2})
        assert longer.computed == 1 and longer.items[0].status == "learned"


def test_learn_batch_timeout_option_is_bounded(recordings, tmp_path, capsys):
    from pcpg.batch import MAX_TIMEOUT

    with pytest.raises(SystemExit):
        main(["learn-batch", str(recordings), "-o", str(tmp_path / "o"), "--timeout", str(2 * MAX_TIMEOUT)])
    with pytest.raises(PcpgError, match="timeout"):
        pcpg.learn_batch(recordings, tmp_path / "o", timeout=-1)


# ---------------------------------------------------------------------------------------------
# 5, 6: bounded work
# ---------------------------------------------------------------------------------------------
class _CountingArms:
    def __init__(self):
        self.calls = 0

    def set_state(self, q, qd=None):
        self.calls += 1

    def stick_tips(self):
        return np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0]])  # always inside the pad


class _Gen:
    """Counts the generator steps it is asked for (a real one would record each)."""

    position = np.zeros(1)

    def __init__(self):
        self.steps = 0

    def run(self, n):
        self.steps += n

    def step(self):
        self.steps += 1

    def perturb(self, phase=0.0, radius=0.0):
        assert 0 < phase < 1.0


_perturb = _Gen.perturb


@pytest.mark.parametrize("with_perturb", [True, False])
def test_clear_of_pad_is_bounded_for_very_slow_patterns(with_perturb):
    import importlib

    sim = importlib.import_module("pcpg.sim.simulate")  # the module (pcpg.sim.simulate is also the function)

    pad = sim.DrumPad((0.0, 0.0, 0.0), (1.0, 1.0, 0.1), ((), ()), 0.01)
    arms, gen = _CountingArms(), _Gen()
    if not with_perturb:
        del _Gen.perturb  # a generator= without perturb: stepped, still at most _CLEAR_SAMPLES times
    try:
        sim._clear_of_pad(gen, arms, np.array([0]), None, pad, period=2 * math.pi / 1e-6 / 1e-9, dt=0.001)
    finally:
        if not with_perturb:
            _Gen.perturb = _perturb
    assert arms.calls <= sim._CLEAR_SAMPLES + 1
    assert gen.steps <= sim._CLEAR_SAMPLES


def test_timestamps_in_microsecond_bursts_are_refused(tmp_path):
    t = np.concatenate([k + np.arange(5) * 1e-6 for k in range(40)]) * 0.05
    a = np.stack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)], axis=1)
    rows = ["time,RShoulderPitch,RShoulderRoll"] + [f"{ti:.9f},{x:.6f},{y:.6f}" for ti, (x, y) in zip(t, a)]
    p = tmp_path / "bursts.csv"
    p.write_text("\n".join(rows) + "\n")
    with pytest.raises(pcpg.DemonstrationError, match="median interval"):
        pcpg.load_demonstration(p)


@pytest.mark.parametrize("option", [{"resample_rate": 1e6}, {"frame_rate": 1e9}, {"resample_rate": 0.01}])
def test_rates_are_bounded(option, tmp_path):
    with pytest.raises(pcpg.DemonstrationError, match="must lie in"):
        pcpg.load_demonstration(wave_csv(tmp_path / "w.csv"), **option)


@pytest.mark.parametrize("frame_time", [1e-12, 1e6])
def test_bvh_frame_time_out_of_range_is_one_clean_error(frame_time, tmp_path, capsys):
    from pcpg.testing.recordings import write_bvh

    n = 60
    ang = np.zeros((n, 4)) + 0.3 * np.sin(np.linspace(0, 12, n))[:, None]
    p = tmp_path / "tiny.bvh"
    write_bvh(p, ang, ang)
    lines = [f"Frame Time: {frame_time!r}" if ln.startswith("Frame Time:") else ln
             for ln in p.read_text().splitlines()]
    p.write_text("\n".join(lines) + "\n")
    code, _, err = cli(capsys, "learn", p, "-o", tmp_path / "p.json")
    assert_one_line_error(code, err, str(p), "Frame Time")
    assert "LinAlgError" not in err


def test_lowpass_at_an_extreme_rate_is_a_demonstration_error():
    from pcpg.cleaning import lowpass

    with pytest.raises(pcpg.DemonstrationError):
        lowpass(np.random.default_rng(0).normal(size=(200, 2)), 1e12, 6.0)


# ---------------------------------------------------------------------------------------------
# 6: non-regular and oversized inputs
# ---------------------------------------------------------------------------------------------
def _fifo(tmp_path, name="fifo"):
    p = tmp_path / name
    os.mkfifo(p)
    return p


def test_a_fifo_as_a_recording_or_pattern_does_not_block(tmp_path):
    """Run in a child process: if the check regressed, opening the FIFO would block forever."""
    fifo = _fifo(tmp_path)
    code = textwrap.dedent(f"""
        import pcpg
        for call in (lambda: pcpg.load_demonstration({str(fifo)!r}), lambda: pcpg.Pattern.load({str(fifo)!r})):
            try:
                call()
            except pcpg.PcpgError as exc:
                assert "FIFO" in str(exc), exc
            else:
                raise SystemExit("accepted a FIFO")
        print("ok")
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def test_a_device_as_a_recording_is_refused(tmp_path):
    if not ROOT:
        pytest.skip("making a character device needs root")
    zero = tmp_path / "zero"
    os.mknod(zero, 0o600 | stat.S_IFCHR, os.makedev(1, 5))
    with pytest.raises(pcpg.DemonstrationError, match="character device"):
        pcpg.load_demonstration(zero)
    with pytest.raises(pcpg.PatternFileError, match="character device"):
        pcpg.Pattern.load(zero)


def test_oversized_inputs_are_refused_before_reading(tmp_path, monkeypatch):
    from pcpg import pattern as pattern_module

    p = _pattern().save(tmp_path / "p.json")
    monkeypatch.setattr(pattern_module, "MAX_PATTERN_BYTES", 10)
    with pytest.raises(pcpg.PatternFileError, match="larger than"):
        pcpg.Pattern.load(p)
    monkeypatch.setattr(_files, "MAX_INPUT_BYTES", 100)
    with pytest.raises(pcpg.DemonstrationError, match="larger than"):
        pcpg.load_demonstration(wave_csv(tmp_path / "w.csv"))


def test_underscores_in_numbers_are_not_digits(tmp_path):
    p = wave_csv(tmp_path / "w.csv")
    lines = p.read_text().splitlines()
    head, first = lines[0], lines[1].split(",")
    first[1] = "1_0"
    p.write_text("\n".join([head, ",".join(first), *lines[2:]]) + "\n")
    with pytest.raises(pcpg.DemonstrationError, match="1_0"):
        pcpg.load_demonstration(p)


def test_a_fifo_in_a_batch_folder_is_not_read(recordings, tmp_path):
    _fifo(recordings, "stuck.csv")
    report = pcpg.learn_batch(recordings, tmp_path / "o", workers=1, progress=False, method="fourier",
                              pattern="*.csv")
    by = {i.recording: i for i in report.items}
    assert by["a.csv"].status == "learned"
    assert "stuck.csv" not in by or (by["stuck.csv"].status == "failed" and "FIFO" in by["stuck.csv"].reason)


# ---------------------------------------------------------------------------------------------
# 8, 9, 10, 11: one line and exit 1, never a traceback
# ---------------------------------------------------------------------------------------------
FREE_FORM = [
    {"source": "recorded by hand"},
    {"rounds": 3},
    {"rounds": [{"round": 0, "error": "bad", "fundamental": "fast", "oscillators": "many"}], "best_round": "x"},
    {"rounds": [1, None, {"error": None}], "best_round": 0, "method": ["rsl"], "pcpg_version": {"v": 1}},
    {"source": {"path": ["a", "b"], "format": {"x": 1}}},
]


@pytest.mark.parametrize("provenance", FREE_FORM)
def test_inspect_reads_free_form_provenance(provenance, tmp_path, capsys):
    p = _pattern(provenance=provenance).save(tmp_path / "p.json")
    for extra in ([], ["--json"], ["--json", "--full"], ["-v"]):
        code, out, err = cli(capsys, "inspect", p, *extra)
        assert code == 0, err
        assert "fundamental" in out
    code, out, _ = cli(capsys, "inspect", p)
    if provenance.get("source") == "recorded by hand":
        assert "recorded by hand" in out


_json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=8),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=6), kids, max_size=4), max_leaves=12)
_provenance = st.dictionaries(st.sampled_from(["source", "rounds", "best_round", "method", "pcpg_version", "x"]),
                              _json_values, max_size=5)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(provenance=_provenance)
def test_inspect_never_raises_on_any_provenance(provenance, tmp_path_factory):
    d = tmp_path_factory.mktemp("prov")
    p = _pattern(provenance=provenance).save(d / "p.json")
    from pcpg import cli as cli_module

    s = cli_module.pattern_summary(pcpg.Pattern.load(p), str(p))
    json.dumps(s, default=str)
    for argv in (["-q", "inspect", str(p)], ["-q", "-v", "inspect", str(p)]):
        assert main(argv) == 0


def _bad_pattern_files(d: Path) -> dict[str, Path]:
    good = json.loads(_pattern().to_json())
    files = {}

    def put(name, text):
        files[name] = d / f"{name}.json"
        files[name].write_text(text)

    put("not-json", "{")
    put("empty", "")
    put("list", "[1]")
    put("version-1e30", json.dumps(dict(good, version=1e30)))
    put("binary", "\x00\x01")
    fifo = d / "fifo.json"
    os.mkfifo(fifo)
    files["fifo"] = fifo
    (d / "dir.json").mkdir()
    files["directory"] = d / "dir.json"
    files["missing"] = d / "missing.json"
    return files


@pytest.mark.parametrize("command", ["inspect", "play", "simulate"])
def test_every_pattern_command_on_bad_pattern_files(command, tmp_path, capsys):
    out = tmp_path / ("o.csv" if command == "play" else "o")
    for name, p in _bad_pattern_files(tmp_path).items():
        args = [command, p] + (["-o", out] if command != "inspect" else [])
        code, _, err = cli(capsys, *args)
        assert_one_line_error(code, err)
        if name == "version-1e30":
            assert "version 1e+30" in err and "expected an integer" not in err
    assert not out.exists()


def test_every_recording_command_on_bad_recordings(tmp_path, capsys):
    fifo = _fifo(tmp_path, "fifo.csv")
    (tmp_path / "bin.csv").write_bytes(b"\x00\xff" * 10)
    (tmp_path / "dir.csv").mkdir()
    for p in (fifo, tmp_path / "bin.csv", tmp_path / "dir.csv", tmp_path / "missing.csv"):
        code, _, err = cli(capsys, "learn", p, "-o", tmp_path / "p.json")
        assert_one_line_error(code, err, str(p))
    assert not (tmp_path / "p.json").exists()


@pytest.mark.parametrize("args, needle", [
    (["--duration", "1e7"], "samples"),
    (["--dt", "1e-9"], "--dt"),
    (["--speed", "1e9"], "--speed"),
    (["--speed", "90", "--dt", "0.01"], "highest harmonic"),
    (["--amplitude", "1e308"], "--amplitude"),
    (["--duration", "0.0004"], "shorter than one step"),
])
def test_play_bounds(args, needle, tmp_path, capsys):
    p = _pattern().save(tmp_path / "p.json")
    code, _, err = cli(capsys, "play", p, "-o", tmp_path / "t.csv", *args)
    assert_one_line_error(code, err, needle)
    assert not (tmp_path / "t.csv").exists()


def test_play_refuses_a_non_finite_trajectory(tmp_path, capsys):
    p = pcpg.Pattern.from_components(1.0, {"LShoulderPitch": (1e307, [(1, 1e307, 0.0)])}).save(tmp_path / "p.json")
    code, _, err = cli(capsys, "play", p, "-o", tmp_path / "t.csv", "--amplitude", "50", "--duration", "1")
    assert_one_line_error(code, err, "not finite")
    assert not (tmp_path / "t.csv").exists()


@needs_dart
@pytest.mark.parametrize("args, needle", [
    (["--duration", "0.0004"], "duration"),
    (["--duration", "1e7"], "duration"),
    (["--speed", "1e9"], "speed"),
    (["--speed", "70"], "too fast for dt"),
])
def test_simulate_bounds(args, needle, tmp_path, capsys):
    p = _pattern(fundamental=8.0, harmonics=((1, 0.3, 0.0), (2, 0.1, 0.0))).save(tmp_path / "p.json")
    code, _, err = cli(capsys, "simulate", p, "--scene", "none", "-o", tmp_path / "o", *args)
    assert_one_line_error(code, err, needle)
    assert not (tmp_path / "o").exists()


@needs_dart
@pytest.mark.parametrize("kwargs, needle", [
    ({"amplitude": -1}, "amplitude"),
    ({"amplitude": float("nan")}, "amplitude"),
    ({"fps": 0}, "fps"),
    ({"debounce": -1}, "debounce"),
    ({"strike_depth": -0.01}, "strike_depth"),
    ({"hold": {"LElbowRoll": float("nan")}}, "hold"),
    ({"dt": 1e-9}, "dt"),
    ({"duration": 1e7}, "duration"),
    ({"perturbation": {"force": (0.0, 0.0, 1e12)}}, "force"),
])
def test_simulate_api_rejects_out_of_range_arguments(kwargs, needle):
    args = dict(duration=0.05, scene=None)
    args.update(kwargs)
    with pytest.raises(pcpg.SimulationError, match=needle):
        pcpg.simulate(_pattern(), **args)


@needs_dart
def test_simulate_api_rejects_what_is_not_a_pattern():
    with pytest.raises(pcpg.SimulationError, match="Pattern"):
        pcpg.simulate({"fundamental": 1.0}, 1.0)


@needs_dart
def test_simulate_metrics_are_finite_or_none():
    r = pcpg.simulate(_pattern(), 0.05, scene=None)

    def walk(x):
        if isinstance(x, dict):
            for v in x.values():
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)
        elif isinstance(x, float):
            assert math.isfinite(x)

    walk(r.metrics)


def test_divergence_is_reported():
    from pcpg.sim.simulate import _check_diverged

    q = np.zeros((5, 10))
    q[3, 2] = 1e205
    with pytest.raises(pcpg.SimulationError, match="diverged"):
        _check_diverged(q, np.zeros((5, 10)), np.zeros((5, 10)))
    q[3, 2] = np.nan
    with pytest.raises(pcpg.SimulationError, match="diverged"):
        _check_diverged(q, np.zeros((5, 10)), np.zeros((5, 10)))
    _check_diverged(np.zeros((5, 10)), np.zeros((5, 10)), np.zeros((5, 10)))


def test_pattern_api_raises_pcpg_errors():
    with pytest.raises(pcpg.PatternError, match="name"):
        pcpg.Pattern.from_components(1.0, {"": (0.0, [(1, 1.0, 0.0)])})
    with pytest.raises(pcpg.PatternFileError, match="NoneType"):
        pcpg.Pattern.from_json(None)
    with pytest.raises(pcpg.PatternError):
        pcpg.Pattern.from_components(1.0, {"a": (0.0, [(1, "x", 0.0)])})


# ---------------------------------------------------------------------------------------------
# 12, 14: the generator refuses what would alias (the rule lives in the C++ core)
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("fundamental, harmonic, dt", [(1e308, 1, 1e-3), (1.0, 100000, 1e-3), (50.0, 30, 1e-3)])
def test_generator_refuses_patterns_that_alias(fundamental, harmonic, dt):
    p = pcpg.Pattern.from_components(fundamental, {"a": (0.0, [(harmonic, 1.0, 0.0)])})
    with pytest.raises(ValueError, match="too large for the highest harmonic"):
        pcpg.PatternGenerator(p, dt)
    core = pcpg._core.PatternGenerator  # the core itself, without the Python wrapper
    with pytest.raises(ValueError, match="too large for the highest harmonic"):
        core(p._core, dt)


@given(scale=st.floats(min_value=0.0, max_value=1e300))
@settings(max_examples=50, deadline=None)
def test_generator_speed_commands_never_alias(scale):
    p = pcpg.Pattern.from_components(10.0, {"a": (0.0, [(1, 1.0, 0.0), (3, 0.5, 0.0)])})
    gen = pcpg.PatternGenerator(p, 1e-3)
    if scale * 30.0 * 1e-3 <= 1.0:
        gen.set_frequency_scale(scale)
    else:
        with pytest.raises(ValueError):
            gen.set_frequency_scale(scale)
    traj = gen.run(50)
    assert np.all(np.isfinite(traj.position)) and np.all(np.isfinite(traj.acceleration))
    assert gen.frequency * 3 * 1e-3 <= 1.0 + 1e-9  # the highest harmonic turns at most 1 rad per step


@pytest.mark.parametrize("up_axis", [(0.0, 0.0, 0.0), (1.0, float("nan"), 0.0), "w", (1.0, 2.0)])
def test_a_degenerate_up_axis_is_refused(up_axis, tmp_path):
    with pytest.raises(pcpg.DemonstrationError, match="up_axis"):
        pcpg.load_demonstration(wave_csv(tmp_path / "w.csv"), up_axis=up_axis)


_EXTREMES = [0.0, 1e-300, 1e-9, 1e-6, 1e-3, 0.5, 1.0, 3.0, 99.0, 1e9, 1e300, 1.7e308]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(duration=st.sampled_from(_EXTREMES[1:]) | st.floats(0.001, 3.0),
       dt=st.sampled_from(_EXTREMES[1:]) | st.floats(1e-4, 0.5),
       speed=st.sampled_from(_EXTREMES) | st.floats(0.0, 50.0),
       amplitude=st.sampled_from(_EXTREMES) | st.floats(0.0, 50.0))
def test_play_output_is_finite_or_the_command_fails(duration, dt, speed, amplitude, tmp_path_factory):
    from hypothesis import assume

    assume(duration / dt < 2e5 or duration / dt > 2e6)  # keep the successful runs small
    d = tmp_path_factory.mktemp("play")
    p = _pattern(fundamental=3.0, harmonics=((1, 0.3, 0.0), (3, 0.1, 0.5))).save(d / "p.json")
    out = d / "t.csv"
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["-q", "play", str(p), "--duration", repr(duration), "--dt", repr(dt), "--speed", repr(speed),
                     "--amplitude", repr(amplitude), "-o", str(out)])
    assert code in (0, 1), err.getvalue()
    if code == 1:
        assert_one_line_error(code, err.getvalue())
        assert not out.exists()
    else:
        data = np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2)
        assert data.shape[0] >= 1 and np.all(np.isfinite(data))
        assert speed * 9.0 * dt <= 1.0 + 1e-9  # no alias: the highest harmonic turned at most 1 rad per step


@needs_dart
def test_simulation_save_refuses_a_symlink_in_its_folder(tmp_path):
    r = pcpg.simulate(_pattern(), 0.05, scene=None)
    d = tmp_path / "sim"
    d.mkdir()
    real = tmp_path / "real.json"
    real.write_text("precious")
    (d / "metrics.json").symlink_to(real)
    with pytest.raises(OutputFileError, match="symbolic link"):
        r.save(d, gif=False, stills=0, plots=False)
    assert real.read_text() == "precious" and (d / "metrics.json").is_symlink()
    out = r.save(tmp_path / "fresh", gif=True, stills=1, plots=True)
    assert all(Path(v).is_file() for k, v in out.items() if k != "stills")
    assert not [p for p in os.listdir(tmp_path / "fresh") if ".part" in p]


def test_a_batch_stopped_right_after_its_first_pattern_resumes(tmp_path, monkeypatch):
    """The window kill -9 hits only sometimes: the first pattern is written, the manifest not yet
    updated. The folder must still be resumable and the summary complete."""
    import logging

    import distributed

    from pcpg import batch

    d = tmp_path / "in"
    d.mkdir()
    for k, f in enumerate((0.9, 1.3)):
        wave_csv(d / f"w{k}.csv", f_hz=f)
    out = tmp_path / "out"
    settle = batch._settle

    def killed(*args, **kwargs):
        settle(*args, **kwargs)  # the pattern file is written ...
        raise KeyboardInterrupt  # ... and the process dies before the manifest is rewritten

    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0",
                                  scheduler_kwargs={"dashboard": False}, silence_logs=logging.ERROR) as cluster:
        monkeypatch.setattr(batch, "_settle", killed)
        with pytest.raises(KeyboardInterrupt):
            pcpg.learn_batch(d, out, scheduler=cluster.scheduler_address, progress=False, method="fourier")
        monkeypatch.setattr(batch, "_settle", settle)
        assert len(list(out.glob("*.pattern.json"))) == 1
        report = pcpg.learn_batch(d, out, scheduler=cluster.scheduler_address, progress=False, method="fourier")
    assert sorted(i.status for i in report.items) == ["learned", "up to date"]
    assert all(i.fundamental_hz is not None and i.joints == 2 and i.components for i in report.items)


def test_generator_run_refuses_a_run_that_cannot_fit_in_memory():
    gen = pcpg.PatternGenerator(_pattern(), 1e-3)
    with pytest.raises(ValueError, match="GiB"):
        gen.run(10**10)
    assert gen.run(3).position.shape == (3, 1)


def test_an_output_folder_inside_the_input_is_never_read_as_input(recordings, tmp_path):
    out = recordings / "patterns"
    first = pcpg.learn_batch(recordings, out, workers=1, progress=False, method="fourier", pattern="**/*")
    again = pcpg.learn_batch(recordings, out, workers=1, progress=False, method="fourier", pattern="**/*")
    for r in (first, again):
        assert [i.recording for i in r.items] == ["a.csv"] and r.ok
    assert again.computed == 0
    mask = os.umask(0)
    os.umask(mask)
    for name in ("a.pattern.json", "summary.json", "summary.csv", "manifest.json"):  # as `pcpg learn` would
        assert stat.S_IMODE(os.stat(out / name).st_mode) == 0o666 & ~mask, name


@pytest.mark.parametrize("options, says", [
    (dict(band=(1,)), "band must be two"), (dict(band=(2.0, 1.0)), "0 < low < high"),
    (dict(seed=-1), "seed"), (dict(seed=2**70), "seed"), (dict(seed=1.5), "whole number"),
    (dict(dt=1e-12), "dt"), (dict(record_interval=0), "record_interval"),
    (dict(initial_oscillators=2000), "initial_oscillators"), (dict(gains={"eta": -1}), "gain eta"),
    (dict(gains={"epsilon": float("nan")}), "gain epsilon"), (dict(max_rounds=1000), "max_rounds"),
    (dict(method="pool", learn_time=1e9), "learn_time"), (dict(round_periods=float("inf")), "round_periods"),
])
def test_learning_options_are_checked_against_their_bounds(options, says):
    import pcpg

    t = np.arange(0.0, 10.0, 0.02)
    with pytest.raises(pcpg.LearningError, match=says):
        options = dict(options)
        method = options.pop("method", None)
        pcpg.learn(t, np.sin(2 * np.pi * t), method=method, options=options)
