//! Stage 4 of semvis: tables of specimens, descriptive statistics and correlations.
//!
//! The table reader is shared by the statistics and the models: it reads a CSV with a header row,
//! keeps every column as text and parses numeric columns on request, so that a missing column or a
//! NaN is reported with the file, the row and the column that hold it.
//!
//! # Example
//! ```
//! use semvis_stats::{describe, spearman, Table};
//!
//! let csv = b"specimen,temperature_c,carbides\nS1,850,2.5\nS2,900,3.0\nS3,950,4.0\n";
//! let table = Table::from_bytes("specimens.csv", csv)?;
//! assert_eq!(table.len(), 3);
//! let t = table.numeric_column("temperature_c")?;
//! let summary = describe(&t).expect("three values");
//! assert_eq!(summary.mean, 900.0);
//! assert_eq!(summary.median, 900.0);
//! assert_eq!(summary.standard_deviation, 50.0); // sqrt((50^2 + 0 + 50^2) / (3 - 1))
//! // Both columns rise together: rank correlation 1.
//! let rho = spearman(&t, &table.numeric_column("carbides")?)?;
//! assert!((rho - 1.0).abs() < 1e-12);
//! // A missing column is an error that names it.
//! assert!(table.numeric_column("hardness").is_err());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod correlation;
pub mod describe;
pub mod e562;
pub mod error;
pub mod precision;
pub mod protocol;
pub mod reproduce;
pub mod table;

pub use correlation::{correlate, kendall_tau, pearson, spearman, Correlations, Kendall};
pub use describe::{describe, descriptive, Descriptive, Summary};
pub use error::StatsError;
pub use precision::article_precision;
pub use protocol::Protocol;
pub use table::{Dialect, Table, TableError};
