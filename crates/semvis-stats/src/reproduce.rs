//! The article's printed numbers recomputed from its tables in `data/`, each compared with the
//! value the article prints.
//!
//! Sections: the four precisions of Table 4 (text of section 3; tolerance 0.01 because Table 4
//! prints rounded predictions), every cell of Table 6 from Table 5 (tolerance one unit of the last
//! printed digit, as the article truncates some values and rounds others) and the two Kendall
//! coefficients of section 3 (tolerance 0.001). Other stages may append their own checks.

use crate::correlation::kendall_tau;
use crate::describe::{descriptive, Descriptive};
use crate::error::StatsError;
use crate::precision::article_precision;
use crate::table::{Table, TableError};
use std::path::{Path, PathBuf};

/// One recomputed number beside the article's.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Check {
    /// Which table or passage of the article the value comes from, e.g. "Table 6".
    pub section: String,
    /// What the value is, e.g. "kurtosis of number_of_edges".
    pub name: String,
    /// Our value.
    pub ours: f64,
    /// The article's printed value.
    pub article: f64,
    /// Largest accepted |ours - article|.
    pub tolerance: f64,
    /// Whether |ours - article| <= tolerance.
    pub matches: bool,
}

impl Check {
    /// A check of `ours` against `article` within `tolerance` (with a relative slack of 1e-9 so that
    /// a difference of exactly one printed unit is not lost to binary rounding).
    pub fn new(
        section: impl Into<String>,
        name: impl Into<String>,
        ours: f64,
        article: f64,
        tolerance: f64,
    ) -> Self {
        let matches = ours.is_finite() && (ours - article).abs() <= tolerance * (1.0 + 1e-9);
        Check {
            section: section.into(),
            name: name.into(),
            ours,
            article,
            tolerance,
            matches,
        }
    }
}

/// Why the article's tables could not be checked.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    /// A table is missing, malformed or lacks a column.
    #[error(transparent)]
    Table(#[from] TableError),
    /// A statistic is undefined on a table's column.
    #[error("{path}: {what}: {cause}")]
    Stats {
        path: PathBuf,
        what: String,
        /// In the message, not a chained `source`, so `{err:#}` prints it once.
        cause: StatsError,
    },
    /// A table's content does not have the expected shape.
    #[error("{path}: {message}")]
    Malformed { path: PathBuf, message: String },
}

/// The precisions the article prints in section 3, in percent, for Table 4's prediction columns.
pub const ARTICLE_PRECISIONS: [(&str, f64); 4] = [
    ("mr", 80.87),
    ("nn", 90.57),
    ("gp", 85.57),
    ("hybrid", 62.98),
];

/// The Kendall coefficients the article prints in section 3: x5 (Table 3, density of the 3D
/// visibility network) against the measured carbide content (Table 3 `y_carbide_content`), and
/// against the NN predictions (Table 4 `nn`).
pub const ARTICLE_KENDALL: [(&str, &str, f64); 2] = [
    ("table3.csv", "y_carbide_content", 0.131),
    ("table4.csv", "nn", 0.021),
];

/// Recomputes every checked number from `data_dir` (holding table3.csv to table6.csv).
pub fn article_checks(data_dir: &Path) -> Result<Vec<Check>, ReproduceError> {
    let mut checks = precision_checks(data_dir)?;
    checks.extend(table6_checks(data_dir)?);
    checks.extend(kendall_checks(data_dir)?);
    Ok(checks)
}

fn stats_err(path: &Path, what: String) -> impl FnOnce(StatsError) -> ReproduceError + '_ {
    move |cause| ReproduceError::Stats {
        path: path.to_path_buf(),
        what,
        cause,
    }
}

/// Table 4's four precisions (measured column `measured`).
pub fn precision_checks(data_dir: &Path) -> Result<Vec<Check>, ReproduceError> {
    let path = data_dir.join("table4.csv");
    let t4 = Table::read(&path)?;
    let measured = t4.numeric_column("measured")?;
    ARTICLE_PRECISIONS
        .iter()
        .map(|&(col, article)| {
            let predicted = t4.numeric_column(col)?;
            let ours = article_precision(&measured, &predicted)
                .map_err(stats_err(&path, format!("precision of {col}")))?;
            Ok(Check::new(
                "Table 4 precision (%)",
                col,
                ours,
                article,
                0.01,
            ))
        })
        .collect()
}

/// One unit of the last digit printed in `text` ("0.05" -> 0.01, "121792" -> 1).
pub fn last_digit_unit(text: &str) -> f64 {
    let mantissa = text.split(['e', 'E']).next().unwrap_or(text);
    let decimals = mantissa.split_once('.').map_or(0, |(_, f)| f.len());
    10f64.powi(-(decimals as i32))
}

/// Every cell of Table 6 recomputed from the same-named column of Table 5.
pub fn table6_checks(data_dir: &Path) -> Result<Vec<Check>, ReproduceError> {
    let p5 = data_dir.join("table5.csv");
    let p6 = data_dir.join("table6.csv");
    let t5 = Table::read(&p5)?;
    let t6 = Table::read(&p6)?;
    let stat_col = t6.column_index("statistic")?;
    let mut checks = Vec::new();
    for (c, column) in t6.headers.iter().enumerate() {
        if c == stat_col {
            continue;
        }
        let values = t5.numeric_column(column)?;
        let d = descriptive(&values).map_err(stats_err(&p5, format!("column {column:?}")))?;
        let printed = t6.numeric_column(column)?;
        for (r, row) in t6.rows.iter().enumerate() {
            let stat = &row[stat_col];
            let ours = d.get(stat).ok_or_else(|| ReproduceError::Malformed {
                path: p6.clone(),
                message: format!(
                    "row {}: unknown statistic {stat:?} (known: {})",
                    r + 1,
                    Descriptive::NAMES.join(", ")
                ),
            })?;
            let ours = ours.ok_or_else(|| ReproduceError::Malformed {
                path: p5.clone(),
                message: format!("{stat} is undefined for column {column:?}"),
            })?;
            checks.push(Check::new(
                "Table 6",
                format!("{stat} of {column}"),
                ours,
                printed[r],
                last_digit_unit(&row[c]),
            ));
        }
    }
    Ok(checks)
}

/// A numeric column of a table, ordered by the table's `specimen` column to line up with `order`.
fn by_specimen(t: &Table, column: &str, order: &[&str]) -> Result<Vec<f64>, ReproduceError> {
    let names = t.text_column("specimen")?;
    let values = t.numeric_column(column)?;
    order
        .iter()
        .map(|s| {
            names
                .iter()
                .position(|n| n == s)
                .map(|i| values[i])
                .ok_or_else(|| ReproduceError::Malformed {
                    path: t.source.clone(),
                    message: format!("no row for specimen {s:?}"),
                })
        })
        .collect()
}

/// The article's two Kendall coefficients (tau-b) of x5 against the measured and NN contents.
pub fn kendall_checks(data_dir: &Path) -> Result<Vec<Check>, ReproduceError> {
    let p3 = data_dir.join("table3.csv");
    let t3 = Table::read(&p3)?;
    let specimens = t3.text_column("specimen")?;
    let x5 = t3.numeric_column("x5_density_3d_vn")?;
    let mut checks = Vec::new();
    for &(file, column, article) in &ARTICLE_KENDALL {
        let path = data_dir.join(file);
        let t = Table::read(&path)?;
        let y = by_specimen(&t, column, &specimens)?;
        let k = kendall_tau(&x5, &y)
            .map_err(stats_err(&path, format!("Kendall tau of x5 and {column}")))?;
        checks.push(Check::new(
            "Kendall tau-b (section 3)",
            format!("x5_density_3d_vn vs {file} {column}"),
            k.tau,
            article,
            0.001,
        ));
    }
    Ok(checks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn printed_digit_units() {
        assert_eq!(last_digit_unit("121792"), 1.0);
        assert_eq!(last_digit_unit("0.05"), 0.01);
        assert!((last_digit_unit("7.454659") - 1e-6).abs() < 1e-18);
        assert_eq!(last_digit_unit("2.5e3"), 0.1);
    }

    #[test]
    fn check_tolerance_is_inclusive_and_rejects_nan() {
        assert!(Check::new("s", "n", 0.06, 0.05, 0.01).matches);
        assert!(!Check::new("s", "n", 0.0601, 0.05, 0.01).matches);
        assert!(!Check::new("s", "n", f64::NAN, 0.05, 0.01).matches);
    }
}
