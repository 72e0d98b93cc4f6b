#!/usr/bin/env python3
"""Temporal against independent seeding on a time series: lines that change between
consecutive frame times, and the image difference (RMSE) between consecutive frames.

Usage: bench_temporal.py BINARY [SPEC] [--threads N] [--csv FILE]
Renders SPEC (default docs/examples/tornado_time_series.json, the moving tornado) twice, with
lines.temporal "coherent" and "independent", in a fresh temporary folder (no cache shared),
then reads report.json's time.frames (lines kept, added, dropped per time) and runs
`BINARY compare --json` on every pair of consecutive frames. Prints a table that names the
machine and the inputs (docs/performance.md, "Time series").
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_SPEC = os.path.join(HERE, "..", "..", "docs", "examples", "tornado_time_series.json")


def run(argv):
    p = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode not in (0, 1):  # compare exits 1 for images that differ
        sys.exit(f"{' '.join(argv)}: exit {p.returncode}: {p.stderr[:2000]}")
    return p.stdout


def one(binary, spec, mode, threads, work):
    with open(spec) as f:
        j = json.load(f)
    j["lines"]["temporal"] = mode
    path = os.path.join(work, mode + ".json")
    with open(path, "w") as f:
        json.dump(j, f)
    out = os.path.join(work, mode)
    t0 = time.monotonic()
    run([binary, "render", path, "--out", out, "--quiet", "--no-cache", "--threads", str(threads)])
    seconds = time.monotonic() - t0
    with open(os.path.join(out, "report.json")) as f:
        report = json.load(f)
    times = report["time"]["frames"]
    changed = sum(e["added"] + e["dropped"] for e in times[1:])
    kept = sum(e["kept"] for e in times[1:])
    before = sum(e["lines"] for e in times[:-1])
    rmse = []
    for f in range(report["frames"]["of"] - 1):
        a = os.path.join(out, "frames", "frame_%04d.png" % f)
        b = os.path.join(out, "frames", "frame_%04d.png" % (f + 1))
        rmse.append(json.loads(run([binary, "compare", "--json", a, b]))["rmse"])
    return {"mode": mode, "times": len(times), "lines_mean": sum(e["lines"] for e in times) / len(times),
            "kept": kept, "changed": changed, "kept_share": kept / before if before else 0,
            "rmse_mean": sum(rmse) / len(rmse), "rmse_max": max(rmse),
            "coherence_min": min(e["coherence"] for e in times), "seconds": seconds}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("spec", nargs="?", default=DEFAULT_SPEC)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--csv")
    a = ap.parse_args()
    threads = a.threads or os.cpu_count()
    with tempfile.TemporaryDirectory() as work:
        rows = [one(a.binary, a.spec, m, threads, work) for m in ("coherent", "independent")]
    print(f"machine: {platform.node()}, {os.cpu_count()} cores, {platform.platform()}; "
          f"load average {os.getloadavg()[0]:.1f}; threads {threads}")
    print(f"inputs: {os.path.relpath(a.spec)}")
    print(f"{'temporal':12} {'times':>5} {'lines':>6} {'kept':>5} {'changed':>8} {'kept %':>7} "
          f"{'rmse mean':>10} {'rmse max':>9} {'coh min':>8} {'seconds':>8}")
    for r in rows:
        print(f"{r['mode']:12} {r['times']:5d} {r['lines_mean']:6.1f} {r['kept']:5d} {r['changed']:8d} "
              f"{100 * r['kept_share']:6.1f}% {r['rmse_mean']:10.4f} {r['rmse_max']:9.4f} "
              f"{r['coherence_min']:8.3f} {r['seconds']:8.1f}")
    if a.csv:
        with open(a.csv, "w") as f:
            f.write(",".join(rows[0].keys()) + "\n")
            for r in rows:
                f.write(",".join(str(v) for v in r.values()) + "\n")


if __name__ == "__main__":
    main()
