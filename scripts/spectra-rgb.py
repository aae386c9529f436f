#!/usr/bin/env python3
"""Writes data/spectra/mitsuba-rgb.json: the RGB values Mitsuba 3.9.1's RGB variants give
`<spectrum>` properties, for tests/spectra.rs to match (ptlab converts spectra itself, in
src/scene/spectrum.rs; this file is the independent check).

Each case is a `<spectrum>` element put in one of three places, because Mitsuba converts a
spectrum differently by where it is read (`Properties::get_texture_impl`):
  reflectance  `diffuse` reflectance: integrated against CIE 1931 x D65, clamped to [0, 1]
  unbounded    `conductor` eta / k:  integrated against CIE 1931 x D65, clamped below at 0
  emitter      `area` radiance:      integrated against CIE 1931 alone (no D65), clamped
               below at 0; a uniform value v becomes v * xyz_to_srgb(1, 1, 1)
The spectra are every wavelength:value list of Mitsuba's documentation scenes
(../shared/scenes/mitsuba-data, when present), synthetic ones (narrow lines, out-of-gamut,
lists beyond 360-830 nm, irregular spacing) and a few `.spd` files of Mitsuba's own
`data/ior` (their text is stored in the JSON so the Rust test needs no Mitsuba).
Values are read back with `mi.traverse` from `scalar_rgb`. Deterministic; needs
scripts/setup-mitsuba.
"""
import glob
import json
import os
import re
import sys
import tempfile

import mitsuba as mi

mi.set_variant("scalar_rgb")
mi.logger().set_log_level(mi.LogLevel.Error)
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "data", "spectra", "mitsuba-rgb.json")
DOCS = os.path.join(ROOT, "..", "shared", "scenes", "mitsuba-data", "docs", "scenes")
IOR = os.path.join(os.path.dirname(mi.__file__), "data", "ior")

PLACES = {
    "reflectance": ('<bsdf type="diffuse" id="x">{s}</bsdf>', "x.reflectance.value", "reflectance"),
    "unbounded": (
        '<bsdf type="conductor" id="x">{s}</bsdf>', "x.eta.value", "eta"),
    "emitter": (
        '<shape type="rectangle"><emitter type="area" id="x">{s}</emitter></shape>',
        "x.radiance.value", "radiance"),
}


def rgb_of(place, attr):
    template, key, name = PLACES[place]
    spectrum = f'<spectrum name="{name}" {attr}/>'
    p = mi.traverse(mi.load_string(f'<scene version="3.0.0">{template.format(s=spectrum)}</scene>'))
    keys = [k for k in p.keys() if k.endswith(key.split(".", 1)[1])]
    v = p[keys[0]]
    try:
        return [float(v[i]) for i in range(3)]
    except TypeError:  # a uniform texture holds one float
        return [float(v)] * 3


def main():
    values = []
    if os.path.isdir(DOCS):
        for f in sorted(glob.glob(os.path.join(DOCS, "**", "*.xml"), recursive=True)):
            for m in re.finditer(r'<spectrum\s+name="[^"]*"\s+value="([^"]*:[^"]*)"', open(f).read()):
                if m.group(1) not in values:
                    values.append(m.group(1))
    values += [
        "400:0.5, 500:0.5, 600:0.5, 700:0.5",
        "360:1, 830:1",
        "300:0.2, 900:0.9",
        "550:1, 551:1",
        "450:0, 455:1, 460:0",
        "380:0.05, 420:0.9, 470:0.1, 540:0.02, 610:0.95, 700:0.3, 780:0.6",
        "400:2.5, 700:2.5",
        "400:0.01, 520:0.99, 540:0.99, 560:0.01",
        "500:3, 600:7, 700:1",
    ]
    cases = []
    for v in values:
        for place in PLACES:
            cases.append({"place": place, "value": v, "rgb": rgb_of(place, f'value="{v}"')})
    for v in ["0.5", "2", "0", "17.5"]:
        for place in PLACES:
            cases.append({"place": place, "value": v, "rgb": rgb_of(place, f'value="{v}"')})
    with tempfile.TemporaryDirectory() as tmp:
        for name in ["Au.eta.spd", "Au.k.spd", "Cu.k.spd", "Al.eta.spd"]:
            text = open(os.path.join(IOR, name)).read()
            path = os.path.join(tmp, name)
            with open(path, "w") as fh:
                fh.write(text)
            for place in ["unbounded", "reflectance", "emitter"]:
                cases.append({"place": place, "spd_name": name, "spd": text,
                              "rgb": rgb_of(place, f'filename="{path}"')})
    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    doc = {"mitsuba_version": mi.__version__, "variant": "scalar_rgb",
           "generator": "scripts/spectra-rgb.py", "cases": cases}
    tmp = OUT + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(doc, fh, indent=1)
        fh.write("\n")
    os.replace(tmp, OUT)
    print(f"{len(cases)} cases -> {os.path.relpath(OUT, ROOT)}", file=sys.stderr)


if __name__ == "__main__":
    main()
