//! `semvis phase`: area fraction (ASTM E1245), systematic point count (ASTM E562) and particle
//! statistics of a phase of a micrograph (see `semvis::measures::phase`).

use anyhow::{Context, Result};
use semvis::image::read_height_field;
use semvis::measures::phase::{
    phase_analysis, phase_analysis_with_particles, Background, Denoise, MinArea, PhaseOptions,
    PhaseThreshold, Preprocess, Split,
};
use semvis::pipeline::{particle_rows, particles_csv, AnalyzeOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
#[command(after_help = "\
The phase is the bright class (dark with --invert) of the threshold; its area fraction equals its
volume fraction. Particles are 8-connected; those touching the border are counted but left out of
the size statistics. Lengths are in µm when the pixel size is known, else in pixels.")]
pub struct Args {
    /// Micrograph (TIFF, PNG, JPEG, BMP) or a 2D NumPy .npy array.
    pub image: PathBuf,
    /// otsu, multi-otsu:K (K classes, 2-5; the phase is the brightest) or a grey level.
    #[arg(long, default_value_t = PhaseThreshold::Otsu, value_name = "T")]
    pub threshold: PhaseThreshold,
    /// The phase is the darkest class.
    #[arg(long)]
    pub invert: bool,
    /// E562 point grid, RxC (default: as E562 suggests for the measured fraction).
    #[arg(long, value_name = "RxC", value_parser = parse_grid)]
    pub grid: Option<(usize, usize)>,
    #[command(flatten)]
    pub read: super::ReadArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Start from a named recipe: default (no filters) or carbide (--background poly:2 --denoise
    /// gaussian:auto --fill-holes --min-area 3 --split watershed, as `analyze --preset carbide`);
    /// filter flags typed
    /// on the command line beat it.
    #[arg(long, default_value = "default", value_name = "NAME", value_parser = clap::builder::PossibleValuesParser::new(["default", "carbide"]))]
    pub preset: String,
    /// Flat-field correction before the threshold: none; poly:K (a polynomial of degree K, 1-4,
    /// fitted to the matrix pixels and subtracted; does not cap particle size); rolling-ball:R
    /// (ImageJ's sliding paraboloid of radius R) or tophat:R (the white top-hat by a flat octagon
    /// of radius R; particles wider than it lose their interior), R in pixels, in µm (2um) or
    /// auto (twice the largest inscribed radius of a first pass, plus one).
    #[arg(long, default_value_t = Background::None, value_name = "SPEC")]
    pub background: Background,
    /// Denoising before the threshold: none, gaussian:SIGMA or median:R (pixels), or
    /// gaussian:auto (the least of 0.5, 0.7, 1, 1.4, 2, 2.8, 4 px after which the measurement is
    /// not fragile).
    #[arg(long, default_value_t = Denoise::None, value_name = "SPEC")]
    pub denoise: Denoise,
    /// Fill holes in the particles (background the border cannot reach).
    #[arg(long)]
    pub fill_holes: bool,
    /// Remove particles smaller than this, pixels (3) or square micrometres (0.05um2; needs the
    /// pixel size).
    #[arg(long, default_value_t = MinArea::Px(0), value_name = "AREA")]
    pub min_area: MinArea,
    /// Separate touching particles: none, or watershed (distance transform, h-maxima markers of
    /// 0.5 px, marker-controlled watershed, a one-pixel cut; the area fraction is measured before
    /// the cut).
    #[arg(long, default_value_t = Split::None, value_name = "SPEC")]
    pub split: Split,
    /// Write the micrograph with the counted particles' outlines (red; blue where they touch the
    /// border), the threshold and area fraction in the title, to this PNG.
    #[arg(long, value_name = "FILE.png")]
    pub overlay: Option<PathBuf>,
    /// Write one row per particle (centroid, area, equivalent diameter, Feret max and min,
    /// aspect ratio, perimeter, circularity, touching border; µm columns when calibrated) to this
    /// CSV.
    #[arg(long, value_name = "FILE.csv")]
    pub particles: Option<PathBuf>,
}

fn parse_grid(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("{s:?}: expected RxC with R, C >= 1, e.g. 10x10");
    let (r, c) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    match (r.trim().parse::<usize>(), c.trim().parse::<usize>()) {
        (Ok(r), Ok(c)) if r > 0 && c > 0 => Ok((r, c)),
        _ => Err(bad()),
    }
}

/// The filters: the preset's, with each filter flag typed on the command line in its place, by
/// the library's one precedence rule ([`AnalyzeOptions::layered`]).
fn preprocess(args: &Args, matches: &clap::ArgMatches) -> Result<Preprocess> {
    use serde_json::json;
    let values = [
        ("background", json!(args.background.to_string())),
        ("denoise", json!(args.denoise.to_string())),
        ("fill_holes", json!(args.fill_holes)),
        ("min_area", semvis::pipeline::min_area_value(&args.min_area)),
        ("split", json!(args.split.to_string())),
    ];
    let typed: serde_json::Map<String, serde_json::Value> = values
        .into_iter()
        .filter(|(id, _)| matches.value_source(id) == Some(clap::parser::ValueSource::CommandLine))
        .map(|(id, v)| (id.to_string(), v))
        .collect();
    Ok(AnalyzeOptions::layered(&args.preset, &typed)?.preprocess())
}

pub fn run(args: Args, matches: &clap::ArgMatches) -> Result<ExitCode> {
    let field = read_height_field(&args.image, &args.read.options())?;
    let name = args.image.display().to_string();
    for w in &field.warnings {
        eprintln!("semvis: warning: {name}: {w}");
    }
    let options = PhaseOptions {
        threshold: args.threshold,
        invert: args.invert,
        grid: args.grid,
        preprocess: preprocess(&args, matches)?,
    };
    let table_wanted = args.overlay.is_some() || args.particles.is_some();
    let (r, table) = if table_wanted {
        let (r, t) = phase_analysis_with_particles(&field.heights, field.pixel_size_m, &options)
            .with_context(|| name.clone())?;
        (r, Some(t))
    } else {
        let r = phase_analysis(&field.heights, field.pixel_size_m, &options)
            .with_context(|| name.clone())?;
        (r, None)
    };
    if let Some(table) = table {
        if let Some(path) = &args.overlay {
            let file = args
                .image
                .file_name()
                .map_or(name.clone(), |f| f.to_string_lossy().into_owned());
            let title = semvis::figures::phase_overlay_title(&file, &r);
            semvis::figures::phase_overlay(
                &field.heights,
                &table,
                field.pixel_size_m,
                path,
                &title,
            )?;
        }
        if let Some(path) = &args.particles {
            let rows = particle_rows(&name, field.pixel_size_m, &table.particles);
            semvis::output::write_atomic(path, &particles_csv(&rows))
                .with_context(|| format!("writing {}", path.display()))?;
        }
    }
    for w in &r.warnings {
        eprintln!("semvis: warning: {name}: {w}");
    }
    if args.json {
        let mut v = serde_json::to_value(&r)?;
        v["file"] = serde_json::json!(name);
        v["width"] = serde_json::json!(field.width());
        v["height"] = serde_json::json!(field.height());
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    let unit = if r.pixel_size_m.is_some() {
        "µm"
    } else {
        "px"
    };
    let opt = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.4}"));
    println!(
        "{name}: {} x {} pixels, threshold {} ({}), phase = {} class",
        field.width(),
        field.height(),
        r.thresholds
            .iter()
            .map(|&t| semvis::output::fmt_num(t))
            .collect::<Vec<_>>()
            .join(", "),
        args.threshold,
        if r.invert { "darkest" } else { "brightest" }
    );
    println!("area fraction A_A      {:.4}", r.area_fraction);
    println!(
        "point fraction P_P     {:.4}  ({} of {}x{} grid points)",
        r.point_fraction, r.points_in_phase, r.grid[0], r.grid[1]
    );
    let p = &r.particles;
    println!(
        "particles              {} ({} touching the border), {} per µm^2",
        p.count,
        p.touching_border,
        opt(p.per_um2)
    );
    println!(
        "area (interior), px    mean {}, median {}",
        opt(p.mean_area_px),
        opt(p.median_area_px)
    );
    if let Some([a, b, c]) = p.equivalent_diameter_p10_p50_p90 {
        println!("equivalent diameter    p10 {a:.4}, p50 {b:.4}, p90 {c:.4} {unit}");
    }
    println!(
        "nearest neighbour      {} {unit}; mean free path {} {unit}",
        opt(p.nearest_neighbour_mean),
        opt(p.mean_free_path)
    );
    Ok(ExitCode::SUCCESS)
}
