#!/usr/bin/env python3
"""One Mitsuba 3 peer measurement for experiments/peers.rs.

Loads a scene with `-D`-style parameters, renders it with the given variant, spp and thread
count, and prints one JSON object on the last stdout line:
  render_wall_s, render_cpu_s (user + system CPU of the whole process, every Dr.Jit worker
  thread included, as the difference of resource.getrusage(RUSAGE_SELF) across the render),
  peak_rss_bytes (ru_maxrss of the process), load_s, warmup_wall_s, samples, versions.
ptlab's `render --stats` measures its render with the same getrusage definition
(src/resources.rs), so the two are comparable.

`--warmup` renders once with the same spp and seed before the timed render: for the JIT
variants (llvm_*) that compiles the kernel, and the timed render reuses it from Dr.Jit's
kernel cache, so compilation is not counted. `--exr PATH` writes the timed image (float32
RGB, temp file + rename). Exit code 2 with {"skipped": reason} when Mitsuba or the variant
is unavailable, so the harness records the reason instead of failing.
"""
import argparse
import json
import os
import resource
import sys
import time


def usage():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime, r.ru_maxrss * 1024


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("--variant", required=True)
    ap.add_argument("--spp", type=int, required=True)
    ap.add_argument("--threads", type=int, required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-D", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--warmup", action="store_true")
    ap.add_argument("--exr")
    a = ap.parse_args()

    try:
        import drjit as dr
        import mitsuba as mi
    except Exception as e:  # noqa: BLE001 - any import failure is a skip reason
        print(json.dumps({"skipped": f"import mitsuba failed: {e}"}))
        return 2
    try:
        mi.set_variant(a.variant)
    except Exception as e:  # noqa: BLE001
        print(json.dumps({"skipped": f"variant {a.variant} unavailable: {e}"}))
        return 2
    # Dr.Jit's thread pool runs both the scalar and the LLVM variants' parallel loops.
    dr.set_thread_count(a.threads)

    params = {}
    for d in a.D:
        k, _, v = d.partition("=")
        params[k] = v
    t0 = time.perf_counter()
    scene = mi.load_file(a.scene, **params)
    load_s = time.perf_counter() - t0
    film = scene.sensors()[0].film()
    w, h = (int(x) for x in film.crop_size())

    def render():
        img = mi.render(scene, seed=a.seed, spp=a.spp)
        dr.eval(img)
        dr.sync_thread()
        return img

    warm = None
    if a.warmup:
        t0 = time.perf_counter()
        render()
        warm = time.perf_counter() - t0
    cpu0, _ = usage()
    t0 = time.perf_counter()
    img = render()
    wall = time.perf_counter() - t0
    cpu1, rss = usage()
    if a.exr:
        import numpy as np

        arr = np.array(img, dtype=np.float32)[..., :3]
        tmp = a.exr + ".tmp.exr"
        mi.Bitmap(arr, mi.Bitmap.PixelFormat.RGB).write(tmp)
        os.replace(tmp, a.exr)
    print(json.dumps({
        "variant": a.variant,
        "mitsuba_version": mi.__version__,
        "drjit_version": dr.__version__,
        "width": w,
        "height": h,
        "spp": a.spp,
        "samples": w * h * a.spp,
        "threads": a.threads,
        "load_s": load_s,
        "warmup_wall_s": warm,
        "render_wall_s": wall,
        "render_cpu_s": cpu1 - cpu0,
        "peak_rss_bytes": rss,
        "integrator": str(scene.integrator()).replace("\n", " "),
        "rfilter": str(film.rfilter()),
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
