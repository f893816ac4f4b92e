"""Type stubs of the PyO3 extension `semvis._native` (see python/src/lib.rs); use the wrappers in
`semvis` rather than these."""

from os import PathLike
from typing import Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike[str]]

def version() -> str: ...
def read_micrograph(
    path: _Path,
    page: int = 1,
    crop: str = "auto",
    max_pixels: int = ...,
    pixel_size_m: Optional[float] = None,
    resample: Optional[int] = None,
    level: bool = False,
) -> Tuple[npt.NDArray[np.float32], str]: ...
def network(
    heights: npt.NDArray[np.float32],
    nodes: str = "random:1000",
    horizontal: bool = False,
    seed: int = 0,
    counts_only: bool = False,
    algorithm: str = "auto",
) -> Tuple[
    Optional[npt.NDArray[np.uint32]], npt.NDArray[np.uint32], npt.NDArray[np.uint32], str
]: ...
def resample(heights: npt.NDArray[np.float32], longer_side: int) -> npt.NDArray[np.float32]: ...
def vg1d(
    series: npt.NDArray[np.float64], horizontal: bool = False
) -> Tuple[npt.NDArray[np.uint32], npt.NDArray[np.uint32]]: ...
def triad_census(edges: npt.NDArray[np.uint32], n: int, directed: bool = False) -> str: ...
def hurst_series(x: npt.NDArray[np.float64], as_: str = "noise") -> str: ...
def hurst_surface(z: npt.NDArray[np.float32], as_: str = "noise") -> str: ...
def box_counting(
    image: npt.NDArray[np.float32], threshold: Optional[float] = None, invert: bool = False
) -> str: ...
def analyze(
    paths: Sequence[_Path],
    out: _Path,
    options_json: str,
    jobs: int = 0,
    recursive: bool = False,
    force: bool = False,
    follow_links: bool = False,
    specimen_from: str = "prefix",
) -> Tuple[str, str, str]: ...
def preset_options(name: str) -> str: ...
def predict(model_dir: _Path, table: _Path) -> str: ...
