"""pcpg learn-batch: a folder of good, bad and duplicate recordings on a local Dask cluster."""

from __future__ import annotations

import argparse
import csv
import json
import logging
import shutil

import numpy as np
import pytest

import pcpg
from pcpg.batch import BatchReport, learn_batch
from pcpg.cli import add_batch_parser, run_batch
from pcpg.demonstration import Demonstration

distributed = pytest.importorskip("distributed")

F_WAVE = 1.1


def _wave(path, f_hz=F_WAVE, seconds=12.0):
    t = np.arange(0.0, seconds, 1 / 30)
    a = np.stack([0.3 * np.sin(2 * np.pi * f_hz * t) - 1.0, 0.2 * np.sin(2 * np.pi * f_hz * t + 1.0) + 0.3], axis=1)
    Demonstration(t, a, ("RShoulderPitch", "RShoulderRoll")).save_csv(path)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("recordings")
    (d / "takes").mkdir()
    meta = pcpg.write_default_recording(d / "drumming.kinect.txt", seed=0)
    shutil.copy(d / "drumming.kinect.txt", d / "takes" / "drumming_again.txt")  # duplicate content
    _wave(d / "wave.csv")
    _wave(d / "takes" / "slow_wave.csv", f_hz=0.6, seconds=15.0)
    # bad ones: constant (no rhythm), too few frames, a broken Kinect table, not a recording at all
    t = np.arange(0.0, 10.0, 1 / 30)
    Demonstration(t, np.stack([np.full_like(t, -1.0), np.full_like(t, 0.3)], axis=1),
                  ("RShoulderPitch", "RShoulderRoll")).save_csv(d / "still.csv")
    (d / "two_frames.csv").write_text("time,RShoulderPitch\n0.0,0.1\n0.033,0.2\n")
    lines = (d / "drumming.kinect.txt").read_text().splitlines()
    lines[40] = lines[40].replace(" ", " x", 3)
    (d / "broken.kinect.txt").write_text("\n".join(lines[:60]) + "\n")
    (d / "README.md").write_text("not a recording\n")
    return d, meta


@pytest.fixture(scope="module")
def first_run(folder, tmp_path_factory):
    d, _ = folder
    out = tmp_path_factory.mktemp("patterns")
    report = learn_batch(d, out, workers=2, progress=False, **SAME_AS_CLI)
    return d, out, report


# the options `pcpg learn-batch` passes by default, so that the CLI run below finds the patterns up to date
SAME_AS_CLI = dict(load_options={"arms": "both", "mirror": False}, method="rsl")
GOOD = {"drumming.kinect.txt", "wave.csv", "takes/slow_wave.csv"}
BAD = {"still.csv": "no periodic component", "two_frames.csv": "", "broken.kinect.txt": ""}


def test_every_good_recording_is_learned(first_run, folder):
    d, out, report = first_run
    _, meta = folder
    assert isinstance(report, BatchReport) and report.workers == 2 and report.scheduler == "local"
    by = {i.recording: i for i in report.items}
    assert set(by) == GOOD | set(BAD) | {"takes/drumming_again.txt"}
    assert report.ignored == ["README.md"]
    for name in GOOD:
        assert by[name].status == "learned", by[name]
        p = pcpg.Pattern.load(out / by[name].pattern)
        assert p.provenance["source"]["sha256"] == by[name].sha256
        assert p.provenance["source"]["recording"] == name
    assert by["wave.csv"].fundamental_hz == pytest.approx(F_WAVE, rel=5e-3)
    assert by["takes/slow_wave.csv"].fundamental_hz == pytest.approx(0.6, rel=5e-3)
    assert by["drumming.kinect.txt"].fundamental_hz == pytest.approx(meta["frequency_hz"], rel=0.02)
    assert (out / "takes" / "slow_wave.pattern.json").is_file()


def test_every_bad_recording_is_reported_with_its_reason(first_run):
    d, out, report = first_run
    failed = {i.recording: i for i in report.failed}
    assert set(failed) == set(BAD)
    for name, words in BAD.items():
        assert failed[name].reason and words in failed[name].reason
        assert failed[name].retry is False  # the data is at fault: not retried
    assert "line" in failed["broken.kinect.txt"].reason
    assert not report.ok


def test_duplicates_are_learned_once(first_run):
    d, out, report = first_run
    by = {i.recording: i for i in report.items}
    dup = by["takes/drumming_again.txt"]
    assert dup.status == "duplicate" and dup.duplicate_of == "drumming.kinect.txt"
    assert dup.pattern == by["drumming.kinect.txt"].pattern
    assert report.computed == len(GOOD) + len(BAD)
    assert not (out / "takes" / "drumming_again.pattern.json").exists()


def test_summary_files(first_run):
    d, out, report = first_run
    summary = json.loads((out / "summary.json").read_text())
    assert summary["totals"] == report.totals()
    assert summary["totals"]["failed"] == len(BAD) and summary["totals"]["learned"] == len(GOOD)
    with (out / "summary.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["recording"]: r["status"] for r in rows}["still.csv"] == "failed"
    assert "still.csv" in report.table() and "3 learned" in report.table()
    # the cycle fidelity pcpg learn prints, against the recording as the batch loaded it
    from pcpg.fidelity import judge

    by = {i.recording: i for i in report.items}
    for name in GOOD:
        it = by[name]
        fid = judge(pcpg.Pattern.load(out / it.pattern), pcpg.load_demonstration(d / name))
        assert it.fidelity_error == pytest.approx(fid.error) and it.faithful == fid.faithful
        assert {r["recording"]: r for r in rows}[name]["fidelity_error"] == str(it.fidelity_error)
    assert by["takes/drumming_again.txt"].fidelity_error == by["drumming.kinect.txt"].fidelity_error
    assert "fidelity" in report.table().splitlines()[0]


def test_a_second_run_does_no_work(first_run):
    d, out, report = first_run
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*.pattern.json")}
    again = learn_batch(d, out, workers=2, progress=False, **SAME_AS_CLI)
    assert again.computed == 0 and again.workers == 0  # not even a cluster was started
    assert again.learned == 0 and again.up_to_date == len(GOOD) and len(again.failed) == len(BAD)
    first = {i.recording: i for i in report.items}
    for i in again.items:  # the figures of a reused pattern come from the manifest, the fidelity too
        if i.status == "up to date":
            assert (i.fidelity_error, i.fidelity_ratio, i.faithful) == (
                first[i.recording].fidelity_error, first[i.recording].fidelity_ratio, first[i.recording].faithful)
            assert i.fidelity_error is not None
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*.pattern.json")} == before
    # a glob picks recordings
    some = learn_batch(d, out, workers=2, progress=False, pattern="takes/*.csv", **SAME_AS_CLI)
    assert [i.recording for i in some.items] == ["takes/slow_wave.csv"] and some.computed == 0


def test_cli_on_an_existing_scheduler_relearns_only_what_changed(first_run, tmp_path):
    d, out, _ = first_run
    work = tmp_path / "in"
    shutil.copytree(d, work)
    target = tmp_path / "out"
    shutil.copytree(out, target)
    _wave(work / "wave.csv", f_hz=1.4)  # new content
    parser = argparse.ArgumentParser(prog="pcpg")
    sub = parser.add_subparsers(dest="command")
    add_batch_parser(sub)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0",
                                  scheduler_kwargs={"dashboard": False}, silence_logs=logging.ERROR) as cluster:
        args = parser.parse_args(["learn-batch", str(work), "-o", str(target), "--scheduler",
                                  cluster.scheduler_address, "--method", "rsl"])
        args.verbosity = -1
        code = args.func(args)
    assert code == 1  # bad recordings remain
    summary = json.loads((target / "summary.json").read_text())
    by = {i["recording"]: i for i in summary["items"]}
    assert by["wave.csv"]["status"] == "learned"
    assert by["wave.csv"]["fundamental_hz"] == pytest.approx(1.4, rel=5e-3)
    assert summary["totals"]["computed"] == 1  # only the changed recording was learned again
    assert {n for n, i in by.items() if i["status"] == "up to date"} == GOOD - {"wave.csv"}
    assert summary["scheduler"] == cluster.scheduler_address


def test_cli_usage_errors(tmp_path, capsys):
    parser = argparse.ArgumentParser(prog="pcpg")
    sub = parser.add_subparsers(dest="command")
    add_batch_parser(sub)
    args = parser.parse_args(["learn-batch", str(tmp_path / "missing"), "-o", str(tmp_path / "o")])
    assert run_batch(args) == 1
    assert "no such directory" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        parser.parse_args(["learn-batch", str(tmp_path), "-o", "x", "--workers", "0"])
    args = parser.parse_args(["learn-batch", str(tmp_path), "-o", str(tmp_path / "o"), "--method", "fourier",
                              "--integrator", "auto"])
    assert run_batch(args) == 2
    assert "--integrator applies to --method rsl or --method pool or --method afs, not to --method fourier" \
        in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    with pytest.raises(pcpg.LearningError, match="max_rounds is an option of method 'rsl', not of 'fourier'"):
        learn_batch(tmp_path, tmp_path / "o", progress=False, method="fourier", options={"max_rounds": 2})
    assert not (tmp_path / "o").exists()
