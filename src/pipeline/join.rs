//! The join of image features to a specimen table, for predictions from micrographs.

use semvis_stats::Table;
use std::path::PathBuf;

/// Which image feature fills which specimen-table column, by default: the article's x3 (2D
/// complexity) from `d2_box`, x4 (3D complexity) from `d3`, x5 (network density) from `density`.
pub const DEFAULT_JOIN_MAP: [(&str, &str); 3] = [
    ("x3_complexity_2d", "d2_box"),
    ("x4_complexity_3d", "d3"),
    ("x5_density_3d_vn", "density"),
];

/// The join map of a features table: its article columns as they are when it has them (the
/// article protocol's features.csv), else [`DEFAULT_JOIN_MAP`].
pub fn join_map_for(features: &Table) -> Vec<(&'static str, &'static str)> {
    let has = |c: &str| features.headers.iter().any(|h| h == c);
    if DEFAULT_JOIN_MAP.iter().all(|(article, _)| has(article)) {
        DEFAULT_JOIN_MAP.iter().map(|(a, _)| (*a, *a)).collect()
    } else {
        DEFAULT_JOIN_MAP.to_vec()
    }
}

/// The specimen an image row belongs to: its `specimen` cell when the features table has that
/// column, else the prefix of the file's base name up to the first `_`, `-`, `.` or space
/// (`S1_01.tif` and `sub/S1-b.png` both belong to `S1`).
pub fn specimen_of_file(file: &str) -> String {
    let base = file.rsplit('/').next().unwrap_or(file);
    base.split(['_', '-', '.', ' '])
        .next()
        .unwrap_or(base)
        .to_string()
}

/// The joined table and what did not match.
#[derive(Debug, Clone, PartialEq)]
pub struct Joined {
    /// The specimen rows that have images, with the mapped columns set to the mean of their
    /// images' features (added when the table lacks them), other columns as they were.
    pub table: Table,
    /// Images per joined specimen, in table order.
    pub images_per_specimen: Vec<(String, usize)>,
    /// Specimens of the table with no image (left out of `table`).
    pub unmatched_specimens: Vec<String>,
    /// Image rows (file names) whose specimen is not in the table.
    pub unmatched_images: Vec<String>,
}

/// Why a join failed.
#[derive(Debug, thiserror::Error)]
pub enum JoinError {
    /// A column is missing or a cell is not a number.
    #[error(transparent)]
    Table(#[from] semvis_stats::table::TableError),
    /// Nothing matched.
    #[error("no image of {features} belongs to a specimen of {specimens} (by the specimen column or the file-name prefix)")]
    NothingMatched {
        /// The features table.
        features: PathBuf,
        /// The specimen table.
        specimens: PathBuf,
    },
}

/// Joins image features (`features.csv` of [`analyze_batch`]) to specimen rows by
/// `specimen_column` of `specimens` (see [`specimen_of_file`] for an image's specimen), averaging
/// the images of one specimen, filling the columns of `map` (`(specimen column, feature column)`).
pub fn join_features(
    specimens: &Table,
    features: &Table,
    specimen_column: &str,
    map: &[(&str, &str)],
) -> Result<Joined, JoinError> {
    let sc = specimens.column_index(specimen_column)?;
    let ids: Vec<String> = if features.headers.iter().any(|h| h == "specimen") {
        features
            .text_column("specimen")?
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        features
            .text_column("file")?
            .iter()
            .map(|f| specimen_of_file(f))
            .collect()
    };
    let files: Vec<String> = match features.text_column("file") {
        Ok(f) => f.iter().map(|s| s.to_string()).collect(),
        Err(_) => ids.clone(),
    };
    let values: Vec<Vec<f64>> = map
        .iter()
        .map(|(_, feat)| features.numeric_column(feat))
        .collect::<Result<_, _>>()?;
    let known: std::collections::HashSet<&str> =
        specimens.rows.iter().map(|r| r[sc].as_str()).collect();
    let unmatched_images: Vec<String> = ids
        .iter()
        .zip(&files)
        .filter(|(id, _)| !known.contains(id.as_str()))
        .map(|(_, f)| f.clone())
        .collect();
    let mut headers = specimens.headers.clone();
    let cols: Vec<usize> = map
        .iter()
        .map(|(col, _)| match headers.iter().position(|h| h == col) {
            Some(c) => c,
            None => {
                headers.push(col.to_string());
                headers.len() - 1
            }
        })
        .collect();
    let mut rows = Vec::new();
    let mut per = Vec::new();
    let mut unmatched_specimens = Vec::new();
    for row in &specimens.rows {
        let id = &row[sc];
        let mine: Vec<usize> = (0..ids.len()).filter(|&i| &ids[i] == id).collect();
        if mine.is_empty() {
            unmatched_specimens.push(id.clone());
            continue;
        }
        let mut out = row.clone();
        out.resize(headers.len(), String::new());
        for (k, &c) in cols.iter().enumerate() {
            let mean = mine.iter().map(|&i| values[k][i]).sum::<f64>() / mine.len() as f64;
            out[c] = mean.to_string();
        }
        per.push((id.clone(), mine.len()));
        rows.push(out);
    }
    if rows.is_empty() {
        return Err(JoinError::NothingMatched {
            features: features.source.clone(),
            specimens: specimens.source.clone(),
        });
    }
    Ok(Joined {
        table: Table {
            source: specimens.source.clone(),
            headers,
            rows,
            dialect: Default::default(),
        },
        images_per_specimen: per,
        unmatched_specimens,
        unmatched_images,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Table {
        Table::from_bytes("t.csv", text.as_bytes()).unwrap()
    }

    #[test]
    fn specimen_prefix_rule() {
        assert_eq!(specimen_of_file("S1_01.tif"), "S1");
        assert_eq!(specimen_of_file("sub/S10-b.png"), "S10");
        assert_eq!(specimen_of_file("S2.tif"), "S2");
        assert_eq!(specimen_of_file("S3 x.tif"), "S3");
    }

    #[test]
    fn join_averages_images_of_a_specimen_and_lists_the_unmatched() {
        let spec = table("specimen,x1,x3_complexity_2d\nS1,1000,9\nS2,1100,9\nS3,1200,9\n");
        let feat = table(
            "file,d2_box,d3,density\nS1_a.tif,1.8,2.2,0.1\nS1_b.tif,2.0,2.4,0.3\nS2.png,1.5,2.5,0.2\nX9_a.tif,1,1,1\n",
        );
        let j = join_features(&spec, &feat, "specimen", &DEFAULT_JOIN_MAP).unwrap();
        assert_eq!(
            j.table.headers,
            [
                "specimen",
                "x1",
                "x3_complexity_2d",
                "x4_complexity_3d",
                "x5_density_3d_vn"
            ]
        );
        assert_eq!(j.table.rows.len(), 2);
        let r1 = &j.table.rows[0];
        assert_eq!(r1[0], "S1");
        assert_eq!(r1[1], "1000");
        assert!((r1[2].parse::<f64>().unwrap() - 1.9).abs() < 1e-12);
        assert!((r1[3].parse::<f64>().unwrap() - 2.3).abs() < 1e-12);
        assert!((r1[4].parse::<f64>().unwrap() - 0.2).abs() < 1e-12);
        assert_eq!(j.table.rows[1][2], "1.5");
        assert_eq!(
            j.images_per_specimen,
            [("S1".to_string(), 2), ("S2".to_string(), 1)]
        );
        assert_eq!(j.unmatched_specimens, ["S3"]);
        assert_eq!(j.unmatched_images, ["X9_a.tif"]);
    }

    #[test]
    fn join_prefers_a_specimen_column_and_refuses_no_match() {
        let spec = table("specimen,x1\nA,1\n");
        let feat = table("file,specimen,d2_box,d3,density\nS1_a.tif,A,1,2,0.5\n");
        let j = join_features(&spec, &feat, "specimen", &DEFAULT_JOIN_MAP).unwrap();
        assert_eq!(j.table.rows, [["A", "1", "1", "2", "0.5"]]);
        let feat = table("file,d2_box,d3,density\nS1_a.tif,1,2,0.5\n");
        assert!(matches!(
            join_features(&spec, &feat, "specimen", &DEFAULT_JOIN_MAP),
            Err(JoinError::NothingMatched { .. })
        ));
        let feat = table("file,d3,density\nA_1.tif,2,0.5\n");
        assert!(join_features(&spec, &feat, "specimen", &DEFAULT_JOIN_MAP)
            .unwrap_err()
            .to_string()
            .contains("d2_box"));
    }
}
