"""The peers' side of the benchmarks: one workload per call, run as a whole process by run.py.

Usage: python peer.py TASK ARGS...   (prints one JSON object; `compute_s` is the in-process time of
the work itself, excluding imports and input reading, which are in the whole-process time).

Tasks (each reads the same input file semvis reads):
  ts2vg SERIES.npy natural|horizontal counts|edges
  igraph_triangles EDGES.txt N     igraph_census EDGES.txt N     nx_census EDGES.txt N
  nolds_rs SERIES.npy              nolds_dfa SERIES.npy
  gplearn TABLE.csv SEED           sk_mr TABLE.csv               sk_nn TABLE.csv SEED
  numpy_vis FIELD.npy              (the definition of the 3D network, all pairs, in NumPy)
  gdal_vis FIELD.npy               (GDAL's viewshed from every cell; run under the python with osgeo)
  wbw_vis FIELD.npy                (whitebox_workflows' visibility_index: every cell a station)
  skimage_phase FIELD.npy otsu|multi-otsu:K [uint8|float32]   (scikit-image: threshold, label, regionprops)
  rsciio_metadata FILE.tif PAGE    (RosettaSciIO's TIFF reader: its metadata mapping, the axes, and the
                                   vendor records the comparison's notes cite)
  surfalize_surface FIELD.npy STEP_UM none|plane|poly:K   (surfalize: ISO 25178-2 texture parameters)
  read_export tiff|gsf|sdf|surfalize-sdf FILE REF.npy   (a height-field export of `semvis heightfield`
                                   read by tifffile, gsffile, sdfio or surfalize: shape, pixel size,
                                   heights against the float32 .npy of the same run)
"""
import json
import sys
import time

import numpy as np


def out(**kw):
    print(json.dumps(kw))


def ts2vg_task(path, crit, mode):
    import ts2vg

    y = np.load(path)
    cls = ts2vg.NaturalVG if crit == "natural" else ts2vg.HorizontalVG
    t = time.perf_counter()
    if mode == "counts":
        g = cls()
        g.build(y, only_degrees=True)
        edges = int(np.asarray(g.degrees).sum()) // 2
    else:
        g = cls()
        g.build(y)
        edges = len(g.edges)
    out(nodes=len(y), edges=edges, compute_s=time.perf_counter() - t)


def ts2vg_arbitrate(path, semvis_edges):
    """Diffs ts2vg's NVG edge set against semvis' edge list and decides every disagreeing pair (up
    to 200) by the definition in exact rational arithmetic (fractions of the float64 values)."""
    from fractions import Fraction
    import ts2vg

    y = np.load(path)
    g = ts2vg.NaturalVG()
    g.build(y)
    a = {(min(u, v), max(u, v)) for u, v in g.edges}
    e = np.loadtxt(semvis_edges, dtype=np.int64, ndmin=2)
    b = set(zip(np.minimum(e[:, 0], e[:, 1]).tolist(), np.maximum(e[:, 0], e[:, 1]).tolist()))

    def visible(i, j):
        # float slack first; exact fractions only where the float answer is within rounding
        k = np.arange(i + 1, j)
        line = y[j] + (y[i] - y[j]) * (j - k) / (j - i)
        slack = line - y[k]
        tol = 1e-9 * (np.abs(line) + np.abs(y[k]) + 1e-300)
        if np.any(slack < -tol):
            return False
        yi, yj = Fraction(float(y[i])), Fraction(float(y[j]))
        return all(Fraction(float(y[kk])) < yj + (yi - yj) * Fraction(j - kk, j - i)
                   for kk in k[slack <= tol].tolist())

    only_t, only_s = sorted(a - b), sorted(b - a)
    semvis_right = sum(not visible(*p) for p in only_t[:100]) + sum(visible(*p) for p in only_s[:100])
    out(only_ts2vg=len(only_t), only_semvis=len(only_s), decided=min(len(only_t), 100) +
        min(len(only_s), 100), semvis_right=semvis_right)


def read_igraph(path, n):
    import igraph as ig

    g = ig.Graph.Read_Edgelist(path, directed=False)
    if g.vcount() < n:
        g.add_vertices(n - g.vcount())
    g.simplify()
    return g


def igraph_triangles(path, n):
    g = read_igraph(path, int(n))
    t = time.perf_counter()
    trans = g.transitivity_undirected()
    deg = np.asarray(g.degree(), dtype=np.float64)
    triples = float((deg * (deg - 1) / 2).sum())
    # transitivity = 3 T / (connected triples), so T follows (exact to rounding at these sizes)
    tri = int(round(trans * triples / 3)) if triples > 0 else 0
    dt = time.perf_counter() - t
    # exact connected-triple count (Python integers), for checking a census igraph cannot finish
    exact_triples = sum(d * (d - 1) // 2 for d in g.degree())
    out(nodes=g.vcount(), edges=g.ecount(), triangles=tri, triples=str(exact_triples), compute_s=dt)


CENSUS = ["003", "012", "102", "021D", "021U", "021C", "111D", "111U",
          "030T", "030C", "201", "120D", "120U", "120C", "210", "300"]


def igraph_census(path, n):
    import warnings

    g = read_igraph(path, int(n))
    t = time.perf_counter()
    with warnings.catch_warnings():
        # igraph warns that an undirected graph is read as every edge a mutual dyad: what we want
        warnings.simplefilter("ignore")
        c = g.triad_census()
    dt = time.perf_counter() - t
    census = {k: str(int(v)) for k, v in zip(CENSUS, list(c))}
    out(nodes=g.vcount(), edges=g.ecount(), triad_census=census, compute_s=dt)


def nx_census(path, n):
    import networkx as nx

    g = nx.read_edgelist(path, nodetype=int)
    g.add_nodes_from(range(int(n)))
    d = g.to_directed()  # every edge a mutual dyad, as in semvis' undirected census
    t = time.perf_counter()
    c = nx.triadic_census(d)
    dt = time.perf_counter() - t
    out(nodes=d.number_of_nodes(), edges=g.number_of_edges(),
        triad_census={k: str(int(c[k])) for k in CENSUS}, compute_s=dt)


def rs_windows(n):
    # semvis' R/S windows: powers of two from 16 to min(N/4, 2^15)
    hi = min(n // 4, 1 << 15)
    return [1 << k for k in range(4, 40) if (1 << k) <= hi]


def dfa_scales(n):
    # semvis' DFA scales: round(2^(k/2)) from 16 to N/4
    s = sorted({int(round(2 ** (k / 2))) for k in range(128)})
    return [v for v in s if 16 <= v <= n // 4]


def nolds_rs(path):
    import nolds

    x = np.load(path)
    t = time.perf_counter()
    h = nolds.hurst_rs(x, nvals=rs_windows(len(x)), fit="poly", corrected=True)
    out(len=len(x), hurst=float(h), compute_s=time.perf_counter() - t)


def nolds_dfa(path):
    import nolds

    x = np.load(path)
    t = time.perf_counter()
    h = nolds.dfa(x, nvals=dfa_scales(len(x)), overlap=False, order=1, fit_trend="poly",
                  fit_exp="poly")
    out(len=len(x), hurst=float(h), compute_s=time.perf_counter() - t)


def read_table(path):
    import csv

    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    cols = list(rows[0].keys())
    feats = [next(c for c in cols if c.startswith(f"x{j}_")) for j in range(1, 7)]
    target = next(c for c in cols if c.startswith("y_"))
    x = np.array([[float(r[c]) for c in feats] for r in rows])
    y = np.array([float(r[target]) for r in rows])
    return x, y


def r2_mse(y, p):
    res = float(((y - p) ** 2).sum())
    tot = float(((y - y.mean()) ** 2).sum())
    return 1 - res / tot, res / len(y)


def gplearn_task(path, seed):
    from gplearn.genetic import SymbolicRegressor

    x, y = read_table(path)
    t = time.perf_counter()
    # The article's Table 2: population 500, 100 generations, crossover 0.6, reproduction 0.4
    # (no mutation), tournament 7, initial depth 2..6, + - * /; no parsimony pressure (Koza).
    m = SymbolicRegressor(population_size=500, generations=100, tournament_size=7,
                          init_depth=(2, 6), init_method="half and half",
                          function_set=("add", "sub", "mul", "div"), metric="mse",
                          p_crossover=0.6, p_subtree_mutation=0.0, p_hoist_mutation=0.0,
                          p_point_mutation=0.0, parsimony_coefficient=0.0,
                          random_state=int(seed), n_jobs=1)
    m.fit(x, y)
    p = m.predict(x)
    dt = time.perf_counter() - t
    r2, mse = r2_mse(y, p)
    out(r2=r2, mse=mse, formula=str(m._program), compute_s=dt)


def sk_mr(path):
    from sklearn.linear_model import LinearRegression

    x, y = read_table(path)
    t = time.perf_counter()
    m = LinearRegression().fit(x, y)
    p = m.predict(x)
    dt = time.perf_counter() - t
    r2, mse = r2_mse(y, p)
    out(r2=r2, mse=mse, intercept=float(m.intercept_), coefficients=[float(c) for c in m.coef_],
        compute_s=dt)


def sk_nn(path, seed):
    from sklearn.neural_network import MLPRegressor

    x, y = read_table(path)
    t = time.perf_counter()
    # The article's Table 1 network: 2 hidden layers, SGD lr 0.6, momentum 0.5, per-sample updates,
    # inputs and target scaled to [0, 1]; up to 5000 epochs (semvis' cap).
    xmin, xr = x.min(0), np.ptp(x, 0)
    ymin, yr = y.min(), np.ptp(y)
    xs = (x - xmin) / np.where(xr > 0, xr, 1)
    ys = (y - ymin) / yr
    import warnings

    # sklearn's output unit is linear (semvis' is logistic); with lr 0.6 its SGD can diverge, and
    # then the run is repeated (and timed on) with lr 0.1, which is reported as `lr`.
    for lr in (0.6, 0.1):
        m = MLPRegressor(hidden_layer_sizes=(8, 8), activation="tanh", solver="sgd",
                         learning_rate_init=lr, momentum=0.5, nesterovs_momentum=False,
                         batch_size=1, max_iter=5000, tol=1e-6, n_iter_no_change=50, alpha=0.0,
                         random_state=int(seed))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m.fit(xs, ys)
            break
        except ValueError:
            continue
    p = m.predict(xs) * yr + ymin
    dt = time.perf_counter() - t
    r2, mse = r2_mse(y, p)
    out(r2=r2, mse=mse, epochs=int(m.n_iter_), lr=lr, compute_s=dt)


def numpy_visibility(z):
    """Edge count of the natural 3D visibility network over all cells of z (integer heights), by
    the definition: for each displacement (dy, dx) in a half plane, all pairs with it at once;
    each grid-line crossing compares interpolated terrain and segment heights multiplied through by
    the denominator, in int64, so ties are exact. A crossing at a grid node appears as a column and
    a row crossing with the same test, which changes nothing."""
    z = np.asarray(z)
    if not np.all(z == np.round(z)):
        raise SystemExit("numpy_vis needs integer heights")
    z = z.astype(np.int64)
    R, C = z.shape
    edges = 0
    for dy in range(-(R - 1), R):
        for dx in range(0, C):
            if dx == 0 and dy <= 0:
                continue
            r0, r1 = max(0, -dy), R - max(0, dy)  # rows of a
            c0, c1 = 0, C - dx  # columns of a
            if r1 <= r0 or c1 <= c0:
                continue
            za = z[r0:r1, c0:c1]
            zb = z[r0 + dy:r1 + dy, c0 + dx:c1 + dx]
            ok = np.ones(za.shape, dtype=bool)
            ady = abs(dy)
            sy = 1 if dy > 0 else -1
            # column crossings x = ca + k, 0 < k < dx: y offset dy k / dx = f + rem / dx
            for k in range(1, dx):
                f, rem = divmod(dy * k, dx)
                seg = za * (dx - k) + zb * k
                lo = z[r0 + f:r1 + f, c0 + k:c1 + k]
                if rem == 0:
                    ter = lo * dx
                else:
                    hi = z[r0 + f + 1:r1 + f + 1, c0 + k:c1 + k]
                    ter = lo * (dx - rem) + hi * rem
                ok &= ter < seg
            # row crossings y = ra + sy j, 0 < j < |dy|: x offset dx j / |dy| = f + rem / |dy|
            for j in range(1, ady):
                f, rem = divmod(dx * j, ady)
                seg = za * (ady - j) + zb * j
                rr = sy * j
                lo = z[r0 + rr:r1 + rr, c0 + f:c1 + f]
                if rem == 0:
                    ter = lo * ady
                else:
                    hi = z[r0 + rr:r1 + rr, c0 + f + 1:c1 + f + 1]
                    ter = lo * (ady - rem) + hi * rem
                ok &= ter < seg
            edges += int(ok.sum())
    return edges


def numpy_vis(path):
    z = np.load(path)
    t = time.perf_counter()
    e = numpy_visibility(z)
    out(rows=z.shape[0], cols=z.shape[1], nodes=int(z.size), edges=e,
        compute_s=time.perf_counter() - t)


def gdal_agree(path, edges_path):
    """Per-pair agreement of GDAL's viewsheds (a pair counted visible when both see each other,
    or when either does) with semvis' edge list, over all unordered pairs of cells."""
    from osgeo import gdal

    gdal.UseExceptions()
    z = np.load(path).astype(np.float32)
    R, C = z.shape
    n = R * C
    drv = gdal.GetDriverByName("MEM")
    src = drv.Create("", C, R, 1, gdal.GDT_Float32)
    src.SetGeoTransform((0.0, 1.0, 0.0, float(R), 0.0, -1.0))
    band = src.GetRasterBand(1)
    band.WriteArray(z)
    vis = np.zeros((n, n), dtype=bool)
    for r in range(R):
        for c in range(C):
            ds = gdal.ViewshedGenerate(band, "MEM", "", [], c + 0.5, R - r - 0.5, 0.0, 0.0,
                                       1.0, 0.0, 0.0, -1.0, 0.0, gdal.GVM_Edge, 0.0)
            vis[r * C + c] = (ds.GetRasterBand(1).ReadAsArray() > 0.5).ravel()
            ds = None
    np.fill_diagonal(vis, False)
    sem = np.zeros((n, n), dtype=bool)
    e = np.loadtxt(edges_path, dtype=np.int64, ndmin=2)
    sem[e[:, 0], e[:, 1]] = True
    sem |= sem.T
    iu = np.triu_indices(n, 1)
    s_, mutual, either = sem[iu], (vis & vis.T)[iu], (vis | vis.T)[iu]
    out(pairs=int(len(s_)), semvis_edges=int(s_.sum()),
        agree_mutual=float((s_ == mutual).mean()), agree_either=float((s_ == either).mean()),
        semvis_edges_gdal_sees_either=float(either[s_].mean()) if s_.any() else None)


def gdal_vis(path):
    """GDAL's viewshed from every cell (observer and target at the surface, no curvature): the
    count of pairs both of whose viewsheds see the other (symmetric pairs) and of ordered pairs."""
    from osgeo import gdal

    gdal.UseExceptions()
    z = np.load(path).astype(np.float32)
    R, C = z.shape
    t = time.perf_counter()
    drv = gdal.GetDriverByName("MEM")
    src = drv.Create("", C, R, 1, gdal.GDT_Float32)
    src.SetGeoTransform((0.0, 1.0, 0.0, float(R), 0.0, -1.0))
    band = src.GetRasterBand(1)
    band.WriteArray(z)
    vis = np.zeros((R * C, R * C), dtype=bool) if R * C <= 4096 else None
    ordered = 0
    mutual_rows = []
    for r in range(R):
        for c in range(C):
            ds = gdal.ViewshedGenerate(band, "MEM", "", [], c + 0.5, R - r - 0.5, 0.0, 0.0,
                                       1.0, 0.0, 0.0, -1.0, 0.0, gdal.GVM_Edge, 0.0)
            v = ds.GetRasterBand(1).ReadAsArray() > 0.5
            v[r, c] = False
            ordered += int(v.sum())
            if vis is not None:
                vis[r * C + c] = v.ravel()
            ds = None
    dt = time.perf_counter() - t
    res = dict(rows=R, cols=C, nodes=R * C, ordered_pairs=ordered, edges=ordered // 2,
               compute_s=dt, gdal=gdal.__version__)
    if vis is not None:
        res["mutual_edges"] = int(np.triu(vis & vis.T, 1).sum())
        res["either_edges"] = int(np.triu(vis | vis.T, 1).sum())
    out(**res)


def wbw_vis(path):
    """whitebox_workflows' visibility_index with station_height = 0 and resolution_factor = 1: every
    cell is a station, and each cell's value is the fraction of stations that see it (its own
    line-of-sight model, approximate; the time is what compares). The field goes in as an ESRI
    ASCII grid (its reader needs a file); writing it is outside the timed part."""
    import importlib.metadata
    import os
    import tempfile

    import whitebox_workflows as wbw

    z = np.load(path).astype(np.float64)
    R, C = z.shape
    fd, grid = tempfile.mkstemp(suffix=".asc")
    with os.fdopen(fd, "w") as f:
        f.write(f"ncols {C}\nnrows {R}\nxllcorner 0\nyllcorner 0\ncellsize 1\nNODATA_value -99999\n")
        for row in z:
            f.write(" ".join(repr(float(v)) for v in row) + "\n")
    try:
        env = wbw.WbEnvironment()
        env.verbose = False
        dem = env.read_raster(grid)
        t = time.perf_counter()
        vi = env.visibility_index(dem, station_height=0.0, resolution_factor=1)
        dt = time.perf_counter() - t
        index = np.asarray(vi.to_numpy(), dtype=np.float64)
    finally:
        os.unlink(grid)
    out(rows=R, cols=C, nodes=R * C, mean_visibility_index=float(index.mean()), compute_s=dt,
        whitebox_workflows=importlib.metadata.version("whitebox-workflows"))


def skimage_phase(path, mode, dtype="float32"):
    """The phase analysis as a scikit-image user writes it, on the field semvis analyses (its
    cropped height field): threshold_otsu (or threshold_multiotsu), the phase `z > t` (the
    brightest class), label(connectivity=2) and regionprops; particles whose bounding box touches
    the border are left out of the sizes (as semvis does). dtype "uint8" thresholds the field as an
    8-bit array (it must hold integer grey levels 0..255), as a user of an 8-bit micrograph does:
    skimage then makes one bin per grey level (it ignores nbins for integer arrays); "float32"
    (the .npy as written) takes its float path, 256 bins over [min, max]. Timed: thresholding to
    the statistics (the conversion to uint8 is not)."""
    from skimage.filters import threshold_multiotsu, threshold_otsu
    from skimage.measure import label, regionprops

    z = np.load(path)
    if dtype == "uint8":
        if not (np.all(z == np.round(z)) and z.min() >= 0 and z.max() <= 255):
            sys.exit(f"{path}: not an 8-bit field (integer grey levels 0..255)")
        z = z.astype(np.uint8)
    elif dtype != "float32":
        sys.exit(f"dtype {dtype!r}: uint8 or float32")
    if np.all(z == z.reshape(-1)[0]):
        # threshold_otsu's own test: it returns the single value (no error), so the phase is empty;
        # threshold_multiotsu refuses
        t = threshold_otsu(z)
        try:
            threshold_multiotsu(z, classes=3)
            multi = "no error"
        except ValueError as e:
            multi = str(e)
        out(constant=True, value=float(z.reshape(-1)[0]), threshold_otsu=float(t),
            phase_pixels=int((z > t).sum()), multiotsu_error=multi, compute_s=None)
        return
    t0 = time.perf_counter()
    if mode == "otsu":
        ts = [float(threshold_otsu(z))]
    else:
        ts = [float(v) for v in threshold_multiotsu(z, classes=int(mode.split(":")[1]))]
    classes = np.digitize(z, ts, right=True)  # class k: ts[k-1] < z <= ts[k] (z > t is brighter)
    mask = z > ts[-1]
    lab = label(mask, connectivity=2)
    props = regionprops(lab)
    h, w = mask.shape
    border = [p.bbox[0] == 0 or p.bbox[1] == 0 or p.bbox[2] == h or p.bbox[3] == w for p in props]
    inner = np.array([p.area for p, b in zip(props, border) if not b], dtype=np.float64)
    res = dict(thresholds=ts, class_fractions=(np.bincount(classes.ravel(), minlength=len(ts) + 1)
                                               / z.size).tolist(),
               area_fraction=float(mask.sum() / z.size), count=len(props), touching_border=sum(border),
               mean_area_px=float(inner.mean()) if len(inner) else None,
               median_area_px=float(np.median(inner)) if len(inner) else None)
    dt = time.perf_counter() - t0
    out(constant=False, input=dtype, **res, compute_s=dt)


def jsonable(v):
    """Original-metadata values as JSON (tuples as lists, NumPy scalars as numbers)."""
    if isinstance(v, dict):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    return str(v)


def dotted(d, path):
    """d["a"]["b"] for "a.b", KeyError when absent (HyperSpy's DictionaryTreeBrowser item paths)."""
    for k in path.split("."):
        if not isinstance(d, dict) or k not in d:
            raise KeyError(path)
        d = d[k]
    return d


# Zeiss CZ_SEM records the notes cite (their text as written, for the digits they carry)
ZEISS_TEXT = ("AP_WIDTH", "AP_HEIGHT", "AP_PIXEL_SIZE", "AP_IMAGE_PIXEL_SIZE", "AP_MAG", "AP_IPROBE",
              "AP_WD", "AP_ACTUALKV", "DP_DETECTOR_TYPE", "DP_DETECTOR_CHANNEL", "DP_SEM",
              "SV_SERIAL_NUMBER", "DP_DWELL_TIME", "DP_IMAGE_STORE", "DP_USE_REF_MAG")
FEI_RECORDS = ("Beam.Beam", "Beam.HV", "Image.MagCanvasRealWidth", "Image.ResolutionX",
               "Image.ResolutionY", "System.DisplayWidth", "System.SystemType", "System.Dnumber",
               "Scan.HorFieldsize", "Scan.PixelWidth", "Scan.PixelHeight", "Scan.Dwelltime",
               "Detectors.Name", "Detectors.Mode", "Stage.WorkingDistance", "EBeam.BeamCurrent")


def rsciio_metadata(path, page="1"):
    """RosettaSciIO's TIFF reader as a HyperSpy user gets it: `rsciio.tiff.file_reader` (every page
    its own dict, `multipage_as_list=True`, as HyperSpy's own multipage test reads the Zeiss file),
    then the reader's `mapping` applied to `original_metadata` exactly as HyperSpy's
    `io.dict2signal` does (value = function(value) where a function is given, set when not None).
    Also the source value of every mapped key and the vendor records the notes cite (read
    separately, not timed)."""
    import re

    import logging

    import tifffile
    from rsciio.tiff import file_reader

    # RosettaSciIO logs to stdout: its messages go to stderr (stdout is this task's JSON) and are kept
    logger, said = logging.getLogger("rsciio"), []
    for h in logger.handlers:
        if isinstance(h, logging.StreamHandler):
            h.setStream(sys.stderr)

    class Keep(logging.Handler):
        def emit(self, r):
            said.append(f"{r.levelname}: {r.getMessage()}")

    logger.addHandler(Keep(logging.WARNING))
    page = int(page)
    t = time.perf_counter()
    dicts = file_reader(path, multipage_as_list=True)
    d = dicts[page - 1]
    md = d["metadata"]
    om = d["original_metadata"]
    sources = {}
    for opattr, (mpattr, function) in d.get("mapping", {}).items():
        try:
            value = dotted(om, opattr)
        except KeyError:
            continue
        sources[opattr] = jsonable(value)
        if function is not None:
            value = function(value)
        if value is not None:
            node = md
            keys = mpattr.split(".")
            for k in keys[:-1]:
                node = node.setdefault(k, {})
            node[keys[-1]] = value
    dt = time.perf_counter() - t
    keys = list(d.get("mapping", {}))
    vendor = ("fei" if keys and keys[0].startswith("fei_metadata.") else
              "zeiss" if keys and keys[0].startswith("CZ_SEM.") else None)
    records = {}
    if vendor == "zeiss":
        cz = om.get("CZ_SEM", {})
        records["unnamed"] = jsonable(list(cz.get("", ()))[:10])  # the leading block of bare numbers
        with tifffile.TiffFile(path) as tf:
            tag = tf.pages[page - 1].tags.get(34118)
            tf.filehandle.seek(tag.valueoffset)
            text = tf.filehandle.read(tag.count).decode("latin-1")
        for key in ZEISS_TEXT:
            m = re.search(key + r"\r?\n([^\r\n]*)", text)
            if m:
                records[key] = m.group(1).strip()
    elif vendor == "fei":
        fm = om.get("fei_metadata", {})
        beam = (fm.get("Beam") or {}).get("Beam") or "EBeam"
        for key in FEI_RECORDS + (f"{beam}.HFW", f"{beam}.VFW", f"{beam}.BeamCurrent"):
            try:
                records[key] = jsonable(dotted(fm, key))
            except KeyError:
                pass
        records["sections"] = list(fm)
    axes = [{k: jsonable(a.get(k)) for k in ("name", "scale", "units", "size")} for a in d["axes"]]
    out(vendor=vendor, pages=len(dicts), page=page, shape=list(d["data"].shape),
        metadata=jsonable(md), axes=axes, sources=sources, records=records, warnings=said, compute_s=dt)


SURFALIZE_PARAMETERS = ("Sa", "Sq", "Ssk", "Sku", "Sp", "Sv", "Sz", "Sdq", "Sdr", "Sal", "Str")


def surfalize_surface(path, step_um, level):
    """surfalize's texture parameters of a height field (the float32 .npy semvis heightfield wrote,
    as float64) with the same step in x and y (µm, or 1 for an uncalibrated field): `Surface(data,
    step, step)`, then `level()` (plane), `detrend_polynomial(K)` (poly:K) or nothing (none, the
    parameters centre the heights), `roughness_parameters` of Sa..Str and `Std()` (not among them).
    Timed: from the Surface to the last parameter. Beside them, not timed and not among the compared
    parameters: Str with on_undefined='bound' (where the ACF does not decay along some direction)
    and the argmax of `angular_power_spectrum(0.5)` (the angle of power |Z|^2, where Std bins the
    amplitude |Z|)."""
    import warnings

    import surfalize

    z = np.load(path).astype(np.float64)
    step = float(step_um)
    said = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t = time.perf_counter()
        surface = surfalize.Surface(z, step, step)
        if level == "plane":
            surface = surface.level()
        elif level.startswith("poly:"):
            surface = surface.detrend_polynomial(int(level.split(":")[1]))
        elif level != "none":
            sys.exit(f"level {level!r}: none, plane or poly:K")
        res = surface.roughness_parameters(SURFALIZE_PARAMETERS)
        res["Std"] = surface.Std()
        dt = time.perf_counter() - t
        str_bound = surface.Str(on_undefined="bound")
        angles, power = surface.get_fourier_transform().angular_power_spectrum(0.5)
        said += [f"{w.category.__name__}: {w.message}" for w in caught]
    finite = lambda v: float(v) if np.isfinite(v) else None  # NaN as null (JSON has no NaN)
    out(parameters={k: finite(v) for k, v in res.items()}, str_bound=finite(str_bound),
        std_power=float(angles[np.argmax(power)]), shape=list(z.shape), step=step, level=level,
        warnings=said, surfalize=surfalize.__version__, compute_s=dt)


# what a length unit a reader reports is in metres (ImageJ's "micron" and its spellings, GSF's "m")
UNIT_M = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "micron": 1e-6, "microns": 1e-6, "um": 1e-6, "\u00b5m": 1e-6,
          "\u03bcm": 1e-6, "nm": 1e-9}


def read_export(kind, path, ref_path):
    """One export of `semvis heightfield` read by an independent reader, against the float32 heights
    of the same run's .npy (`ref_path`, read with NumPy):
      tiff           tifffile: `imread` for the heights; the calibration from
                     `TiffFile.imagej_metadata['unit']` and the first page's XResolution/YResolution
                     (pixels per unit, a rational): pixel = 1 / (n / d) unit.
      gsf            gsffile: `read_gsf` -> (data, md); pixel = md['XReal'] / columns in md['XYUnits']
                     (none: unitless, Gwyddion's default).
      sdf            sdfio: `read` -> SdfFile; `data` is the coded values x Zscale ("metres" as the
                     format has it), `header.x_scale` metres.
      surfalize-sdf  surfalize: `Surface.load` (its own SDF reader): data x Zscale x 10^6 (its m -> µm
                     factor, `surfalize.file.sdf.CONVERSION_FACTOR`), step_x in µm.
    The heights are compared exactly: the reader's array against the reference put through the
    reader's own stated scaling in the same order of operations (none for tiff and gsf; x Zscale for
    sdf; x Zscale x 10^6 for surfalize), so any difference is a difference of the file, not of
    rounding. `max_abs_dz` is in grey levels (surfalize's divided back by its factor). Timed
    (`compute_s`): the read call alone (after the imports); for tifffile, `imread` and opening the
    TiffFile for its tags."""
    ref = np.load(ref_path)
    cal = {}
    if kind == "tiff":
        import tifffile

        reader, version = "tifffile", tifffile.__version__
        t = time.perf_counter()
        z = tifffile.imread(path)
        with tifffile.TiffFile(path) as tf:
            dt = time.perf_counter() - t
            page = tf.pages[0]
            ij = tf.imagej_metadata or {}
            unit = ij.get("unit")
            tags = page.tags
            xr = tags["XResolution"].value if "XResolution" in tags else None
            yr = tags["YResolution"].value if "YResolution" in tags else None
            ru = tags["ResolutionUnit"].value if "ResolutionUnit" in tags else None
            cal = {"imagej_unit": unit, "XResolution": list(xr) if xr else None,
                   "YResolution": list(yr) if yr else None,
                   "ResolutionUnit": None if ru is None else int(ru),
                   "imagej_min": ij.get("min"), "imagej_max": ij.get("max"),
                   "byteorder": tf.byteorder, "sampleformat": int(page.sampleformat),
                   "bitspersample": int(page.bitspersample)}
        per = UNIT_M.get(unit) if unit else None
        step = lambda r: (r[1] / r[0]) * per if (r and r[0] and per) else None  # noqa: E731
        px, py = step(xr), step(yr)
        factor = 1.0
        expect = ref
    elif kind == "gsf":
        import gsffile

        reader, version = "gsffile", gsffile.__version__
        t = time.perf_counter()
        z, md = gsffile.read_gsf(path)
        dt = time.perf_counter() - t
        unit = md.get("XYUnits")
        cal = {k: md.get(k) for k in ("XReal", "YReal", "XYUnits", "ZUnits", "Title")}
        per = UNIT_M.get(unit) if unit else None
        px = md["XReal"] / z.shape[1] * per if (per and "XReal" in md) else None
        py = md["YReal"] / z.shape[0] * per if (per and "YReal" in md) else None
        cal["step_unitless"] = None if per else [md.get("XReal", 1.0) / z.shape[1],
                                                 md.get("YReal", 1.0) / z.shape[0]]
        factor = 1.0
        expect = ref
    elif kind == "sdf":
        import sdfio

        reader, version = "sdfio", sdfio.__version__
        t = time.perf_counter()
        f = sdfio.read(path)
        dt = time.perf_counter() - t
        z, h = f.data, f.header
        unit = "m"  # the format's: Xscale, Yscale in metres, always
        cal = {"revision": str(h.revision), "format": h.format.name, "data_type": h.data_type.name,
               "x_scale": h.x_scale, "y_scale": h.y_scale, "z_scale": h.z_scale,
               "z_resolution": h.z_resolution, "manufacturer_id": h.manufacturer_id,
               "create_date": None if h.create_date is None else h.create_date.isoformat(),
               "trailer_bytes": len(f.trailer)}
        px, py = h.x_scale, h.y_scale
        factor = 1.0
        expect = ref.astype(np.float64) * h.z_scale
    elif kind == "surfalize-sdf":
        import surfalize
        from surfalize.file.sdf import CONVERSION_FACTOR

        reader, version = "surfalize", surfalize.__version__
        t = time.perf_counter()
        s = surfalize.Surface.load(path)
        dt = time.perf_counter() - t
        z = np.asarray(s.data)
        md = s.metadata or {}
        unit = "m"  # surfalize takes Xscale as metres and gives µm
        cal = {"step_x_um": s.step_x, "step_y_um": s.step_y, "Zscale": md.get("Zscale"),
               "DataType": md.get("DataType"), "conversion_factor": CONVERSION_FACTOR}
        px, py = s.step_x * 1e-6, s.step_y * 1e-6
        factor = float(CONVERSION_FACTOR)
        expect = ref.astype(np.float64) * md.get("Zscale", 1.0) * CONVERSION_FACTOR
    else:
        sys.exit(f"kind {kind!r}: tiff, gsf, sdf or surfalize-sdf")
    same_shape = list(z.shape) == list(ref.shape)
    if same_shape:
        d = np.abs(z.astype(np.float64) - expect.astype(np.float64))
        nan = int(np.isnan(z).sum())
        max_dz = float(np.nanmax(d)) / factor if d.size and np.isfinite(d).any() else 0.0
        exact = bool(np.array_equal(z, expect, equal_nan=True))
    else:
        nan, max_dz, exact = None, None, False
    out(reader=reader, version=version, kind=kind, shape=list(z.shape), dtype=str(z.dtype),
        ref_shape=list(ref.shape), unit=unit, pixel_x_m=px, pixel_y_m=py, calibration=cal,
        exact=exact, max_abs_dz=max_dz, nan=nan, compute_s=dt)


def main():
    task, args = sys.argv[1], sys.argv[2:]
    fns = {"ts2vg": ts2vg_task, "ts2vg_arbitrate": ts2vg_arbitrate, "igraph_triangles": igraph_triangles,
           "igraph_census": igraph_census, "nx_census": nx_census, "nolds_rs": nolds_rs,
           "nolds_dfa": nolds_dfa, "gplearn": gplearn_task, "sk_mr": sk_mr, "sk_nn": sk_nn,
           "numpy_vis": numpy_vis, "gdal_vis": gdal_vis, "gdal_agree": gdal_agree,
           "wbw_vis": wbw_vis, "skimage_phase": skimage_phase,
           "rsciio_metadata": rsciio_metadata, "surfalize_surface": surfalize_surface,
           "read_export": read_export}
    fns[task](*args)


if __name__ == "__main__":
    main()
