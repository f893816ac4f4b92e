//! `semvis hurst`: Hurst exponent of a series or a micrograph (the article's 3D method, D3 = 3 - H).

use anyhow::{Context, Result};
use semvis::fractal::input::{summarise_series, summarise_surface, HurstSummary, Input};
use semvis::fractal::{Estimator, HurstOptions, Order, SeriesKind};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum As {
    /// Stationary increments (grey levels of a micrograph, fGn): the article's reading.
    Noise,
    /// A path (a topography, fBm): R/S and DFA on its increments, the variogram on the heights.
    Path,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum Lines {
    /// Rows laid end to end, row-major (the article's method).
    Rows,
    /// Columns laid end to end.
    Columns,
    /// Both, and the mean of the two.
    Both,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum Est {
    /// Calibrated rescaled range.
    Rs,
    /// Detrended fluctuation analysis (DFA-1).
    Dfa,
    /// Variogram of the path.
    Variogram,
}

#[derive(clap::Args)]
pub struct Args {
    /// A micrograph (TIFF/PNG/JPEG/BMP), a .npy array (1D: series, 2D: surface) or a text series
    /// (.txt/.csv/.dat/.tsv, one number per line).
    pub input: PathBuf,
    /// Read the values as a noise (default, as in the article) or as a path.
    #[arg(long = "as", value_enum, default_value = "noise")]
    pub kind: As,
    /// For surfaces: which lines are laid end to end.
    #[arg(long, value_enum, default_value = "rows")]
    pub order: Lines,
    /// Estimator behind `hurst` and `d3`.
    #[arg(long, value_enum, default_value = "rs")]
    pub estimator: Est,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Refuse images declaring more pixels than this.
    #[arg(long, value_name = "N", default_value_t = semvis::image::DEFAULT_MAX_PIXELS)]
    pub max_pixels: u64,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let kind = match args.kind {
        As::Noise => SeriesKind::Noise,
        As::Path => SeriesKind::Path,
    };
    let order = match args.order {
        Lines::Rows => Order::Rows,
        Lines::Columns => Order::Columns,
        Lines::Both => Order::Both,
    };
    let estimator = match args.estimator {
        Est::Rs => Estimator::Rs,
        Est::Dfa => Estimator::Dfa,
        Est::Variogram => Estimator::Variogram,
    };
    let opt = HurstOptions::default();
    let name = args.input.display().to_string();
    let summary: HurstSummary = match semvis::fractal::input::read_input_with(
        &args.input,
        &semvis::image::ReadOptions {
            max_pixels: args.max_pixels,
            ..Default::default()
        },
    )? {
        Input::Series(x) => summarise_series(&x, kind, estimator, &opt),
        Input::Surface(hf) => {
            for w in &hf.warnings {
                eprintln!("semvis: warning: {name}: {w}");
            }
            summarise_surface(&hf.heights, kind, order, estimator, &opt)
        }
    }
    .with_context(|| name.clone())?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        for w in &summary.warnings {
            eprintln!("semvis: warning: {name}: {w}");
        }
        let s = &summary;
        let kind_word = match args.kind {
            As::Noise => "noise",
            As::Path => "path",
        };
        match (s.rows, s.cols) {
            (Some(r), Some(c)) => println!("{name}: {r} x {c} surface, read as a {kind_word}"),
            _ => println!("{name}: series of {} values, read as a {kind_word}", s.len),
        }
        println!(
            "H (R/S, calibrated)  {:.4}   raw {:.4}, Anis-Lloyd-Peters {:.4}, R^2 {:.4}",
            s.hurst_rs, s.hurst_rs_raw, s.hurst_rs_anis_lloyd, s.r2.rs
        );
        println!(
            "H (DFA-1)            {:.4}   R^2 {:.4}",
            s.hurst_dfa, s.r2.dfa
        );
        println!(
            "H (variogram)        {:.4}   R^2 {:.4}",
            s.hurst_variogram, s.r2.variogram
        );
        if let Some(p) = &s.per_line_mean {
            println!(
                "per-line mean H      R/S {:.4}, DFA {:.4}, variogram {:.4} ({} lines)",
                p.hurst_rs, p.hurst_dfa, p.hurst_variogram, p.lines_used
            );
        } else if let Some(e) = &s.per_line_error {
            println!("per-line mean H      none: {e}");
        }
        let est_word = match args.estimator {
            Est::Rs => "R/S",
            Est::Dfa => "DFA",
            Est::Variogram => "variogram",
        };
        println!("D3 = 3 - H           {:.4}   (H by {est_word})", s.d3);
    }
    Ok(ExitCode::SUCCESS)
}
