#!/usr/bin/env python3
"""Reduced-resolution Mitsuba 3 references for Mitsuba's documentation scene suite.

The suite (mitsuba-renderer/mitsuba-data `docs/scenes/` and `common/`) is read where
`--suite` points (default `$PTLAB_EXTERNAL_SCENES/mitsuba-data`); its `MANIFEST.tsv` says
which scenes are in scope for ptlab. For every in-scope scene (or those named) this renders
independent passes with distinct seeds (mi.render(seed=i)) of the scene with its film
shrunk so that the longest side is `--long-side` pixels (the aspect kept, rounded), and
writes

  data/references/mitsuba-docs/<scene>.exr         mean of the passes (float32 RGB)
  data/references/mitsuba-docs/<scene>_stderr.exr  per-pixel standard error of that mean
  data/references/mitsuba-docs/<scene>.json        provenance (versions, variant, spp,
                                                   passes, seeds, resolution, integrator,
                                                   rfilter, times, scene content hash)

The film is rewritten in a temporary copy, never in the suite: every XML file of
`docs/scenes/` (and `include/`) is copied into a temporary tree laid out as upstream
(`<tmp>/docs/scenes/...`), with the other entries of `docs/scenes/` and `<suite>/common`
linked beside them, so `<path value="../../common"/>`, `<include>` and relative file names
resolve exactly as in the original. Only the `width`/`height` of each `<film>` change; the
integrator, sampler type, filter and everything else are the scene's. The sample count is
set per pass through mi.render(spp=...).

`--calibration` renders a second, independent Mitsuba image of the named scenes (seeds
1000000 + i, so no pass shares a seed with the reference) into
`data/references/mitsuba-docs/calibration/`, at the sample count the agreement test gives
ptlab (`--spp 256 --pass-spp 16`): `tests/mitsuba_docs_agreement.rs` compares it with the
reference by the same criteria, and none may be flagged — the check that the thresholds and
the standard errors are honest.

`--check` renders nothing: it fails (exit 1) when a scene's files (the XML, its includes
and every file it reads) changed since its reference was made, or a reference is missing.

The variant is llvm_ad_rgb (needs Debian's libllvm19, see scripts/setup-mitsuba), falling
back to scalar_rgb with a warning. RGB variants only: ptlab is an RGB renderer.

Multichannel mode: a scene whose integrator has AOV channels (Mitsuba's `aov`, e.g.
`integrator_aov.xml`) keeps every channel of the film's bitmap in both EXRs, named as
Mitsuba names them (`R, G, B, image.R, ..., image.A, nn.X, ..., depth.y.T`); the JSON
gains `channels` (Mitsuba's order) and `channel_means`. Every other scene stays RGB. The
render/accumulate loop is `scripts/mitsuba_passes.py`, shared with `references.py`.
"""
import argparse
import hashlib
import json
import os
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET

# The shared pass loop sits beside this script; importers that load it by path (the
# references notebook) do not put scripts/ on sys.path, so add it here.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mitsuba_passes

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REFS = os.path.join(ROOT, "data", "references", "mitsuba-docs")


def default_suite():
    ext = os.environ.get("PTLAB_EXTERNAL_SCENES")
    return os.path.join(ext, "mitsuba-data") if ext else None


def in_scope(suite):
    names = []
    with open(os.path.join(suite, "MANIFEST.tsv")) as fh:
        for i, line in enumerate(fh):
            cols = line.rstrip("\n").split("\t")
            if i == 0:
                continue
            if len(cols) < 3:
                sys.exit(f"{suite}/MANIFEST.tsv:{i + 1}: expected at least 3 tab-separated columns")
            if cols[2] == "yes":
                names.append(cols[0])
    return names


def resolve(name, search):
    for d in search:
        p = os.path.normpath(os.path.join(d, name))
        if os.path.exists(p):
            return p
    return None


def scene_files(xml_path, seen=None):
    """The scene file and every file it reads (includes, meshes, textures, spectra), in
    Mitsuba's resolution order: `<path>` folders (relative to the including file), then the
    file's own folder."""
    seen = seen if seen is not None else []
    xml_path = os.path.normpath(xml_path)
    if xml_path in seen:
        return seen
    seen.append(xml_path)
    base = os.path.dirname(xml_path)
    tree = ET.parse(xml_path)
    search = [os.path.join(base, el.get("value")) for el in tree.iter("path")] + [base]
    for el in tree.iter():
        if el.tag == "include":
            f = resolve(el.get("filename"), search)
            if f:
                scene_files(f, seen)
            continue
        names = []
        if el.tag == "string" and el.get("name") == "filename":
            names.append(el.get("value"))
        if el.get("filename") and el.tag != "include":
            names.append(el.get("filename"))
        for n in names:
            f = resolve(n, search) if n and not n.startswith("$") else None
            if f and f not in seen:
                seen.append(f)
    return seen


def content_hash(suite, scene):
    h = hashlib.sha256()
    for f in scene_files(os.path.join(suite, "docs", "scenes", scene)):
        h.update(os.path.relpath(f, suite).encode())
        with open(f, "rb") as fh:
            h.update(fh.read())
    return h.hexdigest()


def reduced(w, h, long_side):
    """The film size with the longest side `long_side`, the aspect kept (rounded)."""
    if w >= h:
        return long_side, max(1, round(h * long_side / w))
    return max(1, round(w * long_side / h)), long_side


def film_value(el, defaults):
    v = el.get("value")
    if v.startswith("$"):
        v = defaults[v[1:]]
    return int(v)


def shrink_films(xml_in, xml_out, long_side, sizes):
    """Copies `xml_in` to `xml_out` with every `<film>`'s width/height reduced; records the
    original and reduced sizes in `sizes`."""
    tree = ET.parse(xml_in)
    root = tree.getroot()
    defaults = {d.get("name"): d.get("value") for d in root.iter("default")}
    for film in root.iter("film"):
        els = {c.get("name"): c for c in film if c.tag == "integer" and c.get("name") in ("width", "height")}
        w = film_value(els["width"], defaults) if "width" in els else 768
        h = film_value(els["height"], defaults) if "height" in els else 576
        rw, rh = reduced(w, h, long_side)
        for key, val in (("width", rw), ("height", rh)):
            if key in els:
                els[key].set("value", str(val))
            else:
                ET.SubElement(film, "integer", name=key, value=str(val))
        sizes.append(((w, h), (rw, rh)))
    tree.write(xml_out)


def temp_tree(suite, long_side):
    """The temporary copy of the suite with reduced films; returns (tmpdir, sizes by file)."""
    tmp = tempfile.mkdtemp(prefix="ptlab-docs-refs-")
    src = os.path.join(suite, "docs", "scenes")
    dst = os.path.join(tmp, "docs", "scenes")
    os.makedirs(os.path.join(dst, "include"))
    os.symlink(os.path.join(suite, "common"), os.path.join(tmp, "common"))
    sizes = {}
    for entry in os.listdir(src):
        p = os.path.join(src, entry)
        if entry.endswith(".xml"):
            sizes[entry] = []
            shrink_films(p, os.path.join(dst, entry), long_side, sizes[entry])
        elif entry != "include":
            os.symlink(p, os.path.join(dst, entry))
    for entry in os.listdir(os.path.join(src, "include")):
        p = os.path.join(src, "include", entry)
        if entry.endswith(".xml"):
            sizes["include/" + entry] = []
            shrink_films(p, os.path.join(dst, "include", entry), long_side, sizes["include/" + entry])
        else:
            os.symlink(p, os.path.join(dst, "include", entry))
    return tmp


def stem(scene):
    return scene[:-4] if scene.endswith(".xml") else scene


def check(suite, names):
    bad = 0
    for scene in names:
        js = os.path.join(REFS, stem(scene) + ".json")
        if not os.path.exists(js):
            print(f"{scene}: no reference ({os.path.relpath(js, ROOT)} missing)")
            bad += 1
            continue
        with open(js) as fh:
            prov = json.load(fh)
        now = content_hash(suite, scene)
        if prov.get("scene_hash") != now:
            print(f"{scene}: scene changed since its reference was made "
                  f"(hash {prov.get('scene_hash', '?')[:12]} -> {now[:12]}); rerun scripts/docs_references.py {scene}")
            bad += 1
        else:
            print(f"{scene}: reference up to date ({prov['width']}x{prov['height']}, {prov['spp']} spp, {prov['variant']})")
    return 1 if bad else 0


def render(suite, tmp, scene, spp, pass_spp, variant, long_side, refs=REFS, seed0=0):
    import mitsuba as mi
    import drjit as dr

    passes = max(2, spp // pass_spp)
    xml = os.path.join(tmp, "docs", "scenes", scene)
    scene_obj = mi.load_file(xml)
    film = scene_obj.sensors()[0].film()
    rfilter = str(film.rfilter()).replace("\n", " ")
    multichannel = mitsuba_passes.is_multichannel(scene_obj)
    mean, stderr, names, wall, cpu = mitsuba_passes.accumulate(
        scene_obj, passes, pass_spp, seed0, scene, multichannel)
    os.makedirs(refs, exist_ok=True)
    name = stem(scene)
    for suffix, data in (("", mean), ("_stderr", stderr)):
        mitsuba_passes.write_exr(os.path.join(refs, f"{name}{suffix}.exr"), data, names)
    prov = {
        "name": name,
        "scene_xml": os.path.join("mitsuba-data", "docs", "scenes", scene),
        "film_override": f"every <film> width/height reduced to a longest side of {long_side} px in a temporary copy",
        "scene_hash": content_hash(suite, scene),
        "scene_hash_kind": "sha256 over the suite-relative path and bytes of every file the scene reads",
        "mitsuba_version": mi.__version__,
        "drjit_version": dr.__version__,
        "variant": variant,
        "integrator": str(scene_obj.integrator()).replace("\n", " "),
        "sampler": str(scene_obj.sensors()[0].sampler()).split("[")[0].strip(),
        "width": int(film.size()[0]),
        "height": int(film.size()[1]),
        "spp": passes * pass_spp,
        "pass_spp": pass_spp,
        "passes": passes,
        "seeds": f"{seed0}..{seed0 + passes - 1} (one per pass, mi.render(seed=i))",
        "rfilter": rfilter,
        "wall_s": round(wall, 2),
        "process_cpu_s": round(cpu, 2),
        "mean_rgb": [float(x) for x in mean[..., :3].reshape(-1, 3).mean(axis=0)],
        "cpu_count": os.cpu_count(),
    }
    if multichannel:
        prov["channels"] = names
        prov["channel_means"] = mitsuba_passes.mean_per_channel(mean, names)
    tmp_js = os.path.join(refs, name + ".json.tmp")
    with open(tmp_js, "w") as fh:
        json.dump(prov, fh, indent=1)
    os.replace(tmp_js, os.path.join(refs, name + ".json"))
    print(f"{scene}: {prov['width']}x{prov['height']}, {prov['spp']} spp in {wall:.1f} s")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenes", nargs="*", help="scene files (e.g. shape_disk.xml; default: every in-scope scene)")
    ap.add_argument("--suite", default=default_suite(), help="the mitsuba-data folder (default $PTLAB_EXTERNAL_SCENES/mitsuba-data)")
    ap.add_argument("--check", action="store_true", help="only check that the references match the scenes")
    ap.add_argument("--spp", type=int, default=1024)
    ap.add_argument("--pass-spp", type=int, default=64,
                    help="samples per pass (a square power of two suits every Mitsuba sampler)")
    ap.add_argument("--long-side", type=int, default=64, help="longest film side, pixels")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--calibration", action="store_true",
                    help="render an independent second image (seeds 1000000+i) into calibration/")
    ap.add_argument("--skip-existing", action="store_true", help="leave scenes whose reference is up to date")
    a = ap.parse_args()
    if not a.suite or not os.path.isfile(os.path.join(a.suite, "MANIFEST.tsv")):
        sys.exit("no documentation suite: set PTLAB_EXTERNAL_SCENES or pass --suite")
    scope = in_scope(a.suite)
    names = [n if n.endswith(".xml") else n + ".xml" for n in a.scenes] or scope
    for n in names:
        if n not in scope:
            sys.exit(f"{n}: not an in-scope scene of {a.suite}/MANIFEST.tsv")
    if a.check:
        sys.exit(check(a.suite, names))
    refs, seed0 = (os.path.join(REFS, "calibration"), 1000000) if a.calibration else (REFS, 0)
    import mitsuba as mi
    variant = a.variant
    try:
        mi.set_variant(variant)
    except Exception as e:  # noqa: BLE001 - report and fall back
        print(f"warning: variant {variant} unavailable ({e}); falling back to scalar_rgb", file=sys.stderr)
        variant = "scalar_rgb"
        mi.set_variant(variant)
    tmp = temp_tree(a.suite, a.long_side)
    try:
        for n in names:
            if a.skip_existing:
                js = os.path.join(refs, stem(n) + ".json")
                if os.path.exists(js):
                    with open(js) as fh:
                        prov = json.load(fh)
                    if prov.get("scene_hash") == content_hash(a.suite, n) and prov.get("spp", 0) >= a.spp \
                            and max(prov["width"], prov["height"]) == a.long_side:
                        continue
            render(a.suite, tmp, n, a.spp, a.pass_spp, variant, a.long_side, refs, seed0)
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
