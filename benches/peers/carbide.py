"""Peer carbide pipelines (scikit-image) on the artefact set of `make validate`, and their
whole-process times against `semvis phase --preset carbide` in the same run.

    python benches/peers/carbide.py DIR --out DIR/peers.json      # results for semvis validate
    python benches/peers/carbide.py DIR --time IMAGE.tif          # whole-process times

DIR is written by `semvis synth DIR --artefact-set` (1024x768 scanned rows above an FEI databar).
The pipelines are the ones of ../shared/notes/carbide-artefacts.md, written as a metallurgist
would write them with scikit-image:

- `scikit-image Otsu`: Otsu's threshold, 8-connected particles.
- `scikit-image carde-like`: Gaussian (variance 1), white top-hat by a disk of radius 30, Otsu,
  fill holes, particles of at least 3 pixels (carde 0.2.1's `segment_otsu` recipe).
- `scikit-image ImageJ-like`: ImageJ's Subtract Background at radius 50 as ImageJ runs it (3x3
  mean, 4x block-minimum shrink, a ball of radius 12.5, bilinear enlarge), Gaussian sigma 1,
  Otsu, fill holes, at least 3 pixels, distance-transform watershed from h-maxima of 0.5 px.
"""

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

SCANNED_ROWS = 768
PIPELINES = ["scikit-image Otsu", "scikit-image carde-like", "scikit-image ImageJ-like"]


def read(path):
    import tifffile

    return tifffile.imread(path).astype(float)[:SCANNED_ROWS]


def count(mask):
    import numpy as np
    from scipy import ndimage as ndi

    return int(ndi.label(mask, structure=np.ones((3, 3)))[1])


def plain_otsu(z):
    from skimage.filters import threshold_otsu

    m = z > threshold_otsu(z)
    return m, count(m), False


def carde_like(z):
    from scipy import ndimage as ndi
    from skimage.filters import gaussian, threshold_otsu
    from skimage.morphology import disk, remove_small_objects, white_tophat

    s = gaussian(z, sigma=1.0, preserve_range=True)
    t = white_tophat(s, disk(30))
    m = t > threshold_otsu(t)
    m = ndi.binary_fill_holes(m)
    m = remove_small_objects(m, max_size=2, connectivity=2)
    return m, count(m), False


def imagej_background(z, radius=50.0):
    import numpy as np
    from scipy import ndimage as ndi
    from skimage.restoration import rolling_ball
    from skimage.transform import resize

    shrink = 4
    smooth = ndi.uniform_filter(z, 3, mode="nearest")
    h, w = smooth.shape
    hh, ww = -(-h // shrink), -(-w // shrink)
    pad = np.pad(smooth, ((0, hh * shrink - h), (0, ww * shrink - w)), mode="edge")
    small = pad.reshape(hh, shrink, ww, shrink).min(axis=(1, 3))
    bg_small = rolling_ball(small, radius=radius / shrink)
    return resize(bg_small, (hh * shrink, ww * shrink), order=1, preserve_range=True)[:h, :w]


def imagej_like(z):
    import numpy as np
    from scipy import ndimage as ndi
    from skimage.filters import gaussian, threshold_otsu
    from skimage.morphology import h_maxima, remove_small_objects
    from skimage.segmentation import watershed

    flat = z - imagej_background(z)
    s = gaussian(flat, sigma=1.0, preserve_range=True)
    m = s > threshold_otsu(s)
    m = ndi.binary_fill_holes(m)
    m = remove_small_objects(m, max_size=2, connectivity=2)
    d = ndi.distance_transform_edt(m)
    markers = ndi.label(h_maxima(d, 0.5), structure=np.ones((3, 3)))[0]
    labels = watershed(-d, markers, mask=m, connectivity=2, watershed_line=True)
    return m, int(labels.max()), True


RUN = {
    "scikit-image Otsu": plain_otsu,
    "scikit-image carde-like": carde_like,
    "scikit-image ImageJ-like": imagej_like,
}


def results(folder):
    out = {"pipelines": PIPELINES, "results": {}}
    for tif in sorted(Path(folder).glob("*.tif")):
        z = read(tif)
        row = {}
        for name in PIPELINES:
            mask, particles, splits = RUN[name](z)
            row[name] = {
                "area_fraction": float(mask.mean()),
                "particles": particles,
                "splits": splits,
            }
        out["results"][tif.name] = row
        print(tif.name, {k: round(100 * v["area_fraction"], 2) for k, v in row.items()},
              file=sys.stderr)
    return out


def timed(cmd, repeats):
    best = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        dt = time.perf_counter() - t0
        best = dt if best is None else min(best, dt)
    return best


def times(image, semvis, repeats):
    """Whole-process seconds (best of `repeats`) of each pipeline and of semvis, same run."""
    rows = {
        "semvis phase --preset carbide": timed(
            [semvis, "phase", str(image), "--preset", "carbide", "--json"], repeats),
        "semvis phase (plain Otsu)": timed([semvis, "phase", str(image), "--json"], repeats),
    }
    for name in PIPELINES:
        rows[name] = timed([sys.executable, __file__, "--one", name, str(image)], repeats)
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("path", help="the artefact set's folder (or, with --one/--time, an image)")
    ap.add_argument("--out", help="write the pipelines' results as JSON here")
    ap.add_argument("--time", metavar="IMAGE", help="whole-process times on this image")
    ap.add_argument("--semvis", default="target/release/semvis")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--one", metavar="PIPELINE", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.one:
        mask, particles, _ = RUN[a.one](read(a.path))
        print(json.dumps({"area_fraction": float(mask.mean()), "particles": particles}))
        return
    if a.time:
        t = times(a.time, a.semvis, a.repeats)
        base = t["semvis phase --preset carbide"]
        for name, secs in t.items():
            print(f"| {name} | {secs:.3f} s | {secs / base:.1f}x |")
        if a.out:
            Path(a.out).write_text(json.dumps(t, indent=1))
        return
    r = results(a.path)
    text = json.dumps(r, indent=1)
    if a.out:
        tmp = Path(a.out + ".tmp")
        tmp.write_text(text)
        tmp.replace(a.out)
    else:
        print(text)


if __name__ == "__main__":
    main()
