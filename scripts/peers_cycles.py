#!/usr/bin/env python3
"""One Blender Cycles peer measurement for experiments/peers.rs (`--with-cycles`).

Run with the interpreter of `scripts/setup-cycles` (bpy 5.0.1, CPython 3.11). Builds the
scene in Blender from ptlab's own scene description (the Mitsuba 3 XML subset the
project's `data/scenes/cornell-box` uses: a `path` integrator, a `perspective` sensor with
`lookat`, `box`-filtered `hdrfilm`, `diffuse` BSDFs with `rgb` reflectance, `obj` shapes,
`area` emitters with `rgb` radiance; anything else is refused with the element named) and
renders it with Cycles on the CPU, printing one JSON object on the last stdout line like
scripts/peers_mitsuba.py: render_wall_s, render_cpu_s (getrusage(RUSAGE_SELF) user+system
across the timed `bpy.ops.render.render` call, every Cycles thread included),
peak_rss_bytes, samples, settings.

Matching ptlab / Mitsuba (`path` integrator, independent sampler, box filter):
* depth: Mitsuba's `max_depth` counts path vertices including the emitter's, so
  `max_depth` 2 is direct lighting; Cycles' `max_bounces` 0 is direct lighting, hence
  `max_bounces = max_depth - 2` (every per-type limit set to the same value, so no type
  stops earlier; -1 = unbounded maps to Cycles' maximum, 1024);
* bias-adding defaults off: adaptive sampling, denoising, `sample_clamp_direct/indirect`
  (default indirect 10), `blur_glossy` (1), `light_sampling_threshold` (0.01), path
  guiding; the light tree stays on (it changes only which light is sampled, unbiasedly);
* film: box filter of width 1 pixel (Mitsuba's `box` rfilter: each sample counts for the
  pixel it falls in), float32 EXR written from the linear render result;
* emission: an Emission shader of colour C and strength 1 emits radiance C (Blender's
  manual: strength 1 shows the colour as is), so Mitsuba's `radiance` is the colour;
  Mitsuba's area lights are one-sided, so the emission is multiplied by (1 - backfacing);
* Lambert: Diffuse BSDF, roughness 0 (Lambertian), colour = reflectance (both renderers
  work in linear Rec.709 / sRGB primaries);
* sampler: Cycles has no independent random sampler outside debug builds; the pattern
  used (first accepted of SOBOL_BURLEY, TABULATED_SOBOL) is reported; `seed` fixed.

`--warmup` renders once at 1 spp before the timed render, so that kernel loading and
first-time initialisation are not counted (`use_persistent_data` keeps the synced scene).
`--exr PATH` writes the timed image (temp file + rename). Exit code 2 with
{"skipped": reason} when bpy is unavailable.
"""
import argparse
import json
import math
import os
import re
import resource
import sys
import time
import xml.etree.ElementTree as ET


def usage():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime, r.ru_maxrss * 1024


class SceneError(Exception):
    pass


def parse_scene(path, defines):
    """The supported Mitsuba XML subset as plain data (camera, film, depth, meshes)."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as e:
        raise SceneError(f"{path}: {e}") from e
    params = {}
    for d in root.findall("default"):
        params[d.get("name")] = d.get("value")
    params.update(defines)

    def val(el):
        v = el.get("value")
        if v is None:
            raise SceneError(f"{path}: <{el.tag} name={el.get('name')!r}> has no value")
        return re.sub(r"\$(\w+)", lambda m: params[m.group(1)], v)

    def props(el):
        out = {}
        for c in el:
            if c.tag in ("integer", "float", "string", "boolean", "rgb"):
                out[c.get("name")] = (c.tag, val(c))
        return out

    def rgb(text):
        xs = [float(x) for x in text.replace(",", " ").split()]
        if len(xs) == 1:
            xs = xs * 3
        if len(xs) != 3:
            raise SceneError(f"{path}: rgb value {text!r}: expected 1 or 3 numbers")
        return xs

    def vec(text):
        xs = [float(x) for x in text.replace(",", " ").split()]
        if len(xs) != 3:
            raise SceneError(f"{path}: {text!r}: expected 3 numbers")
        return xs

    scene = {"max_depth": -1, "meshes": []}
    bsdfs = {}
    for el in root:
        if el.tag in ("default",):
            continue
        if el.tag == "integrator":
            if el.get("type") != "path":
                raise SceneError(f"{path}: integrator {el.get('type')!r}: only 'path' is supported")
            p = props(el)
            if "max_depth" in p:
                scene["max_depth"] = int(p["max_depth"][1])
        elif el.tag == "sensor":
            if el.get("type") != "perspective":
                raise SceneError(f"{path}: sensor {el.get('type')!r}: only 'perspective' is supported")
            p = props(el)
            scene["fov"] = float(p["fov"][1])
            scene["fov_axis"] = p.get("fov_axis", ("string", "x"))[1]
            scene["near_clip"] = float(p.get("near_clip", ("float", "0.01"))[1])
            scene["far_clip"] = float(p.get("far_clip", ("float", "10000"))[1])
            look = el.find("transform/lookat")
            if look is None or len(el.find("transform")) != 1:
                raise SceneError(f"{path}: sensor to_world: only a single <lookat> is supported")
            scene["origin"] = vec(look.get("origin"))
            scene["target"] = vec(look.get("target"))
            scene["up"] = vec(look.get("up"))
            film = el.find("film")
            fp = props(film)
            scene["width"] = int(fp.get("width", ("integer", "768"))[1])
            scene["height"] = int(fp.get("height", ("integer", "576"))[1])
            rf = film.find("rfilter")
            if rf is None or rf.get("type") != "box":
                raise SceneError(f"{path}: film: only an explicit <rfilter type=\"box\"/> is supported")
        elif el.tag == "bsdf":
            if el.get("type") != "diffuse":
                raise SceneError(f"{path}: bsdf {el.get('id')!r} of type {el.get('type')!r}: only 'diffuse' is supported")
            p = props(el)
            bsdfs[el.get("id")] = rgb(p.get("reflectance", ("rgb", "0.5"))[1])
        elif el.tag == "shape":
            if el.get("type") != "obj":
                raise SceneError(f"{path}: shape type {el.get('type')!r}: only 'obj' is supported")
            p = props(el)
            ref = el.find("ref")
            if ref is None or ref.get("id") not in bsdfs:
                raise SceneError(f"{path}: shape {p['filename'][1]}: needs a <ref> to a diffuse bsdf defined before it")
            em = el.find("emitter")
            radiance = None
            if em is not None:
                if em.get("type") != "area":
                    raise SceneError(f"{path}: emitter {em.get('type')!r}: only 'area' is supported")
                radiance = rgb(props(em)["radiance"][1])
            if any(c.tag == "transform" for c in el):
                raise SceneError(f"{path}: shape {p['filename'][1]}: to_world transforms are not supported")
            file = os.path.join(os.path.dirname(path), p["filename"][1])
            scene["meshes"].append({
                "file": file,
                "albedo": bsdfs[ref.get("id")],
                "radiance": radiance,
                "face_normals": p.get("face_normals", ("boolean", "false"))[1] == "true",
                "name": os.path.basename(file),
            })
        else:
            raise SceneError(f"{path}: <{el.tag}> is not supported by peers_cycles.py")
    if "fov" not in scene:
        raise SceneError(f"{path}: no sensor")
    return scene


def read_obj(file):
    """Vertices, polygon faces (0-based) and whether `vn` lines exist, of a Wavefront OBJ."""
    verts, faces, has_normals = [], [], False
    with open(file) as f:
        for n, line in enumerate(f, 1):
            t = line.split()
            if not t:
                continue
            if t[0] == "vn":
                has_normals = True
            elif t[0] == "v":
                verts.append(tuple(float(x) for x in t[1:4]))
            elif t[0] == "f":
                idx = []
                for w in t[1:]:
                    i = int(w.split("/")[0])
                    idx.append(i - 1 if i > 0 else len(verts) + i)
                if len(idx) < 3:
                    raise SceneError(f"{file}:{n}: face with fewer than 3 vertices")
                faces.append(idx)
    return verts, faces, has_normals


def build_blender_scene(bpy, s, a):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.engine = "CYCLES"
    cy = sc.cycles
    cy.device = "CPU"
    cy.samples = a.spp
    cy.use_adaptive_sampling = False
    cy.use_denoising = False
    cy.sample_clamp_direct = 0.0
    cy.sample_clamp_indirect = 0.0
    cy.blur_glossy = 0.0
    cy.light_sampling_threshold = 0.0
    cy.use_guiding = False
    cy.seed = a.seed
    cy.use_animated_seed = False
    pattern = None
    for p in ("SOBOL_BURLEY", "TABULATED_SOBOL"):
        try:
            cy.sampling_pattern = p
            pattern = p
            break
        except TypeError:
            continue
    bounces = 1024 if s["max_depth"] < 0 else max(s["max_depth"] - 2, 0)
    cy.max_bounces = bounces
    for k in ("diffuse_bounces", "glossy_bounces", "transmission_bounces",
              "volume_bounces", "transparent_max_bounces"):
        setattr(cy, k, bounces)
    cy.pixel_filter_type = "BOX"
    cy.filter_width = 1.0
    sc.render.threads_mode = "FIXED"
    sc.render.threads = a.threads
    sc.render.use_persistent_data = False
    sc.render.resolution_x = s["width"]
    sc.render.resolution_y = s["height"]
    sc.render.resolution_percentage = 100
    sc.render.film_transparent = False
    try:
        sc.view_settings.view_transform = "Standard"
    except TypeError:
        pass
    sc.view_settings.exposure = 0.0
    sc.view_settings.gamma = 1.0
    world = bpy.data.worlds.new("black")
    world.use_nodes = True
    bg = world.node_tree.nodes.get("Background")
    if bg is not None:
        bg.inputs["Strength"].default_value = 0.0
    sc.world = world

    for m in s["meshes"]:
        verts, faces, has_normals = read_obj(m["file"])
        me = bpy.data.meshes.new(m["name"])
        me.from_pydata(verts, [], faces)
        # An OBJ without `vn` gets smooth, angle-weighted vertex normals in Mitsuba
        # (`Mesh::recompute_vertex_normals`, and ptlab's `shapes::vertex_normals`) unless
        # `face_normals` is set; Blender's smooth shading computes the same angle-weighted
        # normals (from_pydata shades flat by default, which darkens the blocks' faces by
        # up to 2x against ptlab).
        if has_normals:
            raise SceneError(f"{m['file']}: `vn` normals are not supported")
        if m["face_normals"]:
            me.shade_flat()
        else:
            me.shade_smooth()
        me.update()
        mat = bpy.data.materials.new(m["name"])
        mat.use_nodes = True
        nt = mat.node_tree
        nt.nodes.clear()
        out = nt.nodes.new("ShaderNodeOutputMaterial")
        diff = nt.nodes.new("ShaderNodeBsdfDiffuse")
        diff.inputs["Color"].default_value = (*m["albedo"], 1.0)
        diff.inputs["Roughness"].default_value = 0.0
        shader = diff.outputs["BSDF"]
        if m["radiance"] is not None:
            # One-sided emission (Mitsuba's area light): colour = radiance, strength
            # 1 - backfacing.
            em = nt.nodes.new("ShaderNodeEmission")
            em.inputs["Color"].default_value = (*m["radiance"], 1.0)
            geo = nt.nodes.new("ShaderNodeNewGeometry")
            inv = nt.nodes.new("ShaderNodeMath")
            inv.operation = "SUBTRACT"
            inv.inputs[0].default_value = 1.0
            nt.links.new(geo.outputs["Backfacing"], inv.inputs[1])
            nt.links.new(inv.outputs["Value"], em.inputs["Strength"])
            add = nt.nodes.new("ShaderNodeAddShader")
            nt.links.new(shader, add.inputs[0])
            nt.links.new(em.outputs["Emission"], add.inputs[1])
            shader = add.outputs["Shader"]
        nt.links.new(shader, out.inputs["Surface"])
        me.materials.append(mat)
        ob = bpy.data.objects.new(m["name"], me)
        # Cycles offsets shadow rays of smooth-shaded low-poly meshes (default 0.1) to
        # hide the shadow terminator; Mitsuba and ptlab do not.
        ob.cycles.shadow_terminator_geometry_offset = 0.0
        ob.cycles.shadow_terminator_offset = 0.0
        sc.collection.objects.link(ob)

    # Camera: Mitsuba's lookat frame is (left, up, dir) with the camera looking along +z;
    # Blender's camera looks along -Z with +X right, so its frame is (-left, up, -dir).
    from mathutils import Matrix, Vector
    o, t, up = (Vector(x) for x in (s["origin"], s["target"], s["up"]))
    d = (t - o).normalized()
    left = up.cross(d).normalized()
    new_up = d.cross(left)
    right = -left
    back = -d
    mat = Matrix((
        (right.x, new_up.x, back.x, o.x),
        (right.y, new_up.y, back.y, o.y),
        (right.z, new_up.z, back.z, o.z),
        (0, 0, 0, 1),
    ))
    cam = bpy.data.cameras.new("camera")
    cam.type = "PERSP"
    cam.sensor_fit = "HORIZONTAL" if s["fov_axis"] == "x" else "VERTICAL"
    if s["fov_axis"] not in ("x", "y"):
        raise SceneError(f"fov_axis {s['fov_axis']!r}: only x or y is supported")
    cam.angle = math.radians(s["fov"])
    cam.clip_start = s["near_clip"]
    cam.clip_end = s["far_clip"]
    cob = bpy.data.objects.new("camera", cam)
    cob.matrix_world = mat
    sc.collection.objects.link(cob)
    sc.camera = cob
    return pattern, bounces


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("--spp", type=int, required=True)
    ap.add_argument("--threads", type=int, required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-D", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--warmup", action="store_true")
    ap.add_argument("--exr")
    a = ap.parse_args()
    defines = dict(d.partition("=")[::2] for d in a.D)
    try:
        s = parse_scene(a.scene, defines)
    except (SceneError, KeyError, ValueError) as e:
        print(f"peers_cycles.py: {e}", file=sys.stderr)
        return 1
    try:
        import bpy
    except Exception as e:  # noqa: BLE001 - any import failure is a skip reason
        print(json.dumps({"skipped": f"import bpy failed ({sys.executable}): {e}; run scripts/setup-cycles"}))
        return 2
    t0 = time.perf_counter()
    try:
        pattern, bounces = build_blender_scene(bpy, s, a)
    except (SceneError, OSError, ValueError) as e:
        print(f"peers_cycles.py: {e}", file=sys.stderr)
        return 1
    load_s = time.perf_counter() - t0
    sc = bpy.context.scene

    warm = None
    if a.warmup:
        sc.cycles.samples = 1
        t0 = time.perf_counter()
        bpy.ops.render.render(write_still=False)
        warm = time.perf_counter() - t0
        sc.cycles.samples = a.spp
    cpu0, _ = usage()
    t0 = time.perf_counter()
    bpy.ops.render.render(write_still=False)
    wall = time.perf_counter() - t0
    cpu1, rss = usage()
    if a.exr:
        st = sc.render.image_settings
        st.file_format = "OPEN_EXR"
        st.color_depth = "32"
        st.color_mode = "RGB"
        st.exr_codec = "ZIP"
        tmp = a.exr + ".tmp.exr"
        bpy.data.images["Render Result"].save_render(filepath=tmp, scene=sc)
        os.replace(tmp, a.exr)
    w, h = s["width"], s["height"]
    print(json.dumps({
        "renderer": "cycles",
        "blender_version": bpy.app.version_string,
        "width": w,
        "height": h,
        "spp": a.spp,
        "samples": w * h * a.spp,
        "threads": a.threads,
        "max_bounces": bounces,
        "sampling_pattern": pattern,
        "load_s": load_s,
        "warmup_wall_s": warm,
        "render_wall_s": wall,
        "render_cpu_s": cpu1 - cpu0,
        "peak_rss_bytes": rss,
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
