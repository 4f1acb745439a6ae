"""Benchmark pplc.mic against minepy (the reference) on realistic synthetic 1 Hz channels.

Part 1: the same CHANNELS channels × ROWS rows scored against one target by minepy
(``MINE(alpha, c, est="mic_approx")``) and by ``pplc.mic.mic``, one pair at a time on one
core for both (CPU time of this process, which runs single-threaded). Prints per-pair
times, the per-core throughput ratio and the largest absolute difference.

Part 2: pplc.mic time against log length (1, 3, 12, 48 h of logs at 1 Hz by default).
minepy is timed on one channel up to --minepy-max-rows; beyond that its time is
extrapolated from the growth between the two longest timed lengths (and marked so).

Quick run:  python benchmarks/bench_mic.py --channels 2 --rows 5000 --lengths 1000,5000
Full run:   python benchmarks/bench_mic.py            (~10 min of minepy time at 43,200 rows)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from pplc.mic import mic, mic_many  # noqa: E402

CHANNEL_NAMES = [
    "swing_smooth",
    "white_noise",
    "cutter_quantised",
    "pump_flag",
    "gear_mode",
    "target_squared",
    "target_sine_lag",
    "temp_random_walk",
]


def synthetic(n: int, k: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Target y (n) and k channels (n × k), deterministic in (n, seed)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=float)
    ar = np.zeros(n)
    e = rng.normal(0, 0.4, n)
    for i in range(1, n):
        ar[i] = 0.95 * ar[i - 1] + e[i]
    y = 12 + 3 * np.sin(2 * np.pi * t / 900) + ar  # concentration-like target
    cols = []
    for j in range(k):
        kind = j % 8
        if kind == 0:
            c = 10 + 3 * np.sin(2 * np.pi * t / 90 + 0.3 * j) + rng.normal(0, 0.2, n)
        elif kind == 1:
            c = rng.normal(size=n)
        elif kind == 2:
            c = np.round((90 + 4 * y + rng.normal(0, 3, n)) / 5) * 5
        elif kind == 3:
            c = ((t // rng.integers(400, 1200)) % 2).astype(float)
            c[rng.random(n) < 0.01] = 0.0
        elif kind == 4:
            c = (t // 1800 % 3).astype(float)
        elif kind == 5:
            c = (y - 12) ** 2 + rng.normal(0, 0.5, n)
        elif kind == 6:
            c = np.sin(np.roll(y, 15)) + rng.normal(0, 0.1, n)
        else:
            c = np.round(15 + np.cumsum(rng.normal(0, 0.01, n)), 1)
        cols.append(c)
    names = [CHANNEL_NAMES[j % 8] + ("" if j < 8 else f"_{j // 8}") for j in range(k)]
    return y, np.column_stack(cols), names


def timed(fn, *args, **kw):
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn(*args, **kw)
    return out, time.process_time() - c0, time.perf_counter() - w0


def minepy_mic(x, y, alpha, c):
    import minepy

    m = minepy.MINE(alpha=alpha, c=c, est="mic_approx")
    m.compute_score(x, y)
    return m.mic()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--channels", type=int, default=8)
    ap.add_argument("--rows", type=int, default=43200)
    ap.add_argument("--alpha", type=float, default=0.6)
    ap.add_argument("--c", type=float, default=15)
    ap.add_argument(
        "--lengths", default="3600,10800,43200,172800", help="comma-separated row counts ('' to skip)"
    )
    ap.add_argument("--length-channels", type=int, default=2, help="channels timed per length (pplc)")
    ap.add_argument("--minepy-max-rows", type=int, default=43200, help="longest length timed with minepy")
    ap.add_argument("--n-jobs", type=int, default=0, help="also time mic_many with this many threads")
    ap.add_argument("--json", default=None, help="write the figures to this file")
    args = ap.parse_args(argv)
    a, c = args.alpha, args.c
    res: dict = {"alpha": a, "c": c, "rows": args.rows, "channels": args.channels}

    # warm-up (numba compiles or loads its cache)
    yw, Xw, _ = synthetic(300, 2, seed=1)
    mic(Xw[:, 0], yw, a, c)

    # ------------------------------------------------------------ part 1
    y, X, names = synthetic(args.rows, args.channels)
    print(f"Part 1: {args.channels} channels x {args.rows} rows, alpha={a}, c={c}, one core each")
    print(f"{'channel':>18} {'minepy_s':>9} {'pplc_s':>8} {'speedup':>8} {'mic':>10} {'|diff|':>9}")
    t_ref = t_new = 0.0
    w_ref = w_new = 0.0
    maxdiff = 0.0
    per_channel = []
    for j, name in enumerate(names):
        x = np.ascontiguousarray(X[:, j])
        r, cr, wr = timed(minepy_mic, x, y, a, c)
        v, cn, wn = timed(mic, x, y, a, c)
        d = abs(v - r)
        maxdiff = max(maxdiff, d)
        t_ref += cr
        t_new += cn
        w_ref += wr
        w_new += wn
        per_channel.append({"channel": name, "minepy_s": cr, "pplc_s": cn, "mic": v, "minepy_mic": r})
        print(f"{name:>18} {cr:9.2f} {cn:8.2f} {cr / cn:7.1f}x {v:10.6f} {d:9.2e}", flush=True)
    ratio = t_ref / t_new
    print(
        f"total CPU: minepy {t_ref:.1f} s, pplc {t_new:.1f} s -> per-core throughput ratio {ratio:.1f}x "
        f"(wall {w_ref:.1f} s vs {w_new:.1f} s: {w_ref / w_new:.1f}x); largest |difference| {maxdiff:.3g}"
    )
    res.update(
        per_channel=per_channel,
        minepy_cpu_s=t_ref,
        pplc_cpu_s=t_new,
        ratio_per_core=ratio,
        max_abs_diff=maxdiff,
    )

    if args.n_jobs:
        vals, cm, wm = timed(mic_many, X, y, a, c, n_jobs=args.n_jobs)
        same = bool(np.array_equal(vals, [p["mic"] for p in per_channel]))
        print(
            f"mic_many n_jobs={args.n_jobs}: wall {wm:.1f} s for {args.channels} channels "
            f"(serial pplc wall {w_new:.1f} s); identical to serial: {same}"
        )
        res["mic_many"] = {"n_jobs": args.n_jobs, "wall_s": wm, "identical": same}

    # ------------------------------------------------------------ part 2
    lengths = [int(s) for s in args.lengths.split(",") if s.strip()]
    if lengths:
        print(f"\nPart 2: time per pair vs log length ({args.length_channels} channel(s) for pplc)")
        head = ["rows", "hours", "B=n^a", "pplc_s/pair", "growth", "minepy_s/pair", "speedup"]
        print(" ".join(f"{h:>{w}}" for h, w in zip(head, [8, 6, 7, 12, 7, 14, 8])))
        table = []
        prev = None
        ref_times: dict[int, float] = {}
        for n in lengths:
            yl, Xl, _ = synthetic(n, max(args.length_channels, 1))
            ts = [
                timed(mic, np.ascontiguousarray(Xl[:, j]), yl, a, c)[1] for j in range(args.length_channels)
            ]
            tn = float(np.mean(ts))
            growth = "" if prev is None else f"n^{math.log(tn / prev[1]) / math.log(n / prev[0]):.2f}"
            if n <= args.minepy_max_rows:
                if n == args.rows:  # same channel 0 data as part 1
                    tr = per_channel[0]["minepy_s"]
                else:
                    tr = timed(minepy_mic, np.ascontiguousarray(Xl[:, 0]), yl, a, c)[1]
                ref_times[n] = tr
                tr_txt = f"{tr:14.2f}"
            else:
                known = sorted(ref_times)
                if len(known) >= 2:
                    n1, n2 = known[-2], known[-1]
                    e = math.log(ref_times[n2] / ref_times[n1]) / math.log(n2 / n1)
                    tr = ref_times[n2] * (n / n2) ** e
                    tr_txt = f"~{tr:.0f} (extrap.)".rjust(14)
                else:
                    tr, tr_txt = float("nan"), f"{'n/a':>14}"
            B = max(n**a, 4) if a <= 1 else min(a, n)
            print(
                f"{n:8d} {n / 3600:6.1f} {B:7.0f} {tn:12.2f} {growth:>7} {tr_txt} {tr / tn:7.1f}x", flush=True
            )
            table.append(
                {"rows": n, "pplc_s": tn, "minepy_s": tr, "minepy_extrapolated": n > args.minepy_max_rows}
            )
            prev = (n, tn)
        res["vs_length"] = table
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
