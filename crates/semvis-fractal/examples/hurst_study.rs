//! The error study quoted in the crate docs: each estimator on exact fGn of 2^16 points (Davies-Harte)
//! for 10 seeds at H in {0.2, 0.4, 0.5, 0.6, 0.8, 0.9}; prints the bias (mean estimate - truth),
//! the mean absolute error and the largest absolute error.
//!
//! Run: `cargo run -p semvis-fractal --release --example hurst_study`

use semvis_fractal::{estimate, HurstOptions, SeriesKind};
use semvis_image::synth::fractional_gaussian_noise;

fn main() {
    println!("Each cell: bias (mean estimate - H), mean absolute error, largest absolute error.");
    println!("H   | R/S calibrated       | R/S Anis-Lloyd-Peters | R/S raw              | DFA-1                | variogram (of the profile)");
    for h in [0.2, 0.4, 0.5, 0.6, 0.8, 0.9] {
        let reports: Vec<_> = (0..10u64)
            .map(|seed| {
                let x = fractional_gaussian_noise(1 << 16, h, seed);
                estimate(&x, SeriesKind::Noise, &HurstOptions::default()).expect("estimate")
            })
            .collect();
        let col = |f: &dyn Fn(&semvis_fractal::HurstReport) -> f64| {
            let v: Vec<f64> = reports.iter().map(f).collect();
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let worst = v.iter().map(|e| (e - h).abs()).fold(0.0, f64::max);
            let mae = v.iter().map(|e| (e - h).abs()).sum::<f64>() / v.len() as f64;
            format!("{:+.4} {mae:.4} {worst:.4}", mean - h)
        };
        println!(
            "{h:.1} | {} | {}  | {} | {} | {}",
            col(&|r| r.rs.hurst),
            col(&|r| r.rs.hurst_anis_lloyd),
            col(&|r| r.rs.hurst_raw),
            col(&|r| r.dfa.hurst),
            col(&|r| r.variogram.hurst)
        );
    }
}
