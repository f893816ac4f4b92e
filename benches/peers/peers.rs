//! The semvis side of the peer benchmarks (benches/peers/run.py) through the library: each
//! subcommand reads the same input file the peer reads, does the same work, and prints one JSON
//! object with the answer and the in-process compute time in seconds (`compute_s`, excluding input
//! reading, which is in `read_s`).
//!
//! Run: `cargo run --release --example peers -- <command> ...`
//! - `vg1d SERIES.npy natural|horizontal counts|edges`
//! - `triads EDGES.txt NODES`
//! - `network FIELD.npy|IMAGE all|lattice:RxC|random:N|extrema SEED [RESAMPLE|-] [ALGORITHM]`
//!   (ALGORITHM: auto, the default, sweep or pairwise)
//! - `hurst SERIES.npy rs|dfa`
//!
//! (The models are in `peers_models.rs`: a binary that links libtorch starts slower.)
use semvis::fractal::hurst::{dfa, rescaled_range, DfaOptions, RsOptions};
use semvis::image::{read_height_field, ReadOptions};
use semvis::measures::edgelist::read_edge_list;
use semvis::measures::{triangle_count, undirected_census};
use semvis::visibility::graph::Csr;
use semvis::visibility::network::{Algorithm, Terrain};
use semvis::visibility::nodes::NodeSpec;
use semvis::visibility::{series, Criterion};
use serde_json::{json, Value};
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

type Res<T> = Result<T, String>;

/// Reads a 1D little-endian `<f8` or `<f4` C-order .npy file (what the harness writes).
fn read_npy_1d(path: &Path) -> Res<Vec<f64>> {
    let b = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if b.len() < 10 || &b[..6] != b"\x93NUMPY" {
        return Err(format!("{}: not a .npy file", path.display()));
    }
    let (hlen, start) = if b[6] == 1 {
        (u16::from_le_bytes([b[8], b[9]]) as usize, 10)
    } else {
        (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12)
    };
    let header = String::from_utf8_lossy(&b[start..start + hlen]).to_string();
    let data = &b[start + hlen..];
    if header.contains("'fortran_order': True") {
        return Err(format!(
            "{}: Fortran order is not read here",
            path.display()
        ));
    }
    if header.contains("'<f8'") {
        Ok(data
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect())
    } else if header.contains("'<f4'") {
        Ok(data
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")) as f64)
            .collect())
    } else {
        Err(format!("{}: dtype not <f8/<f4 in {header}", path.display()))
    }
}

fn criterion(s: &str) -> Res<Criterion> {
    match s {
        "natural" => Ok(Criterion::Natural),
        "horizontal" => Ok(Criterion::Horizontal),
        _ => Err(format!("criterion {s:?}: natural|horizontal")),
    }
}

fn vg1d(a: &[String]) -> Res<Value> {
    let [file, crit, mode] = a else {
        return Err("vg1d SERIES.npy natural|horizontal counts|edges".into());
    };
    let t0 = Instant::now();
    let y = read_npy_1d(Path::new(file))?;
    let read_s = t0.elapsed().as_secs_f64();
    let c = criterion(crit)?;
    let t = Instant::now();
    let edges = match mode.as_str() {
        "counts" => {
            series::visibility_counts(&y, c)
                .map_err(|e| e.to_string())?
                .edges
        }
        "edges" => series::visibility_graph(&y, c)
            .map_err(|e| e.to_string())?
            .edge_count(),
        _ => return Err(format!("mode {mode:?}: counts|edges")),
    };
    Ok(
        json!({"nodes": y.len(), "edges": edges, "compute_s": t.elapsed().as_secs_f64(), "read_s": read_s}),
    )
}

fn triads(a: &[String]) -> Res<Value> {
    let [file, nodes] = a else {
        return Err("triads EDGES.txt NODES".into());
    };
    let n: usize = nodes.parse().map_err(|_| format!("nodes {nodes:?}"))?;
    let t0 = Instant::now();
    let list = read_edge_list(file, Some(n)).map_err(|e| e.to_string())?;
    let g = Csr::from_edges(list.nodes, &list.edges);
    let read_s = t0.elapsed().as_secs_f64();
    let t = Instant::now();
    let tri = triangle_count(&g);
    let triangles_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let census = undirected_census(&g);
    let census_s = t.elapsed().as_secs_f64();
    let census: serde_json::Map<String, Value> = census
        .iter()
        .map(|(k, v)| (k.to_string(), json!(v.to_string())))
        .collect();
    Ok(
        json!({"nodes": g.node_count(), "edges": g.edge_count(), "triangles": tri,
        "triad_census": census, "triangles_s": triangles_s, "census_s": census_s,
        "compute_s": census_s, "read_s": read_s}),
    )
}

fn network(a: &[String]) -> Res<Value> {
    if a.len() < 3 {
        return Err("network FIELD SPEC SEED [RESAMPLE|-] [ALGORITHM]".into());
    }
    let spec: NodeSpec = a[1]
        .parse()
        .map_err(|e: semvis::visibility::VisibilityError| e.to_string())?;
    let seed: u64 = a[2].parse().map_err(|_| format!("seed {:?}", a[2]))?;
    let resample: Option<usize> = match a.get(3).map(String::as_str) {
        Some("-") | None => None,
        Some(s) => Some(s.parse().map_err(|_| format!("resample {s:?}"))?),
    };
    let algorithm: Algorithm = match a.get(4) {
        Some(s) => s.parse()?,
        None => Algorithm::Auto,
    };
    let t0 = Instant::now();
    let opts = ReadOptions {
        resample,
        ..ReadOptions::default()
    };
    let hf = read_height_field(Path::new(&a[0]), &opts).map_err(|e| e.to_string())?;
    let z = hf.heights;
    let read_s = t0.elapsed().as_secs_f64();
    let t = Instant::now();
    let nodes = spec.build(&z, seed).map_err(|e| e.to_string())?;
    let terrain = Terrain::new(&z).map_err(|e| e.to_string())?;
    let (counts, stats) = terrain
        .counts_with(&nodes, Criterion::Natural, algorithm)
        .map_err(|e| e.to_string())?;
    Ok(
        json!({"rows": z.nrows(), "cols": z.ncols(), "nodes": nodes.len(), "edges": counts.edges,
        "algorithm": stats.algorithm.name(), "pairs": stats.pairs,
        "simd": stats.simd.map(|s| s.name()),
        "pairs_certified": stats.pairs_certified, "pairs_walked": stats.pairs_walked,
        "compute_s": t.elapsed().as_secs_f64(), "read_s": read_s}),
    )
}

fn hurst(a: &[String]) -> Res<Value> {
    let [file, which] = a else {
        return Err("hurst SERIES.npy rs|dfa".into());
    };
    let x = read_npy_1d(Path::new(file))?;
    let t = Instant::now();
    let h = match which.as_str() {
        "rs" => {
            let e = rescaled_range(&x, &RsOptions::default()).map_err(|e| e.to_string())?;
            json!({"hurst": e.hurst, "hurst_raw": e.hurst_raw, "hurst_anis_lloyd": e.hurst_anis_lloyd})
        }
        "dfa" => {
            let e = dfa(&x, &DfaOptions::default()).map_err(|e| e.to_string())?;
            json!({"hurst": e.hurst})
        }
        _ => return Err(format!("estimator {which:?}: rs|dfa")),
    };
    let mut v = h;
    v["compute_s"] = json!(t.elapsed().as_secs_f64());
    v["len"] = json!(x.len());
    Ok(v)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some((cmd, rest)) = args.split_first() else {
        eprintln!("usage: peers vg1d|triads|network|hurst ...");
        return ExitCode::from(2);
    };
    let out = match cmd.as_str() {
        "vg1d" => vg1d(rest),
        "triads" => triads(rest),
        "network" => network(rest),
        "hurst" => hurst(rest),
        _ => Err(format!("unknown command {cmd:?}")),
    };
    match out {
        Ok(v) => {
            println!("{v}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("peers: {e}");
            ExitCode::FAILURE
        }
    }
}
