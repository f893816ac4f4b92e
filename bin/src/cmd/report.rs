//! `semvis report`: one self-contained HTML page of a batch (see `semvis::report`).

use anyhow::{bail, Context, Result};
use semvis::report::{write_report, PredictionTable, ReferenceValues, ReportOptions};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args)]
#[command(after_help = "\
Reads OUT (the folder `semvis analyze` wrote): every <name>.json, errors.csv, the figures. Writes
one HTML file with the CSS, the script and the thumbnails inline (the figures are linked beside it
in OUT); it opens offline. With --model and --specimens the specimens' predictions (as `semvis
predict --features OUT/features.csv` makes them) are shown too. --measured names the column of
--specimens holding each specimen's carbide content measured another way (or the truth of
synthetic micrographs), in percent: shown beside the batch's area fractions, and against the
predictions.")]
pub struct Args {
    /// The output folder of `semvis analyze`.
    #[arg(value_name = "OUT")]
    pub folder: PathBuf,
    /// The page to write (default OUT/report.html).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Models saved by `semvis train`: predict the specimens of --specimens from OUT's features.
    #[arg(long, value_name = "DIR", requires = "specimens")]
    pub model: Option<PathBuf>,
    /// The specimen table for --model (as `semvis predict --csv`).
    #[arg(long, value_name = "CSV")]
    pub specimens: Option<PathBuf>,
    /// A predictions table written by `semvis predict`, instead of --model.
    #[arg(long, value_name = "CSV", conflicts_with = "model")]
    pub predictions: Option<PathBuf>,
    /// Column of --specimens holding reference carbide contents, % (beside the measurement and
    /// the predictions).
    #[arg(long, value_name = "COLUMN", requires = "specimens")]
    pub measured: Option<String>,
    /// Page title.
    #[arg(long)]
    pub title: Option<String>,
}

fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>)> {
    let mut r =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    let header: Vec<String> = r
        .headers()
        .with_context(|| format!("reading {}", path.display()))?
        .iter()
        .map(String::from)
        .collect();
    let mut rows = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let rec = rec.with_context(|| format!("{}, row {}", path.display(), i + 2))?;
        rows.push(rec.iter().map(String::from).collect());
    }
    Ok((header, rows))
}

/// Runs `semvis-models predict` (beside this executable) into a temporary table.
fn predict(
    model: &Path,
    specimens: &Path,
    features: &Path,
) -> Result<(Vec<String>, Vec<Vec<String>>)> {
    let me = std::env::current_exe().context("cannot locate the semvis executable")?;
    let models = me.with_file_name(format!("semvis-models{}", std::env::consts::EXE_SUFFIX));
    let tmp = tempfile_path();
    let out = std::process::Command::new(&models)
        .arg("predict")
        .arg("--model")
        .arg(model)
        .arg("--csv")
        .arg(specimens)
        .arg("--features")
        .arg(features)
        .arg("--out")
        .arg(&tmp)
        .output()
        .with_context(|| format!("cannot run {}", models.display()))?;
    let table = read_csv(&tmp);
    let _ = std::fs::remove_file(&tmp);
    if !out.status.success() {
        bail!(
            "semvis predict failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    table
}

/// The `column` of the specimen table `path`, per specimen; empty cells are left out, anything
/// else that is not a number is an error naming the row.
fn reference_values(path: &Path, column: &str) -> Result<ReferenceValues> {
    let (h, rows) = read_csv(path)?;
    let (Some(si), Some(mi)) = (
        h.iter().position(|c| c == "specimen"),
        h.iter().position(|c| c == column),
    ) else {
        bail!(
            "{}: needs the columns specimen and {column} for --measured",
            path.display()
        );
    };
    let mut values = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        let cell = row.get(mi).map(|c| c.trim()).unwrap_or_default();
        if cell.is_empty() {
            continue;
        }
        match cell.parse::<f64>() {
            Ok(v) if v.is_finite() => values.push((row[si].clone(), v)),
            _ => bail!(
                "{}, row {}: {column} is {cell:?}, not a number",
                path.display(),
                i + 2
            ),
        }
    }
    Ok(ReferenceValues {
        column: column.to_string(),
        values,
    })
}

fn tempfile_path() -> PathBuf {
    std::env::temp_dir().join(format!(
        "semvis-report-predictions-{}.csv",
        std::process::id()
    ))
}

pub fn run(args: Args) -> Result<ExitCode> {
    let page = args
        .out
        .clone()
        .unwrap_or_else(|| args.folder.join("report.html"));
    let table = match (&args.model, &args.specimens, &args.predictions) {
        (Some(m), Some(s), _) => Some(predict(m, s, &args.folder.join("features.csv"))?),
        (None, _, Some(p)) => Some(read_csv(p)?),
        _ => None,
    };
    let predictions = table.map(|(header, rows)| PredictionTable { header, rows });
    let reference = match (&args.measured, &args.specimens) {
        (Some(column), Some(spec)) => Some(reference_values(spec, column)?),
        _ => None,
    };
    let opts = ReportOptions {
        title: args.title.clone(),
        predictions,
        reference,
    };
    let s = write_report(&args.folder, &page, &opts)?;
    eprintln!(
        "semvis report: {} images, {} failed, {} skipped; {} ({:.0} kB)",
        s.images,
        s.failed,
        s.skipped,
        s.path.display(),
        s.bytes as f64 / 1024.0
    );
    println!("{}", s.path.display());
    Ok(ExitCode::SUCCESS)
}
