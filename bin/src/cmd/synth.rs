//! `semvis synth`: write synthetic micrographs: the fBm demo set (surfaces with databars), or
//! with `--carbides` one carbide micrograph with a known area fraction and its truth.

use anyhow::Result;
use semvis::image::carbides::CarbideSpec;
use semvis::image::micrograph::BitDepth;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Folder to write into (created if missing).
    pub dir: PathBuf,
    /// Columns of each micrograph's scanned area, pixels.
    #[arg(long, default_value_t = 256, value_name = "PX")]
    pub cols: usize,
    /// Rows of each micrograph's scanned area, pixels (a databar is added below on three of them).
    #[arg(long, default_value_t = 192, value_name = "PX")]
    pub rows: usize,
    /// Instead of the demo set: one carbide micrograph with this carbide area fraction (0-0.6),
    /// exact in the noiseless image, as carbides_<fraction>_s<seed>.tif plus .truth.csv.
    #[arg(long, value_name = "FRACTION")]
    pub carbides: Option<f64>,
    /// Seed of the carbide micrograph.
    #[arg(long, default_value_t = 1, requires = "carbides")]
    pub seed: u64,
    /// Grey depth of the carbide micrograph: 8 or 16.
    #[arg(long, default_value_t = 8, requires = "carbides", value_parser = clap::builder::TypedValueParser::map(clap::builder::PossibleValuesParser::new(["8", "16"]), |s: String| s.parse::<u8>().expect("8 or 16")))]
    pub bits: u8,
    /// Pixel size written into the carbide micrograph's resolution tags, metres.
    #[arg(long, default_value_t = 20e-9, requires = "carbides", value_name = "M")]
    pub pixel_size: f64,
    /// Shot noise of the carbide micrograph (standard deviation at full scale, share of it).
    #[arg(long, default_value_t = CarbideSpec::default().noise, requires = "carbides")]
    pub noise: f64,
    /// Illumination gradient: an additive linear ramp in a random direction, peak to peak, as a
    /// share of the phase contrast (e.g. 0.4).
    #[arg(long, default_value_t = 0.0, requires = "carbides", value_parser = share(0.0, 4.0))]
    pub gradient: f64,
    /// Vignetting: the signal times 1 - V (r / r_corner)^2 (e.g. 0.3).
    #[arg(long, default_value_t = 0.0, requires = "carbides", value_parser = share(0.0, 0.9))]
    pub vignette: f64,
    /// Secondary-electron edge effects, 0-1: bright rims inside particle edges, grey interiors
    /// in large particles, a halo outside.
    #[arg(long, default_value_t = 0.0, requires = "carbides", value_parser = share(0.0, 1.0))]
    pub edge_rims: f64,
    /// Share of placements that are clusters of 3-8 touching particles (e.g. 0.3).
    #[arg(long, default_value_t = 0.0, requires = "carbides", value_parser = share(0.0, 1.0))]
    pub touching: f64,
    /// Instead of the demo set: the carbide artefact study's micrographs and truth.csv (`make
    /// validate`; `semvis validate --artefacts DIR`).
    #[arg(long, conflicts_with = "carbides")]
    pub artefact_set: bool,
    /// Instead of the fBm demo set: a small lab's carbide micrographs with a known answer (8
    /// specimens x 3 fields, 768 x 576 pixels of 20 nm, FEI databar and metadata, 8/16-bit,
    /// noise, a mild gradient and vignetting, some touching particles) in DIR/micrographs, with
    /// DIR/specimens.csv (process parameters, true carbide content) and DIR/truth.csv (`make
    /// demo`).
    #[arg(long, conflicts_with_all = ["carbides", "artefact_set"])]
    pub demo_lab: bool,
    /// Large particles (60-140 px equivalent diameter) placed among the others.
    #[arg(long, default_value_t = 0, requires = "carbides", value_name = "N")]
    pub large: usize,
}

/// A parser of a number in `[lo, hi]`.
fn share(lo: f64, hi: f64) -> impl Fn(&str) -> Result<f64, String> + Clone {
    move |s: &str| match s.trim().parse::<f64>() {
        Ok(v) if (lo..=hi).contains(&v) => Ok(v),
        _ => Err(format!("{s:?}: expected a number from {lo} to {hi}")),
    }
}

pub fn run(args: Args) -> Result<ExitCode> {
    if args.demo_lab {
        let set = semvis::demo::write_demo_lab(&args.dir).map_err(anyhow::Error::msg)?;
        for f in &set.micrographs {
            println!("{}", args.dir.join("micrographs").join(f).display());
        }
        println!("{}", args.dir.join("specimens.csv").display());
        println!("{}", args.dir.join("truth.csv").display());
        return Ok(ExitCode::SUCCESS);
    }
    if args.artefact_set {
        let written =
            semvis::artefacts::write_artefact_set(&args.dir).map_err(anyhow::Error::msg)?;
        for p in written {
            println!("{}", p.display());
        }
        return Ok(ExitCode::SUCCESS);
    }
    if let Some(fraction) = args.carbides {
        let spec = CarbideSpec {
            rows: args.rows,
            cols: args.cols,
            fraction,
            seed: args.seed,
            noise: args.noise,
            gradient: args.gradient,
            vignette: args.vignette,
            edge_rims: args.edge_rims,
            touching: args.touching,
            large: args.large,
            ..CarbideSpec::default()
        };
        let bits = if args.bits == 16 {
            BitDepth::Sixteen
        } else {
            BitDepth::Eight
        };
        let stem = format!("carbides_{fraction}_s{}", args.seed);
        let written = semvis::pipeline::write_carbide_micrograph(
            &args.dir,
            &stem,
            &spec,
            bits,
            Some(args.pixel_size),
            semvis::image::micrograph::DatabarStyle::FeiBand,
        )?;
        for p in written {
            println!("{}", p.display());
        }
        return Ok(ExitCode::SUCCESS);
    }
    let written = semvis::pipeline::write_synthetic_set(&args.dir, args.cols, args.rows)?;
    for p in written {
        println!("{}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}
