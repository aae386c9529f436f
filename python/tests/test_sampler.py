"""ptlab.Sampler and the sampler tools against `ptlab sampler points|check|tvalue|discrepancy`."""
import numpy as np
import pytest

import ptlab


def cli_points(cli, *args):
    """`ptlab sampler points --csv` as (n, d) float32 (the CLI prints the f32 values)."""
    lines = cli("sampler", "points", "--csv", *args).stdout.splitlines()
    rows = [line.split(",") for line in lines[1:]]
    assert all(int(r[0]) == i for i, r in enumerate(rows))
    return np.array([[np.float32(x) for x in r[1:]] for r in rows], dtype=np.float32)


POINTS = [
    (dict(name="sobol", randomize="owen", seed=1), dict(n=256, dims=range(0, 4)),
     ["--sampler", "sobol", "--randomize", "owen", "--seed", "1", "--n", "256", "--dims", "1..4"]),
    (dict(name="sobol", randomize="none"), dict(n=64, dims=range(5, 9)),
     ["--sampler", "sobol", "--randomize", "none", "--n", "64", "--dims", "6..9"]),
    (dict(name="sobol", randomize="xor", decorrelation="shuffle", seed=3),
     dict(n=32, dims=range(0, 3), pixel=(5, 9)),
     ["--sampler", "sobol", "--randomize", "xor", "--decorrelation", "shuffle", "--seed", "3",
      "--n", "32", "--dims", "1..3", "--pixel", "5,9"]),
    (dict(name="sobol", dim_map="list:1,5,9"), dict(n=16, dims=3),
     ["--sampler", "sobol", "--dim-map", "list:1,5,9", "--n", "16", "--dims", "1..3"]),
    (dict(name="halton", seed=4), dict(n=100, dims=range(0, 5)),
     ["--sampler", "halton", "--seed", "4", "--n", "100", "--dims", "1..5"]),
    (dict(name="burley", seed=2), dict(n=64, dims=range(0, 6)),
     ["--sampler", "burley", "--seed", "2", "--n", "64", "--dims", "1..6"]),
    (dict(name="stratified", seed=5), dict(n=16, dims=range(0, 4)),
     ["--sampler", "stratified", "--seed", "5", "--n", "16", "--dims", "1..4"]),
    (dict(name="independent", seed=9), dict(n=50, dims=range(0, 3), pixel=(3, 1)),
     ["--sampler", "independent", "--seed", "9", "--n", "50", "--dims", "1..3", "--pixel", "3,1"]),
]


@pytest.mark.parametrize("ctor,call,flags", POINTS)
def test_points_equal_cli(cli, ctor, call, flags):
    pts = ptlab.Sampler(**ctor).points(**call)
    assert pts.dtype == np.float64
    ref = cli_points(cli, *flags)
    assert pts.shape == ref.shape
    # The module widens the kernel's f32 exactly; the CLI prints the shortest f32 repr.
    assert np.array_equal(pts.astype(np.float32), ref)
    assert np.array_equal(pts, pts.astype(np.float32).astype(np.float64))


def test_points_any_dimension_order():
    s = ptlab.Sampler("sobol", randomize="owen", seed=1)
    a = s.points(32, [7, 2, 0])
    b = s.points(32, range(0, 8))
    assert np.array_equal(a, b[:, [7, 2, 0]])


def test_plain_sobol_is_joe_kuo():
    p = ptlab.Sampler("sobol", randomize="none").points(4, 3)
    assert p.tolist() == [[0, 0, 0], [0.5, 0.5, 0.5], [0.25, 0.75, 0.75], [0.75, 0.25, 0.25]]


@pytest.mark.parametrize(
    "ctor,call",
    [
        (dict(name="nope"), None),
        (dict(name="sobol", randomize="bogus"), None),
        (dict(name="stratified"), dict(n=10, dims=2)),  # not a square
        (dict(name="sobol"), dict(n=0, dims=2)),
        (dict(name="sobol"), dict(n=4, dims=[-1])),
        (dict(name="sobol", dim_map="list:0,1"), None),  # dimension maps are 1-based
        (dict(name="burley", randomize="xor"), None),
        (dict(name="sobol"), dict(n=2**32 + 5, dims=1)),
    ],
)
def test_bad_sampler_arguments(ctor, call):
    with pytest.raises(ValueError):
        ptlab.Sampler(**ctor).points(**(call or dict(n=4)))


def test_sampler_check_equals_cli(cli_json):
    got = ptlab.sampler_check(property="a", dims=range(1, 41), sets=[[1, 5, 9], [2, 3]])
    assert got == cli_json("sampler", "check", "--property", "a", "--dims", "1..40",
                           "--set", "1,5,9", "--set", "2,3", "--json")
    got = ptlab.sampler_check(property="a-prime", dims=(3, 12), empirical=False)
    assert got == cli_json("sampler", "check", "--property", "a-prime", "--dims", "3..12",
                           "--json", "--no-empirical")


def test_sampler_check_default_is_the_cli_default(cli_json):
    assert ptlab.sampler_check(property="a", empirical=False) == cli_json(
        "sampler", "check", "--property", "a", "--json", "--no-empirical")


def test_t_value_and_discrepancy_equal_cli(cli_json):
    assert ptlab.t_value((2, 5), m=12) == cli_json("sampler", "tvalue", "--dims", "2,5", "--m", "12", "--json")
    got = ptlab.discrepancy("halton", n=128, dims=3, seed=2)
    assert got == cli_json("sampler", "discrepancy", "--sampler", "halton", "--n", "128", "--dims", "3",
                           "--seed", "2", "--json")
    got = ptlab.discrepancy("sobol", n=64, dims=2, randomize="owen")
    assert got == cli_json("sampler", "discrepancy", "--sampler", "sobol", "--randomize", "owen",
                           "--n", "64", "--dims", "2", "--json")


def test_tool_errors_are_value_errors():
    with pytest.raises(ValueError):
        ptlab.sampler_check(property="b", dims=4)
    with pytest.raises(ValueError):
        ptlab.sampler_check(property="a", dims=range(1, 10, 2))
    with pytest.raises(ValueError):
        ptlab.t_value((1, 2, 3), m=4)
    with pytest.raises(ValueError):
        ptlab.discrepancy("sobol", n=0, dims=2)


def test_lists(cli):
    names = [n for n, _ in ptlab.sampler_list()]
    assert names == [line.split()[0] for line in cli("sampler", "list").stdout.splitlines()]
    scheds = [n for n, _ in ptlab.scheduler_list()]
    assert "dynamic-rows" in scheds and not any(n.startswith("mpi-") for n in scheds)
