//! The semvis side of the model benchmarks (benches/peers/run.py) through the library: fits MR,
//! NN or GP on a table (the article's Table 3) and prints one JSON object with the training R^2,
//! MSE and the in-process fit time in seconds (`compute_s`). Kept apart from `peers.rs` because
//! it links libtorch (the NN), which costs every process that loads it startup time.
//!
//! Run: `cargo run --release --example peers_models -- TABLE.csv mr|nn|gp SEED`
use semvis::models::gp::{Gp, GpConfig};
use semvis::models::mr::Mr;
use semvis::models::nn::{Nn, NnConfig};
use semvis::models::Dataset;
use semvis::stats::Table;
use serde_json::{json, Value};
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

type Res<T> = Result<T, String>;

fn r2_mse(y: &[f64], p: &[f64]) -> (f64, f64) {
    let n = y.len() as f64;
    let mean = y.iter().sum::<f64>() / n;
    let ss_res: f64 = y.iter().zip(p).map(|(a, b)| (a - b) * (a - b)).sum();
    let ss_tot: f64 = y.iter().map(|a| (a - mean) * (a - mean)).sum();
    (1.0 - ss_res / ss_tot, ss_res / n)
}

fn models(a: &[String]) -> Res<Value> {
    let [file, which, seed] = a else {
        return Err("models TABLE.csv mr|nn|gp SEED".into());
    };
    let seed: u64 = seed.parse().map_err(|_| format!("seed {seed:?}"))?;
    let table = Table::read(Path::new(file)).map_err(|e| e.to_string())?;
    let features: Vec<String> = (1..=6)
        .map(|j| {
            table
                .headers
                .iter()
                .find(|h| h.starts_with(&format!("x{j}_")))
                .cloned()
                .ok_or_else(|| format!("{file}: no column x{j}_*"))
        })
        .collect::<Res<_>>()?;
    let target = table
        .headers
        .iter()
        .find(|h| h.starts_with("y_"))
        .cloned()
        .ok_or_else(|| format!("{file}: no y_* column"))?;
    let data = Dataset::from_table(&table, &features, &target).map_err(|e| e.to_string())?;
    let t = Instant::now();
    let (pred, extra): (Vec<f64>, Value) = match which.as_str() {
        "mr" => {
            let m = Mr::fit(&data).map_err(|e| e.to_string())?;
            let p = data.x.iter().map(|r| m.predict_row(r)).collect();
            (
                p,
                json!({"intercept": m.intercept, "coefficients": m.coefficients}),
            )
        }
        "nn" => {
            let cfg = NnConfig {
                seed,
                ..NnConfig::default()
            };
            let m = Nn::fit(&data, &cfg).map_err(|e| e.to_string())?;
            let p = data.x.iter().map(|r| m.predict_row(r)).collect();
            (p, json!({"epochs": m.epochs, "converged": m.converged}))
        }
        "gp" => {
            let cfg = GpConfig {
                seed,
                ..GpConfig::default()
            };
            let m = Gp::fit(&data, &cfg).map_err(|e| e.to_string())?;
            let p = data.x.iter().map(|r| m.predict_row(r)).collect();
            (p, json!({"formula": m.formula()}))
        }
        _ => return Err(format!("model {which:?}: mr|nn|gp")),
    };
    let compute_s = t.elapsed().as_secs_f64();
    let (r2, mse) = r2_mse(&data.y, &pred);
    let mut v = extra;
    v["r2"] = json!(r2);
    v["mse"] = json!(mse);
    v["rows"] = json!(data.len());
    v["compute_s"] = json!(compute_s);
    Ok(v)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match models(&args) {
        Ok(v) => {
            println!("{v}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("peers_models: {e}");
            ExitCode::FAILURE
        }
    }
}
