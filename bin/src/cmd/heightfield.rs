//! `semvis heightfield`: read a micrograph, lift it to a calibrated height field, report it.

use anyhow::{Context, Result};
use semvis::image::{export, read_height_field, CropSpec, HeightField, ReadOptions};
use semvis::pipeline::ImageInfo;
use serde_json::{json, Value};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Micrograph (TIFF, PNG, JPEG, BMP), a 2D NumPy .npy array, or a .gsf / .sdf height field.
    pub image: PathBuf,
    /// Page of a multi-page TIFF, counted from 1.
    #[arg(long, default_value_t = 1)]
    pub page: usize,
    /// Databar removal: auto (metadata, else detection), none, bottom:PX, or x,y,w,h to keep.
    #[arg(long, default_value = "auto")]
    pub crop: CropSpec,
    /// Block-average so that the longer side has N pixels.
    #[arg(long, value_name = "N")]
    pub resample: Option<usize>,
    /// Subtract the least-squares plane.
    #[arg(long)]
    pub level: bool,
    /// Pixel size in metres; overrides the file's metadata.
    #[arg(long, value_name = "M")]
    pub pixel_size: Option<f64>,
    /// Refuse images declaring more pixels than this.
    #[arg(long, value_name = "N", default_value_t = semvis::image::DEFAULT_MAX_PIXELS)]
    pub max_pixels: u64,
    /// Write the heights as a float32 .npy file.
    #[arg(long, value_name = "F")]
    pub save_npy: Option<PathBuf>,
    /// Write the heights as a 16-bit grey PNG (min..max mapped to 0..65535).
    #[arg(long, value_name = "F")]
    pub save_png: Option<PathBuf>,
    /// Write the heights as a 32-bit float TIFF, calibrated as ImageJ/Fiji and tifffile read it.
    #[arg(long, value_name = "F")]
    pub save_tiff: Option<PathBuf>,
    /// Write the heights as a Gwyddion Simple Field (.gsf; pixel size in XReal/XRes, metres).
    #[arg(long, value_name = "F")]
    pub save_gsf: Option<PathBuf>,
    /// Write the heights as an ISO 25178-71 SDF (binary ISO-1.0, doubles; Xscale in metres).
    #[arg(long, value_name = "F")]
    pub save_sdf: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `heightfield --json`: the analyze record's [`ImageInfo`] (one mapping of the provenance for
/// both), the crop again as the nested object earlier versions printed, and what this command
/// adds.
fn report(f: &HeightField, png_range: Option<(f64, f64)>, args: &Args) -> Value {
    let p = &f.provenance;
    let mut out = json!({ "file": args.image.display().to_string() });
    let map = out.as_object_mut().expect("an object");
    let info = serde_json::to_value(ImageInfo::from(f)).expect("ImageInfo serialises");
    map.extend(info.as_object().expect("a struct is an object").clone());
    let extra = json!({
        "crop": {
            "method": p.crop.method.as_str(),
            "x": p.crop.x,
            "y": p.crop.y,
            "width": p.crop.width,
            "height": p.crop.height,
            "removed_bottom_rows": p.crop.removed_bottom_rows,
            "detail": p.crop.detail,
        },
        "scan_height_m": p.scan_height_m,
        "beam_voltage_v": p.beam_voltage_v,
        "working_distance_m": p.working_distance_m,
        "resample_factor": p.resample_factor,
        "saved_npy": args.save_npy.as_ref().map(|p| p.display().to_string()),
        "saved_png": args.save_png.as_ref().map(|p| p.display().to_string()),
        "saved_tiff": args.save_tiff.as_ref().map(|p| p.display().to_string()),
        "saved_gsf": args.save_gsf.as_ref().map(|p| p.display().to_string()),
        "saved_sdf": args.save_sdf.as_ref().map(|p| p.display().to_string()),
        "png_range": png_range.map(|(a, b)| json!([a, b])),
    });
    map.extend(extra.as_object().expect("an object").clone());
    out
}

pub fn run(args: Args) -> Result<ExitCode> {
    let options = ReadOptions {
        page: args.page,
        crop: args.crop,
        resample: args.resample,
        level: args.level,
        max_pixels: args.max_pixels,
        pixel_size_m: args.pixel_size,
    };
    let field = read_height_field(&args.image, &options)?;
    for w in &field.warnings {
        eprintln!("semvis: warning: {}: {w}", args.image.display());
    }
    type Encoder = fn(&HeightField) -> Result<Vec<u8>, semvis::image::ImageError>;
    let exports: [(&Option<PathBuf>, Encoder); 4] = [
        (&args.save_npy, export::to_npy_bytes),
        (&args.save_tiff, export::to_float_tiff_bytes),
        (&args.save_gsf, |f| Ok(export::to_gsf_bytes(f))),
        (&args.save_sdf, export::to_sdf_bytes),
    ];
    for (path, encode) in exports {
        if let Some(out) = path {
            let bytes = encode(&field)?;
            semvis::output::write_atomic(out, &bytes)
                .with_context(|| format!("{}: cannot write", out.display()))?;
        }
    }
    let mut png_range = None;
    if let Some(out) = &args.save_png {
        let (bytes, range) = export::to_png16_bytes(&field)?;
        semvis::output::write_atomic(out, &bytes)
            .with_context(|| format!("{}: cannot write", out.display()))?;
        png_range = Some(range);
    }
    let r = report(&field, png_range, &args);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(ExitCode::SUCCESS);
    }
    let p = &field.provenance;
    println!(
        "{} (page {} of {}, {})",
        args.image.display(),
        p.page,
        p.page_count,
        p.format
    );
    println!(
        "height field: {} x {} pixels (stored frame {} x {})",
        field.width(),
        field.height(),
        p.original_size.0,
        p.original_size.1
    );
    match field.pixel_size_m {
        Some(px) => println!(
            "pixel size: {px:.6e} m ({}: {})",
            p.calibration_source, p.calibration_detail
        ),
        None => println!("pixel size: uncalibrated (distances are in pixels)"),
    }
    println!(
        "instrument: {}",
        p.instrument.as_deref().unwrap_or("unknown")
    );
    println!("crop: {} ({})", p.crop.method.as_str(), p.crop.detail);
    if p.resample_factor != 1.0 {
        println!("resampled: {} source pixels per pixel", p.resample_factor);
    }
    if p.levelled {
        println!("levelled: least-squares plane subtracted");
    }
    // Rounded for reading (--json keeps full precision).
    let num = |k: &str| {
        r[k].as_f64()
            .map_or_else(|| r[k].to_string(), semvis::output::fmt_num)
    };
    println!(
        "heights: min {} max {} mean {}",
        num("min"),
        num("max"),
        num("mean")
    );
    for (flag, path) in [("npy", &args.save_npy), ("png", &args.save_png)] {
        if let Some(path) = path {
            println!("saved {flag}: {}", path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
