"""The package itself: one abi3 extension, documented entry points, version and build."""
import pydoc

import ptlab


def test_extension_is_abi3():
    # One wheel for every CPython >= 3.9: the extension is built against the stable ABI.
    assert ptlab._ptlab.__file__.endswith(".abi3.so"), ptlab._ptlab.__file__


def test_version_and_commit(cli):
    assert cli("--version").stdout.split()[-1] == ptlab.__version__
    assert len(ptlab.GIT_COMMIT) >= 7


def test_help_is_useful():
    text = pydoc.render_doc(ptlab.load, renderer=pydoc.plaintext)
    for word in ("-D", "SceneError", "file:line"):
        assert word in text, word
    text = pydoc.render_doc(ptlab.Scene.render, renderer=pydoc.plaintext)
    for word in ("spp", "sampler", "scheduler", "KeyboardInterrupt", "film_hash", "accumulate",
                 "stderr", "progress"):
        assert word in text, word
    for f in (ptlab.Sampler.points, ptlab.sampler_check, ptlab.compare, ptlab.read_exr,
              ptlab.write_exr, ptlab.experiments.convergence, ptlab.Film):
        assert f.__doc__ and len(f.__doc__) > 80, f


def test_scene_properties(cornell):
    s = ptlab.load(cornell, res=20)
    assert s.resolution == (20, 20) and s.spp == 64
    assert s.path == str(cornell)
    assert "20x20" in repr(s)
