//! `semvis surface`: the ISO 25178-2 texture parameters and the PSD of a height field (see
//! `semvis::fractal::texture`).

use anyhow::{Context, Result};
use semvis::fractal::texture::{surface_texture, Levelling, SurfaceTexture};
use semvis::image::read_height_field;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
#[command(after_help = "\
Heights are the field's values (grey levels of a micrograph); lateral lengths are in µm when the
pixel size is known (metadata or --pixel-size), else in pixels. Sa, Sq, Ssk, Sku, Sp, Sv (a
positive depth), Sz; Sdq (forward differences), Sdr (percent, ISO 25178-2:2021 D.15); Sal and Str
(autocorrelation threshold 0.2), Std (degrees: the peak of the angular amplitude spectrum, the
dominant wave vector counter-clockwise from x; the lay runs perpendicular to it).
The radial PSD's slope over the band from four rings to half the Nyquist frequency gives H =
-(slope + 2) / 2.")]
pub struct Args {
    /// Micrograph (TIFF, PNG, JPEG, BMP), a 2D NumPy .npy array, or a .gsf / .sdf height field.
    pub image: PathBuf,
    /// Form removal: none (heights from their mean), plane, or poly:K (degree K, up to 6).
    #[arg(long, default_value = "plane", value_name = "FORM")]
    pub level: Levelling,
    #[command(flatten)]
    pub read: super::ReadArgs,
    /// Write the radial PSD as CSV (frequency, PSD, samples per ring).
    #[arg(long, value_name = "FILE.csv")]
    pub psd: Option<PathBuf>,
    /// Draw the radial PSD on log-log axes with its fitted slope (PNG).
    #[arg(long, value_name = "FILE.png")]
    pub figure: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let name = args.image.display().to_string();
    let field = read_height_field(&args.image, &args.read.options())?;
    for w in &field.warnings {
        eprintln!("semvis: warning: {name}: {w}");
    }
    let t = surface_texture(&field.heights, field.pixel_size_m, args.level)
        .with_context(|| name.clone())?;
    if let Some(out) = &args.psd {
        semvis::output::write_atomic(out, t.radial_psd.csv(&t.lateral_unit).as_bytes())
            .with_context(|| format!("{}: cannot write", out.display()))?;
    }
    if let Some(out) = &args.figure {
        semvis::figures::psd_loglog(
            &t.radial_psd,
            (t.psd_band[0], t.psd_band[1]),
            None,
            &t.lateral_unit,
            out,
            &format!(
                "{} radial PSD ({} levelling)",
                file_name(&args.image),
                args.level
            ),
        )?;
    }
    if args.json {
        let mut v = serde_json::to_value(&t)?;
        let map = v.as_object_mut().expect("a struct is an object");
        map.insert("file".into(), name.clone().into());
        map.insert("width".into(), field.width().into());
        map.insert("height".into(), field.height().into());
        map.insert("pixel_size_m".into(), field.pixel_size_m.into());
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    print_text(&name, &t, (field.width(), field.height()));
    Ok(ExitCode::SUCCESS)
}

fn file_name(p: &std::path::Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

fn print_text(name: &str, t: &SurfaceTexture, (w, h): (usize, usize)) {
    let n = semvis::output::fmt_num;
    let unit = if t.lateral_unit == "um" { "µm" } else { "px" };
    let x = &t.texture;
    println!(
        "{name}: {w} x {h} pixels of {} {unit}, {} levelling",
        n(t.step),
        x.levelling
    );
    println!(
        "height    Sa {}  Sq {}  Ssk {}  Sku {}",
        n(x.sa),
        n(x.sq),
        n(x.ssk),
        n(x.sku)
    );
    println!(
        "          Sp {}  Sv {}  Sz {}   (height unit)",
        n(x.sp),
        n(x.sv),
        n(x.sz)
    );
    println!(
        "hybrid    Sdq {} (height/{unit})  Sdr {} %",
        n(x.sdq),
        n(x.sdr)
    );
    println!(
        "spatial   Sal {} {unit}  Str {}  Std {}°",
        n(x.sal),
        n(x.str),
        n(x.std)
    );
    match (t.psd_slope, t.psd_hurst) {
        (Some(s), Some(hurst)) => println!("PSD       slope {}  H {}", n(s), n(hurst)),
        _ => println!("PSD       too few rings for a slope"),
    }
}
