#!/usr/bin/env python3
"""Start-up cost of tracevol commands: wall time and peak RSS, median of N runs each.

Usage: bench_startup.py [--runs 10] [--csv FILE] NAME=BINARY ...
Each BINARY runs `--help`, `info builtin:tornado:16` and a `render --no-cache` of a 16^3
one-line spec (one lit 16x16 frame) in a fresh temporary folder; wall time is a monotonic clock
around /usr/bin/time running it (one extra fork and exec, about 1 ms), peak RSS is time's %M.
Prints a table that names the machine (docs/performance.md, "Start-up").
"""
import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

SPEC = """{"version": 1, "field": "builtin:tornado:16",
  "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]},
  "views": [{"mode": "trace", "lighting": true}],
  "output": {"width": 16, "height": 16}}
"""


def run_once(argv, cwd):
    # Peak RSS through /usr/bin/time: a child forked by Python inherits Python's own high-water
    # mark (~15 MB) in its rusage, one forked by time(1) only time's (~1 MB).
    rss_file = os.path.join(cwd, "rss.txt")
    t0 = time.monotonic()
    p = subprocess.run(["/usr/bin/time", "-f", "%M", "-o", rss_file] + argv, cwd=cwd,
                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        sys.exit(f"{' '.join(argv)}: exit {p.returncode}: {p.stderr.decode()[:2000]}")
    with open(rss_file) as f:
        return wall, int(f.read().split()[-1]) / 1024.0  # KiB -> MiB


def machine():
    cpu = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    load = os.getloadavg()
    return (f"{cpu}, {os.cpu_count()} hardware threads, {platform.system()} "
            f"{platform.release()}; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--csv")
    ap.add_argument("binaries", nargs="+", help="NAME=PATH")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="tracevol_startup_") as tmp:
        spec = os.path.join(tmp, "one_line.json")
        with open(spec, "w") as f:
            f.write(SPEC)
        cases = [("--help", ["--help"]),
                 ("info builtin:tornado:16", ["info", "builtin:tornado:16"]),
                 ("render --no-cache (16^3, 1 line, 16x16 lit)",
                  ["render", spec, "--no-cache", "--quiet", "--out", os.path.join(tmp, "out")])]
        print(f"machine: {machine()}")
        print(f"median of {a.runs} runs each, runs interleaved across binaries")
        rows = []
        for label, args in cases:
            samples = {name: [] for name, _ in (b.split("=", 1) for b in a.binaries)}
            for _ in range(a.runs):
                for b in a.binaries:
                    name, path = b.split("=", 1)
                    samples[name].append(run_once([os.path.abspath(path)] + args, tmp))
            for name, s in samples.items():
                rows.append((label, name, statistics.median(w for w, _ in s) * 1000,
                             min(w for w, _ in s) * 1000, statistics.median(r for _, r in s)))
        print(f"{'command':46} {'binary':8} {'median ms':>10} {'min ms':>8} {'max RSS MiB':>12}")
        for label, name, med, lo, rss in rows:
            print(f"{label:46} {name:8} {med:10.1f} {lo:8.1f} {rss:12.1f}")
        if a.csv:
            with open(a.csv, "w") as f:
                f.write("command,binary,median_ms,min_ms,max_rss_mib\n")
                for r in rows:
                    f.write(f"\"{r[0]}\",{r[1]},{r[2]:.2f},{r[3]:.2f},{r[4]:.2f}\n")


if __name__ == "__main__":
    main()
