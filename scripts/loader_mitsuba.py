#!/usr/bin/env python3
"""Times Mitsuba 3's `mi.load_file` (variant `scalar_rgb` unless --variant) on each scene
file given, best of --reps runs, for experiments/loader_scale.rs.

Prints one JSON object on the last stdout line: {"variant": …, "mitsuba": version,
"load_s": [seconds per file, in argument order]}. Load time includes what `load_file`
does: XML parsing, plugin instantiation and the acceleration structure build.
    python3 scripts/loader_mitsuba.py [--reps 3] [--variant scalar_rgb] FILE...
"""
import argparse
import json
import time

import mitsuba as mi


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="+")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--variant", default="scalar_rgb")
    a = ap.parse_args()
    mi.set_variant(a.variant)
    times = []
    for f in a.files:
        best = float("inf")
        for _ in range(a.reps):
            t = time.perf_counter()
            scene = mi.load_file(f)
            best = min(best, time.perf_counter() - t)
            del scene
        times.append(best)
    print(json.dumps({"variant": a.variant, "mitsuba": mi.__version__, "load_s": times}))


if __name__ == "__main__":
    main()
