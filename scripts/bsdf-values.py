#!/usr/bin/env python3
"""Writes data/bsdf-values/mitsuba.json: Mitsuba 3.9.1 (`scalar_rgb`) `eval` and `pdf` of the
plastic, roughplastic and mask BSDFs at fixed direction pairs, for tests/bsdf_plastic.rs to
compare ptlab's implementation against point by point (an independent check of the
precomputed roughplastic tables and of every factor of the formulas).

Needs scripts/setup-mitsuba. Deterministic; rerun it to regenerate the file.
"""
import json
import math
import os

import mitsuba as mi

mi.set_variant("scalar_rgb")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "data", "bsdf-values", "mitsuba.json")

BSDFS = {
    "plastic-default": {"type": "plastic"},
    "plastic-red-nonlinear": {
        "type": "plastic",
        "diffuse_reflectance": {"type": "rgb", "value": [0.7, 0.12, 0.08]},
        "int_ior": 1.7,
        "nonlinear": True,
    },
    "roughplastic-default": {"type": "roughplastic"},
    "roughplastic-ggx": {
        "type": "roughplastic",
        "distribution": "ggx",
        "alpha": 0.3,
        "diffuse_reflectance": {"type": "rgb", "value": [0.1, 0.25, 0.7]},
        "specular_reflectance": {"type": "rgb", "value": [0.9, 0.8, 0.7]},
    },
    "roughplastic-beckmann-nonlinear": {
        "type": "roughplastic",
        "alpha": 0.5,
        "int_ior": 1.33,
        "nonlinear": True,
        "sample_visible": False,
        "diffuse_reflectance": {"type": "rgb", "value": [0.8, 0.5, 0.2]},
    },
    "mask-0.3-roughplastic": {
        "type": "mask",
        "opacity": 0.3,
        "nested": {"type": "roughplastic", "distribution": "ggx", "alpha": 0.2},
    },
}


def direction(theta_deg, phi_deg):
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return [math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)]


PAIRS = [
    (direction(ti, 0.0), direction(to, po))
    for ti in (5.0, 35.0, 60.0, 80.0)
    for (to, po) in ((10.0, 180.0), (35.0, 180.0), (50.0, 90.0), (70.0, 200.0), (85.0, 30.0))
]

records = []
ctx = mi.BSDFContext()
for name, d in BSDFS.items():
    b = mi.load_dict(d)
    for wi, wo in PAIRS:
        si = mi.SurfaceInteraction3f()
        si.wi = mi.Vector3f(wi)
        si.uv = mi.Point2f(0.5, 0.5)
        v = b.eval(ctx, si, mi.Vector3f(wo))
        p = b.pdf(ctx, si, mi.Vector3f(wo))
        records.append({
            "bsdf": name,
            "wi": wi,
            "wo": wo,
            "eval": [float(v[0]), float(v[1]), float(v[2])],
            "pdf": float(p),
        })

doc = {
    "mitsuba_version": mi.__version__,
    "variant": "scalar_rgb",
    "made_by": "scripts/bsdf-values.py",
    "bsdfs": BSDFS,
    "records": records,
}
os.makedirs(os.path.dirname(OUT), exist_ok=True)
tmp = OUT + ".tmp"
with open(tmp, "w") as fh:
    json.dump(doc, fh, indent=1)
os.replace(tmp, OUT)
print(f"{os.path.relpath(OUT, ROOT)}: {len(records)} records")
