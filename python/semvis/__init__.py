"""semvis: SEM micrographs to height fields, 3D visibility networks, fractal measures and
carbide-content predictions, on NumPy arrays and pandas DataFrames, at Rust speed.

Every function is a call into the Rust library (the same code as the ``semvis`` command line,
with the same numbers and the same error messages); the GIL is released while it computes.
Training models needs libtorch and stays on the command line (``semvis train``); predictions from
a saved ``model.json`` do not.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Optional, Sequence, Union

import numpy as np

from . import _native

__all__ = [
    "__version__",
    "__commit__",
    "Micrograph",
    "HeightField",
    "Network",
    "read_micrograph",
    "network",
    "vg1d",
    "triad_census",
    "hurst",
    "box_counting",
    "phase",
    "surface",
    "analyze",
    "predict",
    "DEFAULT_MAX_PIXELS",
]

__version__: str = _native.version()
#: The git commit semvis was built from (``unknown`` outside a git checkout).
__commit__: str = _native.commit()

#: Images declaring more pixels than this are refused unless ``max_pixels`` says otherwise.
DEFAULT_MAX_PIXELS: int = 134_217_728

PathLike = Union[str, "os.PathLike[str]"]


@dataclass
class HeightField:
    """A height field: ``heights`` (2D float32, row = y, column = x, grey levels or the source
    array's unit) and the edge length of a pixel in metres (``None`` when uncalibrated)."""

    heights: np.ndarray
    pixel_size_m: Optional[float] = None

    @classmethod
    def from_array(cls, a: Any, pixel_size_m: Optional[float] = None) -> "HeightField":
        """Wraps a 2D array (kept as it is when it is already C-contiguous float32: no copy)."""
        z = np.asarray(a)
        if z.ndim != 2:
            raise ValueError(f"a height field is 2D, got an array of shape {z.shape}")
        if z.dtype != np.float32 or not z.flags["C_CONTIGUOUS"]:
            z = np.ascontiguousarray(z, dtype=np.float32)
        if not np.isfinite(z).all():
            raise ValueError("the height field holds a non-finite value (NaN or infinity)")
        return cls(z, pixel_size_m)

    @property
    def shape(self) -> tuple:
        return self.heights.shape


@dataclass
class Micrograph(HeightField):
    """A micrograph read from a file, as ``semvis heightfield --json`` describes it."""

    calibration: dict = field(default_factory=dict)
    crop: dict = field(default_factory=dict)
    instrument: Optional[str] = None
    metadata: dict = field(default_factory=dict)


def read_micrograph(
    path: PathLike,
    page: int = 1,
    crop: str = "auto",
    max_pixels: int = DEFAULT_MAX_PIXELS,
    pixel_size_m: Optional[float] = None,
    resample: Optional[int] = None,
    level: bool = False,
) -> Micrograph:
    """Reads a micrograph (TIFF, PNG, JPEG, BMP or .npy) as a calibrated height field.

    ``crop``: ``auto`` (the databar from the metadata, else detected), ``none``, ``bottom:PX`` or
    ``x,y,w,h``. ``resample``: longer side of a block-mean copy. ``pixel_size_m`` overrides the
    calibration. Raises ``OSError`` when the file cannot be read and ``ValueError`` when it is not
    a usable micrograph, with the command line's messages.
    """
    heights, info = _native.read_micrograph(
        os.fspath(path), page, crop, max_pixels, pixel_size_m, resample, level
    )
    meta = json.loads(info)
    return Micrograph(
        heights=heights,
        pixel_size_m=meta.get("pixel_size_m"),
        calibration={
            "source": meta.get("calibration_source"),
            "detail": meta.get("calibration_detail"),
        },
        crop={
            "method": meta.get("crop_method"),
            "xywh": tuple(meta.get("crop_xywh", ())),
            "removed_bottom_rows": meta.get("crop_removed_bottom_rows"),
            "detail": meta.get("crop_detail"),
        },
        instrument=meta.get("instrument"),
        metadata=meta,
    )


def _heights_of(field_or_array: Any) -> np.ndarray:
    if isinstance(field_or_array, HeightField):
        return HeightField.from_array(field_or_array.heights).heights
    return HeightField.from_array(field_or_array).heights


@dataclass
class Network:
    """A visibility network: ``edges`` ((m, 2) uint32, each edge once, ``None`` for
    ``counts_only``), ``degrees`` (uint32 per node), ``node_positions`` ((n, 2) uint32, (row,
    col)), ``density`` (eq. 1 of the article) and ``info`` (everything else: pairs tested, the
    algorithm, the node set)."""

    edges: Optional[np.ndarray]
    degrees: np.ndarray
    node_positions: Optional[np.ndarray]
    density: Optional[float]
    info: dict

    @property
    def n(self) -> int:
        return int(self.degrees.shape[0])

    def triad_census(self) -> dict:
        """The 16 triad counts by type name (undirected census, as ``semvis network --json``)."""
        if self.edges is None:
            raise ValueError("a counts_only network keeps no edges: no triadic census")
        return triad_census(self.edges, self.n)["triad_census"]

    def to_networkx(self):
        """The network as a ``networkx.Graph`` with node attributes row and col (needs networkx)."""
        try:
            import networkx as nx
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("to_networkx needs networkx: pip install networkx") from e
        if self.edges is None:
            raise ValueError("a counts_only network keeps no edges")
        g = nx.Graph()
        if self.node_positions is not None:
            for i, (r, c) in enumerate(self.node_positions.tolist()):
                g.add_node(i, row=r, col=c)
        else:
            g.add_nodes_from(range(self.n))
        g.add_edges_from(self.edges.tolist())
        return g


def network(
    field_or_array: Any,
    nodes: str = "random:1000",
    horizontal: bool = False,
    seed: int = 0,
    resample: Optional[int] = None,
    counts_only: bool = False,
    algorithm: str = "auto",
) -> Network:
    """The exact 3D visibility network of a height field (as ``semvis network``).

    ``nodes``: ``random:N``, ``lattice:RxC``, ``all`` or ``extrema``. ``resample``: the longer side
    of a block-mean copy the network is built on (``None``: full resolution). A C-contiguous
    float32 array is used without a copy.
    """
    z = _heights_of(field_or_array)
    if resample:
        z = _block_mean(z, int(resample))
    edges, degrees, positions, info = _native.network(
        z, nodes, horizontal, seed, counts_only, algorithm
    )
    meta = json.loads(info)
    return Network(edges, degrees, positions, meta.get("density"), meta)


def _block_mean(z: np.ndarray, longer_side: int) -> np.ndarray:
    """The block-mean copy ``semvis`` builds with ``--resample`` (the library's own)."""
    return _native.resample(z, longer_side)


def vg1d(series: Any, horizontal: bool = False) -> Network:
    """The natural (or, with ``horizontal``, horizontal) visibility graph of a 1D series."""
    y = np.ascontiguousarray(np.asarray(series, dtype=np.float64))
    if y.ndim != 1:
        raise ValueError(f"a series is 1D, got an array of shape {y.shape}")
    edges, degrees = _native.vg1d(y, horizontal)
    n = len(y)
    density = 2.0 * len(edges) / (n * (n - 1)) if n >= 2 else None
    return Network(edges, degrees, None, density, {"nodes": n, "edges": len(edges)})


def triad_census(edges: Any, n: int, directed: bool = False) -> dict:
    """Triadic census of a graph of ``n`` nodes given by an (m, 2) array of edges (or arcs, with
    ``directed``): nodes, edges, density, triangles and the 16 counts (``semvis triads --json``)."""
    e = np.ascontiguousarray(np.asarray(edges, dtype=np.int64).reshape(-1, 2))
    if (e < 0).any():
        raise ValueError("edges: node ids are non-negative integers")
    return json.loads(_native.triad_census(e.astype(np.uint32), int(n), directed))


def hurst(x: Any, as_: str = "noise") -> dict:
    """Hurst exponents by calibrated R/S, DFA-1 and the variogram, and D3 = 3 - H (``semvis hurst
    --json``). A 2D array is a surface read by the article's method (rows laid end to end);
    ``as_`` says whether the values are a noise (the article) or a path."""
    a = np.asarray(x)
    if a.ndim == 1:
        return json.loads(_native.hurst_series(np.ascontiguousarray(a, dtype=np.float64), as_))
    if a.ndim == 2:
        return json.loads(_native.hurst_surface(_heights_of(a), as_))
    raise ValueError(f"hurst takes a 1D series or a 2D surface, got shape {a.shape}")


def box_counting(image: Any, threshold: Optional[float] = None, invert: bool = False) -> dict:
    """Box-counting dimension of the binarised image (x3; Otsu's threshold unless given) and
    differential box counting (``semvis fractal --json``)."""
    return json.loads(_native.box_counting(_heights_of(image), threshold, invert))


def surface(field: Any, level: str = "plane", pixel_size_m: Optional[float] = None) -> dict:
    """The surface texture of a height field (a path, read as ``read_micrograph`` reads it; a
    ``HeightField``; or a 2D array) as ``semvis surface --json``: the ISO 25178-2 parameters
    ``sa, sq, ssk, sku, sp, sv, sz`` (height unit: grey levels of a micrograph), ``sdq``,
    ``sdr`` (percent), ``sal`` (µm when the pixel size is known, else pixels), ``str``, ``std``
    (degrees), after the form removal ``level`` (``none``, ``plane``, ``poly:K``), with
    ``psd_slope`` and ``psd_hurst``; plus ``psd``, the radial power spectral density as arrays
    ``frequency`` (1 / lateral unit), ``psd`` (height^2 x lateral unit^2) and ``samples`` (per
    ring). ``pixel_size_m`` overrides the calibration."""
    if isinstance(field, (str, os.PathLike)):
        field = read_micrograph(field, pixel_size_m=pixel_size_m)
    if pixel_size_m is None and isinstance(field, HeightField):
        pixel_size_m = field.pixel_size_m
    report, frequency, psd, samples = _native.surface(_heights_of(field), pixel_size_m, level)
    result = json.loads(report)
    result["psd"] = {"frequency": frequency, "psd": psd, "samples": samples}
    return result


def phase(
    image: Any,
    threshold: str = "otsu",
    invert: bool = False,
    grid: Optional[tuple] = None,
    pixel_size_m: Optional[float] = None,
    preset: str = "default",
    background: Optional[str] = None,
    denoise: Optional[str] = None,
    fill_holes: Optional[bool] = None,
    min_area: Optional[int] = None,
    split: Optional[str] = None,
    **read_options: Any,
) -> dict:
    """The phase analysis of a micrograph (a path, read as ``read_micrograph`` reads it with
    ``read_options``; a ``HeightField``; or a 2D array), as ``semvis phase --json``: area
    fraction, E562 point count, particle statistics; plus ``particle_table``, a pandas DataFrame
    with one row per particle (the columns of ``semvis phase --particles``: centroid, area,
    equivalent diameter, Feret max and min, aspect ratio, perimeter, circularity, touching
    border; micrometre columns when the pixel size is known).

    ``threshold``: ``otsu``, ``multi-otsu:K`` or a grey level; ``invert``: the phase is the
    darkest class; ``grid``: the E562 grid ``(rows, cols)``; ``pixel_size_m`` overrides the
    calibration. The filters as ``semvis phase``'s flags: ``preset`` (``default`` or
    ``carbide``), then ``background`` (``none``, ``poly:K``, ``rolling-ball:R``, ``tophat:R``; R
    in pixels, ``2um`` or ``auto``), ``denoise`` (``none``, ``gaussian:SIGMA``, ``median:R``),
    ``fill_holes``, ``min_area`` (pixels, or ``"0.05um2"``) and ``split`` (``none``, ``watershed``); those given
    beat the preset's."""
    import io

    import pandas as pd

    given = {
        k: v
        for k, v in dict(
            background=background,
            denoise=denoise,
            fill_holes=fill_holes,
            min_area=min_area,
            split=split,
        ).items()
        if v is not None
    }
    filters = json.loads(_native.layered_options(preset, json.dumps(given)))
    name = "array"
    if isinstance(image, (str, os.PathLike)):
        name = os.fspath(image)
        image = read_micrograph(image, pixel_size_m=pixel_size_m, **read_options)
    if pixel_size_m is None and isinstance(image, HeightField):
        pixel_size_m = image.pixel_size_m
    report, csv_text = _native.phase(
        _heights_of(image), name, pixel_size_m, str(threshold), invert, grid,
        filters.get("background", "none"), filters.get("denoise", "none"),
        filters.get("fill_holes", False), str(filters.get("min_area", 0)),
        filters.get("split", "none"),
    )
    result = json.loads(report)
    result["particle_table"] = pd.read_csv(io.StringIO(csv_text))
    return result


def analyze(
    paths: Union[PathLike, Sequence[PathLike]],
    preset: Optional[str] = None,
    jobs: Optional[int] = None,
    out: Optional[PathLike] = None,
    recursive: bool = False,
    force: bool = False,
    follow_links: bool = False,
    specimen_from: str = "prefix",
    **options: Any,
):
    """The whole pipeline over micrographs (files or folders), as ``semvis analyze``: a pandas
    DataFrame with the columns of features.csv, one row per image. The failed and skipped files
    are in ``df.attrs["errors"]`` (a DataFrame: file, stage, message), the batch's counts in
    ``df.attrs["summary"]``.

    ``preset``: ``default`` or ``article``; ``options`` override it, even when equal to the
    default, as options typed on the command line do (``nodes="random:500"``, ``resample=0``,
    ``seed=2``, ``horizontal=True``, ``as_="path"``, ...; the names of ``semvis analyze``'s
    flags, ``pixel_size_m`` for ``--pixel-size``).
    ``out``: keep the result files there (default: a temporary folder, removed after).
    ``follow_links``: enter symbolic links to folders when ``recursive`` (loops are named in the
    errors and not entered; a file reached twice is analysed once).
    ``specimen_from``: how images are grouped into specimens (the ``specimen`` column), as
    ``--specimen-from``: ``prefix``, ``regex:PATTERN`` (a named group ``specimen``), ``folder``
    or ``map:FILE.csv``.
    """
    import pandas as pd

    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    # The options given beat the preset's whatever their value, by the library's one rule
    # (semvis::pipeline::AnalyzeOptions::layered), as on the command line.
    given = {}
    for k, v in options.items():
        if k == "as_":
            k = "hurst_as"
        given[k] = v if isinstance(v, (bool, int, float, type(None))) else str(v)
    opts = _native.layered_options(preset or "default", json.dumps(given))
    tmp = None
    if out is None:
        tmp = tempfile.TemporaryDirectory(prefix="semvis-analyze-")
        out = tmp.name
    try:
        features, errors, counts = _native.analyze(
            [os.fspath(p) for p in paths],
            os.fspath(out),
            opts,
            jobs or 0,
            recursive,
            force,
            follow_links,
            specimen_from,
        )
        df = pd.read_csv(features)
        df.attrs["errors"] = pd.read_csv(errors)
        df.attrs["summary"] = json.loads(counts)
        return df
    finally:
        if tmp is not None:
            tmp.cleanup()


def predict(model_dir: PathLike, table: Any):
    """Predictions of the models saved by ``semvis train --out`` for a table of specimens (a
    DataFrame or a CSV path with the training feature columns): a DataFrame with the columns of
    ``semvis predict`` (specimen when the table has one, prediction, lower, upper, mr, nn, gp,
    in_domain, leverage, outside). Needs no libtorch."""
    import io

    import pandas as pd

    if isinstance(table, (str, os.PathLike)):
        csv_text = _native.predict(os.fspath(model_dir), os.fspath(table))
    else:
        with tempfile.TemporaryDirectory(prefix="semvis-predict-") as d:
            p = os.path.join(d, "table.csv")
            pd.DataFrame(table).to_csv(p, index=False)
            csv_text = _native.predict(os.fspath(model_dir), p)
    df = pd.read_csv(io.StringIO(csv_text), keep_default_na=False, dtype={"specimen": str})
    # pandas may already have read true/false as booleans.
    df["in_domain"] = df["in_domain"].astype(str).str.lower() == "true"
    df["leverage"] = pd.to_numeric(df["leverage"], errors="coerce")
    return df
