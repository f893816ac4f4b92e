//! The measures on real SEM micrographs (read from the folder named by SEMVIS_SEM_DIR, else from
//! ../shared/data/sem beside the repository; skipped if absent): the extreme number against a
//! direct count, and the census of a real 3D visibility network against O(n^3) brute force.

use ndarray::{s, Array2};
use semvis_image::{read_height_field, ReadOptions};
use semvis_measures::extrema::extreme_number;
use semvis_measures::graph::measure;
use semvis_measures::triads::{directed_census, triples, undirected_census};
use semvis_visibility::network::visibility_network;
use semvis_visibility::series::Criterion;
use std::path::{Path, PathBuf};

/// The 1k Zeiss micrograph in `SEMVIS_SEM_DIR` if set, else in `../shared/data/sem` beside the
/// repository (this crate's manifest folder is `crates/semvis-measures`, two levels below it).
fn sem_file() -> PathBuf {
    let dir = match std::env::var_os("SEMVIS_SEM_DIR") {
        Some(d) if !d.is_empty() => PathBuf::from(d),
        _ => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/sem"),
    };
    dir.join("test_tiff_Zeiss_SEM_1k.tif")
}

fn heights() -> Option<Array2<f32>> {
    let sem = sem_file();
    if !sem.exists() {
        eprintln!("skipped: {} not found", sem.display());
        return None;
    }
    Some(
        read_height_field(&sem, &ReadOptions::default())
            .unwrap()
            .heights,
    )
}

#[test]
fn extreme_number_of_a_real_micrograph() {
    let Some(z) = heights() else { return };
    // Direct count over 3x3 windows: the centre strictly above (below) its 8 neighbours.
    let (mut maxima, mut minima) = (0u64, 0u64);
    for w in z.windows((3, 3)) {
        let c = w[[1, 1]];
        let others = w.indexed_iter().filter(|&((r, k), _)| (r, k) != (1, 1));
        let (mut hi, mut lo) = (true, true);
        for (_, &v) in others {
            hi &= c > v;
            lo &= c < v;
        }
        maxima += hi as u64;
        minima += lo as u64;
    }
    let e = extreme_number(&z);
    assert_eq!((e.maxima, e.minima), (maxima, minima));
    assert_eq!(e.total, maxima + minima);
    // Two strict maxima are never 8-neighbours: at most one per 2x2 block.
    let (r, c) = z.dim();
    assert!(e.maxima <= (r as u64).div_ceil(2) * (c as u64).div_ceil(2));
    assert!(e.maxima > 0 && e.minima > 0, "a real micrograph has both");
}

#[test]
fn census_of_a_real_visibility_network_equals_brute_force() {
    let Some(z) = heights() else { return };
    let patch = z.slice(s![100..116, 200..216]).to_owned();
    let nodes: Vec<(u32, u32)> = (0..16).flat_map(|r| (0..16).map(move |c| (r, c))).collect();
    let g = visibility_network(&patch, &nodes, Criterion::Natural).unwrap();
    let n = g.node_count() as u32;
    assert_eq!(n, 256);
    let (mut e0, mut e1, mut e2, mut e3) = (0u128, 0u128, 0u128, 0u128);
    for a in 0..n {
        for b in a + 1..n {
            let ab = g.has_edge(a, b);
            for c in b + 1..n {
                match ab as u8 + g.has_edge(a, c) as u8 + g.has_edge(b, c) as u8 {
                    0 => e0 += 1,
                    1 => e1 += 1,
                    2 => e2 += 1,
                    _ => e3 += 1,
                }
            }
        }
    }
    let c = undirected_census(&g);
    assert_eq!(
        [c.get("003"), c.get("102"), c.get("201"), c.get("300")],
        [Some(e0), Some(e1), Some(e2), Some(e3)]
    );
    assert_eq!(c.total(), triples(256));
    assert_eq!(measure(&g).triangles as u128, e3);
    // Oriented from low to high: each triangle is one transitive triad, nothing is mutual.
    let heights: Vec<f32> = nodes
        .iter()
        .map(|&(r, k)| patch[[r as usize, k as usize]])
        .collect();
    let d = g.orient_by_height(&heights);
    let dc = directed_census(&d);
    assert_eq!(dc.get("030T"), Some(e3));
    assert_eq!(dc.total(), triples(256));
    let arcs: u64 = (0..n).map(|v| d.out_neighbours(v).len() as u64).sum();
    assert_eq!(arcs, g.edge_count());
    // Every edge becomes one asymmetric dyad: types keep their edge counts.
    let get = |t: &str| dc.get(t).unwrap();
    assert_eq!((get("003"), get("012")), (e0, e1));
    assert_eq!(get("021D") + get("021U") + get("021C"), e2);
}
