#!/usr/bin/env python3
"""Mitsuba 3 references for the project's scenes.

For each scene in data/scenes/ (or those named), renders independent passes with distinct
seeds (mi.render(seed=i)) and writes
  data/references/<scene>.exr         mean of the passes (float32 RGB)
  data/references/<scene>_stderr.exr  per-pixel standard error of that mean, from the
                                      spread of the passes
  data/references/<scene>.json        provenance (Mitsuba/Dr.Jit versions, variant, spp,
                                      passes, seeds, resolution, integrator, rfilter, wall
                                      time, scene content hash)
`--check` renders nothing: it fails (exit 1) when a scene's files changed since its
reference was made, or a reference is missing.

The variant is llvm_ad_rgb (needs Debian's libllvm19, see scripts/setup-mitsuba), falling
back to scalar_rgb with a warning. RGB variants only: ptlab is an RGB renderer and spectral
variants differ by 0.5-3 %.
"""
import argparse
import hashlib
import json
import os
import sys
import xml.etree.ElementTree as ET

# The shared pass loop sits beside this script; importers that load it by path (the
# references notebook) do not put scripts/ on sys.path, so add it here.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mitsuba_passes

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENES = os.path.join(ROOT, "data", "scenes")
REFS = os.path.join(ROOT, "data", "references")


def scene_files(xml_path, seen=None):
    """The scene file and every file it reads (includes, meshes, textures), recursively."""
    seen = seen if seen is not None else []
    xml_path = os.path.normpath(xml_path)
    if xml_path in seen:
        return seen
    seen.append(xml_path)
    base = os.path.dirname(xml_path)
    for el in ET.parse(xml_path).iter():
        if el.tag == "include":
            scene_files(os.path.join(base, el.get("filename")), seen)
        elif el.tag == "string" and el.get("name") == "filename":
            seen.append(os.path.normpath(os.path.join(base, el.get("value"))))
    return seen


def content_hash(xml_path):
    h = hashlib.sha256()
    for f in scene_files(xml_path):
        h.update(os.path.relpath(f, SCENES).encode())
        with open(f, "rb") as fh:
            h.update(fh.read())
    return h.hexdigest()


def all_scenes():
    return sorted(d for d in os.listdir(SCENES) if os.path.isfile(os.path.join(SCENES, d, "scene.xml")))


def check(names):
    bad = 0
    for name in names:
        js = os.path.join(REFS, name + ".json")
        xml = os.path.join(SCENES, name, "scene.xml")
        if not os.path.exists(js):
            print(f"{name}: no reference ({js} missing)")
            bad += 1
            continue
        with open(js) as fh:
            prov = json.load(fh)
        now = content_hash(xml)
        if prov.get("scene_hash") != now:
            print(f"{name}: scene changed since its reference was made "
                  f"(hash {prov.get('scene_hash', '?')[:12]} -> {now[:12]}); rerun scripts/references.py {name}")
            bad += 1
        else:
            print(f"{name}: reference up to date ({prov['spp']} spp, {prov['variant']})")
    return 1 if bad else 0


def render(name, spp, pass_spp, res, max_depth, variant):
    import mitsuba as mi
    import drjit as dr

    xml = os.path.join(SCENES, name, "scene.xml")
    passes = max(1, spp // pass_spp)
    scene = mi.load_file(xml, res=str(res), max_depth=str(max_depth), spp=str(pass_spp))
    film = scene.sensors()[0].film()
    rfilter = str(film.rfilter())
    # ptlab reproduces these by filter importance sampling (same mean image); the per-pixel
    # standard error still comes from the spread of independent passes.
    if not any(k in rfilter for k in ("Box", "Tent", "Gaussian")):
        sys.exit(f"{name}: film's rfilter is {rfilter}; ptlab reproduces box, tent and gaussian only")
    mean, stderr, names, wall, cpu = mitsuba_passes.accumulate(scene, passes, pass_spp, 0, name)
    os.makedirs(REFS, exist_ok=True)
    for suffix, data in (("", mean), ("_stderr", stderr)):
        mitsuba_passes.write_exr(os.path.join(REFS, f"{name}{suffix}.exr"), data, names)
    integ = scene.integrator()
    prov = {
        "name": name,
        "scene_xml": os.path.relpath(xml, ROOT),
        "scene_params": {"res": str(res), "max_depth": str(max_depth)},
        "scene_hash": content_hash(xml),
        "scene_hash_kind": "sha256 over the relative path and bytes of every file the scene reads",
        "mitsuba_version": mi.__version__,
        "drjit_version": dr.__version__,
        "variant": variant,
        "integrator": str(integ).replace("\n", " "),
        "width": int(film.size()[0]),
        "height": int(film.size()[1]),
        "spp": passes * pass_spp,
        "pass_spp": pass_spp,
        "passes": passes,
        "seeds": f"0..{passes - 1} (one per pass, mi.render(seed=i))",
        "rfilter": rfilter,
        "wall_s": round(wall, 2),
        "process_cpu_s": round(cpu, 2),
        "mean_rgb": [float(x) for x in mean.reshape(-1, 3).mean(axis=0)],
        "cpu_count": os.cpu_count(),
    }
    tmp = os.path.join(REFS, name + ".json.tmp")
    with open(tmp, "w") as fh:
        json.dump(prov, fh, indent=1)
    os.replace(tmp, os.path.join(REFS, name + ".json"))
    print(f"{name}: {prov['spp']} spp in {wall:.0f} s -> {os.path.relpath(REFS, ROOT)}/{name}.exr")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenes", nargs="*", help="scene names under data/scenes (default: all)")
    ap.add_argument("--check", action="store_true", help="only check that references match the scenes")
    ap.add_argument("--spp", type=int, default=8192)
    ap.add_argument("--pass-spp", type=int, default=256)
    ap.add_argument("--res", type=int, default=256)
    ap.add_argument("--max-depth", type=int, default=8)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    a = ap.parse_args()
    names = a.scenes or all_scenes()
    if a.check:
        sys.exit(check(names))
    import mitsuba as mi
    variant = a.variant
    try:
        mi.set_variant(variant)
    except Exception as e:  # noqa: BLE001 - report and fall back
        print(f"warning: variant {variant} unavailable ({e}); falling back to scalar_rgb", file=sys.stderr)
        variant = "scalar_rgb"
        mi.set_variant(variant)
    for n in names:
        render(n, a.spp, a.pass_spp, a.res, a.max_depth, variant)


if __name__ == "__main__":
    main()
