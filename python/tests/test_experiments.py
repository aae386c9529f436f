"""ptlab.experiments runs the experiment binaries and returns their rows."""
import csv
import json

import numpy as np
import pytest

import ptlab
from ptlab import experiments

TINY = """
[tiny]
scenes = ["cornell-box"]
max_spp = 4
replicates = 2
downsample = 4
threads = 2
fit_min_spp = 1

[[tiny.samplers]]
name = "independent"

[[tiny.samplers]]
name = "sobol"
randomize = "owen"
"""


def test_convergence_rows(tmp_path, root):
    cfg = tmp_path / "conv.toml"
    cfg.write_text(TINY)
    out = tmp_path / "out"
    rows = experiments.convergence(profile="tiny", out=out, config=cfg, root=root, as_dataframe=False)
    with open(out / "results" / "convergence" / "tiny.csv", newline="") as f:
        raw = list(csv.DictReader(f))
    # 1 scene × 2 samplers × 2 seeds × spp 1, 2, 4
    assert len(rows) == len(raw) == 12
    assert {r["sampler"] for r in rows} == {"independent", "sobol-owen"}
    assert all(isinstance(r["mse"], float) and r["mse"] > 0 for r in rows)
    assert [r["spp"] for r in rows[:3]] == [1, 2, 4]
    assert rows[0]["scene"] == raw[0]["scene"] == "cornell-box"
    slopes = experiments.convergence(profile="tiny", out=out, config=cfg, root=root,
                                     table="slopes", as_dataframe=False)
    assert slopes and "slope" in slopes[0]


def test_convergence_row_equals_a_render_from_python(tmp_path, root):
    """A row of the experiment is what Scene.render + compare give for the same job: the
    scene at its reference's -D parameters, rendered at 1/4 resolution, against the
    reference box-filtered 4×4 (as experiments/common does)."""
    cfg = tmp_path / "conv.toml"
    cfg.write_text(TINY.replace("replicates = 2", "replicates = 1"))
    rows = experiments.convergence(profile="tiny", out=tmp_path / "o", config=cfg, root=root,
                                   as_dataframe=False)
    row = next(r for r in rows if r["sampler"] == "sobol-owen" and r["spp"] == 4)
    refs = root / "data" / "references"
    params = json.loads((refs / "cornell-box.json").read_text())["scene_params"]
    ref = ptlab.read_exr(refs / "cornell-box.exr")[0].astype(np.float64)
    h, w = ref.shape[0] // 4, ref.shape[1] // 4
    ref4 = ref.reshape(h, 4, w, 4, 3).mean(axis=(1, 3)).astype(np.float32)
    scene = ptlab.load(root / "data" / "scenes" / "cornell-box" / "scene.xml", **params)
    img = scene.render(spp=4, sampler="sobol", randomize="owen", seed=row["seed"], res=(w, h), threads=2)
    assert (row["width"], row["height"]) == (w, h)
    assert ptlab.compare(img, ref4)["mse"] == pytest.approx(row["mse"], rel=2e-6)


def test_convergence_dataframe_when_pandas(tmp_path, root):
    pd = pytest.importorskip("pandas")
    cfg = tmp_path / "conv.toml"
    cfg.write_text(TINY.replace("replicates = 2", "replicates = 1"))
    df = experiments.convergence(profile="tiny", out=tmp_path / "o", config=cfg, root=root)
    assert isinstance(df, pd.DataFrame) and len(df) == 6
    assert list(df.columns[:4]) == ["scene", "sampler", "seed", "spp"]


def test_experiment_errors(tmp_path, root):
    with pytest.raises(ValueError, match="unknown experiment"):
        experiments.run("nope", root=root)
    with pytest.raises(ptlab.experiments.subprocess.CalledProcessError) as e:
        experiments.convergence(profile="missing", out=tmp_path, root=root, quiet=True)
    assert "no profile `missing`" in e.value.stderr
    with pytest.raises(FileNotFoundError, match="checkout"):
        experiments.find_root(tmp_path)
