//! `semvis network`: the visibility network of a height field (exact 3D, or IVG_8 / IVG_4).

use anyhow::{bail, Context, Result};
use semvis::image::{read_height_field, ReadOptions};
use semvis::visibility::graph::{Counts, Csr};
use semvis::visibility::ivg::{image_visibility_counts, image_visibility_graph, Neighbourhood};
use semvis::visibility::network::{Algorithm, PairStats, Terrain};
use semvis::visibility::nodes::{Node, NodeSpec};
use semvis::visibility::{export, input, Criterion, Kind};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Node count above which the 3D network warns that it may be slow (about 2*10^8 pairs).
const LARGE_NODE_SET: usize = 20_000;

#[derive(clap::Args)]
pub struct Args {
    /// Micrograph (TIFF, PNG, JPEG, BMP), a 2D NumPy .npy array, or a .gsf / .sdf height field.
    pub image: PathBuf,
    /// Node set: all, lattice:RxC, random:N or extrema (strict local extrema: maxima, then minima).
    #[arg(long, default_value = "all")]
    pub nodes: String,
    /// Node list instead of --nodes: an (N, 2) integer .npy array of (row, col); ids follow its order.
    #[arg(long, value_name = "F")]
    pub nodes_npy: Option<PathBuf>,
    /// Seed of random:N node sets (ChaCha8).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Block-average the field so that the longer side has N pixels before building the network.
    #[arg(long, value_name = "N")]
    pub resample: Option<usize>,
    /// Horizontal criterion (every crossing strictly below both ends) instead of natural.
    #[arg(long)]
    pub horizontal: bool,
    /// Network: 3d (exact 3D visibility), ivg8 or ivg4 (image visibility graphs, all pixels).
    #[arg(long, default_value = "3d")]
    pub kind: Kind,
    /// Write the edge list ("u v" per line, each edge once) to this file.
    #[arg(long, value_name = "FILE")]
    pub edges: Option<PathBuf>,
    /// Write GraphML with node attributes x (column), y (row), z (height) to this file.
    #[arg(long, value_name = "FILE")]
    pub graphml: Option<PathBuf>,
    /// How the 3D network decides its pairs: pairwise (one exact line walk per pair), sweep (one
    /// sweep per source over certified bounds, walking only undecided pairs), lanes (the pairwise
    /// walk lean: integer heights, both ends, 8 pairs per AVX2 vector, near-end horizons;
    /// SEMVIS_SIMD=scalar forces the portable path) or auto (the lanes on 8/16-bit fields; on
    /// others the sweep when the nodes cover at least 25 % of the pixels, else pairwise). All give
    /// the same network.
    #[arg(long, default_value = "auto")]
    pub algorithm: Algorithm,
    /// Count degrees and edges only (O(n) memory): no adjacency is kept, so no triadic census.
    #[arg(long, conflicts_with_all = ["edges", "graphml"])]
    pub counts_only: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Refuse images declaring more pixels than this.
    #[arg(long, value_name = "N", default_value_t = semvis::image::DEFAULT_MAX_PIXELS)]
    pub max_pixels: u64,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let options = ReadOptions {
        resample: args.resample,
        max_pixels: args.max_pixels,
        ..ReadOptions::default()
    };
    let field = read_height_field(&args.image, &options)?;
    let z = &field.heights;
    let (rows, cols) = z.dim();
    let criterion = if args.horizontal {
        Criterion::Horizontal
    } else {
        Criterion::Natural
    };
    let spec: NodeSpec = args.nodes.parse()?;
    let nodes: Vec<Node> = match (&args.nodes_npy, args.kind) {
        (Some(p), Kind::ThreeD) => input::read_nodes_npy(p)?,
        (None, Kind::ThreeD) => spec.build(z, args.seed)?,
        (Some(_), _) => bail!("--nodes-npy applies to --kind 3d only (IVGs use every pixel)"),
        (None, _) if spec != NodeSpec::All => {
            bail!(
                "--kind {} uses every pixel; --nodes must be all",
                args.kind.name()
            )
        }
        (None, _) => semvis::visibility::nodes::all(rows, cols)?,
    };
    if args.kind == Kind::ThreeD && nodes.len() > LARGE_NODE_SET {
        let pairs = nodes.len() as u128 * (nodes.len() as u128 - 1) / 2;
        eprintln!(
            "semvis: note: {}: {} nodes, {pairs} line-of-sight tests; this can take minutes \
             (smaller: --nodes random:N, --nodes lattice:RxC or --resample N)",
            args.image.display(),
            nodes.len()
        );
    }
    // The adjacency is needed for the triadic census and the exports; --counts-only skips both.
    let want_graph = !args.counts_only;
    let start = Instant::now();
    let mut pair_stats: Option<PairStats> = None;
    let (counts, graph): (Counts, Option<Csr>) = match (args.kind, want_graph) {
        (Kind::ThreeD, true) => {
            let (g, stats) = Terrain::new(z)?.network_with(&nodes, criterion, args.algorithm)?;
            pair_stats = Some(stats);
            (g.counts(), Some(g))
        }
        (Kind::ThreeD, false) => {
            let (c, stats) = Terrain::new(z)?.counts_with(&nodes, criterion, args.algorithm)?;
            pair_stats = Some(stats);
            (c, None)
        }
        (k, want) => {
            let nb = if k == Kind::Ivg8 {
                Neighbourhood::Eight
            } else {
                Neighbourhood::Four
            };
            if want {
                let g = image_visibility_graph(z, nb, criterion)?;
                (g.counts(), Some(g))
            } else {
                (image_visibility_counts(z, nb, criterion)?, None)
            }
        }
    };
    let seconds = start.elapsed().as_secs_f64();
    let census = graph
        .as_ref()
        .map(semvis::measures::triads::undirected_census);
    let extremes = semvis::measures::extrema::extreme_number(z);
    if let Some(g) = &graph {
        if let Some(path) = &args.edges {
            let mut buf = Vec::new();
            export::write_edge_list(g, &mut buf)?;
            semvis::output::write_atomic(path, &buf)
                .with_context(|| format!("writing {}", path.display()))?;
        }
        if let Some(path) = &args.graphml {
            let heights: Vec<f32> = nodes
                .iter()
                .map(|&(r, c)| z[[r as usize, c as usize]])
                .collect();
            let mut buf = Vec::new();
            export::write_graphml(g, &nodes, &heights, &mut buf)?;
            semvis::output::write_atomic(path, &buf)
                .with_context(|| format!("writing {}", path.display()))?;
        }
    }
    let n = counts.node_count();
    if args.json {
        let out = json!({
            "file": args.image.display().to_string(),
            "width": cols,
            "height": rows,
            "kind": args.kind.name(),
            "criterion": criterion.name(),
            "node_set": if args.nodes_npy.is_some() { "npy".to_string() } else { args.nodes.clone() },
            "nodes": n,
            "edges": counts.edges,
            "density": counts.density(),
            "mean_degree": counts.mean_degree(),
            "max_degree": counts.max_degree(),
            "triad_census": census,
            "triangles": census.map(|c| c.get("300")),
            "extreme_number": extremes,
            "algorithm": pair_stats.map(|p| p.algorithm.name()),
            "pairs": pair_stats.map(|p| p.pairs),
            "pairs_certified": pair_stats.map(|p| p.pairs_certified),
            "pairs_walked": pair_stats.map(|p| p.pairs_walked),
            "simd": pair_stats.and_then(|p| p.simd).map(|s| s.name()),
            "seconds": seconds,
            "edges_file": args.edges.as_ref().map(|p| p.display().to_string()),
            "graphml_file": args.graphml.as_ref().map(|p| p.display().to_string()),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{}: {}x{} field, {} network ({}), {} nodes, {} edges",
            args.image.display(),
            cols,
            rows,
            args.kind.name(),
            criterion.name(),
            n,
            counts.edges
        );
        if let (Some(d), Some(k)) = (counts.density(), counts.mean_degree()) {
            println!(
                "density {d:.6}, mean degree {k:.3}, max degree {}",
                counts.max_degree()
            );
        }
        if let Some(c) = &census {
            let line: Vec<String> = c.iter().map(|(name, k)| format!("{name}: {k}")).collect();
            println!("triadic census (undirected): {}", line.join(", "));
        }
        println!(
            "extreme number {} ({} maxima, {} minima)",
            extremes.total, extremes.maxima, extremes.minima
        );
        if let Some(p) = pair_stats {
            println!(
                "pairs: {} ({}{}): {} certified, {} walked ({:.2} %)",
                p.pairs,
                p.algorithm.name(),
                p.simd.map_or(String::new(), |s| format!(", {}", s.name())),
                p.pairs_certified,
                p.pairs_walked,
                100.0 * p.pairs_walked as f64 / p.pairs.max(1) as f64
            );
        }
        println!("built in {seconds:.3} s");
    }
    Ok(ExitCode::SUCCESS)
}
