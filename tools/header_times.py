#!/usr/bin/env python3
"""Which headers the compiler spends its time parsing, over a whole build.

Runs clang (-ftime-trace, at -O0) on every translation unit
of BUILD_DIR/compile_commands.json, then sums each header's inclusive parse
time (its own text and what it includes) over the units that include it.

    tools/header_times.py [BUILD_DIR] [N] [--jobs J] [--filter REGEX]

Needs clang++ (Debian's clang, any version with -ftime-trace: 9 or later).
Times are front-end CPU-seconds, not a build's wall time: code generation
and linking are left out (tools/build_times.sh has whole steps). A header
counts once per unit, where it was first included; a unity-build unit
(CMakeFiles/<target>.dir/Unity/unity_<N>_cxx.cxx) counts as one unit.
"""
import argparse
import collections
import concurrent.futures
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile


def clang_command(entry, trace_dir, index):
    args = entry.get("arguments") or shlex.split(entry["command"])
    out = []
    skip = False
    for arg in args[1:]:
        if skip:
            skip = False
            continue
        if arg in ("-o", "-MF", "-MT", "-MQ"):
            skip = True
            continue
        if arg in ("-c", "-MD", "-MMD") or arg.startswith("-fno-fat-lto") or arg == "-flto=auto":
            continue
        out.append(arg)
    # clang 14 writes the trace beside the object (-fsyntax-only writes none),
    # so the unit is compiled, at -O0 -g0 to keep the back end cheap.
    obj = os.path.join(trace_dir, f"{index}.o")
    return ["clang++", *out, "-ftime-trace", "-ftime-trace-granularity=100",
            "-Wno-unknown-warning-option", "-Wno-everything", "-O0", "-g0", "-c", "-o", obj], \
        obj[:-2] + ".json"


def run_one(entry, trace_dir, index):
    cmd, trace = clang_command(entry, trace_dir, index)
    proc = subprocess.run(cmd, cwd=entry["directory"], capture_output=True, text=True)
    if proc.returncode != 0:
        return entry["file"], None, proc.stderr.strip().splitlines()[:3]
    if not os.path.exists(trace):
        return entry["file"], None, [f"no trace written at {trace}"]
    return entry["file"], trace, None


def parse(trace_path):
    with open(trace_path) as f:
        events = json.load(f)["traceEvents"]
    total_frontend = 0.0
    seen = {}
    for e in events:
        if e.get("name") == "Total Frontend":
            total_frontend = e.get("dur", 0) / 1e6
        if e.get("name") != "Source":
            continue
        header = e.get("args", {}).get("detail", "")
        if header and header not in seen:
            seen[header] = e.get("dur", 0) / 1e6
    return total_frontend, seen


def short(path):
    path = os.path.normpath(path)
    for prefix in ("/usr/include/c++/12/", "/usr/include/"):
        if path.startswith(prefix):
            return path[len(prefix):]
    return path


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("build_dir", nargs="?", default="build")
    ap.add_argument("n", nargs="?", type=int, default=15)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--filter", default="", help="only units whose path matches")
    opts = ap.parse_args()
    db_path = os.path.join(opts.build_dir, "compile_commands.json")
    if not os.path.exists(db_path):
        sys.exit(f"header_times: {db_path} not found: configure first (container/build.sh)")
    if not shutil.which("clang++"):
        sys.exit("header_times: clang++ not found (apt-get install clang)")
    with open(db_path) as f:
        db = [e for e in json.load(f) if re.search(opts.filter, e["file"])]
    totals = collections.defaultdict(float)
    units = collections.Counter()
    frontend = 0.0
    failed = []
    with tempfile.TemporaryDirectory() as trace_dir:
        with concurrent.futures.ThreadPoolExecutor(opts.jobs) as pool:
            futures = [pool.submit(run_one, e, trace_dir, i) for i, e in enumerate(db)]
            for fut in concurrent.futures.as_completed(futures):
                source, trace, err = fut.result()
                if trace is None:
                    failed.append((source, err))
                    continue
                fe, seen = parse(trace)
                frontend += fe
                for header, seconds in seen.items():
                    if header != source:
                        totals[header] += seconds
                        units[header] += 1
    print(f"{len(db) - len(failed)} units parsed, front end {frontend:.0f} CPU-s in all")
    print(f"top {opts.n} headers by inclusive parse time summed over the units that include them:")
    print(f"{'total s':>9} {'units':>6} {'each s':>7}  header")
    for header, seconds in sorted(totals.items(), key=lambda kv: -kv[1])[: opts.n]:
        print(f"{seconds:9.1f} {units[header]:6d} {seconds / units[header]:7.2f}  {short(header)}")
    for source, err in failed:
        print(f"header_times: clang could not parse {source}: {' '.join(err or [])}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
