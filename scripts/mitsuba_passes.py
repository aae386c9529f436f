"""The render/accumulate loop the reference scripts share (`references.py`,
`docs_references.py`): independent Mitsuba passes with distinct seeds, their mean and the
per-pixel standard error of that mean from the spread of the passes.

RGB mode keeps the first three channels of `mi.render`'s tensor. Multichannel mode (for the
`aov` integrator) keeps every channel of the film's developed bitmap instead - what
Mitsuba's own `mitsuba scene.xml` writes to its EXR: `R, G, B` (the first nested
integrator, from the aov integrator's own pass) then the integrator's `aov_names()`
(`<inner>.R/G/B/A`, then each AOV's channels, e.g. `nn.X`, `depth.y.T`), in that order.
"""
import os
import time


def is_multichannel(scene):
    """True where the scene's integrator has AOV channels (the `aov` integrator)."""
    return len(scene.integrator().aov_names()) > 0


def accumulate(scene, passes, pass_spp, seed0=0, label="", multichannel=False):
    """Renders `passes` passes (seeds seed0..seed0+passes-1) of `pass_spp` samples each.

    Returns (mean, stderr, channel_names, wall_s, cpu_s); mean/stderr are float64 arrays of
    shape (height, width, channels)."""
    import mitsuba as mi
    import numpy as np

    t0 = time.time()
    cpu0 = time.process_time()
    film = scene.sensors()[0].film()
    s = s2 = names = None
    for i in range(passes):
        img = mi.render(scene, seed=seed0 + i, spp=pass_spp)
        if multichannel:
            bmp = film.bitmap()
            names = [f.name for f in bmp.struct_()]
            img = np.array(bmp, dtype=np.float64)
        else:
            names = ["R", "G", "B"]
            img = np.array(img, dtype=np.float64)[..., :3]
        if s is None:
            s, s2 = np.zeros_like(img), np.zeros_like(img)
        s += img
        s2 += img * img
        print(f"  {label}: pass {i + 1}/{passes}", end="\r", flush=True)
    mean = s / passes
    var = np.maximum(s2 / passes - mean * mean, 0.0) * passes / max(passes - 1, 1)
    stderr = np.sqrt(var / passes)
    return mean, stderr, names, time.time() - t0, time.process_time() - cpu0


def write_exr(path, data, names):
    """Writes float32 `data` (h, w, c) atomically: RGB for ["R", "G", "B"], else a
    multichannel EXR with `names` as the channel names."""
    import mitsuba as mi
    import numpy as np

    data = data.astype(np.float32)
    if list(names) == ["R", "G", "B"]:
        bmp = mi.Bitmap(data, mi.Bitmap.PixelFormat.RGB)
    else:
        bmp = mi.Bitmap(data, mi.Bitmap.PixelFormat.MultiChannel, list(names))
    tmp = path + ".tmp.exr"
    bmp.write(tmp)
    os.replace(tmp, path)


def mean_per_channel(mean, names):
    """{channel name: image mean} for the provenance JSON."""
    flat = mean.reshape(-1, mean.shape[-1]).mean(axis=0)
    return {n: float(v) for n, v in zip(names, flat)}
