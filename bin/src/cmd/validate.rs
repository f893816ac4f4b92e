//! `semvis validate`: the ground-truth study (`make validate`): synthetic specimens with a known
//! carbide content through analyze, the join and train, scored against the truth
//! ([`semvis::validation`]).

use anyhow::{Context, Result};
use semvis::models::eval::{train, Cv};
use semvis::models::hybrid::{Combination, Settings};
use semvis::models::Dataset;
use semvis::stats::Table;
use semvis::validation::{run_study, Fitted, StudySpec, HYBRID_STACKED};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Working folder: micrographs/ (with truth.csv and process.csv), analysis/, joined.csv.
    #[arg(long, default_value = "target/validation")]
    pub out: PathBuf,
    /// Write the results as Markdown here, with the figures beside it (e.g. docs/validation.md).
    #[arg(long, value_name = "FILE")]
    pub doc: Option<PathBuf>,
    /// Synthetic specimens.
    #[arg(long, default_value_t = StudySpec::default().specimens)]
    pub specimens: usize,
    /// Micrographs (fields) per specimen.
    #[arg(long, default_value_t = StudySpec::default().fields)]
    pub fields: usize,
    /// Columns of each micrograph, pixels.
    #[arg(long, default_value_t = StudySpec::default().cols, value_name = "PX")]
    pub cols: usize,
    /// Rows of each micrograph, pixels.
    #[arg(long, default_value_t = StudySpec::default().rows, value_name = "PX")]
    pub rows: usize,
    /// Seed of the specimens and images.
    #[arg(long, default_value_t = StudySpec::default().seed)]
    pub seed: u64,
    /// Also the carbide artefact study on the micrographs in this folder (written by `semvis synth
    /// DIR --artefact-set`): plain Otsu and the carbide preset against the truth.
    #[arg(long, value_name = "DIR")]
    pub artefacts: Option<PathBuf>,
    /// The peer pipelines' results on the artefact set (`benches/peers/carbide.py --out FILE`),
    /// as further columns.
    #[arg(long, value_name = "FILE.json", requires = "artefacts")]
    pub artefact_peers: Option<PathBuf>,
    /// Seed of the models.
    #[arg(long, default_value_t = StudySpec::default().model_seed)]
    pub model_seed: u64,
}

pub fn run(args: Args) -> Result<ExitCode> {
    anyhow::ensure!(
        args.specimens >= 14 && args.fields >= 1,
        "--specimens {} --fields {}: the study needs at least 14 specimens (the stacked hybrid \
         fits MR on two thirds of the 13 rows a leave-one-out fold keeps, with 6 features) and 1 \
         field each",
        args.specimens,
        args.fields
    );
    let spec = StudySpec {
        specimens: args.specimens,
        fields: args.fields,
        cols: args.cols,
        rows: args.rows,
        seed: args.seed,
        model_seed: args.model_seed,
        ..StudySpec::default()
    };
    let figures = args.doc.as_ref().map(|d| {
        d.parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map_or_else(|| PathBuf::from("."), PathBuf::from)
    });
    if let Some(dir) = &figures {
        std::fs::create_dir_all(dir).with_context(|| dir.display().to_string())?;
    }
    let result = run_study(&spec, &args.out, figures.as_deref(), &loo)?;
    eprintln!(
        "semvis validate: {} images of {} specimens; area fraction: largest error {:.3} points; \
         E562 95 % CI holds the truth for {:.1} % of specimens; stacked hybrid LOO precision {:.2} % \
         (x1..x5), {:.2} % (x1..x5 + area fraction)",
        result.fields.len(),
        result.specimens.len(),
        result.max_area_error_pp(),
        100.0 * result.e562_coverage(),
        result.article_features.precision_of(HYBRID_STACKED),
        result.with_area_fraction.precision_of(HYBRID_STACKED),
    );
    if let Some(doc) = &args.doc {
        let command = format!(
            "semvis validate --out {} --doc {}{}",
            args.out.display(),
            doc.display(),
            if spec == StudySpec::default() {
                String::new()
            } else {
                format!(
                    " --specimens {} --fields {} --cols {} --rows {} --seed {} --model-seed {}",
                    spec.specimens, spec.fields, spec.cols, spec.rows, spec.seed, spec.model_seed
                )
            }
        );
        let mut md = result.markdown(&command);
        if let Some(dir) = &args.artefacts {
            let peers = match &args.artefact_peers {
                Some(f) => {
                    let text = std::fs::read(f).with_context(|| f.display().to_string())?;
                    serde_json::from_slice(&text).with_context(|| f.display().to_string())?
                }
                None => semvis::artefacts::PeerResults::default(),
            };
            let rows =
                semvis::artefacts::run_artefact_study(dir, &peers).map_err(anyhow::Error::msg)?;
            let mut command = format!(
                "semvis synth {0} --artefact-set && semvis validate --artefacts {0}",
                dir.display()
            );
            if let Some(f) = &args.artefact_peers {
                command = format!(
                    "semvis synth {0} --artefact-set && python benches/peers/carbide.py {0} --out \
                     {1} && semvis validate --artefacts {0} --artefact-peers {1}",
                    dir.display(),
                    f.display()
                );
            }
            md.push_str(&semvis::artefacts::artefact_markdown(&rows, &command));
        }
        semvis::output::write_atomic(doc, md.as_bytes())
            .with_context(|| doc.display().to_string())?;
        eprintln!("semvis validate: {}", doc.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// The study's trainer ([`semvis::validation::Trainer`]): `semvis train --cv loo --combination
/// COMBINATION --seed SEED` on the joined table.
fn loo(
    table: &Table,
    features: &[String],
    target: &str,
    seed: u64,
    combination: &str,
) -> Result<Fitted, String> {
    let data = Dataset::from_table(table, features, target).map_err(|e| e.to_string())?;
    let settings = Settings {
        combination: combination.parse::<Combination>()?,
        ..Settings::with_seed(seed)
    };
    let t = train(&data, &settings, Cv::Loo, 0.1).map_err(|e| e.to_string())?;
    Ok(Fitted {
        measured: t.measured,
        in_sample: t.in_sample,
        cross_validated: t.cross_validated,
    })
}
