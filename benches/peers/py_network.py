#!/usr/bin/env python3
"""The Python side of the `python` group of benches/peers/run.py: one timed call of the semvis
package in a fresh process, printed as one JSON object (as `peers network` prints the library's).

Run with the interpreter that has the package (target/pyvenv/bin/python):
`py_network.py MODE FIELD.npy SPEC SEED [ALGORITHM]`, MODE one of
- `network`: `semvis.network(z, nodes=SPEC, seed=SEED, algorithm=ALGORITHM)`, what a user calls
  (argument checks, the Rust computation, the edge list, degrees and positions back as arrays,
  the JSON info parsed);
- `counts`: the same with `counts_only=True` (no edge list: the work `peers network` times);
- `native`: `semvis._native.network(...)` alone, the extension call without the wrapper;
- `pieces`: the body of `semvis.network` (python/semvis/__init__.py) step by step, each step
  timed: `_heights_of` (dtype, contiguity, `np.isfinite(z).all()`), `_native.network`,
  `json.loads` of the info, the `Network` built; `compute_s` is their sum.
`compute_s` is time.perf_counter around that one call; the field is read with NumPy before it
(float32, C-contiguous, so the package uses it without a copy). After the timed call, `network`
mode also times the wrapper's own pieces once: the array check (`_heights_of`) and `json.loads`.
"""
import json
import sys
import time

import numpy as np


def main():
    mode, path, spec, seed = sys.argv[1:5]
    algorithm = sys.argv[5] if len(sys.argv) > 5 else "auto"
    seed = int(seed)
    t0 = time.perf_counter()
    import semvis
    from semvis import _native
    import_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    z = np.ascontiguousarray(np.load(path), dtype=np.float32)
    read_s = time.perf_counter() - t0
    assert z.dtype == np.float32 and z.flags["C_CONTIGUOUS"] and z.ndim == 2
    out = {"mode": mode, "rows": z.shape[0], "cols": z.shape[1], "import_s": import_s,
           "read_s": read_s, "semvis": semvis.__version__}
    if mode in ("network", "counts"):
        t = time.perf_counter()
        net = semvis.network(z, nodes=spec, seed=seed, counts_only=(mode == "counts"),
                             algorithm=algorithm)
        out["compute_s"] = time.perf_counter() - t
        edges, degrees, info = net.edges, net.degrees, net.info
    elif mode == "pieces":  # semvis.network's body (no resample), a timer around each step
        t = time.perf_counter()
        zz = semvis._heights_of(z)
        t1 = time.perf_counter()
        edges, degrees, positions, info_s = _native.network(zz, spec, False, seed, False, algorithm)
        t2 = time.perf_counter()
        info = json.loads(info_s)
        t3 = time.perf_counter()
        net = semvis.Network(edges, degrees, positions, info.get("density"), info)
        t4 = time.perf_counter()
        out.update({"compute_s": t4 - t, "heights_check_s": t1 - t, "native_s": t2 - t1,
                    "json_s": t3 - t2, "dataclass_s": t4 - t3, "same_array": zz is z})
    elif mode == "native":
        t = time.perf_counter()
        edges, degrees, _positions, info_s = _native.network(z, spec, False, seed, False, algorithm)
        out["compute_s"] = time.perf_counter() - t
        info = json.loads(info_s)
    else:
        sys.exit(f"mode {mode!r}: network|counts|native|pieces")
    # the answer, outside the timed part: edges returned (the (m, 2) array's rows) where there is
    # an edge list, else the info's count; both where both exist
    out["edges"] = int(edges.shape[0]) if edges is not None else int(info["edges"])
    out["edges_info"] = int(info["edges"])
    out["edge_array"] = None if edges is None else [list(edges.shape), str(edges.dtype)]
    out["nodes"] = int(degrees.shape[0])
    out["degree_sum_ok"] = int(degrees.sum(dtype=np.int64)) == 2 * out["edges_info"]
    out["algorithm"] = info.get("algorithm")
    if mode == "network":
        # the wrapper's pieces around the extension call, timed once more each (warm)
        t = time.perf_counter()
        semvis._heights_of(z)
        out["heights_check_s"] = time.perf_counter() - t
        s = json.dumps(info)
        t = time.perf_counter()
        json.loads(s)
        out["json_s"] = time.perf_counter() - t
    print(json.dumps(out))


if __name__ == "__main__":
    main()
