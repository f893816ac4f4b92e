//! `semvis fractal`: box-counting dimension of a binarised micrograph (the article's x3) and
//! differential box counting of its grey surface.

use anyhow::{bail, Context, Result};
use semvis::fractal::input::{summarise_fractal, Input};
use semvis::fractal::{BoxOptions, InputError, IMAGEJ_BOX_SIZES};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// A micrograph (TIFF/PNG/JPEG/BMP) or a 2D .npy array.
    pub image: PathBuf,
    /// Grey level above which a pixel is foreground (default: Otsu's threshold).
    #[arg(long)]
    pub threshold: Option<f64>,
    /// Dark pixels are the foreground instead of bright ones.
    #[arg(long)]
    pub invert: bool,
    /// Count only the outline of the foreground.
    #[arg(long)]
    pub outline: bool,
    /// Box sizes in pixels, comma-separated (default ImageJ's 2,3,4,6,8,12,16,32,64).
    #[arg(long, value_delimiter = ',')]
    pub box_sizes: Option<Vec<usize>>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Refuse images declaring more pixels than this.
    #[arg(long, value_name = "N", default_value_t = semvis::image::DEFAULT_MAX_PIXELS)]
    pub max_pixels: u64,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let name = args.image.display().to_string();
    let hf = match semvis::fractal::input::read_input_with(
        &args.image,
        &semvis::image::ReadOptions {
            max_pixels: args.max_pixels,
            ..Default::default()
        },
    )? {
        Input::Surface(hf) => hf,
        Input::Series(x) => bail!(InputError::NotASurface {
            path: args.image.clone(),
            len: x.len()
        }),
    };
    for w in &hf.warnings {
        eprintln!("semvis: warning: {name}: {w}");
    }
    let opt = BoxOptions {
        threshold: args.threshold,
        invert: args.invert,
        outline: args.outline,
        sizes: args.box_sizes.unwrap_or_else(|| IMAGEJ_BOX_SIZES.to_vec()),
    };
    let s = summarise_fractal(&hf.heights, &opt).with_context(|| name.clone())?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
    } else {
        println!("{name}: {} x {} pixels", s.rows, s.cols);
        println!(
            "D2 (box counting)    {:.4}   R^2 {:.4}, threshold {}, {} foreground, {:.1}% counted",
            s.d2_box,
            s.r2,
            s.threshold,
            if s.invert { "dark" } else { "bright" },
            100.0 * s.foreground_fraction
        );
        println!("box sizes            {:?}", s.box_sizes);
        println!("boxes counted        {:?}", s.box_counts);
        match s.d_dbc {
            Some(d) => println!("D (differential box counting of the grey surface) {d:.4}"),
            None => println!("D (differential box counting): image too small or constant"),
        }
    }
    Ok(ExitCode::SUCCESS)
}
