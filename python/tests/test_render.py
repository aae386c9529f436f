"""Scene.load / info / render against `ptlab render` and `ptlab info`."""
import json
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import ptlab

# (ptlab render flags, Scene.render kwargs, load defines) describing the same job.
JOBS = [
    (["--spp", "3", "--res", "48x40", "--threads", "2"], dict(spp=3, res=(48, 40), threads=2), {}),
    (
        ["--spp", "4", "--sampler", "sobol", "--randomize", "owen", "--seed", "7",
         "--scheduler", "tile-stack", "--tile", "16", "--order", "spiral", "--threads", "2"],
        dict(spp=4, sampler="sobol", randomize="owen", seed=7,
             scheduler="tile-stack --tile 16 --order spiral", threads=2),
        {"res": 32},
    ),
    (
        ["--spp", "5", "--sampler", "halton", "--max-depth", "3", "--threads", "1",
         "--scheduler", "static-tiles"],
        dict(spp=5, sampler="halton", max_depth=3, threads=1, scheduler="static-tiles"),
        {"res": 24, "max_depth": 5},
    ),
    (
        ["--spp", "4", "--sampler", "sobol", "--decorrelation", "zsobol", "--dim-map",
         "offset:3", "--threads", "2"],
        dict(spp=4, sampler="sobol", decorrelation="zsobol", dim_map="offset:3", threads=2),
        {"res": 16},
    ),
]


@pytest.mark.parametrize("flags,kwargs,defines", JOBS)
def test_render_equals_cli_bit_for_bit(cli, cornell, tmp_path, flags, kwargs, defines):
    """The module's image, standard error and film hash are `ptlab render`'s of the same job."""
    out, se, st = tmp_path / "o.exr", tmp_path / "se.exr", tmp_path / "st.json"
    dflags = [a for k, v in defines.items() for a in ("-D", f"{k}={v}")]
    cli("render", cornell, *dflags, *flags, "-o", out, "--stderr", se, "--stats", st, "--quiet")
    cli_stats = json.loads(st.read_text())
    scene = ptlab.load(cornell, **defines)
    img, err, stats = scene.render(**kwargs, stderr=True, stats=True)
    assert stats["provenance"]["film_hash"] == cli_stats["provenance"]["film_hash"]
    ref, meta = ptlab.read_exr(out)
    assert meta["ptlab.film_hash"] == stats["provenance"]["film_hash"]
    assert img.dtype == np.float32 and img.shape == ref.shape
    assert np.array_equal(img, ref)
    assert np.array_equal(err, ptlab.read_exr(se)[0])
    for k in ("scene_hash", "sampler", "spp", "seed", "width", "height", "max_depth", "nonfinite"):
        assert stats["provenance"][k] == cli_stats["provenance"][k], k
    assert stats["format"] == cli_stats["format"]
    # The same --stats document: same keys (pass sizes are timed, so unit counts may differ).
    assert set(stats) == set(cli_stats) - {"resources"}
    assert set(stats["summary"]) == set(cli_stats["summary"])
    assert set(stats["run"]) == set(cli_stats["run"])
    assert stats["summary"]["total_samples"] == cli_stats["summary"]["total_samples"]


def test_image_independent_of_scheduler_and_threads(cornell):
    scene = ptlab.load(cornell, res=32)
    hashes = {
        scene.render(spp=4, sampler="sobol", scheduler=s, threads=t, stats=True)[1]["provenance"]["film_hash"]
        for s, t in [("dynamic-rows", 1), ("work-stealing", 2), ("dynamic-pixels --chunk 7", 2),
                     ("balanced-rows", 2)]
    }
    assert len(hashes) == 1


def test_accumulate_continues_to_a_fresh_render(cornell):
    """A film rendered to 1, 2, 4, 6 spp in steps holds exactly a fresh 6-spp render."""
    scene = ptlab.load(cornell, res=24)
    film = ptlab.Film()
    assert film.spp == 0 and film.image() is None
    for spp in (1, 2, 4, 6):
        img = scene.render(spp=spp, sampler="sobol", seed=2, threads=2, accumulate=film)
        assert film.spp == spp
    fresh, st = scene.render(spp=6, sampler="sobol", seed=2, threads=1, stats=True)
    assert film.film_hash == st["provenance"]["film_hash"]
    assert np.array_equal(img, fresh) and np.array_equal(film.image(), fresh)
    assert film.stderr().shape == fresh.shape
    with pytest.raises(ValueError, match="seed"):
        scene.render(spp=8, sampler="sobol", seed=3, accumulate=film)
    with pytest.raises(ValueError, match="already holds 6"):
        scene.render(spp=4, sampler="sobol", seed=2, accumulate=film)
    strat = ptlab.Film()
    scene.render(spp=4, sampler="stratified", accumulate=strat)
    with pytest.raises(ValueError, match="depend on the total spp"):
        scene.render(spp=16, sampler="stratified", accumulate=strat)


def test_progress_callback(cornell):
    scene = ptlab.load(cornell, res=16)
    calls = []
    scene.render(spp=8, threads=2, progress=lambda done, total: calls.append((done, total)))
    assert calls and calls[-1] == (16 * 16 * 8, 16 * 16 * 8)
    assert all(a[0] <= b[0] for a, b in zip(calls, calls[1:]))

    class Stop(Exception):
        pass

    def stop(done, total):
        raise Stop()

    with pytest.raises(Stop):
        ptlab.load(cornell, res=128).render(spp=100000, threads=1, progress=stop)


def test_gil_released_while_rendering(cornell):
    """Python code keeps running in another thread while a render is in flight."""
    scene = ptlab.load(cornell, res=64)
    scene.render(spp=1, threads=1)  # builds the BVH outside the measured part
    done = threading.Event()
    t = threading.Thread(target=lambda: (scene.render(spp=64, threads=1), done.set()))
    ticks = 0
    t.start()
    while not done.is_set() and t.is_alive():
        ticks += 1
        time.sleep(0)
    t.join()
    assert ticks > 1000, ticks


CHILD = r"""
import signal, sys, ptlab
# Python installs its KeyboardInterrupt handler only where SIGINT is not ignored at start-up,
# and a test command launched in the background (`cmd &` in a script, nohup) starts with it
# ignored: give the child the handler an interactive session has.
signal.signal(signal.SIGINT, signal.default_int_handler)
scene = ptlab.load(sys.argv[1], res=128)
film = ptlab.Film()
scene.render(spp=2, sampler="sobol", accumulate=film)
before = film.film_hash
def progress(done, total):
    if not progress.said:
        print("rendering", flush=True); progress.said = True
progress.said = False
try:
    scene.render(spp=1_000_000, sampler="sobol", threads=1, progress=progress, accumulate=film)
    print("finished")
except KeyboardInterrupt:
    print("KeyboardInterrupt", film.spp, film.film_hash == before, flush=True)
"""


def test_ctrl_c_raises_keyboard_interrupt_within_a_pass(cornell):
    """SIGINT during a render that would take hours raises KeyboardInterrupt promptly, and
    the film it was accumulating into keeps exactly what it held before the call."""
    p = subprocess.Popen([sys.executable, "-c", CHILD, str(cornell)], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "rendering"
    time.sleep(0.3)
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    try:
        out, _ = p.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        p.kill()  # never leave a million-spp render running behind the test suite
        p.communicate()
        raise
    assert out.strip() == "KeyboardInterrupt 2 True"
    assert p.returncode == 0
    assert time.monotonic() - t0 < 10  # one work unit (a row), not the million-spp job


def test_info_equals_ptlab_info(cli, cornell):
    text = cli("info", cornell, "-D", "res=40").stdout
    lines = dict(line.split(None, 1) for line in text.splitlines() if line.strip())
    info = ptlab.load(cornell, res=40).info()
    assert lines["content"] == f"hash {info['content_hash']}"
    f = info["film"]
    assert lines["film"] == f"{f['width']}x{f['height']} {f['filter']}"
    assert lines["spp"] == f"{info['spp']} ({info['sampler']})"
    i = info["integrator"]
    assert lines["integrator"] == (
        f"path max_depth={i['max_depth']} rr_depth={i['rr_depth']} "
        f"hide_emitters={str(i['hide_emitters']).lower()}"
    )
    assert lines["meshes"] == f"{info['meshes']} ({info['triangles']} triangles)"
    for k in ("spheres", "bsdfs", "emitters"):
        assert lines[k] == str(info[k])
    assert info["defines"] == ["res=40"]


BAD_SCENES = {
    "unknown_plugin": """<scene version="3.0.0">
    <bsdf type="diffuse" id="a"/>
    <shape type="teapot"/>
</scene>""",
    "bad_xml": """<scene version="3.0.0">
    <integrator type="path">
</scene>""",
    "bad_value": """<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="eight"/></integrator>
</scene>""",
}


@pytest.mark.parametrize("name", sorted(BAD_SCENES))
def test_scene_errors_carry_the_cli_message(cli, tmp_path, name):
    xml = tmp_path / f"{name}.xml"
    xml.write_text(BAD_SCENES[name])
    p = cli("info", xml, check=False)
    assert p.returncode == 1
    msg = p.stderr.strip().removeprefix("error: ")
    with pytest.raises(ptlab.SceneError) as e:
        ptlab.load(xml)
    assert str(e.value) == msg
    assert str(xml) in msg and ":" in msg
    assert isinstance(e.value, ptlab.PtlabError)


def test_any_define_name_is_free(cornell):
    """`path` is positional-only, so even a scene parameter called `path` can be overridden."""
    s = ptlab.load(cornell, path="x", res=8)
    assert s.info()["defines"] == ["path=x", "res=8"]


def test_missing_scene_is_a_scene_error(tmp_path):
    with pytest.raises(ptlab.SceneError, match="missing.xml"):
        ptlab.load(tmp_path / "missing.xml")


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(spp=0), "spp must be at least 1"),
        (dict(sampler="sobolt"), "sobolt"),
        (dict(sampler="sobol", randomize="owne"), "owne"),
        (dict(scheduler="dynamic-row"), "dynamic-row"),
        (dict(scheduler="dynamic-rows --tile 4"), "--tile"),
        (dict(scheduler="mpi-master-worker"), "mpiexec"),
        (dict(threads=0), "threads"),
        (dict(res=(0, 4)), "res"),
        (dict(dim_map="shift:3"), "dim_map"),
        (dict(sampler="stratified", spp=5), "square"),
    ],
)
def test_bad_render_arguments_are_value_errors(cornell, kwargs, match):
    with pytest.raises(ValueError, match=match):
        ptlab.load(cornell, res=8).render(**kwargs)


def test_defaults_are_the_cli_defaults(cli, cornell, tmp_path):
    """`scene.render()` is `ptlab render` with no flags (the scene's spp, independent, seed 0)."""
    st = tmp_path / "st.json"
    cli("render", cornell, "-D", "res=16", "-D", "spp=3", "-o", tmp_path / "o.exr", "--stats", st, "--quiet")
    _, stats = ptlab.load(cornell, res=16, spp=3).render(stats=True)
    assert stats["provenance"]["film_hash"] == json.loads(st.read_text())["provenance"]["film_hash"]
    assert stats["provenance"]["spp"] == 3
