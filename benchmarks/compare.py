"""Compare the learning methods of pcpg.learn on generated signals and on real recordings.

Methods: ``rsl`` (repeated suggestion learning, the default), ``pool`` (one fixed pool of Hopf
oscillators spread over the band), ``afs`` (adaptive Fourier series, Petric et al. 2011) and
``fourier`` (offline least-squares fit with an estimated period). Every method gets the same
signal and its default options; nothing is tuned per signal.

Signal classes (generated, ground truth known):
  harmonics  three harmonics of a fundamental between 0.4 and 3 Hz
  missing    no energy at the fundamental (2w + 3w, 3w + 4w + 5w)
  noise      three harmonics with white noise at 20, 10, 5 and 0 dB SNR
  dropouts   NaN gaps (interpolated linearly before learning) or short cut-outs (samples removed)
  drift      tempo drifting +-4 % (sinusoidally) or +5 % (linearly) over the recording
Recordings: every file in ../shared/demos that pcpg.load_demonstration reads (skipped when absent).

Measures per method and signal (docs/design.md, "Measuring how well a pattern was learned"):
  fundamental error  |w / w_true - 1| (drift: w_true is the mean frequency)
  waveform error     one cycle of the pattern against one period of the clean reference, best
                     circular shift, RMS / std (pcpg.testing.signal_error); for recordings
                     pcpg.metrics.waveform_error (one cycle against the recording folded at the
                     pattern's period)
  convergence        simulated seconds (and periods) until the learned frequency stays within 1 %
                     (of the truth; of the final value for recordings). Oscillator methods only:
                     from the history for pool and afs; rsl at round granularity (the end of the
                     first round from which every round's fundamental is within 1 %)
  wall time, oscillators and components used

Writes benchmarks/results/compare/compare.md (+ PNGs), benchmarks/results/compare.json and the
README's headline table benchmarks/results/compare_headline.md.

Usage:  python benchmarks/compare.py [--quick] [--demos DIR] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
import pcpg  # noqa: E402
from pcpg.metrics import waveform_error  # noqa: E402
from pcpg.testing import harmonic_signal  # noqa: E402
from pcpg.testing import signal_error  # noqa: E402

#: label -> (method, options). "afs K=20" shows the AFS's sensitivity to its coupling gain.
VARIANTS = {"rsl": ("rsl", {}), "pool": ("pool", {"oscillators": 6, "learn_time": 200.0}), "afs": ("afs", {}),
            "afs K=20": ("afs", {"coupling": 20.0, "learning_rate": 2.0}), "fourier": ("fourier", {})}
METHODS = tuple(VARIANTS)
TOL_FUNDAMENTAL = 0.005  # "found" within 0.5 %
TOL_CONVERGED = 0.01


# ---------------------------------------------------------------------------------------------
# generated signals
# ---------------------------------------------------------------------------------------------
def _cases(quick: bool):
    rng = np.random.default_rng(2026)
    cases = []

    def add(cls, name, w, shape, t, x, note=""):
        cases.append(dict(cls=cls, name=name, w=w, shape=shape, t=t, x=x, note=note))

    def three(f_hz, seed):
        r = np.random.default_rng(seed)
        return harmonic_signal(2 * np.pi * f_hz, (1, 2, 3), r.uniform(0.3, 1.0, 3), r.uniform(0, 2 * np.pi, 3),
                               r.uniform(-0.5, 0.5))

    rate = 30.0
    freqs = (0.6, 1.3, 2.6) if not quick else (1.3,)
    for f in freqs:
        w = 2 * np.pi * f
        sig = three(f, int(100 * f))
        t = np.arange(0.0, max(20.0, 12 / f), 1 / rate)
        add("harmonics", f"3 harmonics {f} Hz", w, sig, t, sig(t))
    for f, ks in ((1.2, (2, 3)), (0.8, (3, 4, 5))) if not quick else ((1.2, (2, 3)),):
        w = 2 * np.pi * f
        sig = harmonic_signal(w, ks, rng.uniform(0.5, 1.0, len(ks)), rng.uniform(0, 2 * np.pi, len(ks)))
        r = max(rate, 8 * max(ks) * f)
        t = np.arange(0.0, 20.0, 1 / r)
        add("missing", f"{'+'.join(f'{k}w' for k in ks)} at {f} Hz", w, sig, t, sig(t))
    sig = three(1.1, 7)
    w = 2 * np.pi * 1.1
    t = np.arange(0.0, 20.0, 1 / rate)
    clean = sig(t)
    for snr in ((20, 10, 5, 0) if not quick else (10,)):
        noise = np.sqrt(np.var(clean) / 10 ** (snr / 10)) * rng.normal(size=t.size)
        add("noise", f"{snr} dB SNR", w, sig, t, clean + noise)
    # dropouts: NaN gaps filled by linear interpolation; or the samples cut out (irregular time)
    for kind in (("gaps", "cut-outs") if not quick else ("gaps",)):
        x = clean.copy()
        keep = np.ones(t.size, bool)
        for start in rng.choice(t.size - 20, size=8, replace=False):
            keep[start:start + int(rng.integers(3, 12))] = False
        if kind == "gaps":
            x[~keep] = np.nan
            good = np.isfinite(x)
            x = np.interp(t, t[good], x[good])
            add("dropouts", f"NaN gaps ({100 * (~keep).mean():.0f} %), interpolated", w, sig, t, x)
        else:
            add("dropouts", f"cut-outs ({100 * (~keep).mean():.0f} % of samples)", w, sig, t[keep], clean[keep])
    # tempo drift: phase = integral of a drifting frequency; the reference shape is sig at the mean
    base = three(1.0, 11)
    for kind in (("sine", "linear") if not quick else ("sine",)):
        t = np.arange(0.0, 30.0, 1 / rate)
        f = 1.0 * (1 + (0.04 * np.sin(2 * np.pi * t / t[-1]) if kind == "sine" else 0.05 * t / t[-1]))
        phase = 2 * np.pi * np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))])
        w_mean = phase[-1] / t[-1]
        # the waveform as a function of time at the mean tempo (base has its fundamental at 1 Hz)
        shape = (lambda wm: (lambda tt: base(np.asarray(tt) * wm / (2 * np.pi))))(w_mean)
        x = base(phase / (2 * np.pi * 1.0))
        add("drift", f"{'+-4 % sinusoidal' if kind == 'sine' else '+5 % linear'} drift", w_mean, shape, t, x)
    return cases


# ---------------------------------------------------------------------------------------------
# measures
# ---------------------------------------------------------------------------------------------
def _count_oscillators(result):
    m = result.options["method"]
    p = result.pattern
    comps = int(sum(len(p.components(c)) for c in range(p.n_channels)))
    if m == "rsl":
        best = [r for r in result.rounds if r.get("best")] or result.rounds[-1:]
        osc = int(sum(len(f) for f in best[0]["frequencies"]))
    elif m == "pool":
        osc = int(result.options["oscillators"]) * p.n_channels
    elif m == "afs":
        osc = 1
    else:
        osc = 0
    return osc, comps


def _convergence(result, w_target):
    """(simulated s, None) until the frequency stays within 1 % of w_target; None when never."""
    m = result.options["method"]
    if m == "fourier":
        return None
    if m == "rsl":
        rounds = result.rounds
        end = np.cumsum([r["simulated_time"] for r in rounds])
        ok = [r["fundamental"] > 0 and abs(r["fundamental"] / w_target - 1) < TOL_CONVERGED for r in rounds]
        for i in range(len(rounds)):
            if all(ok[i:]):
                return float(end[i])
        return None
    h = result.history
    if h.time.size == 0:
        return None
    col = 0
    if m == "pool":
        ref = list(result.pattern.channel_names).index(result.options["reference_channel"])
        col = ref * int(result.options["oscillators"])
    f = h.frequency[:, col]
    bad = np.flatnonzero(~(np.abs(f / w_target - 1) < TOL_CONVERGED))
    if bad.size == 0:
        return float(h.time[0])
    if bad[-1] + 1 >= f.size:
        return None
    return float(h.time[bad[-1] + 1])


def _playback_error(pattern, t, x):
    """The project's waveform error of the pattern against the recording (pcpg.metrics); None
    when the pattern's period is longer than the recording."""
    try:
        return waveform_error(pattern, t, x)
    except pcpg.PcpgError:
        return None


def _run(label, *data):
    """Learn ``data`` (a recording's Demonstration, as pcpg learn does, so that the checks that
    need the recording's points apply; or the samples of a generated signal) with one of VARIANTS."""
    method, options = VARIANTS[label]
    try:
        r = pcpg.learn(*data, method=method, options=options)
        return r, None
    except pcpg.PcpgError as exc:
        return None, str(exc).splitlines()[0][:160]


def run_generated(quick):
    rows = []
    for case in _cases(quick):
        for m in METHODS:
            r, err = _run(m, case["t"], case["x"])
            row = dict(cls=case["cls"], signal=case["name"], method=m, f_true_hz=case["w"] / (2 * np.pi))
            if r is None:
                row.update(failed=err)
            else:
                osc, comps = _count_oscillators(r)
                conv = _convergence(r, case["w"])
                row.update(failed=None, f_hz=r.pattern.frequency_hz,
                           fundamental_error=abs(r.pattern.fundamental / case["w"] - 1),
                           waveform_error=float(signal_error(r.pattern, 0, case["shape"], case["w"])),
                           convergence_s=conv,
                           convergence_periods=None if conv is None else conv * case["w"] / (2 * np.pi),
                           wall_time=r.wall_time, oscillators=osc, components=comps,
                           history=_trace(r, case["w"]))
            rows.append(row)
            print(f"  {case['cls']:9s} {case['name']:34s} {m:7s} "
                  + (f"failed: {row['failed'][:60]}" if row["failed"] else
                     f"df {100 * row['fundamental_error']:7.3f} %  wave {row['waveform_error']:.4f}  "
                     f"{row['wall_time']:.2f} s"), flush=True)
    return rows


def _trace(result, w):
    """Decimated frequency trace (s, f / f_true) for the convergence plot."""
    m = result.options["method"]
    h = result.history
    if m == "fourier" or h.time.size == 0:
        return None
    if m == "rsl":
        # every oscillator of the reference channel's pool, NaN where absent
        f = h.frequency / w
    else:
        col = 0 if m == "afs" else list(result.pattern.channel_names).index(result.options["reference_channel"]) * \
            int(result.options["oscillators"])
        f = h.frequency[:, [col]] / w
    step = max(1, h.time.size // 400)
    return {"time": h.time[::step].tolist(), "ratio": np.where(np.isfinite(f[::step]), f[::step], np.nan).tolist()}


def run_recordings(demos: Path, quick):
    rows = []
    if not demos.is_dir():
        print(f"  {demos}: absent, recordings skipped")
        return rows, False
    files = sorted(p for p in demos.rglob("*") if p.is_file() and p.suffix.lower() in (".bvh", ".txt"))
    if quick:
        files = files[:: max(1, len(files) // 3)][:3]
    for path in files:
        try:
            demo = pcpg.load_demonstration(path)
        except pcpg.PcpgError as exc:
            rows.append(dict(recording=path.name, method=None, failed=f"load: {str(exc)[:120]}"))
            continue
        t, x, names = demo.time, demo.angles, list(demo.joint_names)
        for m in METHODS:
            r, err = _run(m, demo)
            row = dict(recording=path.name, folder=path.parent.name, method=m, duration_s=demo.duration,
                       joints=len(names))
            if r is None:
                row.update(failed=err)
            else:
                osc, comps = _count_oscillators(r)
                conv = _convergence(r, r.pattern.fundamental)
                row.update(failed=None, f_hz=r.pattern.frequency_hz, playback_error=_playback_error(r.pattern, t, x),
                           convergence_s=conv, wall_time=r.wall_time, oscillators=osc, components=comps)
            rows.append(row)
            print(f"  {path.name:44s} {m:7s} " + (f"failed: {row['failed'][:60]}" if row["failed"] else
                  f"{row['f_hz']:.3f} Hz  playback {_f(row['playback_error'], '{:.3f}')}  {row['wall_time']:.2f} s"),
                  flush=True)
    return rows, True


# ---------------------------------------------------------------------------------------------
# report
# ---------------------------------------------------------------------------------------------
def _median(values):
    v = [x for x in values if x is not None and np.isfinite(x)]
    return float(np.median(v)) if v else None


def headline(gen, rec):
    out = {}
    learned_by = {}
    for r in rec:
        if r.get("method") and not r["failed"] and r.get("playback_error") is not None:
            learned_by.setdefault(r["recording"], set()).add(r["method"])
    common = {n for n, ms in learned_by.items() if ms >= set(METHODS)}
    for m in METHODS:
        g = [r for r in gen if r["method"] == m]
        ok = [r for r in g if not r["failed"]]
        found = [r for r in ok if r["fundamental_error"] < TOL_FUNDAMENTAL]
        rr = [r for r in rec if r.get("method") == m]
        rok = [r for r in rr if not r["failed"]]
        out[m] = dict(
            signals=len(g), found=len(found),
            median_fundamental_error=_median([r["fundamental_error"] for r in ok]),
            median_waveform_error=_median([r["waveform_error"] for r in ok]),
            waveform_ok=sum(1 for r in ok if r["waveform_error"] < 0.1),
            median_convergence_s=_median([r["convergence_s"] for r in ok]),
            never_converged=sum(1 for r in ok if r["convergence_s"] is None) if m != "fourier" else None,
            median_wall_time=_median([r["wall_time"] for r in ok]),
            median_oscillators=_median([r["oscillators"] for r in ok]),
            median_components=_median([r["components"] for r in ok]),
            recordings=len(rr), recordings_learned=len(rok),
            median_playback_error=_median([r["playback_error"] for r in rok]),
            common_recordings=len(common),
            median_playback_error_common=_median([r["playback_error"] for r in rok if r["recording"] in common]),
        )
    return out


def _f(v, spec, none="–"):
    return none if v is None else spec.format(v)


def headline_markdown(h, have_recordings):
    lines = ["| method | fundamental within 0.5 % | median fundamental error | waveform error < 0.1 | "
             "median waveform error | median convergence | median wall time | oscillators (components) |"
             + (" recordings learned | median playback error (all learned / the ones every method learned) |"
                if have_recordings else ""),
             "|---|---|---|---|---|---|---|---|" + ("---|---|" if have_recordings else "")]
    for m in METHODS:
        x = h[m]
        conv = "offline" if m == "fourier" else (
            _f(x["median_convergence_s"], "{:.0f} s") + (f" ({x['never_converged']} never)" if x["never_converged"] else ""))
        line = (f"| `{m}` | {x['found']}/{x['signals']} | {_f(x['median_fundamental_error'], '{:.3%}')} | "
                f"{x['waveform_ok']}/{x['signals']} | {_f(x['median_waveform_error'], '{:.3f}')} | {conv} | "
                f"{_f(x['median_wall_time'], '{:.2f} s')} | {_f(x['median_oscillators'], '{:.0f}')} "
                f"({_f(x['median_components'], '{:.0f}')}) |")
        if have_recordings:
            line += (f" {x['recordings_learned']}/{x['recordings']} | "
                     f"{_f(x['median_playback_error'], '{:.3f}')} / {_f(x['median_playback_error_common'], '{:.3f}')} "
                     f"({x['common_recordings']}) |")
        lines.append(line)
    return "\n".join(lines) + "\n"


def plots(gen, rec, out: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {"rsl": "C0", "pool": "C1", "afs": "C2", "afs K=20": "C4", "fourier": "C3"}
    files = {}
    classes = list(dict.fromkeys(r["cls"] for r in gen))
    for key, label, fname in (("fundamental_error", "fundamental error |w/w_true - 1|", "fundamental_error.png"),
                              ("waveform_error", "waveform error (RMS / std, one cycle)", "waveform_error.png")):
        fig, ax = plt.subplots(figsize=(9, 4))
        for k, m in enumerate(METHODS):
            xs, ys = [], []
            for i, c in enumerate(classes):
                vals = [r.get(key) for r in gen if r["cls"] == c and r["method"] == m and not r["failed"]]
                xs += [i + (k - 2) * 0.15] * len(vals)
                ys += [max(v, 1e-9) for v in vals]
            ax.scatter(xs, ys, color=colors[m], label=m, s=22, alpha=0.8)
        ax.set_yscale("log")
        ax.set_xticks(range(len(classes)), classes)
        ax.axhline(TOL_FUNDAMENTAL if key == "fundamental_error" else 0.1, color="grey", lw=0.8, ls="--")
        ax.set_ylabel(label)
        ax.legend(ncol=4, fontsize=8)
        ax.grid(alpha=0.3, which="both")
        fig.tight_layout()
        fig.savefig(out / fname, dpi=110)
        plt.close(fig)
        files[key] = fname
    # convergence traces on one harmonics signal and one missing-fundamental signal
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    for ax, cls in zip(axes, ("harmonics", "missing")):
        sig = next((r["signal"] for r in gen if r["cls"] == cls), None)
        for r in gen:
            if r["cls"] != cls or r["signal"] != sig or r["failed"] or not r.get("history"):
                continue
            h = r["history"]
            ratio = np.array(h["ratio"], dtype=float)
            ax.plot(h["time"], ratio, color=colors[r["method"]], lw=0.8, alpha=0.7)
            ax.plot([], [], color=colors[r["method"]], label=r["method"])
        for r in gen:
            if r["cls"] == cls and r["signal"] == sig and r["method"] == "fourier" and not r["failed"]:
                ax.axhline(r["f_hz"] / r["f_true_hz"], color=colors["fourier"], ls=":", label="fourier (offline)")
        ax.axhline(1.0, color="k", lw=0.6)
        ax.set_ylim(0, 4)
        ax.set_title(sig, fontsize=9)
        ax.set_xlabel("simulated time (s)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("oscillator frequency / true fundamental")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "convergence.png", dpi=110)
    plt.close(fig)
    files["convergence"] = "convergence.png"
    if rec:
        names = list(dict.fromkeys(r["recording"] for r in rec if r.get("method")))
        fig, ax = plt.subplots(figsize=(10, 4))
        for k, m in enumerate(METHODS):
            ys = []
            for n in names:
                v = next((r for r in rec if r["recording"] == n and r.get("method") == m), None)
                ys.append(np.nan if v is None or v["failed"] or v["playback_error"] is None else v["playback_error"])
            ax.bar(np.arange(len(names)) + (k - 2) * 0.16, ys, 0.16, color=colors[m], label=m)
        ax.set_xticks(range(len(names)), [n.replace("_skeleton3D.txt", "").replace("dataset-", "").replace(".bvh", "")
                                          for n in names], rotation=70, fontsize=7)
        ax.set_ylabel("playback error over the last 3 periods")
        ax.legend(ncol=4, fontsize=8)
        ax.grid(alpha=0.3, axis="y")
        fig.tight_layout()
        fig.savefig(out / "recordings.png", dpi=110)
        plt.close(fig)
        files["recordings"] = "recordings.png"
    return files


def markdown(gen, rec, have_rec, head_md, files, meta):
    lo, hi = pcpg.options.DEFAULT_BAND_HZ
    band_text = f"{lo:g}–{hi:g} Hz"
    L = ["# Comparison of the learning methods", "",
         f"Generated by `benchmarks/compare.py{' --quick' if meta['quick'] else ''}` on {meta['date']} "
         f"({meta['machine']}); {meta['wall_time']:.0f} s in all.", "",
         "Every method runs with its defaults on the same signals (rsl: repeated suggestion learning; pool: one "
         f"fixed pool of 6 Hopf oscillators per channel spread over {band_text}, 200 s; afs: adaptive Fourier series, "
         "M = 10, K = 5, eta = 1, started at 1 Hz, 200 s, state averaged over the last 40 s; afs K=20: the same with "
         "K = 20, eta = 2; fourier: offline least squares, period from the "
         "autocorrelation). A fundamental counts as found within 0.5 %; waveform error is the measure of docs/design.md "
         "(one cycle, best shift, RMS / std). Convergence: simulated time until the frequency stays within 1 % "
         "(rsl: at the end of a round).", "", "## Headline", "", head_md, "",
         f"![fundamental error]({files['fundamental_error']})", "", f"![waveform error]({files['waveform_error']})",
         "", f"![convergence]({files['convergence']})", "", "## Generated signals", "",
         "| class | signal | method | f true (Hz) | f learned (Hz) | fundamental error | waveform error | "
         "convergence | wall time | oscillators (components) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in gen:
        if r["failed"]:
            L.append(f"| {r['cls']} | {r['signal']} | {r['method']} | {r['f_true_hz']:.3f} | failed: {r['failed']} "
                     "| | | | | |")
            continue
        conv = "offline" if r["method"] == "fourier" else (
            "never" if r["convergence_s"] is None else f"{r['convergence_s']:.0f} s ({r['convergence_periods']:.0f} periods)")
        L.append(f"| {r['cls']} | {r['signal']} | {r['method']} | {r['f_true_hz']:.3f} | {r['f_hz']:.4f} | "
                 f"{r['fundamental_error']:.3%} | {r['waveform_error']:.4f} | {conv} | {r['wall_time']:.2f} s | "
                 f"{r['oscillators']} ({r['components']}) |")
    L += ["", "## Recordings", ""]
    if not have_rec:
        L.append("The recordings in ../shared/demos were absent: skipped.")
    else:
        L += ["No ground truth: the learned fundamental is shown; the playback error compares the pattern "
              "(best phase) with the recording's last three periods, RMS over all joints / their standard "
              "deviation. Convergence is relative to the method's own final frequency.", "",
              f"![recordings]({files.get('recordings', '')})", "",
              "| recording | s | joints | method | f (Hz) | playback error | convergence | wall time | "
              "oscillators (components) |", "|---|---|---|---|---|---|---|---|---|"]
        for r in rec:
            if not r.get("method"):
                L.append(f"| {r['recording']} | | | | {r['failed']} | | | | |")
                continue
            if r["failed"]:
                L.append(f"| {r['recording']} | {r['duration_s']:.1f} | {r['joints']} | {r['method']} | failed: "
                         f"{r['failed']} | | | | |")
                continue
            conv = "offline" if r["method"] == "fourier" else (
                "never" if r["convergence_s"] is None else f"{r['convergence_s']:.0f} s")
            L.append(f"| {r['recording']} | {r['duration_s']:.1f} | {r['joints']} | {r['method']} | {r['f_hz']:.3f} | "
                     f"{_f(r['playback_error'], '{:.3f}')} | {conv} | {r['wall_time']:.2f} s | {r['oscillators']} "
                     f"({r['components']}) |")
    return "\n".join(L) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="a smoke run: one signal per class, 3 recordings")
    ap.add_argument("--demos", default=str(ROOT.parent / "shared" / "demos"), help="folder of recordings")
    ap.add_argument("--out", default=str(HERE / "results"), help="results folder")
    args = ap.parse_args(argv)
    started = time.perf_counter()
    out = Path(args.out)
    figs = out / "compare"
    figs.mkdir(parents=True, exist_ok=True)
    print("generated signals:")
    gen = run_generated(args.quick)
    print("recordings:")
    rec, have_rec = run_recordings(Path(args.demos), args.quick)
    head = headline(gen, rec)
    head_md = headline_markdown(head, have_rec)
    files = plots(gen, rec, figs)
    meta = dict(quick=args.quick, date=time.strftime("%Y-%m-%d"), wall_time=time.perf_counter() - started,
                machine=f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
                        f"pcpg {pcpg.__version__}")
    (figs / "compare.md").write_text(markdown(gen, rec, have_rec, head_md, files, meta))
    note = ("Generated signals (harmonics, missing fundamentals, 0–20 dB noise, dropouts, tempo drift)"
            + (" and the recordings in ../shared/demos" if have_rec else "") + "; every method with its defaults. "
            "Details: benchmarks/results/compare/compare.md.\n\n")
    (out / "compare_headline.md").write_text(note + head_md)
    for r in gen:
        r.pop("history", None)
    (out / "compare.json").write_text(json.dumps({"meta": meta, "headline": head, "generated": gen,
                                                  "recordings": rec, "recordings_found": have_rec}, indent=1))
    print(head_md)
    print(f"wrote {figs / 'compare.md'}, {out / 'compare.json'}, {out / 'compare_headline.md'} "
          f"({meta['wall_time']:.0f} s)")


if __name__ == "__main__":
    main()
