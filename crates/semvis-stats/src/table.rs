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
    /// Decimal commas and decimal points in the same table: which one a cell means is unknowable.
    #[error(
        "{path}: row {row}, column {column:?}: {value:?} has a decimal {found} where the table's \
         other numbers use decimal {expected}s (a table mixing both cannot be read safely)"
    )]
    MixedDecimals {
        path: PathBuf,
        /// 1-based data row.
        row: usize,
        column: String,
        value: String,
        /// `point` or `comma`.
        found: &'static str,
        expected: &'static str,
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

/// How a CSV file was written: its separator and its decimal mark.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dialect {
    /// `,`, `;` or a tab.
    pub delimiter: u8,
    /// Numbers written with a decimal comma (`1,5`), as spreadsheets in many European locales
    /// export them (with `;` between cells); the cells hold them with a point.
    pub decimal_comma: bool,
}

impl Default for Dialect {
    fn default() -> Self {
        Dialect {
            delimiter: b',',
            decimal_comma: false,
        }
    }
}

impl Dialect {
    /// In words, for a note: `";"-separated, decimal commas`.
    pub fn describe(&self) -> String {
        let sep = match self.delimiter {
            b'\t' => "tab".to_string(),
            d => format!("{:?}", d as char),
        };
        format!(
            "{sep}-separated, decimal {}",
            if self.decimal_comma {
                "commas"
            } else {
                "points"
            }
        )
    }

    /// The dialect of `bytes`: the separator the header row holds most of (`,`, `;`, tab; ties
    /// to `,`), and decimal commas when the separator is not `,` and some cell is a number with a
    /// comma (`-1,25`, `3,0e-2`).
    pub fn detect(bytes: &[u8]) -> Dialect {
        let text = String::from_utf8_lossy(&bytes[..bytes.len().min(1 << 16)]);
        let header = text
            .lines()
            .find(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty())
            .unwrap_or("");
        let count = |c: char| {
            let mut quoted = false;
            header
                .chars()
                .filter(|&x| {
                    if x == '"' {
                        quoted = !quoted;
                    }
                    !quoted && x == c
                })
                .count()
        };
        let (commas, semis, tabs) = (count(','), count(';'), count('\t'));
        let delimiter = if tabs > commas && tabs > semis {
            b'\t'
        } else if semis > commas {
            b';'
        } else {
            b','
        };
        let decimal_comma = delimiter != b','
            && text
                .lines()
                .skip(1)
                .flat_map(|l| l.split(delimiter as char))
                .any(|cell| comma_number(cell.trim().trim_matches('"')).is_some());
        Dialect {
            delimiter,
            decimal_comma,
        }
    }
}

/// `cell` with its decimal comma made a point, when it is a number written with one.
fn comma_number(cell: &str) -> Option<String> {
    let (int, rest) = cell.split_once(',')?;
    let digits = |t: &str| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit());
    let int_ok = digits(int.strip_prefix(['-', '+']).unwrap_or(int));
    let (frac, exp) = match rest.find(['e', 'E']) {
        Some(i) => (&rest[..i], Some(&rest[i + 1..])),
        None => (rest, None),
    };
    let exp_ok = exp.is_none_or(|e| digits(e.strip_prefix(['-', '+']).unwrap_or(e)));
    (int_ok && digits(frac) && exp_ok).then(|| format!("{int}.{rest}"))
}

/// Whether `cell` is a number written with a decimal point.
fn point_number(cell: &str) -> bool {
    cell.contains('.') && cell.parse::<f64>().is_ok()
}

/// A CSV table held as text: a header and rows of cells, each row as long as the header.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Where the table came from, for error messages.
    pub source: PathBuf,
    /// Column names, in file order, trimmed.
    pub headers: Vec<String>,
    /// Data rows; `rows[r][c]` is the trimmed cell of row `r`, column `c` (numbers with a decimal
    /// point, whatever the file's [`Dialect`]).
    pub rows: Vec<Vec<String>>,
    /// How the file was written.
    pub dialect: Dialect,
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

    /// Parses CSV bytes of the [`Dialect`] detected in them; `source` names them in error
    /// messages.
    pub fn from_bytes(source: impl AsRef<Path>, bytes: &[u8]) -> Result<Self, TableError> {
        Self::from_bytes_as(source, bytes, Dialect::detect(bytes))
    }

    /// Reads a CSV file of a given dialect (`--delimiter`, `--decimal-comma`).
    pub fn read_as(path: impl AsRef<Path>, dialect: Dialect) -> Result<Self, TableError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|cause| TableError::Io {
            path: path.to_path_buf(),
            cause,
        })?;
        Self::from_bytes_as(path, &bytes, dialect)
    }

    /// A note for the user when the table is not plain `,`-separated with decimal points.
    pub fn dialect_note(&self) -> Option<String> {
        (self.dialect != Dialect::default()).then(|| {
            format!(
                "{}: read as {}",
                self.source.display(),
                self.dialect.describe()
            )
        })
    }

    /// Parses CSV bytes of `dialect`; a decimal-comma table with a decimal point in a number is
    /// an error naming its row and column.
    pub fn from_bytes_as(
        source: impl AsRef<Path>,
        bytes: &[u8],
        dialect: Dialect,
    ) -> Result<Self, TableError> {
        let path = source.as_ref().to_path_buf();
        let csv_error = |e: csv::Error| TableError::Csv {
            path: path.clone(),
            message: e.to_string(),
        };
        let mut reader = csv::ReaderBuilder::new()
            .delimiter(dialect.delimiter)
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
            let mut row: Vec<String> = record.iter().map(str::to_owned).collect();
            if dialect.decimal_comma {
                for (c, cell) in row.iter_mut().enumerate() {
                    if let Some(v) = comma_number(cell) {
                        *cell = v;
                    } else if point_number(cell) {
                        return Err(TableError::MixedDecimals {
                            path,
                            row: rows.len() + 1,
                            column: headers.get(c).cloned().unwrap_or_default(),
                            value: cell.clone(),
                            found: "point",
                            expected: "comma",
                        });
                    }
                }
            }
            rows.push(row);
        }
        Ok(Table {
            source: path,
            headers,
            rows,
            dialect,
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
    fn european_spreadsheets_are_read_and_said_so() {
        let text = "specimen;x1;y\nS1;1,5;-2,25e1\nS2;3;4,0\n";
        let t = Table::from_bytes("eu.csv", text.as_bytes()).unwrap();
        assert_eq!(
            t.dialect,
            Dialect {
                delimiter: b';',
                decimal_comma: true
            }
        );
        assert_eq!(t.numeric_column("x1").unwrap(), [1.5, 3.0]);
        assert_eq!(t.numeric_column("y").unwrap(), [-22.5, 4.0]);
        assert_eq!(
            t.dialect_note().unwrap(),
            "eu.csv: read as ';'-separated, decimal commas"
        );
        // ';' with decimal points (a dialect of its own), tabs, and the plain default.
        let t = Table::from_bytes("p.csv", b"a;b\n1.5;2\n").unwrap();
        assert!(!t.dialect.decimal_comma);
        assert_eq!(t.numeric_column("a").unwrap(), [1.5]);
        let t = Table::from_bytes("t.tsv", b"a\tb\n1\t2,5\n").unwrap();
        assert_eq!(t.dialect.delimiter, b'\t');
        assert_eq!(t.numeric_column("b").unwrap(), [2.5]);
        let t = Table::from_bytes("c.csv", b"a,\"b;c\"\n1,2\n").unwrap();
        assert_eq!(t.dialect, Dialect::default());
        assert!(t.dialect_note().is_none());
        // Text with commas stays text; a mixed file is refused naming the cell.
        let t = Table::from_bytes("n.csv", "name;x\n\"Smith, J\";1,5\n".as_bytes()).unwrap();
        assert_eq!(t.text_column("name").unwrap(), ["Smith, J"]);
        let e = Table::from_bytes("m.csv", b"a;b\n1,5;2\n2.5;3\n").unwrap_err();
        assert!(
            e.to_string()
                .contains("row 2, column \"a\": \"2.5\" has a decimal point"),
            "{e}"
        );
        // Given explicitly: the default comma-separated reading of a ';' file is one column.
        let t = Table::from_bytes_as("x.csv", b"a;b\n1;2\n", Dialect::default()).unwrap();
        assert_eq!(t.headers, ["a;b"]);
    }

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
