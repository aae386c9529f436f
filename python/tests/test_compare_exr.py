"""ptlab.compare against `ptlab compare --json`; read_exr / write_exr and their provenance."""
import json
import os

import numpy as np
import pytest

import ptlab


@pytest.fixture(scope="module")
def renders(tmp_path_factory, cornell, cli):
    """Two CLI renders of the same 32² scene (different seeds) with their standard errors."""
    d = tmp_path_factory.mktemp("renders")
    out = {}
    for seed in (0, 1):
        o, s = d / f"r{seed}.exr", d / f"r{seed}_se.exr"
        cli("render", cornell, "-D", "res=32", "--spp", "4", "--seed", seed, "--threads", "2",
            "-o", o, "--stderr", s, "--quiet")
        out[seed] = (o, s)
    return out


def test_compare_paths_equal_cli(cli_json, renders):
    (t, ts), (r, rs) = renders[0], renders[1]
    assert ptlab.compare(t, r) == cli_json("compare", t, r, "--json")
    got = ptlab.compare(t, r, ref_stderr=rs, test_stderr=ts)
    assert got == cli_json("compare", t, r, "--ref-stderr", rs, "--test-stderr", ts, "--json")
    assert got["z_frac_gt3"] >= 0 and got["pixels"] == 32 * 32


def test_compare_arrays_equal_paths(renders):
    (t, ts), (r, rs) = renders[0], renders[1]
    arrays = [ptlab.read_exr(p)[0] for p in (t, r, rs, ts)]
    assert ptlab.compare(*arrays) == ptlab.compare(t, r, rs, ts)
    # float64 and non-contiguous inputs are converted, not refused
    a = arrays[0].astype(np.float64)[:, ::-1][:, ::-1]
    assert ptlab.compare(a, arrays[1]) == ptlab.compare(t, r)


def test_compare_errors(renders, tmp_path):
    t = ptlab.read_exr(renders[0][0])[0]
    with pytest.raises(ValueError, match="does not match"):
        ptlab.compare(t, t[:16])
    with pytest.raises(ValueError, match="RGB"):
        ptlab.compare(t[..., 0], t)
    with pytest.raises(ptlab.ImageError, match="nothere.exr"):
        ptlab.compare(tmp_path / "nothere.exr", t)
    bad = tmp_path / "bad.exr"
    bad.write_bytes(b"not an exr")
    with pytest.raises(ptlab.ImageError, match="bad.exr"):
        ptlab.read_exr(bad)


def test_read_exr_has_the_render_provenance(renders, cornell):
    img, meta = ptlab.read_exr(renders[0][0])
    assert img.shape == (32, 32, 3) and img.dtype == np.float32
    for k in ("film_hash", "scene_hash", "sampler", "spp", "seed", "git_commit", "crate_version"):
        assert f"ptlab.{k}" in meta, k
    assert meta["ptlab.spp"] == "4"
    _, st = ptlab.load(cornell, res=32).render(spp=4, threads=1, stats=True)
    assert meta["ptlab.film_hash"] == st["provenance"]["film_hash"]


def test_write_exr_round_trip_and_cli_reads_it(cli_json, cornell, tmp_path):
    img, st = ptlab.load(cornell, res=16).render(spp=2, stats=True)
    p = tmp_path / "w.exr"
    ptlab.write_exr(p, img, metadata={"note": "from python", "n": 3}, provenance=st["provenance"])
    back, meta = ptlab.read_exr(p)
    assert np.array_equal(back, img)
    assert meta["note"] == "from python" and meta["n"] == "3"
    assert meta["ptlab.film_hash"] == st["provenance"]["film_hash"]
    assert meta["ptlab.spp"] == "2" and meta["ptlab.git_commit"] == ptlab.GIT_COMMIT
    assert os.listdir(tmp_path) == ["w.exr"]  # written through a temporary file, renamed
    c = cli_json("compare", p, p, "--json")
    assert c["mse"] == 0 and c == ptlab.compare(p, img)


def test_write_exr_defaults_and_errors(tmp_path):
    a = np.linspace(0, 1, 2 * 3 * 3, dtype=np.float64).reshape(2, 3, 3)
    ptlab.write_exr(tmp_path / "a.exr", a)
    back, meta = ptlab.read_exr(tmp_path / "a.exr")
    assert np.array_equal(back, a.astype(np.float32))
    assert meta["ptlab.crate_version"] == ptlab.__version__
    with pytest.raises(ValueError):
        ptlab.write_exr(tmp_path / "b.exr", np.zeros((2, 3)))
    with pytest.raises(ptlab.ImageError):
        ptlab.write_exr(tmp_path / "no" / "dir" / "c.exr", a)
