#!/usr/bin/env python3
"""Writes data/bsdf-values/mitsuba-adapters.json: Mitsuba 3.9.1 (`scalar_rgb`) `eval` and `pdf`
of `bumpmap`, `normalmap`, `blendbsdf`, `pplastic` and textured microfacet roughness (`roughconductor`/`roughdielectric`
with `alpha`, `alpha_u`, `alpha_v` as textures) at fixed surfaces (uv, shading frame, geometric
normal, dp/du, dp/dv) and direction pairs, for tests/bsdf_adapters.rs to compare ptlab against
point by point. The nested BSDFs include an anisotropic roughconductor, so the orientation of
the perturbed tangent frame is checked too, not only its normal.

Textures are small raw bitmaps given as arrays (stored in the JSON, so ptlab builds the same
texels) and a checkerboard. Needs scripts/setup-mitsuba. Deterministic; rerun to regenerate.
"""
import json
import math
import os

import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "data", "bsdf-values", "mitsuba-adapters.json")

W, H = 5, 4
HEIGHTS = [[[0.2 + 0.13 * x + 0.07 * y * y, 0.5 - 0.05 * x * y, 0.1 + 0.2 * ((x + y) % 2)]
            for x in range(W)] for y in range(H)]
NORMALS = [[[0.5 + 0.3 * math.sin(1.3 * x + 0.4 * y), 0.5 + 0.25 * math.cos(0.7 * x - 1.1 * y),
             0.85 + 0.03 * y] for x in range(W)] for y in range(H)]


def bitmap(texels):
    return {
        "type": "bitmap",
        "bitmap": mi.Bitmap(np.array(texels, dtype=np.float32)),
        "raw": True,
        "filter_type": "bilinear",
        "wrap_mode": "repeat",
    }


RC_ANISO = {"type": "roughconductor", "distribution": "ggx", "alpha_u": 0.05, "alpha_v": 0.4,
            "eta": {"type": "rgb", "value": [0.2, 0.9, 1.1]},
            "k": {"type": "rgb", "value": [3.9, 2.4, 1.6]}}
ROUGHPLASTIC = {"type": "roughplastic", "distribution": "ggx", "alpha": 0.2,
                "diffuse_reflectance": {"type": "rgb", "value": [0.6, 0.3, 0.1]}}
DIFFUSE = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.7, 0.5, 0.3]}}

# name -> (Mitsuba dict builder, description for ptlab's test)
BSDFS = {
    "bump-rc-aniso": lambda: {"type": "bumpmap", "scale": 0.6, "tex": bitmap(HEIGHTS),
                              "bsdf": RC_ANISO},
    "bump-roughplastic": lambda: {"type": "bumpmap", "tex": bitmap(HEIGHTS), "bsdf": ROUGHPLASTIC},
    "normalmap-rc-aniso": lambda: {"type": "normalmap", "normalmap": bitmap(NORMALS),
                                   "bsdf": RC_ANISO},
    "normalmap-diffuse": lambda: {"type": "normalmap", "normalmap": bitmap(NORMALS),
                                  "bsdf": DIFFUSE},
    "rc-textured-alpha": lambda: {
        "type": "roughconductor", "distribution": "beckmann",
        "alpha_u": bitmap(HEIGHTS),
        "alpha_v": {"type": "checkerboard", "color0": 0.05, "color1": 0.3},
        "eta": {"type": "rgb", "value": [0.2, 0.9, 1.1]},
        "k": {"type": "rgb", "value": [3.9, 2.4, 1.6]}},
    "rd-textured-alpha": lambda: {"type": "roughdielectric", "distribution": "ggx",
                                  "alpha": bitmap(HEIGHTS), "int_ior": 1.5},
    "pplastic-default": lambda: {"type": "pplastic"},
    "pplastic-ggx-specular": lambda: {
        "type": "pplastic", "distribution": "ggx", "alpha": 0.25, "int_ior": 1.6,
        "diffuse_reflectance": {"type": "rgb", "value": [0.3, 0.6, 0.2]},
        "specular_reflectance": {"type": "rgb", "value": [0.9, 0.8, 0.7]}},
    "pplastic-textured-alpha": lambda: {"type": "pplastic", "alpha": bitmap(HEIGHTS),
                                        "sample_visible": False},
    "blend-textured": lambda: {"type": "blendbsdf", "weight": bitmap(HEIGHTS),
                               "a": DIFFUSE, "b": RC_ANISO},
    "blend-0.3": lambda: {"type": "blendbsdf", "weight": 0.3, "a": ROUGHPLASTIC, "b": DIFFUSE},
}


def normalize(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def surface(uv, n, ng, dp_du, dp_dv):
    n, ng = normalize(n), normalize(ng)
    dp_du, dp_dv = np.asarray(dp_du, float), np.asarray(dp_dv, float)
    s = normalize(dp_du - n * n.dot(dp_du))
    t = np.cross(n, s)
    return {"uv": uv, "s": s.tolist(), "t": t.tolist(), "n": n.tolist(), "ng": ng.tolist(),
            "dp_du": dp_du.tolist(), "dp_dv": dp_dv.tolist()}


SURFACES = [
    surface([0.37, 0.61], [0, 0, 1], [0, 0, 1], [1.3, 0.2, 0.0], [-0.1, 0.9, 0.05]),
    surface([0.83, 0.12], [0.3, -0.2, 0.93], [0.25, -0.1, 0.96], [0.8, 0.4, -0.2],
            [-0.3, 1.1, 0.3]),
    surface([1.05, -0.4], [-0.1, 0.35, 0.9], [0.0, 0.3, 0.95], [0.2, 0.9, -0.3],
            [-1.2, 0.1, 0.2]),
]


def direction(theta_deg, phi_deg):
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return [math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)]


PAIRS = [
    (direction(ti, pi), direction(to, po))
    for (ti, pi) in ((10.0, 20.0), (45.0, 130.0), (70.0, 250.0))
    for (to, po) in ((12.0, 200.0), (40.0, 310.0), (60.0, 45.0), (80.0, 160.0), (150.0, 10.0))
]

records = []
ctx = mi.BSDFContext()
for name, make in BSDFS.items():
    b = mi.load_dict(make())
    for k, sf in enumerate(SURFACES):
        for wi, wo in PAIRS:
            si = mi.SurfaceInteraction3f()
            si.uv = mi.Point2f(sf["uv"])
            si.n = mi.Normal3f(sf["ng"])
            si.sh_frame = mi.Frame3f(mi.Vector3f(sf["s"]), mi.Vector3f(sf["t"]),
                                     mi.Normal3f(sf["n"]))
            si.dp_du = mi.Vector3f(sf["dp_du"])
            si.dp_dv = mi.Vector3f(sf["dp_dv"])
            si.wi = mi.Vector3f(wi)
            v = b.eval(ctx, si, mi.Vector3f(wo))
            p = b.pdf(ctx, si, mi.Vector3f(wo))
            records.append({"bsdf": name, "surface": k, "wi": wi, "wo": wo,
                            "eval": [float(v[0]), float(v[1]), float(v[2])], "pdf": float(p)})

doc = {
    "mitsuba_version": mi.__version__,
    "variant": "scalar_rgb",
    "made_by": "scripts/bsdf-adapter-values.py",
    "heights": HEIGHTS,
    "normals": NORMALS,
    "surfaces": SURFACES,
    "records": records,
}
os.makedirs(os.path.dirname(OUT), exist_ok=True)
tmp = OUT + ".tmp"
with open(tmp, "w") as fh:
    json.dump(doc, fh, indent=1)
os.replace(tmp, OUT)
nz = sum(1 for r in records if max(r["eval"]) > 0)
print(f"{os.path.relpath(OUT, ROOT)}: {len(records)} records, {nz} non-zero")
