//! `semvis predict`: carbide content of new specimens from models saved by `semvis train`.

use anyhow::{Context, Result};
use semvis::models::eval::{RowPrediction, Trained};
use semvis::stats::Protocol;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
#[command(after_help = "\
Output columns: specimen (when the table has one), prediction (the hybrid), lower and upper (its
90 % CV+ interval), mr, nn, gp; then in_domain, leverage and outside. A row is in the model's
domain when every feature lies inside its training range and the row's leverage against the
training features is at most 3p/n (p = features + 1, n = training rows); `outside` names what is
not, with the value and the range, so an extrapolation is never silent.

Exit status: 0 predictions written, 2 with --strict-domain when some rows were outside the domain
(the others are written), 1 on errors.")]
pub struct Args {
    /// Directory written by `semvis train --out` (or its model.json).
    #[arg(long)]
    pub model: PathBuf,
    /// CSV with the feature columns the models were trained on (extra columns are ignored).
    #[arg(long)]
    pub csv: PathBuf,
    #[command(flatten)]
    pub table_format: super::TableFormat,
    /// Write the predictions CSV here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// features.csv of `semvis analyze`: sets x3_complexity_2d (= d2_box), x4_complexity_3d (= d3)
    /// and x5_density_3d_vn (= density) of each --csv specimen to the mean over its images. An
    /// image belongs to a specimen by its `specimen` cell if the file has that column, else by its
    /// file name up to the first `_`, `-`, `.` or space (S1_01.tif -> S1). Unmatched specimens
    /// (left out) and images are listed on stderr.
    #[arg(long, value_name = "FILE")]
    pub features: Option<PathBuf>,
    /// Rows outside the model's domain are errors: listed on stderr, left out of the output, exit 2.
    #[arg(long)]
    pub strict_domain: bool,
    /// Use --features made by another measurement protocol than the model's training features
    /// (their numbers are on another scale, so the predictions are not meaningful).
    #[arg(long)]
    pub allow_protocol_mismatch: bool,
}

/// Refuses image features measured by another protocol than the model's training features.
fn check_protocol(trained: &Trained, features: &std::path::Path, allow: bool) -> Result<()> {
    let sidecar = Protocol::of_table(features)?;
    let theirs = sidecar.as_ref().map(|p| p.protocol.clone());
    let Some(ours) = &trained.protocol else {
        eprintln!(
            "semvis predict: warning: the model does not record the protocol of its training \
             features, so {} (protocol {}) cannot be checked against it",
            features.display(),
            theirs.as_deref().unwrap_or("unknown")
        );
        return Ok(());
    };
    if theirs.as_deref() == Some(ours.as_str()) {
        return Ok(());
    }
    // Another phase recipe changes only the phase's columns: a model that uses none of them
    // applies when the rest was measured by its protocol.
    const PHASE_COLUMNS: [&str; 5] = [
        "area_fraction",
        "point_fraction",
        "particle_count",
        "particles_per_um2",
        "mean_particle_area_um2",
    ];
    let image = sidecar.as_ref().and_then(|p| p.image_protocol.as_deref());
    if image == Some(ours.as_str())
        && !trained
            .features
            .iter()
            .any(|f| PHASE_COLUMNS.contains(&f.as_str()))
    {
        return Ok(());
    }
    let what = format!(
        "{} was made by protocol {}, the model's training features by protocol {ours}",
        features.display(),
        theirs.as_deref().unwrap_or("unknown (no protocol sidecar)")
    );
    if allow {
        eprintln!("semvis predict: warning: {what}; going on (--allow-protocol-mismatch)");
        Ok(())
    } else {
        anyhow::bail!(
            "{what}: the features are not on the scale the model learnt (analyze with \
             --preset {ours}, or pass --allow-protocol-mismatch)"
        )
    }
}

pub fn run(args: Args) -> Result<ExitCode> {
    let trained = Trained::load(&args.model)?;
    let mut table = super::read_table(&args.csv, &args.table_format)?;
    if let Some(f) = &args.features {
        check_protocol(&trained, f, args.allow_protocol_mismatch)?;
        let features = super::read_table(f, &args.table_format)?;
        let map = semvis::pipeline::join_map_for(&features);
        let joined = semvis::pipeline::join_features(&table, &features, "specimen", &map)?;
        super::note_unmatched("predict", &joined, f, &args.csv);
        table = joined.table;
    }
    let predictions = trained.predict_table(&table)?;
    let with_specimen = predictions.iter().any(|p| p.specimen.is_some());
    let name = |i: usize, p: &RowPrediction| {
        p.specimen
            .clone()
            .unwrap_or_else(|| format!("row {}", i + 1))
    };
    let outside: Vec<String> = predictions
        .iter()
        .enumerate()
        .filter(|(_, p)| !p.domain.in_domain)
        .map(|(i, p)| format!("{}: {}", name(i, p), p.domain.describe()))
        .collect();
    if !outside.is_empty() {
        eprintln!(
            "semvis predict: warning: {} of {} rows lie outside the training domain of {}{}:",
            outside.len(),
            predictions.len(),
            args.model.display(),
            if args.strict_domain {
                " and are left out (--strict-domain)"
            } else {
                "; their predictions extrapolate"
            }
        );
        for o in &outside {
            eprintln!("  {o}");
        }
    }
    let kept: Vec<&RowPrediction> = predictions
        .iter()
        .filter(|p| !args.strict_domain || p.domain.in_domain)
        .collect();
    let csv = semvis::pipeline::predictions_csv(&kept, with_specimen);
    match &args.out {
        Some(path) => semvis::output::write_atomic(path, &csv)
            .with_context(|| format!("{}: cannot write predictions", path.display()))?,
        None => std::io::Write::write_all(&mut std::io::stdout(), &csv)?,
    }
    Ok(if args.strict_domain && !outside.is_empty() {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}
