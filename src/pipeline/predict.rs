//! The predictions table of `semvis predict` (and of the Python package's `predict`).

use semvis_models::eval::RowPrediction;

/// The columns of the predictions table, after `specimen` when the table has one: the hybrid's
/// prediction and its interval, MR, NN and GP (target units, e.g. carbide content in %), and the
/// domain check (`in_domain`, `leverage`, `outside` in words).
pub const PREDICTION_COLUMNS: [&str; 9] = [
    "prediction",
    "lower",
    "upper",
    "mr",
    "nn",
    "gp",
    "in_domain",
    "leverage",
    "outside",
];

/// The predictions as CSV bytes (shortest round-trip numbers, quoted where a cell needs it), with
/// a `specimen` column first when `with_specimen`.
pub fn predictions_csv(rows: &[&RowPrediction], with_specimen: bool) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = PREDICTION_COLUMNS.to_vec();
    if with_specimen {
        header.insert(0, "specimen");
    }
    w.write_record(&header).expect("in memory");
    for r in rows {
        let p = &r.prediction;
        let mut record: Vec<String> = Vec::with_capacity(header.len());
        if with_specimen {
            record.push(r.specimen.clone().unwrap_or_default());
        }
        record.extend([p.hybrid, p.lower, p.upper, p.mr, p.nn, p.gp].map(|v| v.to_string()));
        record.push(r.domain.in_domain.to_string());
        record.push(r.domain.leverage.map(|h| h.to_string()).unwrap_or_default());
        record.push(r.domain.describe());
        w.write_record(&record).expect("in memory");
    }
    w.into_inner().expect("in memory")
}
