//! CSV tables with a header row, as the article's Tables 3-6 and a metallurgist's specimen sheets.

use std::path::{Path, PathBuf};

/// Why a table or one of its columns could not be used.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The file could not be opened or read.
    #[error("{path}: cannot read: {cause}")]
    Io {
        path: PathBuf,
        /// In the message, not a chained `source`, so `{err:#}` prints it once.
        cause: std::io::Error,
    },
    /// The CSV text is malformed (ragged rows, bad quoting, invalid UTF-8).
    #[error("{path}: malformed CSV: {message}")]
    Csv { path: PathBuf, message: String },
    /// The file has no header row.
    #[error("{path}: empty file (no header row)")]
    Empty { path: PathBuf },
    /// Two columns have the same name, so a lookup by name would silently take the first.
    #[error("{path}: the header names column {column:?} twice")]
    DuplicateColumn { path: PathBuf, column: String },
    /// A requested column is not in the header.
    #[error("{path}: no column named {column:?} (columns: {available})")]
    MissingColumn {
        path: PathBuf,
        column: String,
        available: String,
    },
    /// A cell of a numeric column is not a finite number.
    #[error("{path}: row {row}, column {column:?}: {value:?} is not a finite number")]
    NotNumeric {
        path: PathBuf,
        /// 1-based data row (the header is row 0).
        row: usize,
        column: String,
        value: String,
    },
}

/// A CSV table held as text: a header and rows of cells, each row as long as the header.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Where the table came from, for error messages.
    pub source: PathBuf,
    /// Column names, in file order, trimmed.
    pub headers: Vec<String>,
    /// Data rows; `rows[r][c]` is the trimmed cell of row `r`, column `c`.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// Reads a CSV file whose first row names the columns.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, TableError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|cause| TableError::Io {
            path: path.to_path_buf(),
            cause,
        })?;
        Self::from_bytes(path, &bytes)
    }

    /// Parses CSV bytes; `source` names them in error messages.
    pub fn from_bytes(source: impl AsRef<Path>, bytes: &[u8]) -> Result<Self, TableError> {
        let path = source.as_ref().to_path_buf();
        let csv_error = |e: csv::Error| TableError::Csv {
            path: path.clone(),
            message: e.to_string(),
        };
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(bytes);
        let mut records = reader.records();
        let headers: Vec<String> = match records.next() {
            None => return Err(TableError::Empty { path }),
            Some(r) => r.map_err(csv_error)?.iter().map(str::to_owned).collect(),
        };
        for (i, name) in headers.iter().enumerate() {
            if headers[..i].contains(name) {
                return Err(TableError::DuplicateColumn {
                    path,
                    column: name.clone(),
                });
            }
        }
        let mut rows = Vec::new();
        for record in records {
            let record = record.map_err(csv_error)?;
            if record.iter().all(str::is_empty) {
                continue;
            }
            rows.push(record.iter().map(str::to_owned).collect());
        }
        Ok(Table {
            source: path,
            headers,
            rows,
        })
    }

    /// Index of the column called `name`.
    pub fn column_index(&self, name: &str) -> Result<usize, TableError> {
        self.headers
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| TableError::MissingColumn {
                path: self.source.clone(),
                column: name.to_owned(),
                available: self.headers.join(", "),
            })
    }

    /// The text cells of column `name`.
    pub fn text_column(&self, name: &str) -> Result<Vec<&str>, TableError> {
        let c = self.column_index(name)?;
        Ok(self.rows.iter().map(|r| r[c].as_str()).collect())
    }

    /// The cells of column `name` as finite f64; NaN, infinities, blanks and text are errors.
    pub fn numeric_column(&self, name: &str) -> Result<Vec<f64>, TableError> {
        let c = self.column_index(name)?;
        self.rows
            .iter()
            .enumerate()
            .map(|(r, row)| {
                let cell = &row[c];
                match cell.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    _ => Err(TableError::NotNumeric {
                        path: self.source.clone(),
                        row: r + 1,
                        column: name.to_owned(),
                        value: cell.clone(),
                    }),
                }
            })
            .collect()
    }

    /// Whether every cell of column `c` parses as a finite number (an empty table is not numeric).
    pub fn is_numeric(&self, c: usize) -> bool {
        !self.rows.is_empty()
            && self
                .rows
                .iter()
                .all(|r| r[c].parse::<f64>().is_ok_and(f64::is_finite))
    }

    /// Number of data rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether the table has no data rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_numbers_and_names_bad_cells() {
        let t = Table::from_bytes("t.csv", b"a, b\n1, 2\n3, NaN\n").unwrap();
        assert_eq!(t.headers, ["a", "b"]);
        assert_eq!(t.numeric_column("a").unwrap(), [1.0, 3.0]);
        let err = t.numeric_column("b").unwrap_err().to_string();
        assert!(
            err.contains("t.csv") && err.contains("row 2") && err.contains("\"b\""),
            "{err}"
        );
        let err = t.numeric_column("c").unwrap_err().to_string();
        assert!(err.contains("no column named \"c\""), "{err}");
        assert!(t.is_numeric(0) && !t.is_numeric(1));
    }

    #[test]
    fn ragged_rows_and_empty_files_are_errors() {
        assert!(matches!(
            Table::from_bytes("r.csv", b"a,b\n1\n"),
            Err(TableError::Csv { .. })
        ));
        assert!(matches!(
            Table::from_bytes("e.csv", b""),
            Err(TableError::Empty { .. })
        ));
    }

    #[test]
    fn a_column_named_twice_is_an_error() {
        let err = Table::from_bytes("d.csv", b"a,b,a\n1,2,3\n")
            .unwrap_err()
            .to_string();
        assert_eq!(err, "d.csv: the header names column \"a\" twice");
    }
}
