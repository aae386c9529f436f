"""ptlab from Python: render Mitsuba 3 scenes into numpy arrays with ptlab's samplers and
schedulers, and use its sampler tools, image comparison and EXR I/O.

    >>> import ptlab
    >>> scene = ptlab.load("data/scenes/cornell-box/scene.xml", res=64)   # -D res=64
    >>> img = scene.render(spp=16, sampler="sobol", threads=2)            # (64, 64, 3) float32
    >>> ptlab.compare(img, "data/references/cornell-box.exr")["relmse"]   # doctest: +SKIP

Every call runs the library code the ``ptlab`` command line runs, so ``scene.render(...)``
gives the pixels (and ``film_hash``) of ``ptlab render`` with the same arguments, and the
dicts are the CLI's ``--json`` output. ``help(ptlab.load)``, ``help(ptlab.Scene.render)``;
details in docs/python.md.
"""

from __future__ import annotations

import json
import os
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _ptlab
from ._ptlab import GIT_COMMIT, ImageError, PtlabError, SceneError, __version__

__all__ = [
    "Film",
    "GIT_COMMIT",
    "ImageError",
    "PtlabError",
    "Sampler",
    "Scene",
    "SceneError",
    "compare",
    "discrepancy",
    "experiments",
    "load",
    "read_exr",
    "sampler_check",
    "sampler_list",
    "scheduler_list",
    "t_value",
    "write_exr",
    "__version__",
]

PathLike = Union[str, "os.PathLike[str]"]
ImageLike = Union[np.ndarray, PathLike]


def _image(width: int, height: int, raw: bytes) -> np.ndarray:
    """(H, W, 3) float32 from the native layer's little-endian bytes (a writable copy)."""
    return np.frombuffer(raw, dtype="<f4").reshape(height, width, 3).astype(np.float32)


def _as_rgb(name: str, a: Any) -> np.ndarray:
    """An (H, W, 3) C-contiguous little-endian float32 array, or ValueError naming `name`."""
    arr = np.asarray(a)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError(f"{name}: expected an (H, W, 3) RGB array, got shape {arr.shape}")
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"{name}: empty image {arr.shape}")
    return np.ascontiguousarray(arr, dtype="<f4")


def _define_value(v: Any) -> str:
    """A -D value as Mitsuba spells it: booleans lower-case, everything else str()."""
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)


def load(path: PathLike, /, **defines: Any) -> "Scene":
    """Load a Mitsuba 3 XML scene.

    Keyword arguments are ``-D name=value`` overrides of the scene's ``$name`` parameters,
    exactly as ``ptlab render -D`` / ``mitsuba -D`` (``res=128`` is ``-D res=128``;
    booleans become ``true``/``false``; ``path`` is positional, so any name is free). The
    overrides are part of the job's identity.

    Raises ``ptlab.SceneError`` with the CLI's message (``file:line: what was expected``)
    when the scene cannot be loaded — a missing file, malformed XML, an unknown plugin or
    parameter, a broken mesh — and ``ValueError`` for invalid parameters.

    >>> scene = ptlab.load("data/scenes/cornell-box/scene.xml", res=64, max_depth=8)
    >>> scene.info()["triangles"]
    32
    """
    pairs = [(str(k), _define_value(v)) for k, v in defines.items()]
    return Scene(_ptlab.load(os.fspath(path), pairs))


class Scene:
    """A loaded scene (``ptlab.load``). Renders reuse its BVH while the resolution and
    ``max_depth`` overrides stay the same."""

    def __init__(self, native: "_ptlab.Scene"):
        self._native = native

    @property
    def path(self) -> str:
        """The scene file."""
        return os.fspath(self._native.path)

    @property
    def resolution(self) -> Tuple[int, int]:
        """The film's ``(width, height)`` as loaded."""
        return tuple(self._native.resolution)  # type: ignore[return-value]

    @property
    def spp(self) -> int:
        """The scene's ``<sampler sample_count>``: ``render``'s default spp."""
        return self._native.spp

    def info(self) -> dict:
        """What ``ptlab info`` prints, as a dict: ``scene``, ``content_hash``, ``defines``,
        ``film`` {width, height, filter}, ``spp``, ``sampler``, ``integrator`` {type,
        max_depth, rr_depth, hide_emitters}, ``meshes``, ``triangles``, ``spheres``,
        ``bsdfs``, ``emitters`` and, for scenes with instances, ``instanced`` {meshes,
        triangles, bytes}."""
        return json.loads(self._native.info_json())

    def render(
        self,
        spp: Optional[int] = None,
        sampler: Optional[str] = None,
        randomize: Optional[str] = None,
        seed: Optional[int] = None,
        scheduler: str = "dynamic-rows",
        threads: Optional[int] = None,
        max_depth: Optional[int] = None,
        accumulate: Optional[Film] = None,
        *,
        decorrelation: Optional[str] = None,
        dim_map: Optional[str] = None,
        res: Optional[Tuple[int, int]] = None,
        stats: bool = False,
        stderr: bool = False,
        progress: Optional[Callable[[int, int], Any]] = None,
        accel: Optional[str] = None,
    ) -> Any:
        """Render and return the image as an (H, W, 3) float32 ``numpy.ndarray``.

        The arguments are ``ptlab render``'s flags of the same names, with its defaults,
        and the result is that command's image bit for bit (equal ``film_hash``):

        * ``spp``: samples per pixel (default: the scene's ``sample_count``);
        * ``sampler``: independent, sobol, burley, stratified, halton, multijitter,
          orthogonal, ldsampler (``sampler_list()``; default: the scene's ``<sampler>``
          with its ``seed``, ``jitter`` and ``strength``, as Mitsuba renders it);
          ``randomize``: sobol none|xor|cp|owen|owen-lk|owen-exact (default owen), halton
          none|permute-digits|owen; ``decorrelation``: sobol none|shuffle|zsobol (default
          shuffle); ``dim_map``: identity | offset:K | list:1,5,9; ``seed`` (default: the
          scene sampler's when it is used, else 0);
        * ``scheduler``: a shared-memory scheduler (``scheduler_list()``), optionally with
          its ``ptlab render`` options in the same string: ``"tile-stack --tile 16
          --order spiral"``, ``"dynamic-rows --chunk 4"``. The image does not depend on it
          nor on ``threads`` (default: all cores);
        * ``max_depth``: override the integrator's max_depth (-1 = unbounded); ``res``:
          ``(width, height)`` override (``--res WxH``);
        * ``accumulate``: a ``ptlab.Film`` to continue: the render adds samples
          ``film.spp .. spp`` to it (same job required) and the result equals a fresh
          ``spp`` render — a convergence curve for the cost of its last point;
        * ``stats=True``: also return the ``--stats`` JSON content as a dict (``format``,
          ``summary``, ``run``, ``provenance`` with ``film_hash``; not the CLI's
          process-level ``resources``);
        * ``stderr=True``: also return the per-pixel standard error of the mean (H, W, 3);
        * ``progress``: called as ``progress(samples_done, samples_total)`` about ten
          times a second and once at the end; an exception it raises stops the render;
        * ``accel``: the triangle acceleration structure, ``"wide"`` (default) or
          ``"cwbvh"`` (``--accel``).

        Returns ``img``, or a tuple ``(img, stderr)``, ``(img, stats)`` or
        ``(img, stderr, stats)``. The GIL is released while rendering; Ctrl-C raises
        ``KeyboardInterrupt`` within a work unit of the pass in flight. Bad arguments
        raise ``ValueError`` with the CLI's message.
        """
        if accumulate is not None and not isinstance(accumulate, Film):
            raise TypeError("accumulate must be a ptlab.Film")
        if res is not None:
            res = (int(res[0]), int(res[1]))
        w, h, rgb, se, st = self._native.render_raw(
            spp=spp,
            sampler=sampler,
            randomize=randomize,
            decorrelation=decorrelation,
            dim_map=dim_map,
            seed=seed,
            scheduler=scheduler,
            threads=threads,
            max_depth=max_depth,
            res=res,
            accumulate=None if accumulate is None else accumulate._native,
            stats=stats,
            stderr=stderr,
            progress=progress,
            accel=accel,
        )
        out: list = [_image(w, h, rgb)]
        if stderr:
            out.append(_image(w, h, se))
        if stats:
            out.append(json.loads(st))
        return out[0] if len(out) == 1 else tuple(out)

    def __repr__(self) -> str:
        return repr(self._native)


class Film:
    """A film that ``Scene.render(..., accumulate=film)`` adds samples to.

    >>> film = ptlab.Film()
    >>> for spp in (1, 2, 4, 8):
    ...     img = scene.render(spp=spp, sampler="sobol", accumulate=film)  # adds spp/2..spp

    Each render continues from the samples the film holds, so the image after
    ``render(spp=8, accumulate=film)`` is bit-identical to a fresh 8-spp render. All renders
    into one film must be the same job (scene, -D overrides, sampler, seed, resolution,
    max_depth); samplers whose points depend on the total spp (stratified, ZSobol) cannot
    accumulate."""

    def __init__(self) -> None:
        self._native = _ptlab.Film()

    @property
    def spp(self) -> int:
        """Samples per pixel the film holds (0 when empty)."""
        return self._native.spp

    @property
    def film_hash(self) -> Optional[str]:
        """``ptlab.film_hash`` of the accumulators: equal hashes = bit-identical renders."""
        return self._native.film_hash

    @property
    def provenance(self) -> Optional[dict]:
        """Provenance of the last render into the film (the EXR's ``ptlab.*`` fields)."""
        p = self._native.provenance_json()
        return None if p is None else json.loads(p)

    def image(self) -> Optional[np.ndarray]:
        """The mean image (H, W, 3) float32, or None when empty."""
        r = self._native.image_raw()
        return None if r is None else _image(*r)

    def stderr(self) -> Optional[np.ndarray]:
        """The per-pixel standard error of the mean (H, W, 3) float32, or None when empty."""
        r = self._native.stderr_raw()
        return None if r is None else _image(*r)

    def clear(self) -> None:
        """Empty the film."""
        self._native.clear()

    def __repr__(self) -> str:
        return repr(self._native)


class Sampler:
    """A sampler as ``ptlab sampler points`` builds it.

    ``Sampler("sobol", randomize="owen", seed=1).points(n=256, dims=range(0, 4))`` is the
    (256, 4) float64 array of ``ptlab sampler points --sampler sobol --randomize owen
    --seed 1 --n 256 --dims 1..4`` (the CLI numbers dimensions from 1, Python from 0: the
    kernel's dimension ``d`` is CLI dimension ``d + 1``). As in the CLI, sobol's per-pixel
    decorrelation defaults to ``none`` here (the plain sequence at every pixel) and the
    sampler is built for ``spp = n`` unless ``spp`` is given.
    """

    def __init__(
        self,
        name: str = "sobol",
        randomize: Optional[str] = None,
        seed: int = 0,
        *,
        decorrelation: Optional[str] = None,
        dim_map: Optional[str] = None,
        spp: Optional[int] = None,
    ):
        self._native = _ptlab.Sampler(name, randomize, decorrelation, dim_map, seed, spp)

    def describe(self) -> str:
        """The sampler's full description (the ``ptlab.sampler`` provenance field)."""
        return self._native.describe()

    def points(
        self, n: int, dims: Union[int, Iterable[int]] = range(0, 2), pixel: Tuple[int, int] = (0, 0)
    ) -> np.ndarray:
        """``n`` points of ``pixel`` in the 0-based dimensions ``dims`` (an iterable, or a
        count D meaning ``range(D)``) as an ``(n, len(dims))`` float64 array (the f32 values
        the kernel draws, widened exactly)."""
        d = list(range(dims)) if isinstance(dims, int) else [int(x) for x in dims]
        if any(x < 0 for x in d):
            raise ValueError(f"dims {d}: dimensions are 0-based, non-negative")
        raw = self._native.points_raw(int(n), d, (int(pixel[0]), int(pixel[1])))
        return np.frombuffer(raw, dtype="<f8").reshape(int(n), len(d)).astype(np.float64)

    def __repr__(self) -> str:
        return repr(self._native)


def _prefixes(dims: Union[int, range, Sequence[int]]) -> Tuple[int, int]:
    """1-based prefix lengths: a count D (1..D), a step-1 range, or (first, last)."""
    if isinstance(dims, int):
        return 1, dims
    if isinstance(dims, range):
        if dims.step != 1 or len(dims) == 0:
            raise ValueError(f"dims {dims}: expected a non-empty range with step 1")
        return dims.start, dims.stop - 1
    first, last = dims
    return int(first), int(last)


def sampler_check(
    property: str = "a",
    dims: Union[int, range, Sequence[int]] = range(1, 1201),
    sets: Iterable[Iterable[int]] = (),
    empirical: bool = True,
) -> dict:
    """Sobol property A (``"a"``) or A' (``"a-prime"``) of the Joe-Kuo table: the dict of
    ``ptlab sampler check --property P --dims FIRST..LAST [--set …] --json``.

    ``dims`` are the prefix lengths to check in Joe-Kuo's 1-based numbering, as on the
    command line: ``range(1, 1201)`` is ``--dims 1..1200``; ``sets`` are explicit 1-based
    dimension sets (``--set 1,5,9``); ``empirical=False`` is ``--no-empirical``.
    Keys: property, prefixes, first_failure, failures, agree, results."""
    first, last = _prefixes(dims)
    s = [[int(d) for d in set_] for set_ in sets]
    return json.loads(_ptlab.sampler_check(property, first, last, s, empirical))


def t_value(dims: Tuple[int, int], m: int) -> dict:
    """t-value of the 2D projection ``dims`` (1-based, as the CLI) of the first 2^m Sobol
    points: ``ptlab sampler tvalue --dims I,J --m M --json`` (keys dims, m, t, profile)."""
    return json.loads(_ptlab.t_value([int(d) for d in dims], int(m)))


def discrepancy(
    sampler: str = "sobol", n: int = 256, dims: int = 2, randomize: Optional[str] = None, seed: int = 0
) -> dict:
    """L2-star and star discrepancy of the first ``n`` points in dimensions 1..``dims``:
    ``ptlab sampler discrepancy --json`` (keys sampler, description, n, dims, l2_star,
    star {lower, upper, method})."""
    return json.loads(_ptlab.discrepancy(sampler, int(n), int(dims), randomize, int(seed)))


def sampler_list() -> list:
    """``ptlab sampler list``: ``(name, description)`` of every sampler."""
    return list(_ptlab.sampler_list())


def scheduler_list() -> list:
    """The schedulers ``Scene.render`` accepts: ``(name, description)``."""
    return list(_ptlab.scheduler_list())


def _image_arg(name: str, img: Optional[ImageLike]) -> Optional[np.ndarray]:
    if img is None:
        return None
    if isinstance(img, (str, os.PathLike)):
        return read_exr(img)[0]
    return _as_rgb(name, img)


def compare(
    test: ImageLike,
    ref: ImageLike,
    ref_stderr: Optional[ImageLike] = None,
    test_stderr: Optional[ImageLike] = None,
) -> dict:
    """Error metrics of ``test`` against ``ref``: the dict ``ptlab compare --json`` prints
    (mse, rmse, relmse, mape, smape, mse_corrected, mean_test, mean_ref, mean_diff,
    mean_diff_se, z_frac_gt3, z_frac_gt5, block_frac_gt4, block_z_max, pixels). Each image
    is an (H, W, 3) array or an EXR path; all must have the test image's size. NaN metrics
    are None, as in the CLI's JSON."""
    t = _image_arg("test", test)
    r = _image_arg("ref", ref)
    rs = _image_arg("ref_stderr", ref_stderr)
    ts = _image_arg("test_stderr", test_stderr)
    for name, a in (("ref", r), ("ref_stderr", rs), ("test_stderr", ts)):
        if a is not None and a.shape != t.shape:
            raise ValueError(
                f"{name}: {a.shape[1]}x{a.shape[0]} does not match the test image "
                f"({t.shape[1]}x{t.shape[0]})"
            )
    h, w = t.shape[:2]
    return json.loads(
        _ptlab.compare(
            w,
            h,
            t.tobytes(),
            r.tobytes(),
            None if ts is None else ts.tobytes(),
            None if rs is None else rs.tobytes(),
        )
    )


def read_exr(path: PathLike) -> Tuple[np.ndarray, dict]:
    """Read the first RGB(A) layer of an EXR (alpha ignored): ``(array (H, W, 3) float32,
    metadata)`` where metadata holds the header's text attributes — for ptlab renders the
    provenance, ``ptlab.film_hash``, ``ptlab.sampler``, ``ptlab.spp``, … as strings.
    Raises ``ptlab.ImageError`` for a missing or unreadable file."""
    w, h, raw, attrs = _ptlab.read_exr(os.fspath(path))
    return _image(w, h, raw), dict(attrs)


def write_exr(
    path: PathLike,
    array: Any,
    metadata: Optional[Mapping[str, Any]] = None,
    provenance: Optional[Mapping[str, Any]] = None,
) -> None:
    """Write an (H, W, 3) image as f32 RGB EXR (ZIP), atomically (temporary file, rename),
    as ``ptlab render`` does. ``metadata`` entries become text attributes as given (values
    that are not strings as JSON); ``provenance`` — e.g. ``stats["provenance"]`` of a
    render or ``film.provenance`` — becomes the CLI's ``ptlab.<key>`` attributes.
    ``ptlab.git_commit`` and ``ptlab.crate_version`` are added when absent."""
    a = _as_rgb("array", array)
    attrs = {}
    for k, v in (provenance or {}).items():
        attrs[f"ptlab.{k}"] = v
    attrs.update(metadata or {})
    pairs = [(str(k), v if isinstance(v, str) else json.dumps(v)) for k, v in attrs.items()]
    _ptlab.write_exr(os.fspath(path), a.shape[1], a.shape[0], a.tobytes(), pairs)


from . import experiments  # noqa: E402  (imports the names above)
