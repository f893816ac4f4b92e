//! Stage 4 of semvis: tables of specimens, descriptive statistics and correlations.
//!
//! The table reader is shared by the statistics and the models: it reads a CSV with a header row,
//! keeps every column as text and parses numeric columns on request, so that a missing column or a
//! NaN is reported with the file, the row and the column that hold it.

pub mod correlation;
pub mod describe;
pub mod error;
pub mod precision;
pub mod reproduce;
pub mod table;

pub use correlation::{correlate, kendall_tau, pearson, spearman, Correlations, Kendall};
pub use describe::{describe, descriptive, Descriptive, Summary};
pub use error::StatsError;
pub use precision::article_precision;
pub use table::{Table, TableError};
