#!/usr/bin/env python3
"""Side-by-side benchmarks of semvis against the tools a researcher would use instead.

Run through `make bench-peers` (which makes the virtual environment and builds semvis), or directly
with the venv's python: `benches/peers/.venv/bin/python benches/peers/run.py [--quick]`.

Every pair runs semvis and the peer on the same input file, alternating A B A B, each run a whole
process timed with time.perf_counter around subprocess.run; each side also reports the in-process
compute time of the work itself. The answers are compared (edge counts, census, estimates) and
RESULTS.md and results.json are written beside this file.
"""
import argparse
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
WORK = HERE / "work"
SEMVIS = ROOT / "target" / "release" / "semvis"
LIB = ROOT / "target" / "release" / "examples" / "peers"
LIB_MODELS = ROOT / "target" / "release" / "examples" / "peers_models"
# the Python package's interpreter (`make test-python` installs ./python there) and its side
PYVENV_PY = ROOT / "target" / "pyvenv" / "bin" / "python"
PY_NETWORK = HERE / "py_network.py"
PEER = HERE / "peer.py"
PY = sys.executable
# the real micrographs: beside the checkout as in the project layout, or where SEMVIS_SEM_DIR says
# (a clone elsewhere would otherwise fall back to synthetic images, named so in the rows)
SEM_DIR = Path(os.environ.get("SEMVIS_SEM_DIR") or ROOT.parent / "shared" / "data" / "sem")
SEED = 20180609
SLOW_S = 25.0  # a side whose first run takes longer than this runs only once (the time budget)


# ---------------------------------------------------------------- running and timing


def shown(arg):
    """A command argument as recorded: existing paths relative to the repository root, so the
    results name no machine's folders."""
    s = str(arg)
    if os.path.isabs(s) and os.path.exists(s):
        return os.path.relpath(s, ROOT)
    return s


def run(cmd, timeout=None):
    """Runs cmd as a whole process: (wall seconds, parsed JSON of stdout or None, error text)."""
    t = time.perf_counter()
    try:
        p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return time.perf_counter() - t, None, f"timeout after {timeout} s"
    wall = time.perf_counter() - t
    if p.returncode != 0:
        return wall, None, (p.stderr or p.stdout).strip()[-600:]
    try:
        return wall, json.loads(p.stdout), None
    except json.JSONDecodeError:
        return wall, None, "no JSON on stdout: " + p.stdout[-300:]


def med(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


class Side:
    """One contender of a pair: a label, a command and how to read its answer."""

    def __init__(self, label, cmd, answer, timeout=None, compute_key="compute_s", max_runs=None,
                 slow_s=None):
        self.label, self.cmd, self.answer = label, cmd, answer
        self.timeout, self.compute_key, self.max_runs = timeout, compute_key, max_runs
        self.slow_s = SLOW_S if slow_s is None else slow_s
        self.walls, self.computes, self.result, self.error = [], [], None, None
        self.outs = []  # every run's JSON, in order

    def once(self):
        if self.error:  # a side that failed or timed out is not rerun
            return
        if self.max_runs is not None and len(self.walls) >= self.max_runs:
            return
        if self.walls and self.walls[0] > self.slow_s:  # long runs: once (noted in the report)
            return
        wall, out, err = run(self.cmd, self.timeout)
        if err:
            self.error = err
            return
        self.walls.append(wall)
        self.computes.append(out.get(self.compute_key))
        self.result = out
        self.outs.append(out)

    def summary(self):
        return {
            "label": self.label,
            "cmd": " ".join(shown(c) for c in self.cmd),
            "runs": len(self.walls),
            "wall_s": self.walls,
            "median_wall_s": med(self.walls),
            "median_compute_s": med(self.computes),
            "answer": None if self.result is None else self.answer(self.result),
            "algorithm": None if self.result is None else self.result.get("algorithm"),
            "error": self.error,
        }


def alternate(sides, reps):
    """A B A B ...: every side once per round, `reps` rounds."""
    for _ in range(reps):
        for s in sides:
            s.once()
    return [s.summary() for s in sides]


ROWS = []
REWRITTEN = []  # set by --rewrite-report: said after the date of the run


def record(group, case, semvis, peer, goal=None, check=None, note="", basis="wall"):
    """One row: semvis (a summary) against a peer (a summary or None); goal = (kind, value, text):
    "ratio" (peer / semvis whole process at least value), "max_s" (semvis at most value seconds)
    or "max_ratio_compute" (peer / semvis in-process compute at most value). basis "compute": the
    row's headline ratio is the in-process one (ratio_compute; "ratio" stays whole process)."""
    row = {"group": group, "case": case, "semvis": semvis, "peer": peer, "note": note}
    if basis != "wall":
        row["ratio_basis"] = basis
    sw = semvis["median_wall_s"]
    pw = peer["median_wall_s"] if peer else None
    row["ratio"] = pw / sw if (sw and pw) else None
    if peer and pw is None and sw and (peer.get("error") or "").startswith("timeout after"):
        # the peer did not finish: its time is at least the timeout
        t_out = float(peer["error"].split()[2])
        row["ratio_lower_bound"] = t_out / sw
        if peer.get("estimate_s"):
            row["ratio_estimate"] = peer["estimate_s"] / sw
    row["ratio_compute"] = (
        peer["median_compute_s"] / semvis["median_compute_s"]
        if peer and peer["median_compute_s"] and semvis["median_compute_s"] else None)
    if goal is not None:
        kind, value, text = goal
        row["goal"] = text
        if kind == "ratio":
            row["met"] = None if row["ratio"] is None else row["ratio"] >= value
            if row.get("ratio_lower_bound", 0) >= value:
                row["met"] = True
        elif kind == "max_ratio_compute":
            row["met"] = None if row["ratio_compute"] is None else row["ratio_compute"] <= value
        else:  # "max_s": absolute time limit for semvis
            row["met"] = None if sw is None else sw <= value
            if sw is None and (semvis.get("error") or "").startswith("timeout after"):
                row["met"] = False  # did not finish within a timeout longer than the limit
    if check is not None:
        row["check_ok"], row["check"] = check
    ROWS.append(row)
    print(f"  {group} | {case} | semvis {fmt_s(sw)} | {peer['label'] if peer else '-'} "
          f"{fmt_s(pw)} | ratio {row_ratio_txt(row)}"
          f"{' | goal ' + row['goal'] + {True: ' met', False: ' NOT met', None: ' unknown'}[row.get('met')] if goal else ''}"
          f"{' | check ' + {True: 'ok', False: 'FAILED', None: 'n/a'}[row.get('check_ok')] + ': ' + row['check'] if check else ''}",
          flush=True)
    return row


def ratio_txt(r, row=None):
    if r is None and row and row.get("ratio_lower_bound"):
        est = f", est. {row['ratio_estimate']:.0f}x" if row.get("ratio_estimate") else ""
        return f">= {row['ratio_lower_bound']:.0f}x (peer timed out{est})"
    return "-" if r is None else f"{r:.1f}x"


def row_ratio_txt(row):
    """A row's ratio as shown: whole process, or for basis "compute" rows in-process first."""
    if row.get("ratio_basis") == "compute":
        rc, rw = row.get("ratio_compute"), row.get("ratio")
        return ("-" if rc is None else f"{rc:.3f}x in-process") + (
            f" ({rw:.2f}x whole process)" if rw else "")
    return ratio_txt(row["ratio"], row)


def fmt_s(s):
    if s is None:
        return "-"
    return f"{s:.3g} s" if s >= 0.001 else f"{s * 1e3:.3g} ms"


def cli_flag(cmd, flag):
    """Whether `semvis cmd --help` lists flag (options land while the project grows)."""
    p = subprocess.run([SEMVIS, cmd, "--help"], capture_output=True, text=True)
    return p.returncode == 0 and flag in p.stdout


def cli_has(cmd):
    return SEMVIS.exists() and subprocess.run([SEMVIS, cmd, "--help"], capture_output=True).returncode == 0


# ---------------------------------------------------------------- inputs (seeded, made once)


def save_once(path, make):
    if not path.exists():
        tmp = path.with_suffix(".tmp" + path.suffix)
        make(tmp)
        tmp.rename(path)
    return path


def series(kind, n):
    def make(p):
        rng = np.random.default_rng([SEED, n, {"uniform": 1, "walk": 2, "gauss": 3}[kind]])
        if kind == "uniform":
            y = rng.random(n)
        elif kind == "walk":
            y = np.cumsum(rng.standard_normal(n))
        else:
            y = rng.standard_normal(n)
        np.save(p, y.astype(np.float64))
    return save_once(WORK / f"series_{kind}_{n}.npy", make)


def write_edges(p, u, v):
    # no comment line: igraph's Read_Edgelist reads integers only
    with open(p, "w") as f:
        np.savetxt(f, np.column_stack([u, v]), fmt="%d")


def gnp_dense(n, prob):
    """G(n, p) by one Bernoulli draw per pair (rows of the upper triangle)."""
    def make(p):
        rng = np.random.default_rng([SEED, n, int(prob * 1e6)])
        us, vs = [], []
        for i in range(n - 1):
            js = np.flatnonzero(rng.random(n - i - 1) < prob) + i + 1
            us.append(np.full(len(js), i, dtype=np.int64))
            vs.append(js)
        write_edges(p, np.concatenate(us), np.concatenate(vs))
    return save_once(WORK / f"gnp_{n}_{prob:g}.txt", make)


def gnp_sparse(n, prob):
    """G(n, p) for small p: the edge count m ~ Binomial(C(n,2), p), then m distinct uniform pairs
    (the same distribution as a draw per pair)."""
    def make(p):
        rng = np.random.default_rng([SEED, n, 7])
        m = rng.binomial(n * (n - 1) // 2, prob)
        keys = np.empty(0, dtype=np.int64)
        while len(keys) < m:
            a = rng.integers(0, n, 2 * (m - len(keys)) + 16)
            b = rng.integers(0, n, len(a))
            ok = a != b
            lo, hi = np.minimum(a[ok], b[ok]), np.maximum(a[ok], b[ok])
            keys = np.unique(np.concatenate([keys, lo * n + hi]))
        keys = rng.permutation(keys)[:m]
        keys.sort()
        write_edges(p, keys // n, keys % n)
    return save_once(WORK / f"gnp_{n}_{prob:g}.txt", make)


def iid_field(s):
    def make(p):
        rng = np.random.default_rng([SEED, s, 11])
        np.save(p, rng.integers(0, 256, (s, s)).astype(np.float32))
    return save_once(WORK / f"iid_{s}x{s}.npy", make)


def synthetic_micrograph(rows, cols):
    """An 8-bit fBm-like surface (spectral synthesis, H = 0.7), for when no real micrograph is
    at hand (a fresh clone without ../shared)."""
    def make(p):
        rng = np.random.default_rng([SEED, rows, cols, 13])
        fy = np.fft.fftfreq(rows)[:, None]
        fx = np.fft.rfftfreq(cols)[None, :]
        f = np.hypot(fx, fy)
        f[0, 0] = 1.0
        amp = f ** (-(0.7 + 1.0))
        amp[0, 0] = 0.0
        spec = amp * (rng.standard_normal(f.shape) + 1j * rng.standard_normal(f.shape))
        z = np.fft.irfft2(spec, s=(rows, cols))
        z = (z - z.min()) / np.ptp(z) * 255
        np.save(p, np.round(z).astype(np.float32))
    return save_once(WORK / f"synth_{rows}x{cols}.npy", make)


def micrographs(quick):
    """(label, path, resample) for the 1280x960 micrograph and the 1024x691 Zeiss image."""
    zeiss1k = SEM_DIR / "test_tiff_Zeiss_SEM_1k.tif"
    multi = SEM_DIR / "ZEISS_SEM_multipage.tif"
    if quick:
        return {"big": ("synthetic fBm 320x240", synthetic_micrograph(240, 320), None),
                "zeiss": ("synthetic fBm 256x173", synthetic_micrograph(173, 256), None)}
    big = (("ZEISS_SEM_multipage.tif page 1, 2048x1536 block-mean resampled to 1280x960", multi, 1280)
           if multi.exists() else ("synthetic fBm 1280x960 (no ../shared)", synthetic_micrograph(960, 1280), None))
    zs = (("test_tiff_Zeiss_SEM_1k.tif, databar cropped: 1024x691", zeiss1k, None)
          if zeiss1k.exists() else ("synthetic fBm 1024x691 (no ../shared)", synthetic_micrograph(691, 1024), None))
    return {"big": big, "zeiss": zs}


# ---------------------------------------------------------------- the pairs


def lib(*args):
    return [LIB, *args]


def peer(task, *args, py=None):
    return [py or PY, PEER, task, *args]


def bench_vg1d(cfg):
    print("1D visibility graphs vs ts2vg", flush=True)
    cli = cli_has("vg1d")
    goals = {("natural", "uniform"): 3, ("natural", "walk"): 10,
             ("horizontal", "uniform"): 5, ("horizontal", "walk"): 50}
    for n in cfg["vg_sizes"]:
        for kind in ("uniform", "walk"):
            f = series(kind, n)
            for crit in ("natural", "horizontal"):
                for mode in ("counts", "edges"):
                    sides = [Side("semvis lib", lib("vg1d", f, crit, mode), lambda o: o["edges"],
                                  max_runs=1 if (cli and mode == "counts") else None),
                             Side("ts2vg", peer("ts2vg", f, crit, mode), lambda o: o["edges"])]
                    if cli and mode == "counts":
                        flag = ["--horizontal"] if crit == "horizontal" else []
                        sides.insert(1, Side("semvis CLI", [SEMVIS, "vg1d", f, *flag, "--json"],
                                             lambda o: o["edges"], compute_key="-"))
                    res = alternate(sides, cfg["reps"])
                    s, p = res[1] if cli and mode == "counts" else res[0], res[-1]
                    a, b = res[0]["answer"], p["answer"]
                    agree = [r["answer"] for r in res[:-1]]
                    ok = a is not None and b is not None and len(set(agree)) == 1 and (
                        a == b or (crit == "natural" and abs(a - b) <= 1e-4 * a))
                    chk = (ok, f"edges semvis {a} ts2vg {b}" + (
                        "" if a == b else " (ts2vg compares slopes in floating point with a 1e-14 "
                        "tolerance; semvis decides exactly)"))
                    if not ok and crit == "natural" and a is not None and b is not None and len(set(agree)) == 1:
                        # beyond the tolerance: decide the disagreeing pairs by the definition
                        arb = arbitrate(f, kind, n)
                        if arb:
                            chk = (arb["semvis_right"] == arb["decided"],
                                   chk[1] + f"; exact arbitration: {arb['text']}")
                    g = goals[(crit, kind)]
                    goal = ("ratio", g, f">= {g}x") if n == max(cfg["vg_sizes"]) else None
                    record("vg1d", f"{crit[0].upper()}VG {kind} n={n} {mode}", s, p, goal, chk,
                           note="" if s["label"] != "semvis lib" or not cli else "")
                    if cli and mode == "counts":
                        record("vg1d", f"{crit[0].upper()}VG {kind} n={n} {mode} (library)",
                               res[0], p, goal, chk)
                    if cli and mode == "counts" and crit == "natural" and a != b and n == min(cfg["vg_sizes"]):
                        arbitrate(f, kind, n)


def arbitrate(f, kind, n):
    """Where semvis and ts2vg disagree on NVG edges, which is right, by exact arithmetic: the
    peer's answer (with "text") or None; once per series (later calls return the first answer)."""
    if (kind, n) in ARBITRATED:
        return ARBITRATED[(kind, n)]
    edges = WORK / f"semvis_nvg_{kind}_{n}.txt"
    run([SEMVIS, "vg1d", f, "--edges", edges, "--json"])
    _, o, err = run(peer("ts2vg_arbitrate", f, edges), 600)
    edges.unlink(missing_ok=True)
    if err:
        print(f"  arbitration failed: {err}")
        ARBITRATED[(kind, n)] = None
        return None
    txt = (f"pairs only in ts2vg {o['only_ts2vg']}, only in semvis {o['only_semvis']}; of "
           f"{o['decided']} decided exactly (fractions), semvis is right on {o['semvis_right']}")
    ARBITRATION.append(f"NVG {kind} n={n}: {txt}")
    print(f"  arbitration NVG {kind} n={n}: {txt}", flush=True)
    o["text"] = txt
    ARBITRATED[(kind, n)] = o
    return o


ARBITRATION = []
ARBITRATED = {}  # (kind, n) -> arbitrate()'s answer
NX_SKIPPED = []
LOAD_AT_START = []


def census_cmp(sem, other, who):
    """(ok, text): all 16 counts equal; a peer that counts in doubles (igraph) may round counts above
    2^53 (003 of large sparse graphs), accepted within 4 ulp and said so."""
    if sem is None or other is None:
        return None, f"{who}: no answer"
    if sem == other:
        return True, "census equal"
    bad = {k: (sem[k], other.get(k)) for k in sem if sem[k] != other.get(k)}
    if all(v is not None and abs(v - u) <= 4 * 2.0 ** -52 * u and u > 2 ** 53 for u, v in bad.values()):
        return True, ("census equal except " + ", ".join(f"{k}: semvis {u} {who} {v}" for k, (u, v) in bad.items())
                      + f" ({who} counts in float64: rounded above 2^53)")
    return False, f"census differs: {bad}"


def undirected_census_from(n, igraph_counts, types):
    """The census (over the type names `types`) of an undirected simple graph on n nodes from
    (triangles, edges, connected triples): 300 = T, 201 = open wedges, 102 = edge-and-outsider
    triads, 003 the rest, every directed type 0."""
    if not igraph_counts or not types:
        return None
    t, m, wedges = igraph_counts
    c = {k: 0 for k in types}
    c["300"] = t
    c["201"] = wedges - 3 * t
    c["102"] = m * (n - 2) - 2 * c["201"] - 3 * t
    c["003"] = n * (n - 1) * (n - 2) // 6 - c["102"] - c["201"] - t
    return c


def census_of(o):
    return {k: int(v) for k, v in o["triad_census"].items()}


def bench_triads(cfg):
    print("triad census vs igraph and networkx", flush=True)
    nx_dead, nx_last = False, None
    ig_times = {}  # dense n -> igraph census whole-process seconds, for extrapolating timeouts
    for (n, prob) in cfg["graphs"]:
        f = gnp_dense(n, prob) if prob >= 0.01 else gnp_sparse(n, prob)
        case = f"G({n}, {prob:g})"
        cli = Side("semvis CLI", [SEMVIS, "triads", "--edges", f, "--nodes", n, "--json"],
                   lambda o: (o["triangles"], census_of(o)), compute_key="-")
        lb = Side("semvis lib", lib("triads", f, n), lambda o: (o["triangles"], census_of(o)),
                  max_runs=1)
        # igraph's triangles, edges and connected triples (the last two for a census check below)
        it = Side("igraph transitivity", peer("igraph_triangles", f, n),
                  lambda o: (o["triangles"], o["edges"], int(o["triples"])))
        ic = Side("igraph triad_census", peer("igraph_census", f, n), lambda o: census_of(o),
                  timeout=cfg["igraph_census_timeout"] if n == cfg["goal_n"] else cfg["igraph_census_timeout_small"])
        sides = [cli, lb, it, ic]
        nxs = None
        if nx_last and prob >= 0.01:
            # networkx's census is O(n^3) here: skip a size it cannot finish in the timeout
            n0, t0 = nx_last
            predicted = t0 * (n / n0) ** 3
            if predicted > cfg["nx_timeout"]:
                nx_dead = True
                print(f"  networkx skipped at n={n}: predicted {predicted:.0f} s (n^3 from n={n0}) "
                      f"> {cfg['nx_timeout']} s", flush=True)
                NX_SKIPPED.append(f"G({n}, {prob:g}): predicted {predicted:.0f} s from n = {n0}")
        if not nx_dead and n <= cfg["nx_max_n"]:
            nxs = Side("networkx triadic_census", peer("nx_census", f, n), lambda o: census_of(o),
                       timeout=cfg["nx_timeout"])
            sides.append(nxs)
        res = alternate(sides, cfg["reps"])
        sc, sl, rt, rc = res[0], res[1], res[2], res[3]
        if prob >= 0.01 and rc["median_wall_s"] and rc["median_compute_s"]:
            ig_times[n] = (rc["median_wall_s"], rc["median_compute_s"])
        elif prob >= 0.01 and len(ig_times) >= 2:
            # extrapolate the census itself (in-process), then add the last size's process overhead
            # (start-up, reading) scaled with the edge count (n^2 at fixed p)
            (n1, (_, c1)), (n2, (w2, c2)) = sorted(ig_times.items())[-2:]
            k = math.log(c2 / c1) / math.log(n2 / n1)
            est_c = c2 * (n / n2) ** k
            rc["estimate_s"] = est_c + (w2 - c2) * (n / n2) ** 2
            rc["estimate_note"] = (f"census extrapolated t ~ n^{k:.2f} from n = {n1}, {n2}: "
                                   f"{est_c:.0f} s in-process, {rc['estimate_s']:.0f} s whole process")
        tri, cen = sc["answer"] if sc["answer"] else (None, None)
        lib_ok = sl["answer"] == sc["answer"]
        big = n == cfg["goal_n"]
        ig_tri = rt["answer"][0] if rt["answer"] else None
        record("triads", f"{case}: census vs igraph triangle count", sc, rt,
               ("ratio", 10, ">= 10x") if big else None,
               (lib_ok and ig_tri == tri, f"triangles semvis {tri} igraph {ig_tri}"))
        if not rc["error"]:
            census_check = census_cmp(cen, rc["answer"], "igraph")
        else:
            # igraph's census did not finish: an undirected graph has only the types 003, 102, 201
            # and 300, which follow exactly from igraph's triangles, edges and connected triples
            ok, text = census_cmp(cen, undirected_census_from(n, rt["answer"], cen), "igraph")
            census_check = (ok, f"igraph's census did not finish; {text} with the census derived from "
                                "igraph's triangle count, edge count and degrees")
        record("triads", f"{case}: census vs igraph census", sc, rc,
               ("ratio", 1000, ">= 1000x") if big else None,
               census_check,
               note=(rc["error"] or "") + (f"; {rc['estimate_note']}" if rc.get("estimate_note") else ""))
        if nxs is not None:
            rn = res[4]
            if rn["error"]:
                nx_dead = True
            elif prob >= 0.01:
                nx_last = (n, rn["median_compute_s"] or rn["median_wall_s"])
            record("triads", f"{case}: census vs networkx census", sc, rn,
                   None, census_cmp(cen, rn["answer"], "networkx") if not rn["error"] else
                   (None, "networkx did not finish"),
                   note=rn["error"] or "")
        record("triads", f"{case}: census (library) vs igraph triangle count", sl, rt,
               ("ratio", 10, ">= 10x") if big else None,
               (lib_ok, "library and CLI agree" if lib_ok else "library and CLI DIFFER"))
        record("triads", f"{case}: census (library, in-process {fmt_s(sl['median_compute_s'])}) "
               "vs igraph census", sl, rc, ("ratio", 1000, ">= 1000x") if big else None,
               (lib_ok, "library and CLI agree" if lib_ok else "library and CLI DIFFER"),
               note=(rc["error"] or "") + (f"; {rc['estimate_note']}" if rc.get("estimate_note") else ""))


def same(a, b):
    return a is not None and b is not None and abs(a - b) <= 1e-9


def bench_hurst(cfg):
    print("Hurst R/S and DFA vs nolds", flush=True)
    cli = cli_has("hurst")
    for n in cfg["hurst_sizes"]:
        f = series("gauss", n)
        for est, task, goal in (("rs", "nolds_rs", 5), ("dfa", "nolds_dfa", 100)):
            sides = [Side("semvis lib", lib("hurst", f, est), lambda o: o["hurst"]),
                     Side(f"nolds {task[6:]}", peer(task, f), lambda o: o["hurst"])]
            if cli:
                sides.insert(1, Side("semvis CLI (R/S + DFA + variogram)",
                                     [SEMVIS, "hurst", f, "--estimator", est, "--json"],
                                     lambda o, e=est: o[f"hurst_{e}"], compute_key="-"))
            res = alternate(sides, cfg["reps"])
            s, p = res[0], res[-1]
            a, b = s["answer"], p["answer"]
            ok = a is not None and b is not None and abs(a - b) <= 0.02
            g = ("ratio", goal, f">= {goal}x") if n == max(cfg["hurst_sizes"]) else None
            chk = (ok, f"H semvis {a:.4f} nolds {b:.4f} (tolerance 0.02; white noise, H = 0.5)"
                   if ok or (a is not None and b is not None) else f"failed: {s['error'] or p['error']}")
            record("hurst", f"{est.upper()} n={n}", s, p, g, chk)
            if cli:
                record("hurst", f"{est.upper()} n={n} (CLI: all three estimators)", res[1], p, None,
                       (same(res[1]["answer"], a), "CLI equals library (to 1e-9)" if
                        same(res[1]["answer"], a) else f"CLI {res[1]['answer']} library {a}"))


def bench_models(cfg):
    print("models vs gplearn and scikit-learn", flush=True)
    table = ROOT / "data" / "table3.csv"
    # GP: both stochastic; the check is that both fit Table 3 well (training R^2 >= 0.7)
    sides = [Side("semvis lib GP", [LIB_MODELS, table, "gp", 1], lambda o: o["r2"]),
             Side("gplearn SymbolicRegressor", peer("gplearn", table, 1), lambda o: o["r2"],
                  slow_s=150)]  # a goal pair: 3 runs even though each takes a while
    res = alternate(sides, cfg["gp_reps"])
    a, b = res[0]["answer"], res[1]["answer"]
    record("models", "GP, Table 2 settings, Table 3 (22 rows)", res[0], res[1], ("ratio", 10, ">= 10x"),
           (a is not None and b is not None and a >= b - 0.05,
            f"training R^2 semvis {a:.3f} gplearn {b:.3f} (stochastic searches: semvis must fit at "
            "least as well, within 0.05)" if a is not None and b is not None else
            f"failed: {res[0]['error'] or res[1]['error']}"))
    sides = [Side("semvis lib MR", [LIB_MODELS, table, "mr", 1],
                  lambda o: [o["intercept"], *o["coefficients"]]),
             Side("sklearn LinearRegression", peer("sk_mr", table),
                  lambda o: [o["intercept"], *o["coefficients"]])]
    res = alternate(sides, cfg["reps"])
    a, b = res[0]["answer"], res[1]["answer"]
    ok = a is not None and b is not None and all(
        abs(x - y) <= 1e-6 * max(1.0, abs(y)) for x, y in zip(a, b))
    record("models", "MR (OLS, 6 features)", res[0], res[1], None,
           (ok, "coefficients equal to 1e-6 relative" if ok else f"semvis {a} sklearn {b}"))
    sides = [Side("semvis lib NN", [LIB_MODELS, table, "nn", 1], lambda o: o["r2"]),
             Side("sklearn MLPRegressor", peer("sk_nn", table, 1), lambda o: o["r2"],
                  max_runs=1)]  # no goal: one run (about 20 s) saves the budget
    res = alternate(sides, cfg["reps"])
    a, b = res[0]["answer"], res[1]["answer"]
    lr = (res[1]["answer"] is not None) and sides[1].result.get("lr")
    record("models", "NN (2 hidden layers of 8, SGD lr 0.6 momentum 0.5, online)", res[0], res[1],
           None, (a is not None and b is not None and a >= 0.7 and b >= 0.7,
                  f"training R^2 semvis {a:.3f} sklearn {b:.3f} (both >= 0.7)"
                  + (f"; sklearn diverged at lr 0.6 (linear output unit) and ran with lr {lr}"
                     if lr and lr != 0.6 else "") if a is not None and b is not None else
                  f"failed: {res[0]['error'] or res[1]['error']}"))


def bench_startup(cfg):
    print("process start-up", flush=True)
    sides = [Side("semvis --version", [SEMVIS, "--version"], lambda o: None),
             Side("python -c pass (venv)", [PY, "-c", "pass"], lambda o: None)]
    for sd in sides:  # neither prints JSON: time them by hand
        for _ in range(max(3, cfg["reps"])):
            t = time.perf_counter()
            subprocess.run([str(c) for c in sd.cmd], capture_output=True)
            sd.walls.append(time.perf_counter() - t)
    res = [sd.summary() for sd in sides]
    record("startup", "empty process (semvis does not link libtorch; semvis-models does)", res[0], res[1],
           None, None)


def gdal_python():
    """A python that imports osgeo.gdal: Debian's python3-gdal, installed with apt-get when it is
    missing and apt-get can run non-interactively as root. Returns (python or None, note)."""
    for py in ("/usr/bin/python3", shutil.which("python3") or ""):
        if py and subprocess.run([py, "-c", "from osgeo import gdal"], capture_output=True).returncode == 0:
            return py, ""
    if shutil.which("apt-get") and hasattr(os, "geteuid") and os.geteuid() == 0:
        env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
        install = ["apt-get", "install", "-y", "-q", "gdal-bin", "python3-gdal"]
        try:
            if subprocess.run(install, env=env, capture_output=True, timeout=900).returncode != 0:
                # a fresh machine may have no package lists yet
                subprocess.run(["apt-get", "update", "-q"], env=env, capture_output=True, timeout=300)
                subprocess.run(install, env=env, capture_output=True, timeout=900)
        except subprocess.TimeoutExpired:
            pass
        if subprocess.run(["/usr/bin/python3", "-c", "from osgeo import gdal"],
                          capture_output=True).returncode == 0:
            return "/usr/bin/python3", "installed by this run with apt-get"
    return None, "GDAL not installable here"


def bench_terrain(cfg, gdal_py):
    print("all-pairs terrain visibility vs GDAL viewshed and NumPy", flush=True)
    cli = cli_has("network")
    for s in cfg["fields"]:
        f = iid_field(s)
        sides = [Side("semvis lib", lib("network", f, "all", 0), lambda o: o["edges"],
                      max_runs=1 if cli else None)]
        if cli and s > cfg["terrain_lib_max"]:
            sides = []  # the CLI alone: a second semvis of a minute would not fit the budget
        if cli:
            co = ["--counts-only"] if cli_flag("network", "--counts-only") else []
            sides.append(Side("semvis CLI", [SEMVIS, "network", f, "--nodes", "all", *co, "--json"],
                              lambda o: o["edges"], compute_key="seconds"))
        g = None
        if gdal_py:
            g = Side("GDAL viewshed from every cell", peer("gdal_vis", f, py=gdal_py),
                     lambda o: o, timeout=cfg["gdal_timeout"])
            sides.append(g)
        wb = Side("whitebox_workflows visibility_index (every cell a station)", peer("wbw_vis", f),
                  lambda o: o.get("mean_visibility_index"), timeout=cfg["gdal_timeout"])
        sides.append(wb)
        npy = None
        if s <= cfg["numpy_max"]:
            npy = Side("NumPy definition", peer("numpy_vis", f), lambda o: o["edges"],
                       timeout=cfg["numpy_timeout"])
            sides.append(npy)
        res = alternate(sides, cfg["reps"])
        has_lib = res[0]["label"] == "semvis lib"
        if not has_lib:
            res.insert(0, None)
        main = res[1] if cli else res[0]
        e = main["answer"]
        cli_ok = (not cli) or (not has_lib) or res[1]["answer"] == res[0]["answer"]
        if g is not None:
            gs = res[2 if cli else 1]
            go = gs["answer"] or {}
            gs["answer"] = go.get("edges")
            txt = (f"semvis {e} edges; GDAL ordered pairs / 2 = {go.get('edges')}"
                   + (f", mutual {go['mutual_edges']}, either {go['either_edges']}" if "mutual_edges" in go else "")
                   + " (GDAL's viewshed uses its own line-of-sight model, not this definition: "
                     "not expected equal)")
            if s <= cfg["numpy_max"] and cli and not gs["error"]:
                ef = WORK / f"semvis_edges_{s}.txt"
                run([SEMVIS, "network", f, "--nodes", "all", "--edges", ef, "--json"])
                _, ag, err = run(peer("gdal_agree", f, ef, py=gdal_py), 600)
                ef.unlink(missing_ok=True)
                if ag:
                    txt += (f"; per pair over all {ag['pairs']} pairs, GDAL (both see each other) "
                            f"agrees with semvis on {100 * ag['agree_mutual']:.1f}%, (either sees "
                            f"the other) on {100 * ag['agree_either']:.1f}%")
            record("terrain", f"all cells of {s}x{s} i.i.d.", main, gs,
                   ("ratio", 10, ">= 10x"), (None, txt), note=gs["error"] or "")
        ws = next(r for r in res if r and r["label"].startswith("whitebox"))
        record("terrain", f"all cells of {s}x{s} i.i.d. vs whitebox_workflows", main, ws,
               ("ratio", 10, ">= 10x"),
               (None, f"semvis {e} edges; whitebox's mean visibility index {ws['answer']} (its own "
                      "approximate model: not comparable)"), note=ws["error"] or "")
        # The baseline in the same run: the pairwise walk (the oracle), once (a minute at 256^2).
        pw = Side("semvis lib, pairwise walk", lib("network", f, "all", 0, "-", "pairwise"),
                  lambda o: o["edges"], max_runs=1, timeout=cfg["gdal_timeout"])
        pws = alternate([pw], 1)[0]
        record("terrain", f"all cells of {s}x{s} i.i.d.: auto ({main.get('algorithm') or 'auto'}) "
               "vs the pairwise walk", main, pws,
               None, (pws["answer"] == e if pws["answer"] is not None else None,
                      f"edges auto {e}, pairwise {pws['answer']}"), note=pws["error"] or "")
        if npy is not None:
            ns = next(r for r in res if r and r["label"] == "NumPy definition")
            ok = ns["answer"] == e and cli_ok
            record("terrain", f"all cells of {s}x{s} i.i.d. vs NumPy", main, ns, None,
                   (ok if not ns["error"] else None,
                    f"edges semvis {e} NumPy {ns['answer']}" + (f" {ns['error']}" if ns["error"] else "")))
        if cli and has_lib:
            gs = res[2] if g is not None else None
            record("terrain", f"all cells of {s}x{s} i.i.d. (library, in-process "
                   f"{fmt_s(res[0]['median_compute_s'])})", res[0], gs,
                   ("ratio", 10, ">= 10x") if gs else None,
                   (cli_ok, "library equals CLI" if cli_ok else "library and CLI DIFFER"))


def bench_network(cfg):
    print("3D network on micrographs (absolute goals)", flush=True)
    cli = cli_has("network")
    m = micrographs(cfg["quick"])
    cases = [("big", f"random:{cfg['random_nodes']}", ("max_s", 0.3, "<= 0.3 s"), cfg["network_timeout"]),
             ("zeiss", "extrema", ("max_s", 15, "<= 15 s"), cfg["extrema_timeouts"][0]),
             ("big", "extrema", ("max_s", 6, "<= 6 s"), cfg["extrema_timeouts"][1])]
    for key, spec, goal, tmo in cases:
        label, path, resample = m[key]
        args = [path, spec, 1] + ([resample] if resample else [])
        sides = [Side("semvis lib", lib("network", *args), lambda o: (o["nodes"], o["edges"]),
                      timeout=tmo)]
        if cli and spec == "extrema":  # minutes each: the CLI alone
            sides = []
        if cli:
            co = ["--counts-only"] if cli_flag("network", "--counts-only") else []
            cmd = [SEMVIS, "network", path, "--nodes", spec, "--seed", 1, *co, "--json"]
            if resample:
                cmd[3:3] = ["--resample", resample]
            sides.append(Side("semvis CLI", cmd, lambda o: (o["nodes"], o["edges"]),
                              compute_key="seconds", timeout=tmo))
        # the slow cases run once: each is minutes of a 2-core machine
        first = alternate(sides, 1)
        slow = any((x["median_wall_s"] or 1e9) > 30 for x in first)
        res = first if slow else None
        lib_s = next((r for r in first if r["label"] == "semvis lib"), None)
        if not slow and cfg["reps"] > 1:
            for _ in range(cfg["reps"] - 1):
                for sd in sides:
                    sd.once()
            res = [sd.summary() for sd in sides]
        res = res or first
        s = res[-1]
        nodes_edges = res[0]["answer"]
        agree = len({str(r["answer"]) for r in res}) == 1
        record("network", f"{spec} over {label}", s, None, goal,
               (agree if nodes_edges is not None else None,
                f"nodes, edges = {nodes_edges}" + ("" if agree else " (library and CLI DIFFER)")
                + (f" {s['error']}" if s["error"] else "")),
               note=("library in-process " + fmt_s(lib_s["median_compute_s"]) if lib_s else "")
               + ("; 1 run (over 30 s)" if slow else ""))
        if len(res) > 1:  # the library too (no process start-up, no image reading in the timed part)
            record("network", f"{spec} over {label} (library)", res[0], None, goal,
                   (agree, "library equals CLI" if agree else "library and CLI DIFFER"))
        # The baseline in the same run: the other algorithm than auto's, once, in the library.
        ran = res[-1].get("algorithm")
        other = "sweep" if ran == "pairwise" else "pairwise"
        base = Side(f"semvis lib, {other}", lib("network", path, spec, 1, resample or "-", other),
                    lambda o: (o["nodes"], o["edges"]), max_runs=1, timeout=tmo)
        bs = alternate([base], 1)[0]
        same_answer = bs["answer"] == nodes_edges if bs["answer"] is not None else None
        record("network", f"{spec} over {label}: auto ({ran}) vs {other}", s, bs, None,
               (same_answer, f"{other}: nodes, edges = {bs['answer']}"), note=bs["error"] or "")
        # The lean lane-parallel walk at each dispatch level against the pairwise walk, all in the
        # library in this run (compute time: the same read and nodes on every side).
        if other == "pairwise":
            pw = bs
        else:
            pw = alternate([Side("semvis lib, pairwise",
                                 lib("network", path, spec, 1, resample or "-", "pairwise"),
                                 lambda o: (o["nodes"], o["edges"]), max_runs=1, timeout=tmo)], 1)[0]
        lanes_goal = ("ratio", 3, ">= 3x the pairwise walk") if spec == "extrema" \
            else ("ratio", 2, ">= 2x the pairwise walk")
        for simd in ("avx2", "scalar"):
            ln = alternate([Side(f"semvis lib, lanes ({simd})",
                                 ["env", f"SEMVIS_SIMD={simd}",
                                  *lib("network", path, spec, 1, resample or "-", "lanes")],
                                 lambda o: (o["nodes"], o["edges"], o.get("simd")), max_runs=1,
                                 timeout=tmo)], 1)[0]
            ok = (list(ln["answer"][:2]) == list(pw["answer"])) if ln["answer"] and pw["answer"] else None
            # semvis = the lanes, peer = the pairwise walk, same run: ratio = pairwise / lanes
            record("network", f"{spec} over {label}: lanes ({simd}) vs pairwise", ln, pw,
                   lanes_goal, (ok, f"lanes ran at {ln['answer'][2] if ln['answer'] else '-'}; "
                                f"nodes, edges = {ln['answer'][:2] if ln['answer'] else '-'}"),
                   note="library, one run each", basis="compute")


# ---------------------------------------------------------------- the Python package

PY_MODES = (("network", "semvis.network (Python)"),
            ("counts", "semvis.network counts_only (Python)"),
            ("native", "semvis._native.network (Python)"),
            ("pieces", "semvis.network step by step (Python)"))


def python_field(quick):
    """The field of the network group's random-N row as a float32 .npy, which both sides read
    (label, path): the micrograph read and block-mean resampled by the package's own reader (the
    library's read_height_field, as `peers network IMAGE ... RESAMPLE`), made once."""
    label, path, resample = micrographs(quick)["big"]
    if path.suffix == ".npy" and not resample:
        return label, path

    def make(p):
        code = ("import sys, numpy as np, semvis; "
                "m = semvis.read_micrograph(sys.argv[1], resample=int(sys.argv[2]) or None); "
                "np.save(sys.argv[3], np.ascontiguousarray(m.heights, dtype=np.float32))")
        subprocess.run([str(PYVENV_PY), "-c", code, str(path), str(resample or 0), str(p)], check=True)
    return label, save_once(WORK / f"{path.stem}_page1_resampled_{resample}.npy", make)


def bench_python(cfg):
    """The goal "calling semvis.network from Python costs at most 5 % more than the library
    call on a 6000-node network": the library (peers.rs: node set + Terrain + counts_with, in
    process) against the package's call timed in the Python process (py_network.py), fresh
    processes alternating, on the same .npy field, seed and algorithm (auto)."""
    print("Python package against the library (in-process times)", flush=True)
    label, f = python_field(cfg["quick"])
    spec, seed, alg = f"random:{cfg['random_nodes']}", 1, "auto"
    shape = list(np.load(f, mmap_mode="r").shape)
    tmo = cfg["network_timeout"]
    sides = [Side("semvis lib", lib("network", f, spec, seed, "-", alg), lambda o: o["edges"],
                  timeout=tmo)]
    sides += [Side(lab, [PYVENV_PY, PY_NETWORK, mode, f, spec, seed, alg], lambda o: o["edges"],
                   timeout=tmo) for mode, lab in PY_MODES]
    res = alternate(sides, cfg["python_reps"])
    lib_s, py = res[0], dict(zip((m for m, _ in PY_MODES), res[1:]))
    lo = sides[0].result or {}
    what = f"{spec} (seed {seed}, {alg}) over {label} as .npy {shape[0]}x{shape[1]}"

    def check(sd, how):
        o = sd.result
        if o is None or not lo:
            return (None, f"no answer: {sd.error or sides[0].error}")
        ok = (o["edges"] == lo["edges"] == o["edges_info"] and o["nodes"] == lo["nodes"]
              and [o["rows"], o["cols"]] == [lo["rows"], lo["cols"]] == shape
              and o["algorithm"] == lo["algorithm"] and o["degree_sum_ok"])
        return (ok, f"edges library {lo['edges']}, Python {o['edges']} ({how}); nodes "
                f"{lo['nodes']}/{o['nodes']}; field {lo['rows']}x{lo['cols']}/{o['rows']}x{o['cols']}; "
                f"algorithm {lo['algorithm']}/{o['algorithm']}; degree sum = 2 m: {o['degree_sum_ok']}")

    def meds(sd, key):
        return med([o.get(key) for o in sd.outs])

    goal = ("max_ratio_compute", 1.05, "<= 1.05x (Python / library, in-process)")
    c = {m: py[m]["median_compute_s"] for m, _ in PY_MODES}
    lc = lib_s["median_compute_s"]
    pieces = {
        "library_compute_s": [o["compute_s"] for o in sides[0].outs],
        **{f"{m}_compute_s": [o["compute_s"] for o in sd.outs] for (m, _), sd in zip(PY_MODES, sides[1:])},
        "median_heights_check_s": meds(sides[1], "heights_check_s"),
        "median_json_loads_s": meds(sides[1], "json_s"),
        # the wrapper's steps, each timed in the first call of a fresh process (pieces mode)
        **{f"pieces_median_{k}": meds(sides[4], k)
           for k in ("heights_check_s", "native_s", "json_s", "dataclass_s")},
        "median_import_s": meds(sides[1], "import_s"),
        "edge_array": (sides[1].result or {}).get("edge_array"),
    }
    # each round's Python / library, in order (the sides alternate, so a round shares the load)
    for (m, _), sd in zip(PY_MODES, sides[1:]):
        pairs = [a / b for a, b in zip(sd.computes, sides[0].computes) if a and b]
        pieces[f"{m}_paired_ratio_median"] = med(pairs)
    if lc and all(c.values()):
        pieces.update({
            "wrapper_minus_native_s": c["network"] - c["native"],
            "native_minus_counts_s": c["native"] - c["counts"],
            "counts_minus_library_s": c["counts"] - lc,
        })
    record("python", f"{what}: semvis.network(z, nodes, seed) with the edge list, against the "
           "library's counts (the Python side does more: neighbour lists, CSR, (m, 2) edges)",
           lib_s, py["network"], goal, check(sides[1], "len(net.edges)"), basis="compute")
    ROWS[-1]["breakdown"] = pieces
    record("python", f"{what}: semvis.network(..., counts_only=True), the library's work exactly "
           "(node set + Terrain + counts_with)", lib_s, py["counts"], goal,
           check(sides[2], "net.info['edges'], no edge list"), basis="compute")
    record("python", f"{what}: semvis._native.network (the extension alone, edge list, no wrapper)",
           lib_s, py["native"], None, check(sides[3], "rows of the edges array"), basis="compute")
    record("python", f"{what}: semvis.network's body step by step (py_network.py pieces: a timer "
           "around each step, their sum)", lib_s, py["pieces"], None,
           check(sides[4], "rows of the edges array"), basis="compute")
    if lc:
        print("  in-process medians: library " + fmt_s(lc) + "; " + "; ".join(
            f"{m} {fmt_s(v)} ({v / lc:.3f}x)" for m, v in c.items() if v), flush=True)


def python_report():
    """RESULTS.md's "Python package" section, from the python rows (this run's or kept)."""
    rows = [r for r in ROWS if r["group"] == "python"]
    if not rows:
        return []
    out = ["", "## Python package", "",
           "The goal: calling `semvis.network` from Python costs at most 5 % more than the "
           "library call on a 6000-node network. Both sides read the same float32 .npy field (the "
           "`network` group's random-6000 micrograph, made once into work/ by the package's reader) "
           "in a fresh process per run, alternating (library, then the Python sides, in every "
           "round), and are compared on in-process time:",
           "- library: `target/release/examples/peers network FIELD.npy random:6000 1 - auto`; its "
           "`compute_s` (benches/peers/peers.rs) is node set + `Terrain::new` + `counts_with` "
           "(degrees and edge count only: no neighbour lists, no CSR, no triad census), the .npy "
           "reading excluded;",
           "- Python (`benches/peers/py_network.py` in target/pyvenv/bin/python): the field loaded "
           "with NumPy (float32, C-contiguous, not timed), then time.perf_counter around the one "
           "call: `semvis.network(z, nodes='random:6000', seed=1)` (600 nodes with --quick; the wrapper's array check, "
           "argument conversion, the Rust computation with the GIL released, edges, degrees and "
           "positions back as NumPy arrays, the JSON info parsed), the same with "
           "`counts_only=True` (the library's work exactly), `semvis._native.network` alone, and "
           "the wrapper's body step by step (`pieces`, a timer around each step).",
           "Whole-process times (in the table) add interpreter start-up and imports on the Python "
           f"side; the goal is on the in-process ratio. {rows[0]['semvis']['runs']} rounds.", ""]
    out += ["| Python call | in-process median | Python / library | goal | met |",
            "| --- | --- | --- | --- | --- |"]
    for r in rows:
        lib_c = r["semvis"]["median_compute_s"]
        p = r["peer"]
        met = {True: "yes", False: "**no**", None: "unknown"}[r.get("met")] if "goal" in r else ""
        out.append(f"| {p['label']} | {fmt_s(p['median_compute_s'])} (library {fmt_s(lib_c)}) | "
                   f"{row_ratio_txt(r)} | {r.get('goal', '')} | {met} |")
    b = next((r["breakdown"] for r in rows if r.get("breakdown")), None)
    if b and b.get("pieces_median_native_s") is not None:
        out += ["", "The wrapper's own steps, timed one by one in the first call of a fresh process "
                "(`pieces`, medians): `_heights_of` (dtype, contiguity, `np.isfinite(z).all()`) "
                f"{b['pieces_median_heights_check_s'] * 1e3:.2f} ms, `_native.network` "
                f"{fmt_s(b['pieces_median_native_s'])}, `json.loads` of the info "
                f"{b['pieces_median_json_s'] * 1e3:.3f} ms, `Network(...)` "
                f"{b['pieces_median_dataclass_s'] * 1e3:.3f} ms: everything but the extension call "
                f"is {sum(b['pieces_median_' + k] for k in ('heights_check_s', 'json_s', 'dataclass_s')) * 1e3:.2f} ms."]
    lib_runs = b.get("library_compute_s") if b else None
    if b and b.get("wrapper_minus_native_s") is not None and lib_runs:
        ea = b.get("edge_array")
        spread = (max(lib_runs) - min(lib_runs)) / statistics.median(lib_runs)
        out += ["", "Differences of the medians of separate processes (the library's own runs spread "
                f"over {spread:.0%} of its median, so these are within the noise unless larger than "
                f"that): `semvis.network` - `_native.network` {b['wrapper_minus_native_s'] * 1e3:+.1f} ms; "
                f"`_native.network` with edges - `counts_only` (neighbour lists, CSR, the (m, 2) "
                f"array{f' {ea[0][0]} x 2 {ea[1]}' if ea else ''}) "
                f"{b['native_minus_counts_s'] * 1e3:+.1f} ms; `counts_only` - library (the binding on "
                f"the library's own work) {b['counts_minus_library_s'] * 1e3:+.1f} ms."]
    if b:
        pr = [f"{m} {b[m + '_paired_ratio_median']:.3f}x" for m, _ in PY_MODES
              if b.get(m + "_paired_ratio_median")]
        if pr:
            out += ["", "Median of each round's own ratio (Python / library of the same round): "
                    + ", ".join(pr) + "."]
        runs = {k: [round(x, 3) for x in v] for k, v in b.items() if k.endswith("_compute_s")}
        out += ["", "Every run's in-process seconds, in order: " + "; ".join(
            f"{k[:-len('_compute_s')]} {v}" for k, v in runs.items()) + "."]
    return out


# ---------------------------------------------------------------- phase (carbide area fraction)

PHASE_MODES = ("otsu", "multi-otsu:3")
SK_PRS = "scikit-image PRs #6596 and #8252 (open)"


def sem_bins(z, lo, hi):
    """semvis' histogram bin of every pixel (crates/semvis-image/src/threshold.rs): 256 bins over
    [min, max], bin = floor((v - lo) / (hi - lo) * 256) in f64, the maximum in the last bin."""
    return np.minimum(((np.asarray(z, dtype=np.float64) - lo) / (hi - lo) * 256).astype(np.int64), 255)


def is_8bit(z):
    """Integer grey levels in 0..255: the field of an 8-bit micrograph (skimage's uint8 path)."""
    return bool(np.all(z == np.round(z)) and z.min() >= 0 and z.max() <= 255)


def grey_offsets(z, lo):
    """The pixels' grey levels relative to the minimum, as semvis sums them (`v - lo`), scaled by a
    power of two 2^p to integers (float32 values are dyadic): (q, p, exact), exact when every q is
    an integer and their total is below 2^53 (so float64 sums of them are exact)."""
    d = z.astype(np.float64) - lo  # exact for float32 values
    for p in range(31):
        q = d * 2.0 ** p
        if np.all(q == np.floor(q)):
            return q, p, bool(q.sum() < 2.0 ** 53)
    return d, None, False


def split_score(q, classes, k):
    """Otsu's criterion of a partition of the pixels, exactly: sum over the classes of S_c^2 / W_c
    (W_c pixels, S_c the sum of their grey levels q; an empty class adds 0). For two classes this
    is the between-class variance w0 w1 (mu0 - mu1)^2 up to terms that do not depend on the split,
    and it does not change when every level is shifted by a constant."""
    from fractions import Fraction

    w = np.bincount(classes.ravel(), minlength=k)
    s = np.bincount(classes.ravel(), weights=q.ravel(), minlength=k)
    return sum((Fraction(float(si)) ** 2 / int(wi) for wi, si in zip(w, s) if wi), Fraction(0))


def best_splits(counts, sums, k, first_extra=0, empty_adds_zero=False):
    """The k - 1 cuts (last bin of each darker class) maximising sum_c S_c^2 / W_c over a histogram
    of pixel counts and per-bin sums of grey levels; ties to the darkest split. Empty classes are
    not allowed (semvis' rule) unless empty_adds_zero (skimage's multi-Otsu: they add 0).
    first_extra is added to the first class's first moment: `counts[0]` reproduces skimage's
    multi-Otsu, which starts its first moment at `first_moment[0] = prob[0]` (bin 0 scored as level
    1, not 0). Candidates in float64 (vectorised), the best decided exactly (Fractions).
    Returns (cuts, exact best score)."""
    from fractions import Fraction

    counts = np.asarray(counts, dtype=np.float64)
    sums = np.asarray(sums, dtype=np.float64)
    n = len(counts)
    W = np.concatenate([[0.0], np.cumsum(counts)])
    S = np.concatenate([[0.0], np.cumsum(sums)])
    empty = 0.0 if empty_adds_zero else -np.inf

    def f(a, b):  # classes of bins a..b (arrays), float64
        w = W[b + 1] - W[a]
        s = S[b + 1] - S[a] + np.where(a == 0, float(first_extra), 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(w > 0, s * s / np.where(w > 0, w, 1), empty)

    if k == 2:
        i = np.arange(n - 1)
        cuts = np.stack([i], axis=1)
        fs = f(np.zeros_like(i), i) + f(i + 1, np.full_like(i, n - 1))
    elif k == 3:
        i, j = np.triu_indices(n - 1, k=1)  # 0 <= i < j <= n - 2
        cuts = np.stack([i, j], axis=1)
        fs = f(np.zeros_like(i), i) + f(i + 1, j) + f(j + 1, np.full_like(j, n - 1))
    else:
        raise ValueError("2 or 3 classes")

    def exact(c):
        edges = [-1, *[int(x) for x in c], n - 1]
        tot = Fraction(0)
        for q, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
            w = int(W[b + 1] - W[a + 1])
            s = Fraction(float(S[b + 1] - S[a + 1])) + (int(first_extra) if q == 0 else 0)
            if w:
                tot += s * s / w
            elif not empty_adds_zero:
                return None
        return tot

    top = fs.max()
    near = [tuple(int(x) for x in c) for c in cuts[fs >= top - abs(top) * 1e-9]]
    scored = [(exact(c), c) for c in near]
    scored = [(e, c) for e, c in scored if e is not None]
    best = max(e for e, _ in scored)
    return min(c for e, c in scored if e == best), best


def level_histogram(z, lo, p):
    """The distinct grey levels of z with their pixel counts and the sums of their offsets
    (v - lo) 2^p: Otsu's criterion over the grey levels themselves."""
    u, c = np.unique(z, return_counts=True)
    return u, c, c * ((u.astype(np.float64) - lo) * 2.0 ** (p or 0))


def exact_level_otsu(z, k, lo, p, max_levels=1024):
    """Otsu (k = 2) or multi-Otsu (k = 3) over the distinct grey levels of z, exactly, by brute
    force over every split between them: the largest grey level of each darker class. None when
    there are more than max_levels levels (a 16-bit field)."""
    u, c, s = level_histogram(z, lo, p)
    if len(u) > max_levels or len(u) < k:
        return None
    cuts, _ = best_splits(c, s, k)
    return [float(u[i]) for i in cuts]


def classes_of(z, ts):
    """Class of every pixel by the rule both sides state: class j holds t_{j-1} < z <= t_j."""
    return sum((z > t).astype(np.int64) for t in ts)


def skimage_u8_bug(z, k, tk):
    """skimage's multi-Otsu on a uint8 array: its histogram has one bin per grey level from the
    image's minimum to its maximum (`source_range='image'`), bin i = level lo + i, the indices i its
    levels (an affine image of the grey levels, so the right criterion), but
    `first_moment[0] = prob[0]` scores bin 0 (the minimum, never empty) as index 1. The split that
    criterion gives, exactly, against the correct one, and whether it is skimage's answer."""
    u = z.astype(np.int64)
    lo = int(u.min())
    h = np.bincount((u - lo).ravel())
    idx = np.arange(len(h), dtype=np.float64)
    bugged, _ = best_splits(h, idx * h, k, first_extra=int(h[0]), empty_adds_zero=True)
    right, _ = best_splits(h, idx * h, k, empty_adds_zero=True)
    bt, rt = [float(lo + i) for i in bugged], [float(lo + i) for i in right]
    return {"bin0_grey": float(lo), "bin0_px": int(h[0]), "bin0_share": float(h[0] / z.size),
            "bugged_thresholds": bt, "correct_thresholds": rt,
            "reproduces_skimage": bt == [float(t) for t in tk],
            "changes_answer": not np.array_equal(classes_of(z, bt), classes_of(z, rt))}


def float_path(z, mode, sem_cls, h_sem):
    """For reference, skimage on the field as float32 (its float path: 256 bins over [min, max],
    the bin CENTRES as levels, i.e. Otsu over bin indices, semvis' convention before its bins kept
    the sums of their values; the threshold returned is the centre of the split bin)."""
    from skimage.filters import threshold_multiotsu, threshold_otsu

    k = 2 if mode == "otsu" else int(mode.split(":")[1])
    zf = z.astype(np.float32)
    tf = ([float(threshold_otsu(zf))] if k == 2 else
          [float(t) for t in threshold_multiotsu(zf, classes=k)])
    h_np, edges = np.histogram(zf, bins=256)
    centres = (edges[:-1] + edges[1:]) / 2
    idx = [int(np.argmin(np.abs(centres - t))) for t in tf]
    ii = np.arange(256, dtype=np.float64)
    by_index, _ = best_splits(h_np, ii * h_np, k)
    d = {"thresholds": tf, "bins": idx, "same_histogram_as_semvis": bool(np.array_equal(h_np, h_sem)),
         "index_criterion_best_bins": list(by_index),
         "class_px_differing_from_semvis": int((classes_of(z, tf) != sem_cls).sum()),
         "area_fraction": float((z > tf[-1]).mean())}
    if k > 2:
        bug, _ = best_splits(h_np, ii * h_np, k, first_extra=int(h_np[0]), empty_adds_zero=True)
        d["index_criterion_with_bin0_bug_bins"] = list(bug)
    d["explained"] = idx == d.get("index_criterion_with_bin0_bug_bins", d["index_criterion_best_bins"])
    return d


def phase_verify(z, sem, sk, mode, sk_input):
    """Everything the phase table says about one field and one threshold mode: semvis' answer
    against NumPy counts and scikit-image's labelling of semvis' own phase; semvis' split against
    the exact maximum of its criterion and the exact Otsu over the grey levels; scikit-image's
    pipeline (on the uint8 array for 8-bit fields) against semvis', and where they differ, which
    side the criterion prefers (exactly) and why."""
    from skimage.measure import label, regionprops

    k = len(sem["thresholds"]) + 1
    n = z.size
    lo, hi = float(z.min()), float(z.max())
    q, p, exact = grey_offsets(z, lo)
    bins = sem_bins(z, lo, hi)
    h_sem = np.bincount(bins.ravel(), minlength=256)
    sums = np.bincount(bins.ravel(), weights=q.ravel(), minlength=256)
    u = np.unique(z)
    ts, tk = sem["thresholds"], sk["thresholds"]
    cls_s, cls_k = classes_of(z, ts), classes_of(z, tk)
    mask_s, mask_k = cls_s == k - 1, cls_k == k - 1
    d = {"mode": mode, "shape": list(z.shape), "grey_range": [lo, hi], "distinct_levels": int(len(u)),
         "skimage_input": sk_input, "bin_width": (hi - lo) / 256,
         "levels_per_bin_max": int(np.bincount(sem_bins(u, lo, hi), minlength=256).max()),
         "semvis_thresholds": ts, "semvis_bins": [int(sem_bins(np.array([t]), lo, hi)[0]) for t in ts],
         "skimage_thresholds": tk,
         "class_px_differing": int((cls_s != cls_k).sum()),
         "mask_px_differing": int((mask_s != mask_k).sum()),
         "area_fraction": {"semvis": sem["area_fraction"], "numpy": float(mask_s.sum() / n),
                           "skimage": sk["area_fraction"]},
         "class_fractions": {"semvis": sem["class_fractions"],
                             "numpy": (np.bincount(cls_s.ravel(), minlength=k) / n).tolist(),
                             "skimage": sk["class_fractions"]}}
    d["same_classes"] = d["class_px_differing"] == 0
    if not d["same_classes"]:
        d["grey_levels_differing"] = [float(v) for v in np.unique(z[cls_s != cls_k])[:8]]
    # semvis' particles against skimage's labelling of semvis' own phase
    props = regionprops(label(mask_s, connectivity=2))
    hh, ww = mask_s.shape
    border = [p_.bbox[0] == 0 or p_.bbox[1] == 0 or p_.bbox[2] == hh or p_.bbox[3] == ww for p_ in props]
    inner = np.array([p_.area for p_, b in zip(props, border) if not b], dtype=np.float64)
    sp = sem["particles"]
    d["particles"] = {
        "semvis": [sp["count"], sp["touching_border"], sp["mean_area_px"], sp["median_area_px"]],
        "skimage_on_semvis_phase": [len(props), int(sum(border)),
                                    float(inner.mean()) if len(inner) else None,
                                    float(np.median(inner)) if len(inner) else None],
        "skimage_pipeline": [sk["count"], sk["touching_border"], sk["mean_area_px"], sk["median_area_px"]]}
    close = lambda a, b: (a is None and b is None) or (a is not None and b is not None and abs(a - b) <= 1e-12 * max(1, abs(b)))
    d["semvis_consistent"] = (
        d["area_fraction"]["semvis"] == d["area_fraction"]["numpy"]
        and d["class_fractions"]["semvis"] == d["class_fractions"]["numpy"]
        and all(close(a, b) for a, b in zip(d["particles"]["semvis"], d["particles"]["skimage_on_semvis_phase"])))
    # Otsu's criterion with the pixels' own grey levels (semvis' per-bin sums), exactly
    best, best_score = best_splits(h_sem, sums, k)
    s_sem, s_k = split_score(q, cls_s, k), split_score(q, cls_k, k)
    d["criterion"] = {"exact": exact, "scale_log2": p, "exact_best_bins": list(best),
                      "semvis_is_best": s_sem == best_score, "skimage_is_best": s_k == best_score,
                      "skimage_rel_below_best": float((best_score - s_k) / best_score)}
    # Otsu over the distinct grey levels themselves, brute force (independent of semvis' bins)
    tl = exact_level_otsu(z, k, lo, p)
    d["exact_level_otsu"] = tl
    d["semvis_equals_level_otsu"] = None if tl is None else bool(np.array_equal(classes_of(z, tl), cls_s))
    d["skimage_equals_level_otsu"] = None if tl is None else bool(np.array_equal(classes_of(z, tl), cls_k))
    if sk_input == "uint8" and k > 2:
        d["skimage_bug"] = skimage_u8_bug(z, k, tk)
    pipe_equal = all(close(a, b) for a, b in zip(d["particles"]["semvis"], d["particles"]["skimage_pipeline"]))
    d["equal"] = (d["same_classes"] and d["semvis_consistent"] and pipe_equal
                  and d["area_fraction"]["skimage"] == d["area_fraction"]["semvis"])
    causes = []
    if not d["same_classes"]:
        bug = d.get("skimage_bug")
        right = ("semvis' split" if d["criterion"]["semvis_is_best"] else
                 "neither side's split" if not d["criterion"]["skimage_is_best"] else "skimage's split")
        if bug and bug["reproduces_skimage"] and bug["changes_answer"]:
            d["tag"] = "skimage's multi-Otsu first-moment bug"
            causes.append(
                f"skimage's thresholds {fmt_t(tk)} are not the maximum of Otsu's criterion over the "
                f"grey levels (exactly {d['criterion']['skimage_rel_below_best']:.2e} below it; the "
                f"maximum is {right}, exact grey-level Otsu {fmt_t(tl or [])}): its multi-Otsu "
                f"starts the first moment at `first_moment[0] = prob[0]`, scoring bin 0 (grey "
                f"{bug['bin0_grey']:g}, {bug['bin0_px']} px, {bug['bin0_share']:.1%}) as level "
                f"{bug['bin0_grey'] + 1:g}; that criterion, exactly, gives skimage's thresholds; {SK_PRS}")
        elif sk_input != "uint8":
            d["tag"] = "skimage's float path scores bin centres"
            causes.append(f"skimage's float path scores the bin centres (not the grey values) and "
                          f"returns a bin centre; by the criterion over the grey values the maximum "
                          f"is {right}")
        elif d["criterion"]["semvis_is_best"] and d["criterion"]["skimage_is_best"]:
            d["tag"] = "a tie"
            causes.append("both splits score the maximum exactly (a tie; semvis takes the darkest)")
        else:
            d["tag"] = "another split"
            causes.append(f"skimage's classes score {d['criterion']['skimage_rel_below_best']:.2e} "
                          f"below the maximum; the maximum is {right}")
        if k > 2 and not d["mask_px_differing"]:
            causes.append("the phase itself (the brightest class) is the same mask: A_A and "
                          "particles equal, the class fractions below it differ")
    elif not pipe_equal:
        d["tag"] = "particles differ"
        causes.append("same classes but skimage's pipeline counts other particles")
    if not d["criterion"]["semvis_is_best"]:
        d["tag"] = "semvis not the maximum"
        causes.append(f"semvis' split is not the exact maximum of its criterion (bins "
                      f"{list(best)}, semvis {d['semvis_bins']})")
    if not d["semvis_consistent"]:
        d["tag"] = "semvis inconsistent"
        causes.append("semvis' own numbers do not match NumPy / skimage's labelling of its phase")
    d["causes"] = causes
    if sk_input == "uint8":
        d["float_path"] = float_path(z, mode, cls_s, h_sem)
    return d


def sem_fields(tmp):
    """(label, tif, page, npy of the cropped height field, heightfield JSON) for every page of
    every shared micrograph; [] when the folder is absent."""
    if not SEM_DIR.is_dir():
        return []
    out = []
    for f in sorted(SEM_DIR.glob("*.tif")):
        page, pages = 1, 1
        while page <= pages:
            npy = Path(tmp) / f"{f.stem}_p{page}.npy"
            _, hf, err = run([SEMVIS, "heightfield", f, "--page", page, "--json", "--save-npy", npy])
            if err:
                print(f"  {f.name} page {page}: heightfield failed: {err}", flush=True)
                break
            pages = hf.get("page_count") or 1
            label = f.name + (f" page {page}" if pages > 1 else "")
            out.append((label, f, page, npy, hf))
            page += 1
    return out


def bench_carbide(cfg):
    """semvis phase --preset carbide against the scikit-image carbide pipelines of carbide.py
    (whole process each, same run) on two images of the artefact set of `make validate`: all
    artefacts but rims at 5 %, and noise at 25 %."""
    import tempfile

    print("carbide recipe vs scikit-image pipelines (whole process)", flush=True)
    tmp = Path(tempfile.mkdtemp(prefix="semvis-carbide-"))
    try:
        subprocess.run([SEMVIS, "synth", tmp, "--artefact-set"], check=True, capture_output=True)
        for image in ["combined_05.tif", "noise_25.tif"]:
            f = tmp / image
            sem = Side("semvis phase --preset carbide",
                       [SEMVIS, "phase", f, "--preset", "carbide", "--json"],
                       lambda o: o["area_fraction"], compute_key="-")
            for name in ["scikit-image ImageJ-like", "scikit-image carde-like"]:
                sk = Side(name, [PY, HERE / "carbide.py", "--one", name, f],
                          lambda o: o.get("area_fraction"), compute_key="-")
                ss, ks = alternate([sem, sk], cfg["reps"])
                goal = (("ratio", 20, ">= 20x the ImageJ-like pipeline, whole process")
                        if name.endswith("ImageJ-like") else None)
                note = (f"area fraction semvis {ss['answer']:.4f}, {name} {ks['answer']:.4f}"
                        if ss["answer"] is not None and ks["answer"] is not None else "")
                record("carbide", f"{image} (1024x768)", ss, ks, goal, None, note)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def bench_phase(cfg):
    """semvis phase against scikit-image on the pixels semvis analyses: every page of every shared
    micrograph, the cropped height field `semvis heightfield --save-npy` writes (into a temporary
    folder outside the repository, removed after); skimage on it as uint8 where it is 8-bit (one
    bin per grey level, what a user of an 8-bit micrograph runs), else as float32."""
    import tempfile

    print("phase (carbide area fraction) vs scikit-image", flush=True)
    tmp = tempfile.mkdtemp(prefix="semvis-phase-")
    try:
        fields = sem_fields(tmp)
        ups = []
        for _ in range(5):
            t = time.perf_counter()
            subprocess.run([SEMVIS, "--version"], capture_output=True)
            ups.append(time.perf_counter() - t)
        startup = statistics.median(ups)
        try:
            torch = "torch" in subprocess.run(["ldd", SEMVIS], capture_output=True, text=True).stdout
        except OSError:
            torch = None
        if not fields:
            msg = f"skipped: no micrographs in {shown(SEM_DIR)} (set SEMVIS_SEM_DIR)"
            print(f"  {msg}", flush=True)
            dummy = {"label": "semvis CLI", "cmd": "", "runs": 0, "wall_s": [], "median_wall_s": None,
                     "median_compute_s": None, "answer": None, "algorithm": None, "error": msg}
            row = record("phase", "no micrographs", dummy, None, None, (None, msg))
            row["phase"] = {"skipped": msg}
            return
        for label, f, page, npy, hf in fields:
            z = np.load(npy)
            sk_input = "uint8" if is_8bit(z) else "float32"
            for mode in PHASE_MODES:
                sem = Side("semvis CLI", [SEMVIS, "phase", f, "--page", page, "--threshold", mode, "--json"],
                           lambda o: o["area_fraction"], compute_key="-")
                sk = Side(f"skimage threshold + label + regionprops ({sk_input})",
                          peer("skimage_phase", npy, mode, sk_input), lambda o: o.get("area_fraction"))
                constant = bool(np.ptp(z) == 0)
                res = alternate([sem, sk], 1 if constant else cfg["reps"])
                ss, ks = res
                case = f"{mode} on {label}"
                if constant or (ss["error"] and "constant" in ss["error"]):
                    o = sk.result or {}
                    reason = (ss["error"] or "").split("error: ")[-1].split(": ", 1)[-1].strip()
                    ok = bool(constant and ss["error"] and "constant" in ss["error"] and o.get("constant"))
                    txt = (f"skipped, constant field {z.shape[1]}x{z.shape[0]} (value {float(z.flat[0]):g}): "
                           f"semvis refuses ({reason!r}); skimage sees it constant too "
                           f"(threshold_otsu returns the value, {o.get('phase_pixels')} phase px; "
                           f"threshold_multiotsu: {o.get('multiotsu_error', '')[:60]}...)"
                           if ok else f"constant {constant}, semvis {ss['error']!r}, skimage {o}")
                    row = record("phase", case, ss, ks, None, (ok, txt))
                    row["phase"] = {"file": label, "mode": mode, "skipped": "constant", "reason": reason,
                                    "shape": list(z.shape), "ok": ok}
                    continue
                if ss["error"] or ks["error"]:
                    row = record("phase", case, ss, ks, None,
                                 (False, f"failed: semvis {ss['error']!r} skimage {ks['error']!r}"))
                    row["phase"] = {"file": label, "mode": mode, "failed": True}
                    continue
                so, ko = sem.result, sk.result
                shape_ok = [so["height"], so["width"]] == list(z.shape)
                d = phase_verify(z, so, ko, mode, sk_input)
                d.update(file=label, shape_equals_phase=shape_ok, semvis_startup_s=startup,
                         semvis_links_libtorch=torch,
                         crop=hf.get("crop_detail"), semvis_wall_s=ss["median_wall_s"],
                         skimage_compute_s=ks["median_compute_s"], skimage_wall_s=ks["median_wall_s"])
                d["ratio_compute_over_semvis_wall"] = (
                    ks["median_compute_s"] / ss["median_wall_s"]
                    if ks["median_compute_s"] and ss["median_wall_s"] else None)
                if not shape_ok:
                    d["causes"].append(f"heightfield's field {z.shape} is not phase's "
                                       f"{so['height']}x{so['width']}")
                ok = d["equal"] and shape_ok
                txt = (f"skimage on {sk_input}; thresholds semvis {fmt_t(d['semvis_thresholds'])} skimage "
                       f"{fmt_t(d['skimage_thresholds'])} exact grey-level Otsu "
                       f"{fmt_t(d['exact_level_otsu']) if d['exact_level_otsu'] else '-'}; "
                       f"px in another class {d['class_px_differing']}; A_A semvis "
                       f"{so['area_fraction']:.6f} skimage {ko['area_fraction']:.6f}; particles "
                       f"{so['particles']['count']} / {ko['count']}" + ("" if ok else "; " + "; ".join(d["causes"])))
                row = record("phase", case, ss, ks, None, (ok, txt))
                row["phase"] = d
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def fmt_t(ts):
    return "[" + ", ".join(f"{t:.6g}" for t in ts) + "]"


def phase_report():
    """The phase section of RESULTS.md from the rows (so a later --only run keeps it)."""
    rows = [r for r in ROWS if r["group"] == "phase"]
    if not rows:
        return []
    lines = ["", "## Phase (carbide area fraction) vs scikit-image", "",
             "`semvis phase FILE [--page P] --threshold otsu|multi-otsu:3 --json` against scikit-image on "
             "exactly the pixels semvis analyses: the cropped height field of `semvis heightfield "
             "--save-npy` (its shape checked equal to phase's width x height). semvis' Otsu scores its "
             "256-bin histogram over [min, max] with each bin's sum of grey values, so the class means "
             "are those of the pixels' own grey levels: on an 8-bit field (at most 256 levels, each bin "
             "holding one level at most) that is exactly Otsu over the grey values. skimage runs on "
             "the field as a uint8 array where it is 8-bit (\"skimage on\": one bin per grey level, "
             "what a user of an 8-bit micrograph gets; the same criterion, so the classes must be "
             "equal pixel for pixel), else as float32. Thresholds: both report the largest grey level "
             "of the darker class (skimage's uint8 thresholds are grey levels), the phase is `z > t` "
             "(the brightest class). \"exact\" is Otsu over the distinct grey levels computed by "
             "brute force in rational arithmetic (NumPy + Fractions). Particles: 8-connected "
             "(`label(connectivity=2)`), those whose bounding box touches the border counted but left "
             "out of the mean and median area (semvis' rule). Cells read semvis / skimage; \"on "
             "semvis' phase\" is skimage's labelling of semvis' own mask (the labelling check "
             "independent of the threshold), \"pipeline\" is skimage's threshold, mask, label and "
             "regionprops end to end. A_A NumPy: the count of semvis' mask / all pixels.", "",
             "| field | threshold | skimage on | t semvis | t skimage | t exact | px in another class | particles semvis / on semvis' phase / pipeline | touching border | mean area px | median area px | A_A semvis / NumPy / skimage | verdict |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    notes, timing, startups = [], [], []
    for r in rows:
        d = r.get("phase") or {}
        if "skipped" in d and "file" not in d:
            lines.append(f"| - | - | - | - | - | - | - | - | - | - | - | - | {d['skipped']} |")
            continue
        if d.get("skipped"):
            lines.append(f"| {d['file']} ({d['shape'][1]}x{d['shape'][0]}) | {d['mode']} | - | refused: constant | "
                         f"constant | - | - | - | - | - | - | - | skipped: constant field "
                         f"({'both see it constant' if d['ok'] else '**check failed**'}) |")
            continue
        if d.get("failed"):
            lines.append(f"| {d['file']} | {d['mode']} | | failed | | | | | | | | | **failed** |")
            continue
        p = d["particles"]
        f3 = lambda i, fmt="{}": " / ".join("-" if x[i] is None else fmt.format(x[i])
                                            for x in (p["semvis"], p["skimage_on_semvis_phase"], p["skimage_pipeline"]))
        af = d["area_fraction"]
        verdict = "equal" if r.get("check_ok") else f"**differs**: {d.get('tag', 'see below')}"
        lines.append(
            f"| {d['file']} ({d['shape'][1]}x{d['shape'][0]}) | {d['mode']} | {d['skimage_input']} | "
            f"{fmt_t(d['semvis_thresholds'])} | {fmt_t(d['skimage_thresholds'])} | "
            f"{fmt_t(d['exact_level_otsu']) if d['exact_level_otsu'] else '-'} | "
            f"{d['class_px_differing']} | {f3(0)} | {f3(1)} | "
            f"{f3(2, '{:.4f}')} | {f3(3, '{:g}')} | {af['semvis']:.6f} / {af['numpy']:.6f} / "
            f"{af['skimage']:.6f} | {verdict} |")
        if d["causes"]:
            notes.append(f"- {d['file']}, {d['mode']}: " + "; ".join(d["causes"]) + ".")
        rc = d.get("ratio_compute_over_semvis_wall")
        startups.append((d.get("semvis_startup_s"), d.get("semvis_links_libtorch")))
        timing.append(f"| {d['file']} | {d['mode']} | {d['skimage_input']} | {fmt_s(d['semvis_wall_s'])} | "
                      f"{fmt_s(d['skimage_compute_s'])} | {fmt_s(d['skimage_wall_s'])} | "
                      f"{'-' if rc is None else f'{rc:.1f}x'} | {ratio_txt(r.get('ratio'))} |")
    checks = [r.get("phase") or {} for r in rows]
    full = [c for c in checks if c.get("file") and not c.get("skipped") and not c.get("failed")]
    if not full:
        return lines
    allof = lambda xs: "all" if all(xs) else "**not all**"
    u8 = [c for c in full if c["skimage_input"] == "uint8"]
    lev = [c for c in full if c.get("semvis_equals_level_otsu") is not None]
    ex = [c for c in full if c["criterion"]["exact"]]
    lines += ["", "Checks on every analysed field: "
              + (f"8-bit fields ({len(u8)} of {len(full)} rows) with at most one grey level in each of "
                 f"semvis' 256 bins ({allof(c['levels_per_bin_max'] <= 1 for c in u8)}); " if u8 else "")
              + "semvis' A_A and class fractions equal to NumPy counts and its particles equal to "
              f"skimage's labelling of its phase ({allof(c['semvis_consistent'] for c in full)}); "
              "semvis' split the exact maximum of Otsu's criterion (sum over classes of S^2 / W) over "
              "its 256-bin histogram with each bin's sum of the pixels' grey values, two and three "
              f"classes, in rational arithmetic ({len([c for c in full if c['criterion']['semvis_is_best']])} "
              f"of {len(full)}{'' if len(ex) == len(full) else f'; exact sums on {len(ex)}'}); "
              "semvis' classes equal to those of the exact grey-level Otsu (brute force over the "
              f"distinct levels) ({len([c for c in lev if c['semvis_equals_level_otsu']])} of {len(lev)}); "
              f"height field shape = phase's ({allof(c['shape_equals_phase'] for c in full)})."]
    bugs = [c for c in full if c.get("skimage_bug")]
    if bugs:
        lines += ["", "skimage's multi-Otsu first-moment error on the uint8 path: its histogram there "
                  "starts at the image's minimum (`source_range='image'`), so bin 0 is the minimum grey "
                  "level (never empty, not necessarily 0) and the indices are the grey levels minus the "
                  "minimum (an affine image, so the right criterion), but `first_moment[0] = prob[0]` "
                  f"scores bin 0 as index 1, not 0 ({SK_PRS}). Reproduced exactly on every field "
                  "(criterion with the error: its thresholds = skimage's) and whether it changes the "
                  "answer (against the same criterion without the error): " + "; ".join(
                      f"{c['file']}: bin 0 = grey {c['skimage_bug']['bin0_grey']:g} "
                      f"({c['skimage_bug']['bin0_px']} px, {c['skimage_bug']['bin0_share']:.3g} of the pixels), with the error "
                      f"{fmt_t(c['skimage_bug']['bugged_thresholds'])}, without "
                      f"{fmt_t(c['skimage_bug']['correct_thresholds'])}: reproduces skimage "
                      f"{'yes' if c['skimage_bug']['reproduces_skimage'] else '**no**'}, changes the "
                      f"answer {'**yes**' if c['skimage_bug']['changes_answer'] else 'no'}"
                      for c in bugs) + "."]
    if notes:
        lines += ["", "Where they differ, and why:", ""] + notes
    fp = [c for c in full if c.get("float_path")]
    if fp:
        def fptxt(c):
            f = c["float_path"]
            why = ("the maximum over bin indices" + (" with bin 0 scored as 1" if c["mode"] != "otsu" else "")
                   + (": yes" if f["explained"] else ": **no**"))
            return (f"{c['file']} {c['mode']}: {fmt_t(f['thresholds'])} (bins {f['bins']}; {why}), "
                    f"{f['class_px_differing_from_semvis']} px in another class than semvis', A_A "
                    f"{f['area_fraction']:.6f}")
        lines += ["", "For reference only (not in the verdicts): skimage on the same 8-bit fields as "
                  "float32, its float path, which makes 256 bins over [min, max] and scores the bin "
                  "centres (an affine image of the bin indices) as levels and returns the centre of "
                  "the split bin: where max - min < 255 the bins are narrower than a grey level, some "
                  "stay empty and the index is not an affine function of the grey level, so this is "
                  "not Otsu over the grey values (it is semvis' convention before its bins kept the "
                  "sums of their values). Its split explained by that criterion, and its classes "
                  "against semvis': " + "; ".join(fptxt(c) for c in fp) + "."]
    ups = [u for u, _ in startups if u is not None]
    lines += ["", "Time: semvis is the whole `semvis phase` process (start-up, TIFF decoding, databar "
              "crop, the threshold, labelling and every statistic incl. the E562 grid and nearest "
              "neighbours; its JSON reports no timing); skimage's compute is in-process threshold, mask, "
              "label and regionprops only (no import, no reading, no conversion to uint8). Ratio = "
              "skimage compute / semvis whole process (a lower bound of semvis' advantage); "
              "whole-process ratio beside it (skimage's includes Python and its imports). "
              + (f"Start-up of this semvis in the same run (`semvis --version`, median of 5): "
                 f"{fmt_s(statistics.median(ups))}"
                 + ("; this build links libtorch (ldd), whose loading is most of semvis' time here "
                    "(the `startup` row: a build without it starts in about 2 ms)"
                    if any(t for _, t in startups) else "") + "." if ups else ""), "",
              "| field | threshold | skimage on | semvis CLI (whole process) | skimage compute | skimage whole process | ratio compute / semvis | ratio whole process |",
              "| --- | --- | --- | --- | --- | --- | --- | --- |"] + timing
    return lines


# ---------------------------------------------------------------- surface texture vs surfalize

# (surfalize's name, semvis' JSON key, how compared): "rel" |semvis - surfalize| / |surfalize|,
# "abs" the absolute difference (Ssk: near zero), "deg" the difference of two angles mod 180 (Std)
SURFACE_PARAMS = (("Sa", "sa", "rel"), ("Sq", "sq", "rel"), ("Ssk", "ssk", "abs"), ("Sku", "sku", "rel"),
                  ("Sp", "sp", "rel"), ("Sv", "sv", "rel"), ("Sz", "sz", "rel"), ("Sdq", "sdq", "rel"),
                  ("Sdr", "sdr", "rel"), ("Sal", "sal", "rel"), ("Str", "str", "rel"), ("Std", "std", "deg"))
SURFACE_TOL = 0.01  # relative (Ssk: absolute)
STD_BIN = 0.5  # degrees: both sides bin the angle floor(theta / 0.5)
SURFACE_EXTRA_LEVELS = ("none", "poly:2")  # on the largest field, beside plane
STR_NAN = "NaN (surfalize: ACF does not decay within the field)"


def angle_diff(a, b):
    """The difference of two texture directions (degrees, no sign: mod 180)."""
    d = abs(a - b) % 180.0
    return min(d, 180.0 - d)


def surface_compare(so, ko):
    """semvis' parameters (its `surface --json`) against surfalize's (peer.py surfalize_surface),
    one dict per parameter: the difference, whether it is within the tolerance, and where it is
    not, whether a documented convention explains it (Str where surfalize is NaN: semvis' value is
    a bound, compared with surfalize's on_undefined='bound'). Std: both bin the amplitude |Z|
    in half-degree bins."""
    kp = ko.get("parameters") or {}
    res = []
    for name, key, kind in SURFACE_PARAMS:
        s, p = so.get(key), kp.get(name)
        d = {"param": name, "kind": kind, "semvis": s, "surfalize": p, "diff": None, "ok": False,
             "explained": None, "note": ""}
        if name == "Str" and p is None and s is not None:
            b = ko.get("str_bound")
            d["ok"], d["explained"] = True, STR_NAN
            if b:
                d["bound_diff"] = abs(s - b) / abs(b)
                d["note"] = (f"semvis' bound {s:.5g}, surfalize's on_undefined='bound' {b:.5g} "
                             f"({fmt_pct(d['bound_diff'])})")
        elif s is None or p is None:
            d["note"] = f"semvis {s}, surfalize {p}"
        elif kind == "deg":
            d["diff"] = angle_diff(s, p)
            d["ok"] = d["diff"] <= STD_BIN
            d["note"] = f"semvis {s:g}°, surfalize {p:g}°"
        elif kind == "abs":
            d["diff"] = abs(s - p)
            d["ok"] = d["diff"] <= SURFACE_TOL
        else:
            d["diff"] = abs(s - p) / abs(p) if p else (0.0 if s == p else math.inf)
            d["ok"] = d["diff"] <= SURFACE_TOL
        res.append(d)
    return res


def fmt_pct(x):
    return "-" if x is None else ("0" if x == 0 else f"{100 * x:.3g} %")


def fmt_diff(d):
    """One parameter's difference as the tables show it."""
    if d["diff"] is None:
        return "NaN in surfalize" if d["explained"] else "-"
    txt = {"rel": fmt_pct, "abs": lambda x: "0" if x == 0 else f"{x:.2g}",
           "deg": lambda x: f"{x:g}°"}[d["kind"]](d["diff"])
    return txt if d["ok"] and not d["explained"] else (
        f"{txt} (explained)" if d["explained"] else f"**{txt}**")


def bench_surface(cfg):
    """semvis surface against surfalize on every page of every shared micrograph with --level
    plane, and the largest field also with none and poly:2. Both sides get the same heights: semvis
    reads the TIFF (databar crop as always), surfalize the float32 .npy of `semvis heightfield
    --save-npy` (written once per page, outside the timing, into a temporary folder removed after)
    with the pixel size of `heightfield --json` in µm (1 where uncalibrated, semvis' px)."""
    import tempfile

    print("surface texture (ISO 25178-2) vs surfalize", flush=True)
    try:
        from importlib.metadata import version as mv
        sf_version = mv("surfalize")
    except Exception as e:  # noqa: BLE001
        sf_version = None
        why = f"surfalize is not installed in {sys.executable} ({e}): pip install -r benches/peers/requirements.txt"
    tmp = tempfile.mkdtemp(prefix="semvis-surface-")
    try:
        fields = sem_fields(tmp) if sf_version else []
        if not fields:
            msg = f"skipped: no micrographs in {shown(SEM_DIR)} (set SEMVIS_SEM_DIR)" if sf_version else why
            print(f"  {msg}", flush=True)
            dummy = {"label": "semvis CLI", "cmd": "", "runs": 0, "wall_s": [], "median_wall_s": None,
                     "median_compute_s": None, "answer": None, "algorithm": None, "error": msg}
            row = record("surface", "no micrographs" if sf_version else "no surfalize", dummy, None, None,
                         (None, msg))
            row["surface"] = {"skipped": msg}
            return
        big = max(fields, key=lambda x: x[4]["width"] * x[4]["height"])
        cases = [(fld, lev) for fld in fields
                 for lev in ("plane",) + (SURFACE_EXTRA_LEVELS if fld is big else ())]
        for (label, f, page, npy, hf), level in cases:
            z = np.load(npy)
            pm = hf.get("pixel_size_m")
            step, unit = (pm * 1e6, "um") if pm else (1.0, "px")
            shape = f"{z.shape[1]}x{z.shape[0]}"
            case = f"{label} ({shape}), --level {level}"
            sem = Side("semvis CLI", [SEMVIS, "surface", f, "--page", page, "--level", level, "--json"],
                       lambda o: o.get("sa"), compute_key="-")
            sf = Side(f"surfalize {sf_version}", peer("surfalize_surface", npy, repr(step), level),
                      lambda o: (o.get("parameters") or {}).get("Sa"))
            constant = bool(np.ptp(z) == 0)
            ss, ks = alternate([sem, sf], 1 if constant else cfg["reps"])
            base = {"file": label, "level": level, "shape": list(z.shape), "step": step, "unit": unit,
                    "surfalize_version": sf_version, "semvis_wall_s": ss["median_wall_s"],
                    "surfalize_wall_s": ks["median_wall_s"], "surfalize_compute_s": ks["median_compute_s"]}
            note = "the peer reads the .npy semvis heightfield wrote, not the TIFF"
            if constant or (ss["error"] and "constant" in ss["error"]):
                o = sf.result or {}
                kp = o.get("parameters") or {}
                reason = (ss["error"] or "").split("error: ")[-1].split(": ", 1)[-1].strip()
                ok = bool(constant and ss["error"] and "constant" in ss["error"] and kp.get("Sq") == 0)
                txt = (f"skipped, constant field {shape} (value {float(z.flat[0]):g}): semvis refuses "
                       f"({reason!r}); surfalize gives Sq {kp.get('Sq'):g}, Ssk, Sku, Sal and Str NaN"
                       if ok and all(kp.get(k) is None for k in ("Ssk", "Sku", "Sal", "Str")) else
                       f"skipped, constant field {shape}: semvis refuses ({reason!r}); surfalize gives "
                       f"{kp}" if ok else
                       f"constant {constant}, semvis {ss['error']!r}, surfalize {kp or ks['error']}")
                row = record("surface", case, ss, ks, None, (ok, txt), note)
                row["surface"] = dict(base, skipped="constant", reason=reason, ok=ok,
                                      surfalize_parameters=kp)
                continue
            goal = (("ratio", 10, ">= 10x surfalize, whole process")
                    if (label, level) == (big[0], "plane") else None)
            if ss["error"] or ks["error"]:
                row = record("surface", case, ss, ks, goal,
                             (False, f"failed: semvis {ss['error']!r} surfalize {ks['error']!r}"), note)
                row["surface"] = dict(base, failed=True)
                continue
            so, ko = sem.result, sf.result
            params = surface_compare(so, ko)
            causes = []
            if [so.get("height"), so.get("width")] != list(z.shape) or list(ko.get("shape", [])) != list(z.shape):
                causes.append(f"shapes: semvis {so.get('width')}x{so.get('height')}, .npy {shape}, "
                              f"surfalize {ko.get('shape')}")
            if so.get("lateral_unit") != unit or not math.isclose(so.get("step") or 0, step, rel_tol=1e-9):
                causes.append(f"lateral step: semvis {so.get('step')} {so.get('lateral_unit')}, "
                              f"surfalize {step} {unit}")
            said = so.get("levelling")  # "none", "plane" or "poly:K"
            if said != level:
                causes.append(f"semvis says levelling {so.get('levelling')!r}")
            bad = [d for d in params if not d["ok"]]
            causes += [f"{d['param']} {fmt_diff(d)}" + (f" ({d['note']})" if d["note"] else "") for d in bad]
            rel = [d for d in params if d["kind"] == "rel" and d["diff"] is not None]
            worst = max(rel, key=lambda d: d["diff"]) if rel else None
            ok = not causes
            expl = [d for d in params if d["explained"]]
            txt = (f"worst relative difference {worst['param']} {fmt_pct(worst['diff'])}" if worst else "no relative differences")
            txt += "; " + "; ".join(f"{d['param']} {d['explained']}" + (f": {d['note']}" if d["note"] else "")
                                    for d in expl) if expl else ""
            if not ok:
                txt += "; " + "; ".join(causes)
            row = record("surface", case, ss, ks, goal, (ok, txt), note)
            row["surface"] = dict(base, parameters=params, causes=causes, ok=ok,
                                  worst=None if worst is None else [worst["param"], worst["diff"]],
                                  semvis=so, surfalize=ko)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def surface_report():
    """The surface section of RESULTS.md from the rows (so a later --only run keeps it)."""
    rows = [r for r in ROWS if r["group"] == "surface"]
    if not rows:
        return []
    ver = next((r["surface"].get("surfalize_version") for r in rows
                if (r.get("surface") or {}).get("surfalize_version")), "?")
    lines = ["", "## Surface texture (ISO 25178-2) vs surfalize", "",
             f"`semvis surface FILE [--page P] --level L --json` against surfalize {ver} (`peer.py "
             "surfalize_surface`: `Surface(z, step, step)`, then `level()` for plane, "
             "`detrend_polynomial(2)` for poly:2, nothing for none, `roughness_parameters` of Sa..Str "
             "and `Std()`) on the same heights: semvis reads the TIFF, surfalize the float32 .npy that "
             "`semvis heightfield --save-npy` wrote of it (the databar-cropped grey levels, as float64), "
             "with the step of `heightfield --json` (pixel_size_m in µm; 1 where uncalibrated, semvis' "
             "px). Every page of every shared micrograph with `--level plane`; the largest field also "
             "with `none` and `poly:2`. Times: medians of whole processes (semvis: start-up, TIFF "
             "decoding, crop, levelling, every parameter and the PSD; surfalize: Python start-up, "
             "imports, reading the .npy and the parameters; in brackets its in-process time from the "
             "Surface to the last parameter). Ratio = surfalize / semvis, whole process.",
             "",
             f"Differences: relative, |semvis - surfalize| / |surfalize|, except Ssk (absolute: near "
             f"zero) and Std (degrees, mod 180); the check: all within {SURFACE_TOL:.0%} (Ssk within "
             f"{SURFACE_TOL:g}, Std within one {STD_BIN:g}° bin), unless a documented convention "
             "explains it: Str where surfalize's ACF does not decay along some direction within the "
             "field (surfalize NaN, semvis a bound, then compared with surfalize's "
             "`Str(on_undefined='bound')`); Std: both bin the amplitude |Z| in half-degree bins. "
             "Known conventions within the tolerance: Sal/Str by semvis' 360 rays, bilinear, first "
             "crossing against surfalize's rays to the edge pixels of the thresholded central region, "
             "cubic spline, argmin |ACF - 0.2|.", "",
             "| case | levelling | semvis s | surfalize s (in-process) | ratio | worst parameter difference | notes |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    detail = []
    for r in rows:
        d = r.get("surface") or {}
        if "skipped" in d and "file" not in d:
            lines.append(f"| - | - | - | - | - | - | {d['skipped']} |")
            continue
        case = f"{d['file']} ({d['shape'][1]}x{d['shape'][0]})"
        sw = fmt_s(d["semvis_wall_s"]) if d.get("semvis_wall_s") else "-"
        kw = (fmt_s(d["surfalize_wall_s"]) if d.get("surfalize_wall_s") else "-") + (
            f" ({fmt_s(d['surfalize_compute_s'])})" if d.get("surfalize_compute_s") else "")
        goal = (f"; goal {r['goal']}: {'met' if r.get('met') else '**not met**'}" if "goal" in r else "")
        if d.get("skipped"):
            lines.append(f"| {case} | {d['level']} | refused: constant | {kw} | - | - | skipped: constant "
                         f"field ({'semvis refuses, surfalize gives Sq 0 and NaN Ssk/Sku/Sal/Str' if d['ok'] else '**check failed**: ' + r.get('check', '')}) |")
            continue
        if d.get("failed"):
            lines.append(f"| {case} | {d['level']} | {sw} | {kw} | - | - | **failed**: {r.get('check', '')}{goal} |")
            continue
        ps = {x["param"]: x for x in d["parameters"]}
        worst = f"{d['worst'][0]} {fmt_pct(d['worst'][1])}" if d.get("worst") else "-"
        notes = [f"Ssk {fmt_diff(ps['Ssk'])} absolute",
                 f"Std semvis {ps['Std']['semvis']:g}° / surfalize {ps['Std']['surfalize']:g}°"]
        if ps["Str"]["explained"]:
            notes.append(f"Str {STR_NAN}" + (f"; {ps['Str']['note']}" if ps["Str"]["note"] else ""))
        notes.append("the peer reads the .npy semvis wrote, not the TIFF")
        if d["causes"]:
            notes.append("**beyond the tolerance**: " + "; ".join(d["causes"]))
        lines.append(f"| {case} | {d['level']} | {sw} | {kw} | {ratio_txt(r.get('ratio'), r)} | {worst} | "
                     + "; ".join(notes) + goal + " |")
        detail.append(f"| {case} | {d['level']} | " + " | ".join(fmt_diff(ps[n]) for n, _, _ in SURFACE_PARAMS) + " |")
    if detail:
        lines += ["", "Every parameter's difference (relative; Ssk absolute; Std degrees; bold: beyond "
                  "the tolerance and not explained):", "",
                  "| case | levelling | " + " | ".join(n for n, _, _ in SURFACE_PARAMS) + " |",
                  "| --- | --- | " + " | ".join("---" for _ in SURFACE_PARAMS) + " |"] + detail
        vals = [r for r in rows if (r.get("surface") or {}).get("parameters")]
        lines += ["", "The values (semvis / surfalize; heights in grey levels, lateral lengths in µm, "
                  "Sdr in percent, Std in degrees):", "",
                  "| case | levelling | " + " | ".join(n for n, _, _ in SURFACE_PARAMS) + " |",
                  "| --- | --- | " + " | ".join("---" for _ in SURFACE_PARAMS) + " |"]
        for r in vals:
            d = r["surface"]
            lines.append(f"| {d['file']} ({d['shape'][1]}x{d['shape'][0]}) | {d['level']} | " + " | ".join(
                " / ".join("NaN" if v is None else f"{v:.6g}" for v in (x["semvis"], x["surfalize"]))
                for x in d["parameters"]) + " |")
    return lines


# ---------------------------------------------------------------- height-field exports vs their readers

# (format, peer.py read_export kind, file suffix, reader's package): each export of `semvis
# heightfield --save-tiff --save-gsf --save-sdf` read by the field's independent readers
EXPORT_READERS = ((".tif", "tiff", ".tif", "tifffile"), (".gsf", "gsf", ".gsf", "gsffile"),
                  (".sdf", "sdf", ".sdf", "sdfio"), (".sdf", "surfalize-sdf", ".sdf", "surfalize"))
EXPORT_PIXEL_RTOL = 1e-8  # the TIFF rationals (u32 / u32) hold a pixel size to ~1e-9 at best
EXPORT_SYNTH = ROOT / "data" / "micrographs" / "fbm_h050_256x192_8bit.png"  # no pixel size


def best_u32_rational(v):
    """The closest n / d to v with n and d in 1..2^32-1 (continued fractions), and its relative
    error: what a TIFF RATIONAL can hold of v at best."""
    from fractions import Fraction

    top = 2**32 - 1
    f = Fraction(v).limit_denominator(top) if v <= 1 else 1 / Fraction(1 / v).limit_denominator(top)
    while f.numerator > top or f.denominator > top:  # (v > 1: the numerator bounds it)
        top //= 2
        f = Fraction(v).limit_denominator(top) if v <= 1 else 1 / Fraction(1 / v).limit_denominator(top)
    return f.numerator, f.denominator, abs(f.numerator / f.denominator - v) / v


def export_verdict(fmt, o, hf, ref_shape):
    """One reader's answer (peer.py read_export) against semvis' (its `heightfield --json` and the
    .npy of the same run): (check_ok, text, details). check_ok: True when the shape is the .npy's,
    the heights equal exactly and the pixel size (x and y) is semvis' within EXPORT_PIXEL_RTOL, or,
    where semvis has no pixel size, the reader reports none either; None where the heights are
    equal but the reader reports a pixel size for an uncalibrated field (recorded: the format
    cannot say "uncalibrated"); False otherwise."""
    pm = hf.get("pixel_size_m")
    shape_ok = (o["shape"] == list(ref_shape) == [hf.get("height"), hf.get("width")])
    z_ok = bool(o["exact"]) and o.get("max_abs_dz") == 0 and not o.get("nan")
    cal = o.get("calibration") or {}
    px, py = o.get("pixel_x_m"), o.get("pixel_y_m")
    rel = None
    causes = []
    if not shape_ok:
        causes.append(f"shape {o['shape']} (semvis {hf.get('height')}x{hf.get('width')} rows x columns, "
                      f".npy {list(ref_shape)})")
    if not z_ok:
        causes.append(f"heights: max |dz| {o.get('max_abs_dz')} grey levels, {o.get('nan')} NaN")
    if pm:
        if px is None or py is None:
            pix_ok = False
            causes.append(f"the reader sees no calibration (unit {o.get('unit')!r}, {cal})")
        else:
            rel = max(abs(px - pm), abs(py - pm)) / pm
            pix_ok = rel <= EXPORT_PIXEL_RTOL
            if not pix_ok:
                txt = f"pixel size {px:.10g} x {py:.10g} m, relative {rel:.2g} > {EXPORT_PIXEL_RTOL:g}"
                if o["kind"] == "tiff" and cal.get("XResolution"):
                    n, d = cal["XResolution"]
                    bn, bd, berr = best_u32_rational(1e-6 / pm)
                    txt += (f" (XResolution {n}/{d} px per µm, a power-of-ten denominator; the best "
                            f"u32 rational {bn}/{bd} holds it to {berr:.2g})")
                causes.append(txt)
        pix = (f"{pm:.10g} / {px:.10g} m" if px is not None else f"{pm:.10g} m / none") + (
            f" (rel. {rel:.1g})" if rel else "")
        unc = None
    else:
        seen = px is not None or py is not None
        pix_ok = not seen
        if o["kind"] == "tiff":
            unc = (f"no unit (XResolution {'/'.join(map(str, cal.get('XResolution') or []))}, "
                   f"ResolutionUnit {cal.get('ResolutionUnit')})")
        elif o["kind"] == "gsf":
            unc = f"no XYUnits (XReal / XRes = {(cal.get('step_unitless') or ['?'])[0]:g}, unitless)"
        elif o["kind"] == "sdf":
            unc = f"Xscale = Yscale = {cal.get('x_scale'):g} m (the format's unit is always metres)"
        else:
            unc = f"step_x = {cal.get('step_x_um'):g} µm"
        pix = "none / " + (f"{px:g} m" if seen else "none") + f": {unc}"
    if causes:
        ok = False
    elif not pix_ok:  # heights equal, an uncalibrated field read with a length: the format's limit
        ok = None
    else:
        ok = True
    verdict = ("equal" if ok else "differs" if ok is False else
               "heights equal; reader sees a physical pixel for an uncalibrated field")
    txt = (f"{o['reader']} {o['version']}: shape {'ok' if shape_ok else 'differs'}, max |dz| "
           f"{o.get('max_abs_dz')}, pixel semvis / reader {pix}"
           + ("; " + "; ".join(causes) if causes else ""))
    return ok, txt, {"format": fmt, "reader": f"{o['reader']} {o['version']}", "kind": o["kind"],
                     "shape_ok": shape_ok, "shape": o["shape"], "dtype": o.get("dtype"),
                     "heights_exact": z_ok, "max_abs_dz": o.get("max_abs_dz"), "pixel_semvis_m": pm,
                     "pixel_reader_m": [px, py], "pixel_rel": rel, "pixel_text": pix,
                     "uncalibrated_as": unc, "verdict": verdict, "causes": causes, "calibration": cal,
                     "unit": o.get("unit")}


def bench_exports(cfg):
    """semvis heightfield's height-field exports (--save-tiff, --save-gsf, --save-sdf) read back by
    the field's independent readers (peer.py read_export: tifffile, gsffile, sdfio and surfalize's
    SDF reader) against the .npy of the same run: every page of every shared micrograph
    (sem_fields; constant fields too: an export of one is still a field the readers must read)
    and the uncalibrated synthetic PNG. Heights exact, pixel size within EXPORT_PIXEL_RTOL. The
    times are whole processes, semvis writing all four files against one reader reading one: not
    a like-for-like pair, so no ratio."""
    import tempfile

    print("height-field exports (TIFF, GSF, SDF) vs their readers", flush=True)
    from importlib.metadata import version as mv
    missing = []
    for pkg in ("tifffile", "gsffile", "sdfio", "surfalize"):
        try:
            mv(pkg)
        except Exception:  # noqa: BLE001
            missing.append(pkg)
    tmp = Path(tempfile.mkdtemp(prefix="semvis-exports-"))
    try:
        if missing:
            msg = (f"{', '.join(missing)} not installed in {sys.executable}: "
                   "pip install -r benches/peers/requirements.txt")
            print(f"  skipped: {msg}", flush=True)
            dummy = {"label": "semvis CLI", "cmd": "", "runs": 0, "wall_s": [], "median_wall_s": None,
                     "median_compute_s": None, "answer": None, "algorithm": None, "error": msg}
            row = record("exports", "readers missing", dummy, None, None, (None, msg))
            row["exports"] = {"skipped": msg}
            return
        fields = sem_fields(tmp)
        cases = [(label, f, page, hf, bool(np.ptp(np.load(npy)) == 0)) for label, f, page, npy, hf in fields]
        if not fields:
            print(f"  no micrographs in {shown(SEM_DIR)} (set SEMVIS_SEM_DIR): the synthetic case only",
                  flush=True)
        cases.append((f"{EXPORT_SYNTH.name}, synthetic", EXPORT_SYNTH, 1, {}, False))
        for i, (label, f, page, _hf, constant) in enumerate(cases):
            d = tmp / f"case{i}"
            d.mkdir()
            out = {k: d / f"field{k}" for k in (".tif", ".gsf", ".sdf", ".npy")}
            # SDF states lengths in metres: semvis refuses to write an uncalibrated field to it
            # (sdfio and surfalize would read 1 m pixels); that refusal is the answer checked.
            _t, probe, _e = run([SEMVIS, "heightfield", f, "--page", page, "--json"])
            calibrated = bool(probe and probe.get("pixel_size_m"))
            sdf_args = ["--save-sdf", out[".sdf"]] if calibrated else []
            written = ".tif .gsf .sdf .npy" if calibrated else ".tif .gsf .npy"
            w = Side(f"semvis heightfield writing {written}",
                     [SEMVIS, "heightfield", f, "--page", page, "--save-tiff", out[".tif"], "--save-gsf",
                      out[".gsf"], *sdf_args, "--save-npy", out[".npy"], "--json"],
                     lambda o: o.get("pixel_size_m"), compute_key="-")
            (ws,) = alternate([w], cfg["reps"])
            hf = w.result
            shape = f"{hf['width']}x{hf['height']}" if hf else "?"
            case = f"{label} ({shape}{', constant field' if constant else ''})"
            if ws["error"]:
                row = record("exports", case, ws, None, None, (False, f"semvis failed: {ws['error']}"))
                row["exports"] = {"file": label, "failed": ws["error"]}
                continue
            ref = np.load(out[".npy"])
            readers = [r for r in EXPORT_READERS if calibrated or r[0] != ".sdf"]
            if not calibrated:
                p = subprocess.run([str(c) for c in [SEMVIS, "heightfield", f, "--page", page,
                                                     "--save-sdf", out[".sdf"]]],
                                   capture_output=True, text=True)
                refused = p.returncode != 0 and "SDF states lengths in metres" in p.stderr
                refused = refused and not out[".sdf"].exists()
                txt = ("semvis refuses to write an uncalibrated field to SDF (lengths in metres), "
                       "nothing written" if refused else
                       f"semvis wrote or failed otherwise: exit {p.returncode}, {p.stderr.strip()[:200]}")
                row = record("exports", f"{case} .sdf / refused", ws, None, None, (refused, txt))
                row["ratio"] = row["ratio_compute"] = None
                row["exports"] = {"format": ".sdf", "reader": "semvis (refusal)", "kind": "sdf",
                                  "verdict": "refused as expected" if refused else "not refused",
                                  "causes": [] if refused else [txt], "file": label,
                                  "shape_text": shape, "constant": constant,
                                  "semvis_pixel_m": None, "calibration_source": hf.get("calibration_source"),
                                  "semvis_write_s": ws["median_wall_s"], "reader_s": None,
                                  "reader_compute_s": None}
            sides = [Side(f"{pkg} reading {fmt}", peer("read_export", kind, out[suf], out[".npy"]),
                          lambda o: o.get("max_abs_dz"))
                     for fmt, kind, suf, pkg in readers]
            res = alternate(sides, cfg["reps"])
            for (fmt, kind, suf, pkg), side, rs in zip(readers, sides, res):
                if rs["error"]:
                    ok, txt, det = False, f"{pkg} failed: {rs['error']}", {
                        "format": fmt, "reader": pkg, "kind": kind, "verdict": "reader failed",
                        "causes": [rs["error"]]}
                else:
                    ok, txt, det = export_verdict(fmt, side.result, hf, ref.shape)
                row = record("exports", f"{case} {fmt} / {pkg}", ws, rs, None, (ok, txt),
                             "times: whole process, semvis writing all four files vs the reader "
                             "reading one (no ratio)")
                row["ratio"] = row["ratio_compute"] = None  # not a like-for-like pair
                row["exports"] = dict(det, file=label, shape_text=shape, constant=constant,
                                      semvis_pixel_m=hf.get("pixel_size_m"),
                                      calibration_source=hf.get("calibration_source"),
                                      semvis_write_s=ws["median_wall_s"], reader_s=rs["median_wall_s"],
                                      reader_compute_s=rs["median_compute_s"])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def exports_report():
    """The exports section of RESULTS.md from the rows (so a later --only run keeps it)."""
    rows = [r for r in ROWS if r["group"] == "exports"]
    if not rows:
        return []
    vers = {}
    for r in rows:
        e = r.get("exports") or {}
        if e.get("reader") and " " in e["reader"]:
            vers.setdefault(e["kind"], e["reader"])
    lines = ["", "## Height-field exports vs their readers", "",
             "`semvis heightfield FILE [--page P] --save-tiff F.tif --save-gsf F.gsf --save-sdf F.sdf "
             "--save-npy F.npy --json`, each file then read by an independent reader (`peer.py "
             "read_export KIND FILE F.npy`): the TIFF by "
             f"{vers.get('tiff', 'tifffile')} (`imread`; `imagej_metadata['unit']` and the page's "
             "XResolution/YResolution, pixels per unit: pixel = d / n unit), the GSF by "
             f"{vers.get('gsf', 'gsffile')} (`read_gsf`: XReal / XRes in XYUnits), the SDF by "
             f"{vers.get('sdf', 'sdfio')} (`read`: data = coded values x Zscale, `header.x_scale` in "
             f"metres) and by {vers.get('surfalize-sdf', 'surfalize')}'s own reader (`Surface.load`: "
             "data x Zscale x 10^6 and step_x in µm, converted back). Every page of every shared "
             "micrograph (constant, blank fields too: their exports are fields like any other, and "
             "they carry calibrations the others do not), and the uncalibrated synthetic "
             f"`{shown(EXPORT_SYNTH)}`.", "",
             "Checks: the shape is the .npy's (rows x columns = semvis' height x width); the heights "
             "equal the float32 .npy of the same run **exactly** (max |dz| = 0: float32 in the TIFF "
             "and the GSF, doubles in the SDF hold float32 exactly, Zscale is 1; surfalize's heights "
             "are compared against the .npy put through its own stated m -> µm factor, in its order "
             "of operations, so exact too); the pixel size, x and y, semvis' `pixel_size_m` within "
             f"{EXPORT_PIXEL_RTOL:g} relative (the TIFF's u32 rationals bound it; GSF writes XReal "
             "in shortest round-trip form, SDF a double). Uncalibrated fields: what each reader "
             "reports is recorded; equal means the reader sees no length unit either. SDF (ISO 25178-71) "
             "has no uncalibrated state, its Xscale is metres (sdfio and surfalize would read a 1 m "
             "pixel): semvis refuses to write an uncalibrated field to SDF, and that refusal (non-zero "
             "exit, the message, no file) is the row checked. Constant (blank) fields' heights are trivially "
             "equal: they are there for their calibrations. Times (in "
             "All rows): whole processes, semvis writing all four files against the reader reading "
             "one; not a like-for-like pair, so no ratio.", "",
             "| case | format | reader | shape ok | pixel size semvis / reader | max \\|dz\\| | verdict |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    counts = {}
    for r in rows:
        e = r.get("exports") or {}
        if "skipped" in e:
            lines.append(f"| - | - | - | - | - | - | skipped: {e['skipped']} |")
            continue
        case = f"{e['file']} ({e.get('shape_text', '?')}{', constant' if e.get('constant') else ''})"
        if "failed" in e:
            lines.append(f"| {case} | - | - | - | - | - | **semvis failed**: {e['failed']} |")
            continue
        v = e["verdict"]
        counts[v] = counts.get(v, 0) + 1
        vt = (v if v in ("equal", "refused as expected") else f"**{v}**" + (": " + "; ".join(e["causes"]) if e.get("causes") else ""))
        dz = "-" if e.get("max_abs_dz") is None else ("0 (exact)" if e.get("heights_exact") else f"**{e['max_abs_dz']:g}**")
        lines.append(f"| {case} | {e['format']} | {e['reader']} | "
                     f"{'-' if 'shape_ok' not in e else ('yes' if e['shape_ok'] else '**no**')} | "
                     f"{e.get('pixel_text', '-')} | {dz} | {vt} |")
    lines += ["", "Verdicts: " + ", ".join(f"{n} {k}" for k, n in counts.items()) + "."]
    return lines


# ---------------------------------------------------------------- acquisition metadata vs RosettaSciIO


MD_RTOL = 1e-6  # numbers: relative tolerance; strings: equal after trimming
# (key, label, semvis' SI unit): the fields compared, in the table's order
MD_FIELDS = (("pixel_size", "pixel size", "m"), ("beam_voltage", "beam voltage", "V"),
             ("beam_current", "beam current", "A"), ("working_distance", "working distance", "m"),
             ("magnification", "magnification", ""), ("dwell_time", "dwell time", "s"),
             ("detector", "detector", None), ("stage_x", "stage x", "m"), ("stage_y", "stage y", "m"),
             ("stage_z", "stage z", "m"), ("stage_tilt", "stage tilt", "deg"),
             ("stage_rotation", "stage rotation", "deg"), ("date_time", "date and time", None),
             ("instrument", "instrument / microscope", None), ("serial", "serial number", None))
# units to semvis' SI (angles to degrees)
TO_SI = {"V": 1.0, "kV": 1e3, "MV": 1e6, "A": 1.0, "mA": 1e-3, "µA": 1e-6, "nA": 1e-9, "pA": 1e-12,
         "m": 1.0, "mm": 1e-3, "µm": 1e-6, "nm": 1e-9, "s": 1.0, "ms": 1e-3, "µs": 1e-6, "ns": 1e-9,
         "rad": 180.0 / math.pi, "°": 1.0, "deg": 1.0, "X": 1.0, "x": 1.0, "": 1.0}
# RosettaSciIO's metadata key of each field (Acquisition_instrument.SEM.*), and the unit its tiff
# mapping (rsciio/tiff/_api.py: mapping_fei, mapping_cz_sem) leaves the value in: a unit where the
# mapping function converts or the vendor's value has a fixed unit, ("record", key) where the Zeiss
# value passes through with the unit its CZ_SEM record states (read from each file)
RS_KEYS = {"beam_voltage": "beam_energy", "beam_current": "beam_current",
           "working_distance": "working_distance", "magnification": "magnification",
           "dwell_time": "dwell_time", "detector": "Detector.detector_type", "stage_x": "Stage.x",
           "stage_y": "Stage.y", "stage_z": "Stage.z", "stage_tilt": "Stage.tilt",
           "stage_rotation": "Stage.rotation", "instrument": "microscope", "serial": "microscope"}
RS_UNITS = {
    "fei": {"beam_voltage": "kV", "beam_current": "nA", "working_distance": "mm", "dwell_time": "s",
            "stage_x": "m", "stage_y": "m", "stage_z": "m", "stage_tilt": "rad", "stage_rotation": "rad"},
    "zeiss": {"beam_voltage": ("record", "CZ_SEM.ap_actualkv"), "beam_current": "nA",
              "working_distance": "mm", "dwell_time": "s", "magnification": ("record", "CZ_SEM.ap_mag"),
              "stage_x": "mm", "stage_y": "mm", "stage_z": "mm",
              "stage_tilt": ("record", "CZ_SEM.ap_stage_at_t"),
              "stage_rotation": ("record", "CZ_SEM.ap_stage_at_r")}}
# what the databars of the shared files print (rendered from the rows below the scanned area and read;
# the FEI navcam files' databars are blank, the multipage Zeiss file has none)
DATABAR = {
    "FEI-Helios-Ebeam-8bits.tif": "HV 5.00 kV | curr 6.3 pA | mag ⊞ 120 x | HFW 1.73 mm | mode SE | det ETD | WD 4.0 mm",
    "FEI-Helios-Ebeam-16bits.tif": "HV 5.00 kV | curr 6.3 pA | mag ⊞ 120 x | HFW 1.73 mm | mode SE | det ETD | WD 4.0 mm",
    "test_tiff_Zeiss_SEM_1k.tif": "EHT = 25.00 kV | Signal A = HE-SE2 | WD = 14.8 mm | Mag = 105 X",
    "test_tiff_Zeiss_SEM_512pix.tif": "EHT = 5.00 kV | WD = 3.9 mm | Signal A = InLens | Mag = 50.00 KX | Date :25 Sep 2018",
}


# the cause of each kind of difference or one-sided field, for the summary under the table (each
# row's note has the file's own records)
MD_CAUSES = {
    ("zeiss", "pixel_size", "differs"):
        "semvis divides the 'Width' record (4 significant digits) by the columns; RosettaSciIO takes the "
        "leading unnamed CZ_SEM record's 4th number (the 'Pixel Size' record at 7 digits, referred to "
        "1024 columns) x 1024 / columns. The same quantity (1024 x that number rounds to Width on every "
        "file), so the difference is Width's rounding, and where the file has an 'Image Pixel Size' "
        "record (4 digits) it is the rounding of RosettaSciIO's value, not of semvis': by the file's own "
        "text semvis' pixel size is the less precise",
    ("zeiss", "magnification", "differs"):
        "both read the 'Mag' record; written with a K prefix ('4.53 K X', '50.00 K X') tifffile keeps it "
        "as one text value and RosettaSciIO's float() fails, so it maps the text unparsed; read as written "
        "it equals semvis' number",
    ("zeiss", "instrument", "differs"):
        "a definition: RosettaSciIO's microscope is the 'Serial No.' record (equal to semvis' serial, "
        "next field); semvis' instrument is 'Zeiss' + the 'Sem' record",
    ("fei", "instrument", "differs"):
        "a definition: semvis prefixes the vendor ('FEI ' + [System] SystemType); RosettaSciIO maps "
        "SystemType alone",
    ("fei", "magnification", "absent in RosettaSciIO"):
        "FEI files state no magnification and RosettaSciIO maps none; semvis' [Image] MagCanvasRealWidth "
        "/ HFW is what the Ebeam databar prints ('mag ⊞ 120 x'; [System] DisplayWidth / HFW would be 300)",
    ("fei", "detector", "absent in RosettaSciIO"): "RosettaSciIO's FEI mapping has no detector ([Detectors] Name, Mode)",
    ("fei", "serial", "absent in RosettaSciIO"): "RosettaSciIO's FEI mapping has no serial ([System] Dnumber)",
    ("zeiss", "detector", "absent in both"):
        "no 'Detector' record; the file's 'Signal A = InLens' (printed in the databar too) is read by neither",
}


def dig(d, path):
    for k in path.split("."):
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


def unit_of(u):
    return None if u is None else str(u).replace("μ", "µ").strip()


def semvis_fields(hf):
    a = hf.get("acquisition") or {}
    st = a.get("stage") or {}
    return {"pixel_size": hf.get("pixel_size_m"), "beam_voltage": a.get("beam_voltage_v"),
            "beam_current": a.get("beam_current_a"), "working_distance": a.get("working_distance_m"),
            "magnification": a.get("magnification"), "dwell_time": a.get("dwell_time_s"),
            "detector": a.get("detector"), "stage_x": st.get("x_m"), "stage_y": st.get("y_m"),
            "stage_z": st.get("z_m"), "stage_tilt": st.get("tilt_deg"),
            "stage_rotation": st.get("rotation_deg"), "date_time": a.get("date_time"),
            "instrument": a.get("instrument"), "serial": a.get("serial")}


def rsciio_fields(p):
    """field -> (value in semvis' unit or text, or None; RosettaSciIO's value as mapped, with its unit)."""
    v = p.get("vendor")
    sem = dig(p["metadata"], "Acquisition_instrument.SEM") or {}
    gen = p["metadata"].get("General") or {}
    out = {}
    width = next((a for a in p["axes"] if a.get("name") == "width"), None)
    if width and unit_of(width.get("units")) in TO_SI:
        u = unit_of(width["units"])
        out["pixel_size"] = (width["scale"] * TO_SI[u], f"width axis scale {width['scale']:.10g} {u}")
    else:
        out["pixel_size"] = (None, "width axis scale {} without units (uncalibrated)".format(
            width.get("scale") if width else "-"))
    for f, key in RS_KEYS.items():
        if f == "serial" and v != "zeiss":
            out[f] = (None, "-")  # FEI: RosettaSciIO's microscope is SystemType, no serial is mapped
            continue
        if f == "instrument" or f == "serial" or f == "detector":
            val = sem.get(key) if "." not in key else dig(sem, key)
            out[f] = (None if val is None else str(val), "-" if val is None else f"{key} {val!r}")
            continue
        val = dig(sem, key)
        if val is None:
            out[f] = (None, "-")
            continue
        u = (RS_UNITS.get(v) or {}).get(f, "")
        if isinstance(u, tuple):  # the unit the file's record states (the value passes through)
            rec = p["sources"].get(u[1]) or []
            u = rec[2] if len(rec) > 2 else ""
        u = unit_of(u)
        if isinstance(val, str) or u not in TO_SI:
            out[f] = (str(val), f"{key} {val!r} (text)")
            continue
        si = float(val) * TO_SI[u]
        out[f] = (si, f"{key} {val:.10g} {u}".rstrip())
    d, t = gen.get("date"), gen.get("time")
    out["date_time"] = ((f"{d}T{t}" if t else d) if d else None,
                        f"General.date {d!r}, General.time {t!r}" if d else "-")
    return out


def md_verdict(a, b):
    if a is None and b is None:
        return "absent in both"
    if a is None:
        return "absent in semvis"
    if b is None:
        return "absent in RosettaSciIO"
    if isinstance(a, str) or isinstance(b, str):
        return "equal" if str(a).strip() == str(b).strip() else "differs"
    if a == b or abs(a - b) <= MD_RTOL * max(abs(a), abs(b)):
        return "equal"
    return "differs"


def fmt_md(v, unit):
    if v is None:
        return "-"
    if isinstance(v, str):
        return repr(v)
    return f"{v:.10g}" + (f" {unit}" if unit else "")


def mag_text(s):
    """A magnification written as text ('50.00 K X') as a number, for the note only."""
    import re

    m = re.fullmatch(r"\s*([0-9.]+)\s*([kKM]?)\s*[xX]\s*", s or "")
    return None if not m else float(m.group(1)) * {"": 1, "k": 1e3, "K": 1e3, "M": 1e6}[m.group(2)]


def last_digit_half(text):
    """'Width = 2.677 mm' -> (2.677e-3 m, half a unit of its last written digit in m)."""
    import re

    m = re.search(r"=\s*([0-9.]+)\s*(\S+)", text or "")
    if not m or unit_of(m.group(2)) not in TO_SI:
        return None, None
    num, u = m.group(1), TO_SI[unit_of(m.group(2))]
    dec = len(num.split(".")[1]) if "." in num else 0
    return float(num) * u, 0.5 * 10 ** -dec * u


def md_note(f, verdict, sv, rv, p, hf, name):
    """Why a field is as it is: what each side reads and, where they differ, the cause (from the
    file's own records)."""
    v, rec, src = p.get("vendor"), p.get("records") or {}, p.get("sources") or {}
    cols = hf.get("original_width") or hf.get("width")
    if v == "zeiss":
        txt = lambda k: rec.get(k) and f"'{rec[k]}'"
        un = rec.get("unnamed") or []
        if f == "pixel_size":
            w, half = last_digit_half(rec.get("AP_WIDTH"))
            if len(un) > 3 and w:
                precise = un[3] * 1024
                n = (f"RosettaSciIO: the leading (unnamed) CZ_SEM record's 4th number {un[3]:.7g} m "
                     f"(the 'Pixel Size' record, {txt('AP_PIXEL_SIZE')}, at 7 digits, referred to 1024 "
                     f"columns) x 1024 / {cols}; semvis: {txt('AP_WIDTH')} / {cols} columns")
                if verdict == "differs":
                    ok = abs(precise - w) <= half * (1 + 1e-9)
                    n += (f". Zeiss writes Width to 4 significant digits: 1024 x {un[3]:.7g} m = "
                          f"{precise / TO_SI['mm'] if w >= 1e-3 else precise / TO_SI['µm']:.7g} "
                          f"{'mm' if w >= 1e-3 else 'µm'}, which {'rounds to' if ok else '**does not round to**'} "
                          f"Width's {rec['AP_WIDTH'].split('=')[1].strip()}: "
                          + ("the same quantity; RosettaSciIO's value carries 7 digits, semvis' the "
                             f"rounding of Width ({abs(sv - rv) / rv:.1e} relative, within Width's "
                             f"+-{half / w:.1e})" if ok else "the records disagree"))
                if rec.get("AP_IMAGE_PIXEL_SIZE") and sv and rv:
                    ip, iph = last_digit_half(rec["AP_IMAGE_PIXEL_SIZE"])
                    agree = [who for who, x in (("RosettaSciIO's", rv), ("semvis'", sv))
                             if abs(ip - x) <= iph * (1 + 1e-9)]
                    n += (f"; {txt('AP_IMAGE_PIXEL_SIZE')} (4 digits, this image's) is the rounding of "
                          + (" and ".join(agree) if agree else "neither") + " value"
                          + (f" (semvis' {sv / TO_SI['nm' if ip < 1e-6 else 'µm']:.6g} "
                             f"{'nm' if ip < 1e-6 else 'µm'} rounds to "
                             f"{sv / TO_SI['nm' if ip < 1e-6 else 'µm']:.4g})" if "semvis'" not in agree else ""))
                return n
        if f == "magnification":
            tail = (f"; the leading record's 5th number is {un[4]:.7g}" if len(un) > 4 else "")
            if verdict == "differs" and isinstance(rv, str):
                m = mag_text(rv)
                return (f"both read {txt('AP_MAG')}; tifffile keeps it as one text value when it "
                        "carries the K prefix and RosettaSciIO's _parse_tuple_Zeiss (float(), else "
                        "the text) maps the text unparsed"
                        + (f"; read as written it is {m:.10g}, " + ("semvis' value" if sv is not None and
                           abs(m - sv) <= MD_RTOL * m else "**not** semvis' value") if m else "") + tail)
            return f"both read {txt('AP_MAG')} (3 significant digits)" + tail
        if f == "detector":
            if verdict == "absent in both":
                return ("no 'Detector' record; the file has "
                        + (f"{txt('DP_DETECTOR_CHANNEL')} (the databar prints it too), read by neither"
                           if rec.get("DP_DETECTOR_CHANNEL") else "no detector channel either"))
            return f"both read {txt('DP_DETECTOR_TYPE')}"
        if f == "instrument":
            return ("RosettaSciIO's microscope is the 'Serial No.' record "
                    f"({txt('SV_SERIAL_NUMBER')}); semvis' instrument is 'Zeiss' + the 'Sem' record"
                    + (f" ({txt('DP_SEM')})" if rec.get("DP_SEM") else " (this file has none: 'Zeiss' alone)")
                    + " and its serial is 'Serial No.' (next row): a different definition")
        if f == "serial":
            return f"both read {txt('SV_SERIAL_NUMBER')} (RosettaSciIO calls it microscope)"
        if f == "date_time":
            return f"both read 'Date :{src.get('CZ_SEM.ap_date', ['', '?'])[1]}' and 'Time :{src.get('CZ_SEM.ap_time', ['', '?'])[1]}'"
        recs = {"beam_voltage": ("AP_ACTUALKV", "EHT"), "beam_current": ("AP_IPROBE", "I Probe"),
                "working_distance": ("AP_WD", "WD"), "dwell_time": ("DP_DWELL_TIME", "Dwell Time")}
        if f in recs:
            key, shown_as = recs[f]
            return f"both read {txt(key)}" if rec.get(key) else f"no '{shown_as}' record"
        if f.startswith("stage"):
            key = {"stage_x": "x", "stage_y": "y", "stage_z": "z", "stage_tilt": "t", "stage_rotation": "r"}[f]
            r = src.get(f"CZ_SEM.ap_stage_at_{key}")
            return f"both read '{r[0]} = {r[1]} {r[2]}'" if r else "no record"
        return ""
    if v == "fei":
        beam = rec.get("Beam.Beam") or "EBeam"
        if f == "pixel_size":
            if rec.get("Scan.PixelWidth") is not None:
                return f"both read [Scan] PixelWidth = {rec['Scan.PixelWidth']}"
            if rec.get(f"{beam}.HFW") is not None:
                h = next((a for a in p["axes"] if a.get("name") == "height"), {})
                n = (f"no [Scan] section: both take [{beam}] HFW / [Image] ResolutionX = "
                     f"{rec[f'{beam}.HFW']} / {rec.get('Image.ResolutionX')}")
                if h.get("scale") and rv and abs(h["scale"] - rv) > MD_RTOL * rv:
                    n += (f"; RosettaSciIO's height axis is VFW / ResolutionY = {h['scale']:.7g} m "
                          f"({abs(h['scale'] - rv) / rv:.1e} from the width's: VFW's rounding; "
                          "semvis states one pixel size)")
                return n
            return (f"[Beam] Beam = {beam!r} but no [{beam}] section and no [Scan] section: no pixel size "
                    "on either side (RosettaSciIO: scale 1, no units)")
        if f == "magnification":
            canvas, hfw, disp = rec.get("Image.MagCanvasRealWidth"), rec.get(f"{beam}.HFW"), rec.get("System.DisplayWidth")
            if sv is not None and canvas and hfw:
                n = (f"FEI files state no magnification and RosettaSciIO maps none; semvis: [Image] "
                     f"MagCanvasRealWidth / [{beam}] HFW = {canvas} / {hfw} = {canvas / hfw:.6g}"
                     + (f" (the whole display, [System] DisplayWidth / HFW = {disp} / {hfw}, would give "
                        f"{disp / hfw:.6g})" if disp else ""))
                said = [x.strip() for x in DATABAR.get(name, "").split("|") if x.strip().startswith("mag")]
                if said:
                    n += f"; the databar prints '{said[0]}': semvis' definition"
                return n
            return (f"no HFW ([Beam] Beam = {beam!r}, no [{beam}] section, no [Scan] HorFieldsize): "
                    "semvis states none; RosettaSciIO maps no FEI magnification")
        if f == "detector":
            return (f"RosettaSciIO maps no FEI detector; semvis: [Detectors] Name (Mode) = "
                    f"{rec.get('Detectors.Name')} ({rec.get('Detectors.Mode')})")
        if f == "instrument":
            return ("semvis: 'FEI' + [System] SystemType (vendor and model); RosettaSciIO: SystemType; "
                    + ("equal without semvis' vendor prefix" if sv and rv and sv.strip() == f"FEI {rv.strip()}"
                       else "**not only the prefix**"))
        if f == "serial":
            return f"semvis: [System] Dnumber = {rec.get('System.Dnumber')}; RosettaSciIO maps no serial"
        if f == "date_time":
            return (f"both read [User] Date = {src.get('fei_metadata.User.Date')!r}, Time = "
                    f"{src.get('fei_metadata.User.Time')!r}")
        raw = {"beam_voltage": ("Beam", "HV"), "beam_current": (beam, "BeamCurrent"),
               "working_distance": ("Stage", "WorkingDistance"), "dwell_time": ("Scan", "Dwelltime"),
               "stage_x": ("Stage", "StageX"), "stage_y": ("Stage", "StageY"), "stage_z": ("Stage", "StageZ"),
               "stage_tilt": ("Stage", "StageT"), "stage_rotation": ("Stage", "StageR")}[f]
        val = src.get(f"fei_metadata.{raw[0]}.{raw[1]}", rec.get(f"{raw[0]}.{raw[1]}"))
        if f == "beam_current":
            if beam != "EBeam":
                return (f"[Beam] Beam = {beam!r}, "
                        + (f"whose section has no BeamCurrent" if beam in rec.get("sections", []) else f"no [{beam}] section")
                        + "; RosettaSciIO reads [EBeam] BeamCurrent"
                        + (" (absent too)" if "EBeam" not in rec.get("sections", []) else ""))
            val = rec.get("EBeam.BeamCurrent")
        if val is None:
            return f"no [{raw[0]}] {raw[1]}" + ("" if raw[0] in rec.get("sections", []) else f" (no [{raw[0]}] section)")
        n = f"both read [{raw[0]}] {raw[1]} = {val!r}"
        if val == "" or (isinstance(val, str) and verdict == "absent in both"):
            n += " (not a number: neither states it)"
        if f in ("stage_tilt", "stage_rotation") and verdict != "absent in both":
            n += (f" (radians); RosettaSciIO keeps the radians under Stage.{'tilt' if f == 'stage_tilt' else 'rotation'}, "
                  "whose HyperSpy convention is degrees (and tilt_alpha); compared after x 180/pi")
        if f in ("stage_x", "stage_y", "stage_z") and verdict != "absent in both":
            n += " (m); RosettaSciIO keeps metres, HyperSpy's convention (and its Zeiss mapping) is mm"
        return n
    return ""


def bench_metadata(cfg):
    """semvis' acquisition record (`semvis heightfield FILE --page P --json`) against what
    RosettaSciIO maps from the same file (peer.py rsciio_metadata), field by field after converting
    units: every page of every TIFF in the shared folder; skipped with a message when it is absent."""
    print("acquisition metadata vs RosettaSciIO", flush=True)
    tifs = sorted(SEM_DIR.glob("*.tif")) if SEM_DIR.is_dir() else []
    try:
        from importlib.metadata import version as mv
        rs_version = mv("rosettasciio")
    except Exception as e:  # noqa: BLE001
        rs_version = None
        why = f"RosettaSciIO is not installed in {sys.executable} ({e}): pip install -r benches/peers/requirements.txt"
    if not tifs or not rs_version:
        msg = (f"skipped: no micrographs in {shown(SEM_DIR)} (set SEMVIS_SEM_DIR)" if not tifs else why)
        print(f"  {msg}", flush=True)
        dummy = {"label": "semvis CLI", "cmd": "", "runs": 0, "wall_s": [], "median_wall_s": None,
                 "median_compute_s": None, "answer": None, "algorithm": None, "error": msg}
        row = record("metadata", "no micrographs" if not tifs else "no RosettaSciIO", dummy, None, None, (None, msg))
        row["metadata"] = {"skipped": msg}
        return
    for f in tifs:
        page, pages = 1, 1
        while page <= pages:
            sem = Side("semvis CLI", [SEMVIS, "heightfield", f, "--page", page, "--json"],
                       lambda o: (o.get("acquisition") or {}).get("date_time"), compute_key="-")
            rs = Side("RosettaSciIO tiff.file_reader", peer("rsciio_metadata", f, page),
                      lambda o: (o.get("metadata") or {}).get("General", {}).get("time"))
            ss, rss = alternate([sem, rs], 1)
            pages = max((sem.result or {}).get("page_count") or 1, (rs.result or {}).get("pages") or 1)
            label = f.name + (f" page {page}" if pages > 1 else "")
            if ss["error"] or rss["error"]:
                row = record("metadata", label, ss, rss, None,
                             (False, f"failed: semvis {ss['error']!r} RosettaSciIO {rss['error']!r}"))
                row["metadata"] = {"file": label, "failed": True}
                page += 1
                continue
            hf, p = sem.result, rs.result
            svals, rvals = semvis_fields(hf), rsciio_fields(p)
            fields = []
            for key, lab, unit in MD_FIELDS:
                sv, (rv, rtxt) = svals[key], rvals[key]
                verdict = md_verdict(sv, rv)
                fields.append({"field": key, "label": lab, "unit": unit, "semvis": sv, "rsciio": rv,
                               "rsciio_as_mapped": rtxt, "verdict": verdict,
                               "note": md_note(key, verdict, sv, rv, p, hf, f.name)})
            counts = {}
            for x in fields:
                counts[x["verdict"]] = counts.get(x["verdict"], 0) + 1
            differ = [x["label"] for x in fields if x["verdict"] == "differs"]
            one_sided = [x["label"] for x in fields if x["verdict"] in ("absent in semvis", "absent in RosettaSciIO")]
            txt = (f"{p['vendor']}: " + ", ".join(f"{n} {k}" for k, n in counts.items())
                   + (f"; differ: {', '.join(differ)}" if differ else "")
                   + (f"; in one only: {', '.join(one_sided)}" if one_sided else ""))
            row = record("metadata", label, ss, rss, None, (not differ, txt))
            row["metadata"] = {"file": label, "vendor": p["vendor"], "fields": fields,
                               "rsciio_version": rs_version, "semvis_warnings": hf.get("warnings", []),
                               "rsciio_warnings": p.get("warnings", []),
                               "semvis_wall_s": ss["median_wall_s"], "rsciio_wall_s": rss["median_wall_s"],
                               "rsciio_compute_s": rss["median_compute_s"]}
            page += 1


def metadata_report():
    """The metadata section of RESULTS.md from the rows (so a later --only run keeps it)."""
    rows = [r for r in ROWS if r["group"] == "metadata"]
    if not rows:
        return []
    ver = next((r["metadata"].get("rsciio_version") for r in rows if r.get("metadata", {}).get("rsciio_version")), "?")
    lines = ["", "## Acquisition metadata vs RosettaSciIO", "",
             f"`semvis heightfield FILE [--page P] --json` (its `acquisition` record and `pixel_size_m`) "
             f"against RosettaSciIO {ver} (`rsciio.tiff.file_reader(FILE, multipage_as_list=True)`, its "
             "`mapping` applied to `original_metadata` as HyperSpy's `io.dict2signal` does; the pixel size "
             "is the width axis' scale), on every page of every TIFF in the shared folder. RosettaSciIO's "
             "values are converted to semvis' units (V, A, m, s, degrees) from the unit each is in: FEI "
             "beam_energy kV, beam_current nA, working_distance mm, dwell_time s, Stage x/y/z **m** and "
             "rotation/tilt **radians** (the file's own values, passed through); Zeiss beam_current nA, "
             "working_distance and Stage x/y/z mm, dwell_time s (converted by its mapping), beam_energy, "
             "magnification and Stage tilt/rotation in the unit their CZ_SEM record states (passed "
             "through: kV, X, ° in these files). Date and time: `General.date` + `T` + `General.time`. "
             f"Numbers equal within {MD_RTOL:g} relative, strings equal after trimming. Cells: semvis' "
             "value; RosettaSciIO's as mapped, then in semvis' unit.", ""]
    allf = [x for r in rows for x in (r.get("metadata") or {}).get("fields", [])]
    if allf:
        tally = {}
        for x in allf:
            tally[x["verdict"]] = tally.get(x["verdict"], 0) + 1
        lines += [f"{len(allf)} field comparisons on {len([r for r in rows if r.get('metadata', {}).get('fields')])} "
                  "pages: " + ", ".join(f"{n} {k}" for k, n in tally.items()) + ".", ""]
    lines += ["| file | field | semvis | RosettaSciIO as mapped | RosettaSciIO in semvis' unit | verdict | note |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    timing = []
    for r in rows:
        d = r.get("metadata") or {}
        if "skipped" in d:
            lines.append(f"| - | - | - | - | - | - | {d['skipped']} |")
            continue
        if d.get("failed"):
            lines.append(f"| {d['file']} | - | - | - | - | **failed** | {r.get('check', '')} |")
            continue
        for x in d["fields"]:
            verdict = x["verdict"] if x["verdict"] != "differs" else "**differs**"
            note = x["note"].replace("|", "\\|")
            lines.append(f"| {d['file']} | {x['label']} | {fmt_md(x['semvis'], x['unit'])} | "
                         f"{x['rsciio_as_mapped'].replace('|', '/')} | {fmt_md(x['rsciio'], x['unit'])} | "
                         f"{verdict} | {note} |")
        timing.append(f"| {d['file']} | {fmt_s(d['semvis_wall_s'])} | {fmt_s(d['rsciio_wall_s'])} | "
                      f"{fmt_s(d['rsciio_compute_s'])} |")
    groups = {}
    for r in rows:
        d = r.get("metadata") or {}
        for x in d.get("fields", []):
            if x["verdict"] != "equal":
                groups.setdefault((d["vendor"], x["field"], x["label"], x["verdict"]), []).append(d["file"])
    if groups:
        lines += ["", "Where they are not equal, and why (each row's note has the file's own records):", ""]
        for (vendor, field, label, verdict), files in groups.items():
            cause = MD_CAUSES.get((vendor, field, verdict))
            if cause is None and verdict == "absent in both":
                continue  # neither side states it: the row's note says what the file has
            lines.append(f"- {label}, {verdict} ({vendor.upper() if vendor == 'fei' else vendor.title()}: "
                         f"{', '.join(files)}): " + (cause or "**not explained**: see the rows") + ".")
        both = [f"{label} ({', '.join(files)})" for (v, f_, label, verdict), files in groups.items()
                if verdict == "absent in both" and (v, f_, verdict) not in MD_CAUSES]
        if both:
            lines.append("- absent in both (the file does not state it, or not as a number): " + "; ".join(both) + ".")
    warn = [(r["metadata"]["file"], w) for r in rows for w in (r.get("metadata") or {}).get("semvis_warnings", [])]
    rwarn = [(r["metadata"]["file"], w) for r in rows for w in (r.get("metadata") or {}).get("rsciio_warnings", [])]
    if warn or rwarn:
        lines += ["", "Warnings: " + "; ".join([f"semvis on {f}: {w}" for f, w in warn]
                                                + [f"RosettaSciIO on {f}: {w}" for f, w in rwarn]) + "."]
    if timing:
        lines += ["", "Time (one run each, for scale only): `semvis heightfield` is the whole process "
                  "(it also decodes the image and crops the databar); RosettaSciIO's whole process "
                  "(Python start-up, imports, `file_reader` with the pixel data, the mapping) and in-process "
                  "(`file_reader` + mapping).", "",
                  "| file | semvis heightfield | RosettaSciIO whole process | RosettaSciIO in-process |",
                  "| --- | --- | --- | --- |"] + timing
    return lines


# ---------------------------------------------------------------- scaling


FIT_MIN_S = 0.005  # times below this are start-up overhead (thread pool, allocation), not the trend
FIT_OVER_FIXED = 3.0  # fitted sizes take at least this multiple of the smallest size's time
FIT_RULE = (f"over the sizes whose time is >= {FIT_MIN_S} s and >= {FIT_OVER_FIXED:g}x the smallest "
            "size's (below that a fixed set-up cost, e.g. the terrain's pyramids, hides the trend), "
            "or the three largest sizes if fewer qualify")


def fit_line(ns, ts):
    """Least-squares line of ln t on ln n (see FIT_RULE for the sizes used): (exponent, intercept,
    sizes used)."""
    valid = [(n, t) for n, t in zip(ns, ts) if t and t > 0]
    if len(valid) < 3:
        return None, None, []
    floor = max(FIT_MIN_S, FIT_OVER_FIXED * min(t for _, t in valid))
    pts = [(n, t) for n, t in valid if t >= floor]
    if len(pts) < 3:
        pts = sorted(valid)[-3:]
    x, y = np.log(np.array(pts, dtype=float)).T
    k, c = np.polyfit(x, y, 1)
    return float(k), float(c), [n for n, _ in pts]


def fit_exponent(ns, ts):
    return fit_line(ns, ts)[0]


def plot(path, title, xlabel, ns, ts, k, ref_label):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2), dpi=120)
    ax.loglog(ns, ts, "o-", label="semvis (in-process, 2 threads)")
    k, lc, used = fit_line(ns, ts)
    if k is not None:
        xs = np.geomspace(used[0], used[-1], 50)
        ax.loglog(xs, math.exp(lc) * xs ** k, "--",
                  label=f"fit: t ∝ n^{k:.2f} (n = {used[0]}..{used[-1]})")
        xs = np.geomspace(ns[0], ns[-1], 50)
        if ref_label:
            kr, lab = ref_label
            cr = ts[-1] / ns[-1] ** kr
            ax.loglog(xs, cr * xs ** kr, ":", color="grey", label=lab)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("time (s)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp)
    tmp.rename(path)
    plt.close(fig)


def bench_scaling(cfg, out_docs):
    print("scaling", flush=True)
    scaling = {}
    label, path, resample = micrographs(cfg["quick"])["big"]
    ns, ts, es = [], [], []
    for n in cfg["scale_network"]:
        args = [path, f"random:{n}", 1] + ([resample] if resample else [])
        _, o, err = run(lib("network", *args), cfg["scale_timeout"])
        if err:
            print(f"  network n={n}: {err}")
            break
        ns.append(n)
        ts.append(o["compute_s"])
        es.append(o["edges"])
        print(f"  network random:{n}: {fmt_s(o['compute_s'])} ({o['edges']} edges, "
              f"{o.get('algorithm')})", flush=True)
    scaling["network"] = {"over": label, "nodes": ns, "compute_s": ts, "edges": es}
    ns, ts, es = [], [], []
    for side in cfg["scale_all_cells"]:
        _, o, err = run(lib("network", iid_field(side), "all", 0), cfg["scale_timeout"])
        if err:
            print(f"  network all cells {side}^2: {err}")
            break
        ns.append(side * side)
        ts.append(o["compute_s"])
        es.append(o["edges"])
        print(f"  network all cells of {side}x{side}: {fmt_s(o['compute_s'])} ({o['edges']} edges, "
              f"{o.get('algorithm')})", flush=True)
    scaling["network_all_cells"] = {"over": "i.i.d. fields, every cell a node", "nodes": ns,
                                    "compute_s": ts, "edges": es}
    ns, ts = [], []
    for n in cfg["scale_triads"]:
        f = gnp_dense(n, 0.2)
        _, o, err = run(lib("triads", f, n))
        if err:
            print(f"  triads n={n}: {err}")
            break
        ns.append(n)
        ts.append(o["census_s"])
        print(f"  triads G({n}, 0.2): {fmt_s(o['census_s'])}", flush=True)
    scaling["triads"] = {"graph": "G(n, 0.2)", "nodes": ns, "census_s": ts}
    fit_and_plot(scaling, out_docs)
    return scaling


def fit_and_plot(scaling, out_docs):
    """Fits the exponents into `scaling` and draws both plots (also used by --rewrite-report)."""
    sn, st = scaling.get("network"), scaling.get("triads")
    sa = scaling.get("network_all_cells")
    if sa and sa["nodes"]:
        sa["exponent"] = fit_exponent(sa["nodes"], sa["compute_s"])
        plot(out_docs / "scaling_network_all_cells.png", "3D visibility network, all cells of\n"
             "i.i.d. fields 32x32 .. 256x256", "nodes n (cells)", sa["nodes"], sa["compute_s"],
             sa["exponent"], (2.0, "n^2 (all pairs)"))
    if sn:
        sn["exponent"] = fit_exponent(sn["nodes"], sn["compute_s"])
        plot(out_docs / "scaling_network.png", f"3D visibility network, random nodes over\n{sn['over']}",
             "nodes n", sn["nodes"], sn["compute_s"], sn["exponent"], (2.0, "n^2 (all pairs)"))
    if st:
        st["exponent"] = fit_exponent(st["nodes"], st["census_s"])
        plot(out_docs / "scaling_triads.png", "Triad census of G(n, 0.2) (undirected, via triangles)",
             "nodes n", st["nodes"], st["census_s"], st["exponent"], (3.0, "n^3 (m x mean degree)"))


# ---------------------------------------------------------------- report


def versions(gdal_py):
    v = {"python": platform.python_version()}
    for mod in ("numpy", "ts2vg", "igraph", "networkx", "nolds", "gplearn", "sklearn", "matplotlib",
                "whitebox_workflows", "skimage", "rsciio", "tifffile", "surfalize", "gsffile", "sdfio"):
        try:
            from importlib.metadata import version as mv
            name = {"sklearn": "scikit-learn", "igraph": "igraph",
                    "whitebox_workflows": "whitebox-workflows", "skimage": "scikit-image",
                    "rsciio": "rosettasciio"}.get(mod, mod)
            v[mod] = mv(name)
        except Exception as e:  # noqa: BLE001  (record what is missing rather than fail)
            v[mod] = f"missing ({e})"
    if gdal_py:
        p = subprocess.run([gdal_py, "-c", "from osgeo import gdal; print(gdal.__version__)"],
                           capture_output=True, text=True)
        v["gdal (python3-gdal)"] = p.stdout.strip()
    for tool, args in (("semvis", [SEMVIS, "--version"]), ("rustc", ["rustc", "--version"])):
        try:
            v[tool] = subprocess.run(args, capture_output=True, text=True).stdout.strip()
        except OSError:
            v[tool] = "missing"
    if PYVENV_PY.exists():  # the package the python group calls, and its NumPy
        p = subprocess.run([str(PYVENV_PY), "-c", "import platform, numpy, semvis; print(semvis.__version__, "
                            "'(Python', platform.python_version() + ', numpy', numpy.__version__ + ')')"],
                           capture_output=True, text=True)
        v["semvis Python package (target/pyvenv)"] = p.stdout.strip() or "not importable"
    try:
        v["semvis git"] = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"],
                                         capture_output=True, text=True).stdout.strip()
    except OSError:
        pass
    return v


def machine():
    model = ""
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name"):
                model = line.split(":", 1)[1].strip()
    except OSError:
        pass
    return {"nproc": os.cpu_count(), "cpu": model, "os": platform.platform(),
            "load_at_end": [round(x, 2) for x in os.getloadavg()], "load_at_start": LOAD_AT_START,
            "written": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "memory_gib": round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1)}


def write_report(cfg, mach, vers, scaling, gdal_note, total_s):
    def cell(summary):
        if not summary:
            return "-"
        c = summary["median_compute_s"]
        return fmt_s(summary["median_wall_s"]) + (f" ({fmt_s(c)})" if c else "")

    lines = ["# semvis against its peers", "",
             f"Written by `make bench-peers`{' --quick (a smoke test: small sizes, 1 repetition)' if cfg['quick'] else ''}"
             f" on {mach.get('written') or time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} in {total_s / 60:.1f} min"
             f"{REWRITTEN[0] if REWRITTEN else ''}. "
             f"Machine: {mach['nproc']} cores ({mach['cpu']}), {mach['memory_gib']} GiB, {mach['os']}; "
             f"load average (1, 5, 15 min) {mach['load_at_start']} at the start, {mach['load_at_end']} "
             "at the end (other work on the machine shows here).", "",
             "Times are medians of whole-process wall times (subprocess + time.perf_counter, "
             f"{cfg['reps']} runs each, semvis and the peer alternating A B A B); in brackets the "
             "median in-process compute time each side reports (input reading excluded). "
             "Ratio = peer / semvis, whole process. semvis runs on 2 threads (rayon); peers as "
             "shipped. \"semvis lib\" is the library through `benches/peers/peers.rs`; \"semvis CLI\" "
             "the `semvis` command.", ""]
    lines += ["## Goals", "", "| case | semvis | ratio or time | goal | met |",
              "| --- | --- | --- | --- | --- |"]
    for r in ROWS:
        if "goal" in r:
            val = row_ratio_txt(r) if (r["goal"].startswith(">=") or r.get("ratio_basis")) else (
                fmt_s(r["semvis"]["median_wall_s"]) if r["semvis"]["median_wall_s"] else
                (r["semvis"]["error"] or "-"))
            met = {True: "yes", False: "**no**", None: "unknown"}[r.get("met")]
            lines.append(f"| {r['case']} | {r['semvis']['label']} | {val} | {r['goal']} | {met} |")
    lines += ["", "## All rows", ""]
    lines += ["| group | case | semvis | time (compute) | peer | time (compute) | ratio | goal | met | answers |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in ROWS:
        s, p = r["semvis"], r["peer"]
        met = {True: "yes", False: "**no**", None: "-"}[r.get("met")] if "goal" in r else ""
        chk = r.get("check", "")
        ok = r.get("check_ok")
        chk = ("equal: " if ok else ("**differ**: " if ok is False else "")) + chk
        if r["note"] and (not p or r["note"] not in chk):
            chk += f" [{r['note']}]"
        lines.append(f"| {r['group']} | {r['case']} | {s['label']} | {cell(s)} | "
                     f"{p['label'] if p else '-'} | {cell(p)} | "
                     f"{row_ratio_txt(r)} | {r.get('goal', '')} | {met} | {chk} |")
    if NX_SKIPPED:
        lines += ["", "networkx's triadic_census was not run where it would not finish in a minute "
                  "(\"on the sizes it finishes in a minute\"): " + "; ".join(NX_SKIPPED) + "."]
    if ARBITRATION:
        lines += ["", "NVG disagreements with ts2vg, decided by the definition in exact rational "
                  "arithmetic: " + "; ".join(ARBITRATION) + "."]
    lines += phase_report()
    lines += surface_report()
    lines += exports_report()
    lines += metadata_report()
    lines += python_report()
    lines += ["", "## Scaling", ""]
    sn, st = scaling.get("network"), scaling.get("triads")
    sa = scaling.get("network_all_cells")
    if sa and sa.get("exponent") is not None:
        lines.append(f"- 3D network, all cells of {sa['over']}: n = {sa['nodes']}, compute "
                     f"{[round(t, 4) for t in sa['compute_s']]} s; fitted exponent "
                     f"{sa['exponent']:.2f} (same fit). Plot: docs/scaling_network_all_cells.png")
    if sn:
        lines.append(f"- 3D network, random nodes over {sn['over']}: n = {sn['nodes']}, compute "
                     f"{[round(t, 4) for t in sn['compute_s']]} s; fitted exponent "
                     f"{sn['exponent']:.2f} (t ∝ n^k, least squares of ln t on ln n {FIT_RULE}; "
                     f"all pairs is k = 2). Plot: docs/scaling_network.png")
    if st:
        lines.append(f"- Triad census of G(n, 0.2): n = {st['nodes']}, census "
                     f"{[round(t, 5) for t in st['census_s']]} s; fitted exponent {st['exponent']:.2f} "
                     "(same fit; triangle listing is O(m * d) = O(n^3) at fixed p). Plot: docs/scaling_triads.png")
    prof = HERE / "PROFILE.md"
    if prof.exists():
        lines += ["", prof.read_text().strip()]
    lines += ["", "## Inputs", "",
              f"Generated once by run.py into benches/peers/work/ with NumPy's default_rng seeded {SEED}: "
              "uniform noise and Gaussian random walks (.npy, float64); Gaussian white noise for Hurst "
              "(H = 0.5); G(n, p) edge lists (text, \"u v\" per line; dense by one draw per pair, sparse "
              "by a binomial edge count and distinct uniform pairs); i.i.d. integer fields 0..255 "
              "(.npy, float32); micrographs as named in the rows. Table 3 is data/table3.csv.", "",
              "## Definitions and choices", "",
              "- Triad census: undirected graphs, every edge a mutual dyad (igraph's triad_census on "
              "an undirected graph and networkx's triadic_census on G.to_directed() count the same); "
              "igraph's triangle count is transitivity_undirected() x connected triples / 3.",
              "- Hurst: nolds gets semvis' own scales (R/S windows 16..min(N/4, 2^15) in powers of 2; "
              "DFA scales round(2^(k/2)) in 16..N/4, non-overlapping), poly fits; semvis R/S is its "
              "calibrated estimate, nolds' the Anis-Lloyd-Peters corrected one.",
              "- GP: gplearn with the article's Table 2 (population 500, 100 generations, crossover "
              "0.6, reproduction 0.4, no mutation, tournament 7, init depth 2..6, + - * /, no "
              "parsimony), n_jobs=1; both fits stochastic, so the check is fit quality.",
              "- Terrain: GDAL's viewshed from every cell (observer and target height 0, no curvature, "
              "MEM driver) is the work a GIS user would do; it does not implement this network's "
              "definition, so its counts are shown, not required equal. The NumPy reference implements "
              "the definition exactly (int64, multiplied through by the denominators) and must equal.",
              "- Phase: semvis' Otsu and multi-Otsu score the 256-bin histogram over [min, max] with "
              "each bin's sum of its pixels' grey values, so the class means are those of the grey "
              "levels themselves (crates/semvis-image/src/threshold.rs): on 8-bit fields exactly Otsu "
              "over the grey values, which skimage computes on the uint8 array (one bin per level), "
              "so skimage runs on uint8 for 8-bit fields and on float32 otherwise; the threshold is "
              "the largest grey level of the darker class and the phase the brightest class, `z > t`; "
              "the field is the databar-cropped height field semvis analyses. Micrographs: every "
              "page of every file in the shared folder, the constant (blank) ones recorded as skipped.",
              f"- GDAL: {gdal_note or 'Debian python3-gdal ' + vers.get('gdal (python3-gdal)', '')}.",
              "", "## Versions", ""]
    lines += [f"- {k}: {v}" for k, v in vers.items()]
    lines.append("")
    (HERE / "RESULTS.md").write_text("\n".join(lines))
    (HERE / "results.json").write_text(json.dumps(
        {"quick": cfg["quick"], "machine": mach, "versions": vers, "rows": ROWS, "scaling": scaling, "nvg_arbitration": ARBITRATION,
         "config": {k: v for k, v in cfg.items()}, "total_s": total_s}, indent=1, default=str))


def rewrite_report():
    """Re-decides the NVG rows whose edge counts differ from ts2vg's by more than the tolerance by
    exact arbitration of every disagreeing pair, refits and replots the scaling series, then
    rewrites RESULTS.md and results.json from results.json (no timing is rerun)."""
    d = json.loads((HERE / "results.json").read_text())
    ROWS[:] = d["rows"]
    ARBITRATION[:] = d.get("nvg_arbitration", [])
    for r in ROWS:
        if r["group"] == "vg1d" and r["case"].startswith("NVG") and r.get("check_ok") is False:
            kind, n = r["case"].split()[1], int(r["case"].split()[2][2:])
            arb = arbitrate(series(kind, n), kind, n)
            if arb:
                r["check_ok"] = arb["semvis_right"] == arb["decided"]
                r["check"] += f"; exact arbitration: {arb['text']}"
    cfg = d["config"]
    REWRITTEN.append(f" (report rewritten from results.json on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
                     " by `run.py --rewrite-report`: checks, fits and plots re-derived, no timing rerun)")
    fit_and_plot(d["scaling"], ROOT / "docs")
    write_report(cfg, d["machine"], d["versions"], d["scaling"], cfg.get("gdal_note", ""), d["total_s"])
    print("rewrote RESULTS.md")


def keep_earlier_groups(groups, scaling):
    """A run of some groups (--only) keeps the rows of the others from results.json, each marked
    with the date of the run that measured it, so RESULTS.md stays whole."""
    path = HERE / "results.json"
    if not path.exists():
        return
    try:
        old = json.loads(path.read_text())
    except ValueError:
        return
    when = (old.get("machine") or {}).get("written") or "an earlier run"
    for r in old.get("rows", []):
        if r["group"] not in groups:
            r.setdefault("measured", when)
            if "earlier run" not in r.get("note", ""):
                r["note"] = (r.get("note", "") + f" (earlier run: {r['measured']})").strip()
            ROWS.append(r)
    for key, val in (old.get("scaling") or {}).items():
        if "scaling" not in groups or key not in scaling:
            scaling.setdefault(key, val)


# the executables each group runs
NEEDS = {"startup": [SEMVIS], "vg1d": [LIB], "triads": [SEMVIS, LIB], "hurst": [LIB],
         "models": [LIB_MODELS], "terrain": [LIB], "network": [LIB], "phase": [SEMVIS],
         "carbide": [SEMVIS], "surface": [SEMVIS], "exports": [SEMVIS],
         "metadata": [SEMVIS], "scaling": [LIB], "python": [LIB, PYVENV_PY]}


def main():
    if "--rewrite-report" in sys.argv:
        return rewrite_report()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes, 1 repetition (smoke test)")
    ap.add_argument("--reps", type=int, default=None, help="repetitions per side (default 3)")
    ap.add_argument("--only", default="startup,vg1d,triads,hurst,models,terrain,network,phase,carbide,surface,exports,metadata,scaling",
                    help="comma-separated groups to run (python, the package against the "
                    "library, only when named: it needs target/pyvenv, `make test-python`)")
    a = ap.parse_args()
    q = a.quick
    cfg = {
        "quick": q,
        "reps": a.reps or (1 if q else 3),
        "gp_reps": a.reps or (1 if q else 3),
        # the Python group's sides differ by a few per cent: more rounds (at least 5)
        "python_reps": 1 if q else max(5, a.reps or 15),
        "vg_sizes": [10_000, 100_000] if q else [100_000, 1_000_000],
        "graphs": [(200, 0.2), (500, 0.2), (100_000, 1e-4)] if q else
                  [(500, 0.2), (2000, 0.2), (6000, 0.2), (1_000_000, 1e-5)],
        "goal_n": 500 if q else 6000,
        "nx_max_n": 2000, "nx_timeout": 60,
        # at the goal size a timeout of 600 s still proves >= 1000x for a semvis time up to 0.6 s;
        # below it, long enough for the two sizes the extrapolation needs
        "igraph_census_timeout": 600, "igraph_census_timeout_small": 300,
        "hurst_sizes": [10_000, 100_000] if q else [100_000, 1_000_000],
        "fields": [16, 32] if q else [64, 128, 256],
        "numpy_max": 32 if q else 64, "numpy_timeout": 120,
        "gdal_timeout": 600,
        "random_nodes": 600 if q else 6000,
        "network_timeout": 100 if q else 120,
        # long enough for the full-size extrema runs to finish (minutes each), so their rows hold
        # a measured time rather than a bound
        "extrema_timeouts": (100, 100) if q else (900, 2400),
        "terrain_lib_max": 128,
        "scale_network": [50, 100, 200, 500, 1000, 2000] if q else
                         [100, 200, 500, 1000, 2000, 5000, 10000, 20000, 50000, 100000],
        "scale_all_cells": [16, 24, 32] if q else [32, 48, 64, 96, 128, 192, 256],
        "scale_timeout": 100 if q else 900,
        "scale_triads": [30, 60, 120, 300, 600, 1200] if q else [60, 120, 300, 600, 1500, 3000, 6000],
    }
    WORK.mkdir(parents=True, exist_ok=True)
    docs = ROOT / "docs"
    docs.mkdir(exist_ok=True)
    groups = a.only.split(",")
    for g in groups:
        if g not in NEEDS:
            sys.exit(f"unknown group {g!r}")
    # only what the chosen groups run (e.g. `--only phase` needs the semvis command alone)
    for exe in dict.fromkeys(e for g in groups for e in NEEDS[g]):
        if not exe.exists():
            sys.exit(f"{exe} is missing: run `make bench-peers` (it builds semvis and benches/peers/peers*.rs)"
                     + ("; target/pyvenv: `make test-python`" if exe == PYVENV_PY else ""))
    LOAD_AT_START[:] = [round(x, 2) for x in os.getloadavg()]
    t0 = time.perf_counter()
    gdal_py, gdal_note = (gdal_python() if "terrain" in groups else (None, "not run"))
    print(f"GDAL: {gdal_py or gdal_note}", flush=True)
    scaling = {}
    for g in groups:
        if g == "startup":
            bench_startup(cfg)
        elif g == "vg1d":
            bench_vg1d(cfg)
        elif g == "triads":
            bench_triads(cfg)
        elif g == "hurst":
            bench_hurst(cfg)
        elif g == "models":
            bench_models(cfg)
        elif g == "terrain":
            bench_terrain(cfg, gdal_py)
        elif g == "network":
            bench_network(cfg)
        elif g == "phase":
            bench_phase(cfg)
        elif g == "carbide":
            bench_carbide(cfg)
        elif g == "surface":
            bench_surface(cfg)
        elif g == "exports":
            bench_exports(cfg)
        elif g == "metadata":
            bench_metadata(cfg)
        elif g == "scaling":
            scaling = bench_scaling(cfg, docs)
        elif g == "python":
            bench_python(cfg)
        else:
            sys.exit(f"unknown group {g!r}")
    total = time.perf_counter() - t0
    keep_earlier_groups(groups, scaling)
    write_report(cfg, machine(), versions(gdal_py), scaling, gdal_note, total)
    print(f"wrote {HERE / 'RESULTS.md'} and results.json in {total / 60:.1f} min", flush=True)


if __name__ == "__main__":
    main()
