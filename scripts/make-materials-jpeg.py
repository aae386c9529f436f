#!/usr/bin/env python3
"""Writes the JPEG textures of the `materials` scene, encoded by Mitsuba 3's own
`mi.Bitmap.write` (libjpeg, quality 95) so the files are made with the pinned tool chain
(scripts/setup-mitsuba) and decoded by the same library when Mitsuba renders the reference:

  data/scenes/materials/textures/tiles.jpg      64x64 greyscale (the scene's floor)
  data/scenes/materials/textures/tiles-rgb.jpg  64x64 colour, 4:2:0 chroma (tests/texture.rs)

The scene uses the greyscale file because ptlab's decoder (jpeg-decoder) is not bit-exact
with libjpeg on colour JPEGs: measured on tiles-rgb.jpg, the linear channel means differ by
up to 0.4 % (blue), enough to fail the 4-sigma image-mean check at 512 spp; on greyscale
(IDCT rounding only) the mean differs by 0.05 %. The script prints Mitsuba's decoded linear channel means of both files, the
values tests/texture.rs holds ptlab's decoder to. Deterministic: rerunning it reproduces the
committed files.
"""
import os

import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TEX = os.path.join(ROOT, "data", "scenes", "materials", "textures")

n = 64
y, x = np.mgrid[0:n, 0:n].astype(np.float64) + 0.5
tile = (np.floor(x / 16) + np.floor(y / 16)) % 2
# Smooth within a tile (a raised-cosine bump), so JPEG's block quantisation stays small.
bump = 0.5 - 0.5 * np.cos(2 * np.pi * x / 16) * np.cos(2 * np.pi * y / 16)
r = 0.25 + 0.6 * tile * (0.6 + 0.4 * bump)
g = 0.35 + 0.3 * (1 - tile) * bump + 0.2 * tile
b = 0.2 + 0.5 * (1 - tile) * (0.5 + 0.5 * bump)
img = np.clip(np.stack([r, g, b], axis=-1) * 255 + 0.5, 0, 255).astype(np.uint8)
os.makedirs(TEX, exist_ok=True)
grey = ((img.astype(np.float64).mean(axis=2) + 0.5).astype(np.uint8))[..., None]
for name, data, fmt in (("tiles-rgb.jpg", img, mi.Bitmap.PixelFormat.RGB),
                        ("tiles.jpg", grey, mi.Bitmap.PixelFormat.Y)):
    out = os.path.join(TEX, name)
    tmp = out + ".tmp.jpg"
    mi.Bitmap(data, fmt).write(tmp, quality=95)
    os.replace(tmp, out)
    b = mi.Bitmap(out)
    lin = np.array(b.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, srgb_gamma=False),
                   dtype=np.float64)
    print(f"{os.path.relpath(out, ROOT)}: {os.path.getsize(out)} bytes, Mitsuba-decoded linear "
          f"channel means {', '.join(f'{m:.7f}' for m in lin.reshape(-1, 3).mean(axis=0))}")
