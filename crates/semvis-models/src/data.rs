//! Training data (a feature matrix and a target column) and the crate's error type.

use semvis_stats::{Table, TableError};
use std::path::PathBuf;

/// Why a model could not be fitted, evaluated, saved or loaded.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// A column is missing or holds a non-number (names file, row and column).
    #[error(transparent)]
    Table(#[from] TableError),
    /// The data cannot support the requested fit.
    #[error("{0}")]
    Data(String),
    /// A numerical step failed (singular matrix, non-finite result).
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// A statistic of the evaluation could not be computed.
    #[error("statistics: {0}")]
    Stats(String),
    /// libtorch reported an error.
    #[cfg(feature = "torch")]
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
    /// Training the network needs libtorch, and this build has none (feature `torch`).
    #[error("training the neural network needs libtorch: this build of semvis-models has no `torch` feature (the semvis-models executable, `semvis train`, has it); loading and predicting need no libtorch")]
    NeedsLibtorch,
    /// Reading or writing a model file failed.
    #[error("{path}: {message}")]
    File { path: PathBuf, message: String },
}

/// Rows of features with one target each; `x[r][j]` is feature `j` of row `r` (raw units).
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Feature names, in column order.
    pub features: Vec<String>,
    /// Name of the target column.
    pub target: String,
    /// Feature rows (raw units of each column).
    pub x: Vec<Vec<f64>>,
    /// Target values (raw units; carbide content in % for Table 3).
    pub y: Vec<f64>,
    /// Specimen identifiers, when the table has a `specimen` column.
    pub ids: Option<Vec<String>>,
}

impl Dataset {
    /// Builds a dataset from in-memory rows; every row must have one value per feature name.
    pub fn new(
        features: Vec<String>,
        target: impl Into<String>,
        x: Vec<Vec<f64>>,
        y: Vec<f64>,
    ) -> Result<Self, ModelError> {
        if x.len() != y.len() {
            return Err(ModelError::Data(format!(
                "{} feature rows but {} targets",
                x.len(),
                y.len()
            )));
        }
        if let Some((r, row)) = x
            .iter()
            .enumerate()
            .find(|(_, row)| row.len() != features.len())
        {
            return Err(ModelError::Data(format!(
                "row {} has {} features, expected {}",
                r + 1,
                row.len(),
                features.len()
            )));
        }
        if x.iter().flatten().chain(&y).any(|v| !v.is_finite()) {
            return Err(ModelError::Data("data hold a non-finite value".into()));
        }
        Ok(Dataset {
            features,
            target: target.into(),
            x,
            y,
            ids: None,
        })
    }

    /// Reads the named feature columns and the target column of `table`; extra columns are ignored.
    pub fn from_table(
        table: &Table,
        features: &[String],
        target: &str,
    ) -> Result<Self, ModelError> {
        let file = table.source.display();
        // Checks that name the file and column here, where both are known; the fits would
        // otherwise fail later with a bare "singular matrix" or "value 1 is zero".
        for (j, f) in features.iter().enumerate() {
            if features[..j].contains(f) {
                return Err(ModelError::Data(format!(
                    "{file}: feature {f:?} is named twice in the feature list"
                )));
            }
            if f == target {
                return Err(ModelError::Data(format!(
                    "{file}: the target column {f:?} is also a feature"
                )));
            }
        }
        let y = table.numeric_column(target)?;
        if let Some(r) = y.iter().position(|v| *v == 0.0) {
            return Err(ModelError::Data(format!(
                "{file}: data row {}, target column {target:?}: the value is zero, so the \
                 relative error |m - p| / m (the article's precision) is undefined",
                r + 1
            )));
        }
        let x = feature_rows(table, features)?;
        for (j, f) in features.iter().enumerate() {
            let col = |k: usize| x.iter().map(move |row| row[k]);
            if x.len() > 1 && col(j).all(|v| v == x[0][j]) {
                return Err(ModelError::Data(format!(
                    "{file}: feature column {f:?} is constant ({}): it is collinear with the \
                     intercept, so the regression cannot be fitted; leave it out",
                    x[0][j]
                )));
            }
            if let Some(k) = (0..j).find(|&k| col(k).eq(col(j))) {
                return Err(ModelError::Data(format!(
                    "{file}: feature columns {:?} and {f:?} hold the same values, so the \
                     regression cannot be fitted; leave one out",
                    features[k]
                )));
            }
        }
        let mut d = Dataset::new(features.to_vec(), target, x, y)?;
        d.ids = specimen_ids(table);
        Ok(d)
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.y.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.y.is_empty()
    }

    /// The rows whose indices are in `rows`, in that order.
    pub fn subset(&self, rows: &[usize]) -> Dataset {
        Dataset {
            features: self.features.clone(),
            target: self.target.clone(),
            x: rows.iter().map(|&r| self.x[r].clone()).collect(),
            y: rows.iter().map(|&r| self.y[r]).collect(),
            ids: self
                .ids
                .as_ref()
                .map(|ids| rows.iter().map(|&r| ids[r].clone()).collect()),
        }
    }
}

/// The named columns of `table` as rows of raw feature values (errors name row and column).
pub fn feature_rows(table: &Table, features: &[String]) -> Result<Vec<Vec<f64>>, ModelError> {
    let columns = features
        .iter()
        .map(|f| table.numeric_column(f))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((0..table.len())
        .map(|r| columns.iter().map(|c| c[r]).collect())
        .collect())
}

/// The `specimen` column, when the table has one.
pub fn specimen_ids(table: &Table) -> Option<Vec<String>> {
    table
        .text_column("specimen")
        .ok()
        .map(|c| c.into_iter().map(str::to_owned).collect())
}

/// Smallest and largest value of each column of `x` (rows of equal length).
pub fn column_bounds(x: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let width = x.first().map_or(0, Vec::len);
    let mut min = vec![f64::INFINITY; width];
    let mut max = vec![f64::NEG_INFINITY; width];
    for row in x {
        for j in 0..width {
            min[j] = min[j].min(row[j]);
            max[j] = max[j].max(row[j]);
        }
    }
    (min, max)
}

/// Per-column minimum and range of `x`, used to scale features to [0, 1].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MinMax {
    /// Minimum of each column (raw units).
    pub min: Vec<f64>,
    /// Range (max - min) of each column; a constant column gets range 1 so it scales to 0.
    pub range: Vec<f64>,
}

impl MinMax {
    /// Fits the scaler to the columns of `x`.
    pub fn fit(x: &[Vec<f64>]) -> Self {
        let (min, max) = column_bounds(x);
        let range = min
            .iter()
            .zip(&max)
            .map(|(lo, hi)| if hi > lo { hi - lo } else { 1.0 })
            .collect();
        MinMax { min, range }
    }

    /// Scales one row to [0, 1] on the training range (new data may fall outside it).
    pub fn scale(&self, row: &[f64]) -> Vec<f64> {
        row.iter()
            .enumerate()
            .map(|(j, v)| (v - self.min[j]) / self.range[j])
            .collect()
    }
}
