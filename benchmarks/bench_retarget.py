"""Retargeting quality: the continuous method against the former per-frame formulas.

For every recording in ../shared/demos (loaded as ``pcpg learn`` loads it, without the rhythm
trimming so that every frame counts) and for generated sweeps through the singular poses, with
both methods of :func:`pcpg.retarget.retarget_arms`:

* the largest frame-to-frame step per joint (deg) and the largest step of any joint;
* the Cartesian error left after retargeting (:func:`pcpg.retarget.arm_errors`): upper-arm
  direction ("elbow") and forearm direction ("hand") error in degrees, RMS and max over frames;
* frames saturated at a limit.

It also times the continuous method on a 10 s, 30 fps recording and on a 100,000-frame one.

    python benchmarks/bench_retarget.py [--demos ../shared/demos] [--out benchmarks/results/bench_retarget.json]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

METHODS = ("per-frame", "continuous")
# the fastest a person's upper arm or forearm turns in these motions (deg/s); a faster step between
# two frames is a tracking glitch (a skeleton that flips for a frame), not motion
PHYSIOLOGICAL_DEG_S = 720.0


@contextlib.contextmanager
def loader_method(method):
    """Make the loaders retarget with ``method`` (the loaders call retarget_arms by name)."""
    import pcpg.loaders as loaders
    from pcpg.retarget import retarget_arms

    saved = loaders.retarget_arms
    captured = []

    def run(*args, **kwargs):
        captured.append(retarget_arms(*args, **kwargs, method=method))
        return captured[-1]

    loaders.retarget_arms = run
    try:
        yield captured
    finally:
        loaders.retarget_arms = saved


def human_steps(res) -> np.ndarray:
    """Per frame step (T-1,): the largest rotation (deg) of the person's upper arm or forearm."""
    out = []
    for upper, fore in res.segments.values():
        for v in (upper, fore):
            out.append(np.degrees(np.arccos(np.clip(np.sum(v[1:] * v[:-1], axis=1), -1.0, 1.0))))
    return np.max(out, axis=0)


def smooth_human_steps(res, rate, bound_deg_s=PHYSIOLOGICAL_DEG_S) -> np.ndarray:
    """Frame steps in which no arm segment of the person turned faster than ``bound_deg_s``."""
    return human_steps(res) <= bound_deg_s / rate


def figures(angles, names, cleaning, smooth=None):
    a = np.degrees(np.asarray(angles))
    d = np.abs(np.diff(a, axis=0))
    steps = d.max(axis=0) if a.shape[0] > 1 else np.zeros(a.shape[1])
    err = cleaning["retarget_error"]
    extra = {}
    if smooth is not None:
        ds = d[smooth] if smooth.any() else np.zeros((1, d.shape[1]))
        extra = {
            "max_step_where_person_smooth_deg": {n: round(float(v), 2) for n, v in zip(names, ds.max(axis=0))},
            "steps_where_person_jumps": int((~smooth).sum()),
        }
    return {
        "max_step_deg": {n: round(float(v), 2) for n, v in zip(names, steps)},
        "max_step_any_deg": round(float(steps.max()), 2),
        **extra,
        "elbow_deg": {k: round(v, 2) for k, v in err["elbow_deg"].items()},
        "hand_deg": {k: round(v, 2) for k, v in err["hand_deg"].items()},
        "hand_position": {k: round(v, 4) for k, v in err["hand_position"].items()},
        "at_limit": {k: round(v, 3) for k, v in cleaning["at_limit"].items() if v > 0},
    }


def recordings(demos: Path) -> dict:
    from pcpg.loaders import load_demonstration

    files = sorted(p for p in demos.glob("*/*") if p.suffix in (".bvh", ".txt"))
    out = {}
    for f in files:
        row = {}
        for m in METHODS:
            with loader_method(m) as res:
                d = load_demonstration(f, trim=False)
            row[m] = figures(d.angles, d.joint_names, d.cleaning, smooth_human_steps(res[0], d.sample_rate))
        row["frames"] = int(d.n_frames)
        row["rate_hz"] = round(float(d.sample_rate), 2)
        out[f"{f.parent.name}/{f.name}"] = row
    return out


def _sweep_points(left, right, noise_m, rng):
    from pcpg.testing.recordings import body_points

    P = body_points(left, right)
    for k in ("LElbow", "LWrist", "LHand", "RElbow", "RWrist", "RHand"):
        P[k] = P[k] + noise_m * rng.standard_normal(P[k].shape)
    return P


def sweeps(seed=0) -> dict:
    """Generated motions through the singular poses, positions with 1 cm of noise, 30 fps."""
    from pcpg.retarget import error_summary, retarget_arms
    from pcpg.testing.recordings import FORE, UPPER

    rng = np.random.default_rng(seed)
    n = 300
    t = np.arange(n) / 30.0
    s = 0.5 - 0.5 * np.cos(2 * np.pi * 0.5 * t)  # 0..1..0 at 0.5 Hz
    rest_l = np.zeros((n, 4)) + [0.3, 0.2, -0.5, -0.6]
    rest_r = np.zeros((n, 4)) + [0.3, -0.2, 0.5, 0.6]
    cases = {}

    def positions(u, f):  # (n,3) directions of the left arm -> points with a fixed right arm
        P = _sweep_points(rest_l, rest_r, 0.0, rng)
        P["LElbow"] = P["LShoulder"] + UPPER * u
        P["LWrist"] = P["LElbow"] + FORE * f
        for k in ("LElbow", "LWrist"):
            P[k] = P[k] + 0.01 * rng.standard_normal(P[k].shape)
        return P

    def direction(az, el):  # azimuth from forward towards left, elevation up
        return np.column_stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])

    # "lift outstretched arms": the upper arm from hanging to overhead through straight sideways,
    # 5 deg in front of and 5 deg behind the shoulder plane; the elbow almost straight (8 deg)
    for tag, az in (("lateral_raise_front", np.radians(85)), ("lateral_raise_behind", np.radians(95))):
        el = np.radians(-85 + 170 * s)
        u = direction(np.full(n, az), el)
        f = direction(np.full(n, az - np.radians(8)), el)
        cases[tag] = positions(u, f)
    # the elbow straightening and bending again (forearm in front of the upper arm)
    el = np.radians(-30.0)
    u = direction(np.full(n, np.radians(30)), np.full(n, el))
    bend = np.radians(60) * (1 - s) + np.radians(1) * s
    f = direction(np.full(n, np.radians(30)) - bend, np.full(n, el))
    cases["elbow_straightens"] = positions(u, f)
    # the upper arm passing straight behind the shoulder (pitch across the +-pi seam)
    u = direction(np.full(n, np.radians(170)), np.radians(-20 + 40 * s))
    f = direction(np.full(n, np.radians(170)), np.radians(-20 + 40 * s) - np.radians(40))
    cases["arm_behind_across_seam"] = positions(u, f)
    out = {}
    for tag, P in cases.items():
        row = {}
        for m in METHODS:
            res = retarget_arms(P, method=m, frame_rate=30.0)
            fig = res.report()
            row[m] = figures(res.angles, res.joint_names, fig)
            del row[m]["at_limit"]
            row[m]["at_limit"] = {k: round(v, 3) for k, v in fig["at_limit"].items() if v > 0 and k[0] == "L"}
            row[m]["max_step_deg"] = {k: v for k, v in row[m]["max_step_deg"].items() if k[0] == "L"}
            le = error_summary({"L": res.errors["L"]})
            row[m]["elbow_deg"] = {k: round(v, 2) for k, v in le["elbow_deg"].items()}
            row[m]["hand_deg"] = {k: round(v, 2) for k, v in le["hand_deg"].items()}
        out[tag] = row
    return out


def timings() -> dict:
    from pcpg.retarget import retarget_arms
    from pcpg.testing.recordings import body_points, random_arm_angles

    rng = np.random.default_rng(1)
    out = {}
    for tag, n in (("10s_at_30fps", 300), ("100k_frames", 100_000)):
        t = np.arange(n) / 30.0
        base_l = random_arm_angles(rng, 1, "L", margin=0.4)[0]
        base_r = random_arm_angles(rng, 1, "R", margin=0.4)[0]
        wave = np.sin(2 * np.pi * 1.2 * t)[:, None] * 0.3
        P = body_points(base_l + wave, base_r - wave)
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            retarget_arms(P, frame_rate=30.0)
            best = min(best, time.perf_counter() - t0)
        out[tag] = {"frames": n, "seconds_best_of_3": round(best, 4)}
    return out


def summary(rec: dict) -> dict:
    """The worst step per joint over all recordings, and the pooled errors, per method."""
    out = {}
    for m in METHODS:
        steps, smooth_steps, elbow_rms, hand_rms, elbow_max, hand_max = {}, {}, [], [], [], []
        for row in rec.values():
            for j, v in row[m]["max_step_deg"].items():
                steps[j] = max(steps.get(j, 0.0), v)
            for j, v in row[m]["max_step_where_person_smooth_deg"].items():
                smooth_steps[j] = max(smooth_steps.get(j, 0.0), v)
            elbow_rms.append(row[m]["elbow_deg"]["rms"])
            hand_rms.append(row[m]["hand_deg"]["rms"])
            elbow_max.append(row[m]["elbow_deg"]["max"])
            hand_max.append(row[m]["hand_deg"]["max"])
        out[m] = {
            "max_step_deg": steps,
            "max_step_where_person_smooth_deg": smooth_steps,
            "elbow_rms_deg_median_over_recordings": round(float(np.median(elbow_rms)), 2),
            "elbow_rms_deg_worst_recording": round(float(np.max(elbow_rms)), 2),
            "elbow_max_deg": round(float(np.max(elbow_max)), 2),
            "hand_rms_deg_median_over_recordings": round(float(np.median(hand_rms)), 2),
            "hand_rms_deg_worst_recording": round(float(np.max(hand_rms)), 2),
            "hand_max_deg": round(float(np.max(hand_max)), 2),
        }
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--demos", type=Path, default=ROOT.parent / "shared" / "demos")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "bench_retarget.json")
    args = ap.parse_args(argv)
    result = {"machine": platform.platform(), "python": platform.python_version()}
    if args.demos.is_dir():
        rec = recordings(args.demos)
        result["summary"] = summary(rec)
        result["recordings"] = rec
    else:
        print(f"{args.demos} is absent: recordings skipped", file=sys.stderr)
    result["sweeps"] = sweeps()
    result["timing"] = timings()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps({k: result[k] for k in ("summary", "timing") if k in result}, indent=1))
    for tag, row in result["sweeps"].items():
        print(tag, {m: (row[m]["max_step_any_deg"], row[m]["elbow_deg"], row[m]["hand_deg"]) for m in METHODS})
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
