//! The ground-truth study behind `make validate` (`semvis validate`): synthetic specimens whose
//! carbide content is known, taken through the user's path (micrographs -> [`analyze_batch`] ->
//! [`join_features`] -> [`semvis_models::eval::train`], the functions behind `semvis analyze` and
//! `semvis train`), and scored against the truth.
//!
//! # The specimens
//! Specimen `k` (of [`StudySpec::specimens`]) gets process-like covariates on the article's grid,
//! a laser-hardening temperature `x1` of 1000-1400 °C and a speed `x2` of 2-5 mm/s (every pair in
//! turn), and a true carbide content (volume = area fraction, stereology) that falls with the
//! temperature (carbides dissolve) and rises with the speed (less time at temperature):
//! `f = 22.5 - 0.06 (x1 - 1200) + 3.5 (x2 - 3.5) + e` percent, `e ~ N(0, 3^2)`, clamped to
//! [5, 40]. Its particles coarsen with the temperature (median diameter `7 + 4 (x1 - 1000) / 400`
//! pixels). Each of its [`StudySpec::fields`] micrographs ([`crate::image::carbides`]) is a field
//! of that specimen: its own exact area fraction `f exp(0.05 z)`, `z ~ N(0, 1)` (field-to-field
//! scatter), its own seed, 8 and 16 bits in turn, an FEI databar and metadata.
//!
//! # What is scored
//! - every image's measured area fraction (E1245, Otsu) against its exact fraction;
//! - per specimen, whether the E562 95 % interval of its fields' point counts holds `f`;
//! - leave-one-out precision (the article's, `100 (1 - mean |m - p| / m)`) against `f` of MR, NN,
//!   GP and the hybrid trained (a) on the article's x1..x5 (x3..x5 measured from the images by
//!   the article preset), (b) on those plus the measured area fraction.

use crate::pipeline::{
    analyze_batch, join_features, specimen_phase_summaries, AnalyzeOptions, BatchOptions,
};
use semvis_image::carbides::CarbideSpec;
use semvis_image::micrograph::BitDepth;
use semvis_models::eval::MODEL_NAMES;
use semvis_stats::Table;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The study's size and seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct StudySpec {
    /// Specimens (40 in `make validate`).
    pub specimens: usize,
    /// Micrographs (fields) per specimen.
    pub fields: usize,
    /// Columns of each micrograph's scanned area, pixels.
    pub cols: usize,
    /// Rows, pixels.
    pub rows: usize,
    /// Pixel size, metres.
    pub pixel_size_m: f64,
    /// Seed of the covariates, the truths and the images.
    pub seed: u64,
    /// Seed of the models (network weights, GP).
    pub model_seed: u64,
}

impl Default for StudySpec {
    fn default() -> Self {
        StudySpec {
            specimens: 40,
            fields: 3,
            cols: 384,
            rows: 288,
            pixel_size_m: 20e-9,
            seed: 1,
            model_seed: 0,
        }
    }
}

/// One synthetic specimen.
#[derive(Debug, Clone, PartialEq)]
pub struct Specimen {
    /// Name, `V01`, `V02`, ... (the file-name prefix of its micrographs).
    pub name: String,
    /// x1, laser-hardening temperature, °C.
    pub temperature_c: f64,
    /// x2, speed, mm/s.
    pub speed_mm_s: f64,
    /// True carbide content, percent (area = volume fraction).
    pub carbide_pct: f64,
}

/// One micrograph of the study and its truth.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// File name (in the micrographs folder).
    pub file: String,
    /// Its specimen.
    pub specimen: String,
    /// Exact carbide area fraction of the scanned area (0..1).
    pub area_fraction: f64,
    /// Particles placed.
    pub particles: usize,
}

/// The specimens of a study (deterministic for `spec.seed`).
pub fn study_specimens(spec: &StudySpec) -> Vec<Specimen> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(spec.seed);
    let noise = Normal::new(0.0, 3.0).expect("sd > 0");
    let temperatures = [1000.0, 1100.0, 1200.0, 1300.0, 1400.0];
    let speeds = [2.0, 3.0, 4.0, 5.0];
    (0..spec.specimens)
        .map(|k| {
            let t = temperatures[k % temperatures.len()];
            let v = speeds[(k / temperatures.len()) % speeds.len()];
            let f = 22.5 - 0.06 * (t - 1200.0) + 3.5 * (v - 3.5) + noise.sample(&mut rng);
            Specimen {
                name: format!("V{:02}", k + 1),
                temperature_c: t,
                speed_mm_s: v,
                carbide_pct: f.clamp(5.0, 40.0),
            }
        })
        .collect()
}

/// Why a study stopped.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A micrograph could not be made or written.
    #[error(transparent)]
    Image(#[from] semvis_image::ImageError),
    /// The batch could not run.
    #[error(transparent)]
    Batch(#[from] crate::pipeline::BatchError),
    /// A table could not be read or joined.
    #[error(transparent)]
    Table(#[from] semvis_stats::table::TableError),
    /// The join failed.
    #[error(transparent)]
    Join(#[from] crate::pipeline::JoinError),
    /// A figure failed.
    #[error(transparent)]
    Figure(#[from] crate::figures::FigureError),
    /// Something else, in words (a missing image, an unwritable file).
    #[error("{0}")]
    Other(String),
}

/// Writes the study's micrographs into `dir` (`V01_a.tif`, ...) with `truth.csv` (per image:
/// `file,specimen,area_fraction,particles`) and `process.csv` (per specimen: `specimen,
/// x1_temperature_c, x2_speed_mm_s, true_carbide_pct`); returns the specimens and fields.
pub fn write_study(
    dir: &Path,
    spec: &StudySpec,
) -> Result<(Vec<Specimen>, Vec<Field>), StudyError> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use rayon::prelude::*;
    let specimens = study_specimens(spec);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(spec.seed ^ 0xf1e1d);
    let unit = Normal::new(0.0, 1.0).expect("unit normal");
    let mut jobs = Vec::new();
    for (k, s) in specimens.iter().enumerate() {
        for j in 0..spec.fields {
            let fraction = (s.carbide_pct / 100.0
                * (0.05 * Distribution::<f64>::sample(&unit, &mut rng)).exp())
            .clamp(0.01, 0.6);
            let letter = (b'a' + (j % 26) as u8) as char;
            let carbides = CarbideSpec {
                rows: spec.rows,
                cols: spec.cols,
                fraction,
                median_diameter_px: 7.0 + 4.0 * (s.temperature_c - 1000.0) / 400.0,
                seed: spec
                    .seed
                    .wrapping_mul(1000)
                    .wrapping_add((k * 31 + j) as u64),
                ..CarbideSpec::default()
            };
            let bits = if j % 2 == 0 {
                BitDepth::Eight
            } else {
                BitDepth::Sixteen
            };
            jobs.push((
                format!("{}_{letter}", s.name),
                s.name.clone(),
                carbides,
                bits,
            ));
        }
    }
    let fields: Vec<Field> = jobs
        .par_iter()
        .map(|(stem, specimen, carbides, bits)| {
            let [_, truth_csv] = crate::pipeline::write_carbide_micrograph(
                dir,
                stem,
                carbides,
                *bits,
                Some(spec.pixel_size_m),
                semvis_image::micrograph::DatabarStyle::FeiBand,
            )?;
            // The per-image truth lives in the study's truth.csv; one file of them is enough.
            let _ = std::fs::remove_file(&truth_csv);
            let (_, truth) = semvis_image::carbides::carbide_mask(carbides)?;
            Ok(Field {
                file: format!("{stem}.tif"),
                specimen: specimen.clone(),
                area_fraction: truth.area_fraction,
                particles: truth.particles,
            })
        })
        .collect::<Result<_, StudyError>>()?;
    let mut truth = String::from("file,specimen,area_fraction,particles\n");
    for f in &fields {
        let _ = writeln!(
            truth,
            "{},{},{},{}",
            f.file, f.specimen, f.area_fraction, f.particles
        );
    }
    write(&dir.join("truth.csv"), truth.as_bytes())?;
    write(&dir.join("process.csv"), process_csv(&specimens).as_bytes())?;
    Ok((specimens, fields))
}

fn process_csv(specimens: &[Specimen]) -> String {
    let mut s = String::from("specimen,x1_temperature_c,x2_speed_mm_s,true_carbide_pct\n");
    for p in specimens {
        let _ = writeln!(
            s,
            "{},{},{},{}",
            p.name, p.temperature_c, p.speed_mm_s, p.carbide_pct
        );
    }
    s
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), StudyError> {
    crate::output::write_atomic(path, bytes)
        .map_err(|e| StudyError::Other(format!("{}: {e}", path.display())))
}

/// The scores of one feature set's models.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelScores {
    /// The feature columns.
    pub features: Vec<String>,
    /// `(model, leave-one-out precision %, in-sample precision %, LOO RMSE in points)` for MR,
    /// NN, GP, the hybrid and the mean baseline.
    pub models: Vec<(String, f64, f64, f64)>,
    /// Leave-one-out predictions of the hybrid, percent, per specimen.
    pub hybrid_loo: Vec<f64>,
}

/// What the study found.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyResult {
    /// The study's definition.
    pub spec: StudySpec,
    /// Its specimens.
    pub specimens: Vec<Specimen>,
    /// Every field with its measured area fraction (0..1).
    pub fields: Vec<(Field, f64)>,
    /// Per specimen: E562 mean point fraction, half-width of its 95 % interval, and whether the
    /// interval holds the truth.
    pub e562: Vec<(String, f64, f64, bool)>,
    /// (a) the article's features x1..x5.
    pub article_features: ModelScores,
    /// (b) x1..x5 and the measured area fraction.
    pub with_area_fraction: ModelScores,
    /// Images that failed in the analysis (file, message).
    pub failures: Vec<(String, String)>,
}

/// The article's features and (b)'s extra column.
pub const ARTICLE_FEATURES: [&str; 5] = [
    "x1_temperature_c",
    "x2_speed_mm_s",
    "x3_complexity_2d",
    "x4_complexity_3d",
    "x5_density_3d_vn",
];

/// What the study needs of a training: predictions per model, in [`MODEL_NAMES`] order.
#[derive(Debug, Clone, PartialEq)]
pub struct Fitted {
    /// The training targets, in row order.
    pub measured: Vec<f64>,
    /// In-sample predictions per model.
    pub in_sample: Vec<Vec<f64>>,
    /// Leave-one-out predictions per model.
    pub cross_validated: Vec<Vec<f64>>,
}

/// How the study trains: `(table, feature columns, target column, seed, combination)` -> the
/// leave-one-out training of every model, the hybrid combined as `combination` says (`stacked`
/// or `auto`; `semvis validate` passes `semvis train --cv loo --combination C`). A parameter,
/// not a call, so that this crate's code, which every executable links, never references the
/// models' libtorch code: only the executable that trains (`semvis-models`) does.
pub type Trainer<'a> = &'a dyn Fn(&Table, &[String], &str, u64, &str) -> Result<Fitted, String>;

/// Runs the whole study in `out` (`micrographs/`, `analysis/`, `joined.csv`) and returns its
/// scores; figures are written to `figures` (a folder) when given; `train` as [`Trainer`] says.
pub fn run_study(
    spec: &StudySpec,
    out: &Path,
    figures: Option<&Path>,
    train: Trainer,
) -> Result<StudyResult, StudyError> {
    let images = out.join("micrographs");
    let analysis = out.join("analysis");
    let (specimens, fields) = write_study(&images, spec)?;
    let options = AnalyzeOptions {
        seed: spec.seed,
        ..AnalyzeOptions::article()
    };
    // Always measured anew: a batch reuses results of the same parameters and input, and a study
    // rerun after a change of semvis (same version number) must not report the old code's numbers.
    let batch = BatchOptions {
        force: true,
        ..BatchOptions::default()
    };
    analyze_batch(
        std::slice::from_ref(&images),
        &analysis,
        &options,
        &batch,
        &|_| {},
    )?;
    let features = Table::read(analysis.join("features.csv"))?;
    let errors = Table::read(analysis.join("errors.csv"))?;
    let failures: Vec<(String, String)> = errors
        .rows
        .iter()
        .filter(|r| r[1] != "skipped")
        .map(|r| (r[0].clone(), r[2].clone()))
        .collect();
    let files = features.text_column("file")?;
    let measured = features.numeric_column("area_fraction")?;
    let points = features.numeric_column("point_fraction")?;
    let by_file: std::collections::HashMap<&str, f64> = files
        .iter()
        .copied()
        .zip(measured.iter().copied())
        .collect();
    let measured_fields: Vec<(Field, f64)> = fields
        .iter()
        .filter_map(|f| by_file.get(f.file.as_str()).map(|m| (f.clone(), *m)))
        .collect();
    let triples: Vec<(String, f64, f64)> = files
        .iter()
        .zip(measured.iter().zip(&points))
        .map(|(f, (a, p))| (f.to_string(), *a, *p))
        .collect();
    let truth_of: std::collections::HashMap<&str, f64> = specimens
        .iter()
        .map(|s| (s.name.as_str(), s.carbide_pct / 100.0))
        .collect();
    let e562 = specimen_phase_summaries(&triples, &crate::pipeline::SpecimenOf::prefix())
        .into_iter()
        .filter_map(|s| {
            let truth = *truth_of.get(s.specimen.as_str())?;
            let p = &s.point_count;
            let ci = p.ci95.unwrap_or(0.0);
            Some((s.specimen, p.mean, ci, (p.mean - truth).abs() <= ci))
        })
        .collect();
    let process = Table::read(images.join("process.csv"))?;
    let map = [
        ("x3_complexity_2d", "d2_box"),
        ("x4_complexity_3d", "d3"),
        ("x5_density_3d_vn", "density"),
        ("area_fraction", "area_fraction"),
    ];
    let joined = join_features(&process, &features, "specimen", &map)?;
    let joined_path = out.join("joined.csv");
    write(&joined_path, &table_csv(&joined.table))?;
    let joined = Table::read(&joined_path)?;
    let score = |features: &[&str], figure: Option<PathBuf>, title: &str| {
        score_models(&joined, features, spec.model_seed, figure, title, train)
    };
    let article_features = score(
        &ARTICLE_FEATURES,
        figures.map(|d| d.join("validation_models_article_features.png")),
        "(a) x1..x5: true vs predicted carbide content, %",
    )?;
    let mut with = ARTICLE_FEATURES.to_vec();
    with.push("area_fraction");
    let with_area_fraction = score(
        &with,
        figures.map(|d| d.join("validation_models_area_fraction.png")),
        "(b) x1..x5 + area fraction: true vs predicted carbide content, %",
    )?;
    if let Some(dir) = figures {
        let truth: Vec<f64> = measured_fields
            .iter()
            .map(|(f, _)| 100.0 * f.area_fraction)
            .collect();
        let got: Vec<f64> = measured_fields.iter().map(|(_, m)| 100.0 * m).collect();
        crate::figures::measured_vs_predicted(
            &truth,
            &[("area fraction (E1245, Otsu)", &got)],
            &[&got],
            &dir.join("validation_area_fraction.png"),
            "Area fraction per image: exact (x) vs measured (y), %",
        )?;
    }
    Ok(StudyResult {
        spec: spec.clone(),
        specimens,
        fields: measured_fields,
        e562,
        article_features,
        with_area_fraction,
        failures,
    })
}

fn table_csv(t: &Table) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&t.headers).expect("in memory");
    for r in &t.rows {
        w.write_record(r).expect("in memory");
    }
    w.into_inner().expect("in memory")
}

fn score_models(
    joined: &Table,
    features: &[&str],
    seed: u64,
    figure: Option<PathBuf>,
    title: &str,
    train: Trainer,
) -> Result<ModelScores, StudyError> {
    let names: Vec<String> = features.iter().map(|s| s.to_string()).collect();
    // Stacked weights; the default equal-weight hybrid is the mean of the same bases' held-out
    // predictions (its weights need no fitting), so one training gives both.
    let trained =
        train(joined, &names, "true_carbide_pct", seed, "stacked").map_err(StudyError::Other)?;
    // `semvis train`'s default: equal or stacked weights chosen inside each outer fold.
    let auto =
        train(joined, &names, "true_carbide_pct", seed, "auto").map_err(StudyError::Other)?;
    let y = &trained.measured;
    let idx = |n: &str| MODEL_NAMES.iter().position(|m| *m == n).expect(n);
    let equal = |preds: &[Vec<f64>]| -> Vec<f64> {
        (0..y.len())
            .map(|i| {
                ["mr", "nn", "gp", "mean"]
                    .iter()
                    .map(|n| preds[idx(n)][i])
                    .sum::<f64>()
                    / 4.0
            })
            .collect()
    };
    let (equal_cv, equal_in) = (equal(&trained.cross_validated), equal(&trained.in_sample));
    let precision = |p: &[f64]| {
        semvis_stats::precision::article_precision(y, p)
            .map_err(|e| StudyError::Other(e.to_string()))
    };
    let rmse = |p: &[f64]| {
        (y.iter().zip(p).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / y.len() as f64).sqrt()
    };
    let mut models = Vec::new();
    for name in MODEL_NAMES {
        let m = idx(name);
        let (cv, ins) = (&trained.cross_validated[m], &trained.in_sample[m]);
        let label = if name == "hybrid" {
            HYBRID_STACKED
        } else {
            name
        };
        models.push((label.to_string(), precision(cv)?, precision(ins)?, rmse(cv)));
        if name == "hybrid" {
            models.push((
                HYBRID_EQUAL.to_string(),
                precision(&equal_cv)?,
                precision(&equal_in)?,
                rmse(&equal_cv),
            ));
            let (cv, ins) = (&auto.cross_validated[m], &auto.in_sample[m]);
            models.push((
                HYBRID_AUTO.to_string(),
                precision(cv)?,
                precision(ins)?,
                rmse(cv),
            ));
        }
    }
    if let Some(path) = figure {
        let preds: Vec<(&str, &[f64])> = vec![
            ("mr", &trained.cross_validated[idx("mr")]),
            ("nn", &trained.cross_validated[idx("nn")]),
            ("gp", &trained.cross_validated[idx("gp")]),
            (HYBRID_STACKED, &trained.cross_validated[idx("hybrid")]),
            (HYBRID_EQUAL, &equal_cv),
        ];
        let held: Vec<&[f64]> = preds.iter().map(|p| p.1).collect();
        crate::figures::measured_vs_predicted(y, &preds, &held, &path, title)?;
    }
    Ok(ModelScores {
        features: names,
        models,
        hybrid_loo: trained.cross_validated[idx("hybrid")].clone(),
    })
}

/// The study's names of the two hybrids.
pub const HYBRID_STACKED: &str = "hybrid (stacked weights)";
/// See [`HYBRID_STACKED`].
pub const HYBRID_EQUAL: &str = "hybrid (equal weights)";
/// See [`HYBRID_STACKED`]: `semvis train`'s default, `--combination auto`.
pub const HYBRID_AUTO: &str = "hybrid (auto: equal or stacked by inner CV)";

impl StudyResult {
    /// Largest |measured - exact| area fraction over the images, percentage points.
    pub fn max_area_error_pp(&self) -> f64 {
        self.fields
            .iter()
            .map(|(f, m)| 100.0 * (m - f.area_fraction).abs())
            .fold(0.0, f64::max)
    }

    /// Share of specimens whose E562 95 % interval holds the truth.
    pub fn e562_coverage(&self) -> f64 {
        let held = self.e562.iter().filter(|e| e.3).count();
        held as f64 / self.e562.len().max(1) as f64
    }

    /// The study as Markdown (docs/validation.md); `command` is how it was made.
    pub fn markdown(&self, command: &str) -> String {
        let s = &self.spec;
        let mut md = String::new();
        let _ = writeln!(md, "# Validation against a known truth\n");
        let _ = writeln!(
            md,
            "Made by `{command}` (semvis {}); every number below is recomputed by it, \
             deterministically for its seeds. Module docs: `semvis::validation`.\n",
            crate::VERSION
        );
        let _ = writeln!(
            md,
            "{} synthetic specimens x {} micrographs ({}x{} pixels of {} nm, FEI databar and \
             metadata, 8 and 16 bit in turn), carbide content 5-40 % set by process-like \
             covariates (x1 temperature 1000-1400 °C, x2 speed 2-5 mm/s, plus N(0, 3²) points), \
             field-to-field scatter 5 % (relative), particles coarsening with x1. They are \
             analysed as `semvis analyze --preset article` analyses micrographs (x3, x4, x5 and \
             the phase), joined per specimen as `semvis predict --features` joins them, and \
             models are trained as `semvis train --cv loo --combination stacked` trains them (seed {}): \
             the stacked hybrid's weights are fitted inside each outer fold on inner 3-fold \
             out-of-fold predictions; the equal-weight hybrid (`train`'s default, chosen on the \
             article's 22 noisy rows) is the mean of the same held-out MR, NN, GP and mean \
             predictions. Precision is \
             the article's, `100 (1 - mean |true - predicted| / true)`, leave-one-out, against \
             the true content.\n",
            s.specimens,
            s.fields,
            s.cols,
            s.rows,
            s.pixel_size_m * 1e9,
            s.model_seed
        );
        let max_err = self.max_area_error_pp();
        let cov = self.e562_coverage();
        let _ = writeln!(md, "## Goals\n");
        let _ = writeln!(md, "| goal | result | met |\n| --- | --- | --- |");
        let yes = |b: bool| if b { "yes" } else { "**no**" };
        let _ = writeln!(
            md,
            "| area fraction within 1 percentage point of the truth on every image | largest \
             error {max_err:.3} points over {} images | {} |",
            self.fields.len(),
            yes(max_err <= 1.0 && self.failures.is_empty())
        );
        let _ = writeln!(
            md,
            "| E562 95 % CI holds the truth for >= 90 % of specimens | {} of {} ({:.1} %) | {} |",
            self.e562.iter().filter(|e| e.3).count(),
            self.e562.len(),
            100.0 * cov,
            yes(cov >= 0.9)
        );
        let hybrid_b = self.with_area_fraction.precision_of(HYBRID_STACKED);
        let _ = writeln!(
            md,
            "| hybrid LOO precision >= 95 % with the area fraction | stacked weights {hybrid_b:.2} %, equal weights {:.2} %, auto {:.2} % | {} |",
            self.with_area_fraction.precision_of(HYBRID_EQUAL),
            self.with_area_fraction.precision_of(HYBRID_AUTO),
            yes(hybrid_b >= 95.0)
        );
        let auto_b = self.with_area_fraction.precision_of(HYBRID_AUTO);
        let _ = writeln!(
            md,
            "| `train --combination auto` (the default) reaches the stacked weights' precision with the area fraction | auto {auto_b:.2} %, stacked {hybrid_b:.2} % | {} |",
            yes(auto_b >= hybrid_b - 0.05)
        );
        let _ = writeln!(
            md,
            "| the article's features alone, reported | stacked weights {:.2} %, equal weights {:.2} %, auto {:.2} % | - |\n",
            self.article_features.precision_of(HYBRID_STACKED),
            self.article_features.precision_of(HYBRID_EQUAL),
            self.article_features.precision_of(HYBRID_AUTO)
        );
        if !self.failures.is_empty() {
            let _ = writeln!(md, "Failed images:\n");
            for (f, m) in &self.failures {
                let _ = writeln!(md, "- `{f}`: {m}");
            }
            md.push('\n');
        }
        let _ = writeln!(md, "## Models (leave-one-out against the truth)\n");
        let _ = writeln!(
            md,
            "| model | (a) x1..x5: LOO precision % | in-sample % | LOO RMSE, points | (b) x1..x5 + area fraction: LOO precision % | in-sample % | LOO RMSE, points |\n| --- | --- | --- | --- | --- | --- | --- |"
        );
        for (a, b) in self
            .article_features
            .models
            .iter()
            .zip(&self.with_area_fraction.models)
        {
            let _ = writeln!(
                md,
                "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
                a.0, a.1, a.2, a.3, b.1, b.2, b.3
            );
        }
        let _ = writeln!(
            md,
            "\n![(a)](validation_models_article_features.png)\n\n\
             ![(b)](validation_models_area_fraction.png)\n\n\
             Reading it: x1 and x2 carry the process law (by construction about nine tenths \
             of the true content's variance: 87 points² of law against 9 of noise, before \
             clamping), so the learners do well on the article's features already; the measured area \
             fraction is the quantity itself, up to the field-to-field scatter, and lifts every \
             learner. The equal-weight hybrid gives the training mean a quarter share: that \
             shrinkage paid on the article's 22 noisy rows and costs here, where the learners \
             are accurate; with 40 rows the stacked weights learn to drop the mean.\n"
        );
        let _ = writeln!(md, "## Area fraction per image\n");
        let errs: Vec<f64> = self
            .fields
            .iter()
            .map(|(f, m)| 100.0 * (m - f.area_fraction))
            .collect();
        let mean = errs.iter().sum::<f64>() / errs.len().max(1) as f64;
        let mae = errs.iter().map(|e| e.abs()).sum::<f64>() / errs.len().max(1) as f64;
        let _ = writeln!(
            md,
            "Measured (Otsu threshold, bright phase) minus exact, percentage points: mean \
             {mean:+.3}, mean absolute {mae:.3}, largest {max_err:.3}.\n\n\
             ![area fraction](validation_area_fraction.png)\n"
        );
        let _ = writeln!(md, "## Specimens\n");
        let _ = writeln!(
            md,
            "The E562 columns come from {} fields of 16 to 49 grid points each (the standard's \
             default grid for the measured fraction): far fewer points than E562 asks for a \
             relative accuracy of 10 %, hence the wide intervals; they hold the truth as often \
             as a 95 % interval should. The area fraction of the same fields (every pixel \
             counted) is the precise measurement.\n",
            s.fields
        );
        let _ = writeln!(
            md,
            "| specimen | x1 °C | x2 mm/s | true % | area fraction, mean of fields % | E562 point fraction % | 95 % CI +- | CI holds truth | stacked hybrid (a) LOO % | stacked hybrid (b) LOO % |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
        );
        for (i, sp) in self.specimens.iter().enumerate() {
            let mine: Vec<f64> = self
                .fields
                .iter()
                .filter(|(f, _)| f.specimen == sp.name)
                .map(|(_, m)| *m)
                .collect();
            let area = 100.0 * mine.iter().sum::<f64>() / mine.len().max(1) as f64;
            let e = self.e562.iter().find(|e| e.0 == sp.name);
            let cell = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.2}"));
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.2} | {:.2} | {} | {} | {} | {} | {} |",
                sp.name,
                sp.temperature_c,
                sp.speed_mm_s,
                sp.carbide_pct,
                area,
                cell(e.map(|e| 100.0 * e.1)),
                cell(e.map(|e| 100.0 * e.2)),
                e.map_or("-", |e| if e.3 { "yes" } else { "no" }),
                cell(self.article_features.hybrid_loo.get(i).copied()),
                cell(self.with_area_fraction.hybrid_loo.get(i).copied()),
            );
        }
        md
    }
}

impl ModelScores {
    /// LOO precision of a model by name (NaN when absent).
    pub fn precision_of(&self, model: &str) -> f64 {
        self.models
            .iter()
            .find(|m| m.0 == model)
            .map_or(f64::NAN, |m| m.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specimens_follow_the_process_law_and_span_the_range() {
        let spec = StudySpec::default();
        let s = study_specimens(&spec);
        assert_eq!(s.len(), 40);
        assert_eq!(s[0].name, "V01");
        // Every (temperature, speed) pair twice.
        let mut pairs: Vec<(i64, i64)> = s
            .iter()
            .map(|p| (p.temperature_c as i64, p.speed_mm_s as i64))
            .collect();
        pairs.sort();
        pairs.dedup();
        assert_eq!(pairs.len(), 20);
        for p in &s {
            assert!((5.0..=40.0).contains(&p.carbide_pct));
            let law = 22.5 - 0.06 * (p.temperature_c - 1200.0) + 3.5 * (p.speed_mm_s - 3.5);
            // Three standard deviations of the process noise (or the clamp).
            assert!(
                (p.carbide_pct - law).abs() < 9.0 || p.carbide_pct == 5.0 || p.carbide_pct == 40.0
            );
        }
        assert_eq!(study_specimens(&spec), s);
    }
}
