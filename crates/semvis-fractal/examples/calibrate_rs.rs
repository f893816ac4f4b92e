//! Regenerates `src/rs_table.rs`, the calibration table of the R/S estimator: the mean R/S of exact
//! fGn (Davies-Harte, `semvis_image::synth`) over all non-overlapping windows of `REPS` series of
//! 2^17 points, for each tabulated Hurst exponent and each window size 2^3 .. 2^15.
//!
//! Run: `cargo run -p semvis-fractal --release --example calibrate_rs > crates/semvis-fractal/src/rs_table.rs`
//! (deterministic: the seeds are fixed and differ from those of the tests).

use rayon::prelude::*;
use semvis_fractal::hurst::rs_of_window;
use semvis_image::synth::fractional_gaussian_noise;

const REPS: u64 = 256;
const LEN: usize = 1 << 17;

fn main() {
    let hurst: Vec<f64> = std::iter::once(0.01)
        .chain((1..20).map(|i| (i as f64 * 0.05 * 100.0).round() / 100.0))
        .chain(std::iter::once(0.99))
        .collect();
    let log2w: Vec<u32> = (3..=15).collect();
    let rows: Vec<Vec<f64>> = hurst
        .iter()
        .enumerate()
        .map(|(j, &h)| {
            // (sum of R/S, number of windows) per window size, over all series.
            let acc = (0..REPS)
                .into_par_iter()
                .map(|rep| {
                    let x = fractional_gaussian_noise(LEN, h, 7_000_000 + 1000 * j as u64 + rep);
                    log2w
                        .iter()
                        .map(|&k| {
                            x.chunks_exact(1 << k)
                                .filter_map(rs_of_window)
                                .fold((0.0, 0usize), |(s, c), v| (s + v, c + 1))
                        })
                        .collect::<Vec<_>>()
                })
                .reduce(
                    || vec![(0.0, 0usize); log2w.len()],
                    |a, b| {
                        a.iter()
                            .zip(&b)
                            .map(|(p, q)| (p.0 + q.0, p.1 + q.1))
                            .collect()
                    },
                );
            eprintln!("H = {h} done");
            acc.iter().map(|&(s, c)| (s / c as f64).ln()).collect()
        })
        .collect();
    println!("//! Calibration table of the R/S estimator, written by `examples/calibrate_rs.rs` (do not edit):");
    println!("//! `ln` of the mean R/S of exact fGn over all non-overlapping windows of {REPS} series of {LEN}");
    println!("//! points, for each Hurst exponent (rows) and window size `2^k` (columns).");
    println!();
    println!("/// Tabulated Hurst exponents (dimensionless), increasing.");
    println!(
        "pub(crate) const RS_TABLE_HURST: [f64; {}] = {:?};",
        hurst.len(),
        hurst
    );
    println!("/// `log2` of the tabulated window sizes (samples).");
    println!(
        "pub(crate) const RS_TABLE_LOG2_WINDOW: [u32; {}] = {:?};",
        log2w.len(),
        log2w
    );
    println!("/// `ln E[R/S](2^k)`, one row per tabulated Hurst exponent.");
    println!(
        "pub(crate) const RS_TABLE_LN_MEAN: [[f64; {}]; {}] = [",
        log2w.len(),
        hurst.len()
    );
    for r in rows {
        let cells: Vec<String> = r.iter().map(|v| format!("{v:.6}")).collect();
        println!("    [{}],", cells.join(", "));
    }
    println!("];");
}
