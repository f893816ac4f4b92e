//! Per-specimen phase statistics: the images (fields) of one specimen, grouped as `predict
//! --features` groups them ([`SpecimenOf`]), summarised as ASTM E562 asks (mean point
//! fraction, its standard deviation, the 95 % confidence interval from the field-to-field scatter
//! and the relative accuracy), beside the mean area fraction (E1245). `analyze` writes them as
//! `specimens.csv`.

use super::grouping::SpecimenOf;
use semvis_stats::e562::{e562_summary, E562Summary};
use serde::Serialize;

/// The phase statistics of one specimen's fields.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpecimenPhase {
    /// The specimen (as [`SpecimenOf`] places its images).
    pub specimen: String,
    /// Mean area fraction of the fields (0..1).
    pub area_fraction_mean: f64,
    /// Sample standard deviation of the fields' area fractions (`None` for one field).
    pub area_fraction_sd: Option<f64>,
    /// The E562 summary of the fields' point fractions (fields, mean, sd, CI, %RA).
    pub point_count: E562Summary,
}

/// The header of `specimens.csv`; point fractions and area fractions are shares (0..1), the
/// interval is `mean +- ci95`, the relative accuracy in percent.
pub const SPECIMEN_COLUMNS: [&str; 10] = [
    "specimen",
    "fields",
    "area_fraction_mean",
    "area_fraction_sd",
    "point_fraction_mean",
    "point_fraction_sd",
    "point_fraction_ci95",
    "point_fraction_ci95_low",
    "point_fraction_ci95_high",
    "point_fraction_relative_accuracy_pct",
];

/// Groups fields `(file, area fraction, point fraction)` by specimen and summarises each;
/// specimens in name order.
pub fn specimen_phase_summaries(
    fields: &[(String, f64, f64)],
    specimen_of: &SpecimenOf,
) -> Vec<SpecimenPhase> {
    let mut groups: std::collections::BTreeMap<String, Vec<(f64, f64)>> = Default::default();
    for (file, area, point) in fields {
        if let Some(specimen) = specimen_of.get(file) {
            groups.entry(specimen).or_default().push((*area, *point));
        }
    }
    groups
        .into_iter()
        .map(|(specimen, v)| {
            let areas: Vec<f64> = v.iter().map(|p| p.0).collect();
            let points: Vec<f64> = v.iter().map(|p| p.1).collect();
            let area = e562_summary(&areas).expect("a group has a field");
            SpecimenPhase {
                specimen,
                area_fraction_mean: area.mean,
                area_fraction_sd: area.std_dev,
                point_count: e562_summary(&points).expect("a group has a field"),
            }
        })
        .collect()
}

impl SpecimenPhase {
    /// The row of `specimens.csv` ([`SPECIMEN_COLUMNS`]); empty cells where undefined.
    pub fn cells(&self) -> Vec<String> {
        let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
        let p = &self.point_count;
        vec![
            self.specimen.clone(),
            p.fields.to_string(),
            self.area_fraction_mean.to_string(),
            opt(self.area_fraction_sd),
            p.mean.to_string(),
            opt(p.std_dev),
            opt(p.ci95),
            opt(p.ci95.map(|c| p.mean - c)),
            opt(p.ci95.map(|c| p.mean + c)),
            opt(p.relative_accuracy_pct),
        ]
    }
}

/// The particle statistics of one specimen's fields: particles not touching a field's border,
/// pooled over its fields.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpecimenParticles {
    /// The specimen (as [`SpecimenOf`] places its images).
    pub specimen: String,
    /// Particles not touching their field's border, all fields.
    pub particles: usize,
    /// Those particles per square micrometre of the fields (`None` unless every field is
    /// calibrated).
    pub per_um2: Option<f64>,
    /// Their equivalent-circle diameters: 10th, 50th and 90th percentiles (`None`: no particle).
    pub equivalent_diameter_p10_p50_p90: Option<[f64; 3]>,
    /// `um` when every particle's diameter is calibrated, else `px`.
    pub diameter_unit: &'static str,
}

/// The columns [`SpecimenParticles::cells`] adds to [`SPECIMEN_COLUMNS`] in `specimens.csv`.
pub const SPECIMEN_PARTICLE_COLUMNS: [&str; 6] = [
    "particles",
    "particles_per_um2",
    "equivalent_diameter_p10",
    "equivalent_diameter_p50",
    "equivalent_diameter_p90",
    "equivalent_diameter_unit",
];

/// One particle of a field for [`specimen_particle_summaries`].
#[derive(Debug, Clone, PartialEq)]
pub struct FieldParticle {
    /// The field's file.
    pub file: String,
    /// Equivalent diameter, pixels.
    pub diameter_px: f64,
    /// Equivalent diameter, micrometres (`None`: uncalibrated).
    pub diameter_um: Option<f64>,
    /// Touches the field's border (left out: its size is unknown).
    pub touching_border: bool,
}

/// Pools the particles of each specimen's fields (`fields`: file and field area in square
/// micrometres, `None` when uncalibrated); specimens in name order, one per specimen of
/// `fields`.
pub fn specimen_particle_summaries(
    fields: &[(String, Option<f64>)],
    particles: &[FieldParticle],
    specimen_of: &SpecimenOf,
) -> Vec<SpecimenParticles> {
    type Group<'a> = (Vec<Option<f64>>, Vec<&'a FieldParticle>);
    let mut groups: std::collections::BTreeMap<String, Group> = Default::default();
    for (file, area) in fields {
        if let Some(specimen) = specimen_of.get(file) {
            groups.entry(specimen).or_default().0.push(*area);
        }
    }
    for p in particles.iter().filter(|p| !p.touching_border) {
        if let Some(g) = specimen_of.get(&p.file).and_then(|s| groups.get_mut(&s)) {
            g.1.push(p);
        }
    }
    groups
        .into_iter()
        .map(|(specimen, (areas, ps))| {
            let (mut d, diameter_unit) = diameters_of(&ps);
            d.sort_by(f64::total_cmp);
            let area: Option<f64> = areas.iter().copied().sum();
            SpecimenParticles {
                specimen,
                particles: ps.len(),
                per_um2: area.filter(|a| *a > 0.0).map(|a| ps.len() as f64 / a),
                equivalent_diameter_p10_p50_p90: (!d.is_empty())
                    .then(|| [0.1, 0.5, 0.9].map(|q| semvis_measures::phase::percentile(&d, q))),
                diameter_unit,
            }
        })
        .collect()
}

/// The equivalent diameters of `particles`: in micrometres (`um`) when every one is
/// calibrated, else in pixels (`px`).
fn diameters_of(particles: &[&FieldParticle]) -> (Vec<f64>, &'static str) {
    let calibrated = particles.iter().all(|p| p.diameter_um.is_some());
    let d = particles
        .iter()
        .map(|p| match (calibrated, p.diameter_um) {
            (true, Some(um)) => um,
            _ => p.diameter_px,
        })
        .collect();
    (d, if calibrated { "um" } else { "px" })
}

/// Per specimen (in name order), the equivalent diameters of its particles not touching a
/// field's border, and their unit (`um` or `px`, as [`specimen_particle_summaries`] gives them).
pub fn specimen_diameters(
    particles: &[FieldParticle],
    specimen_of: &SpecimenOf,
) -> std::collections::BTreeMap<String, (Vec<f64>, &'static str)> {
    let mut groups: std::collections::BTreeMap<String, Vec<&FieldParticle>> = Default::default();
    for p in particles.iter().filter(|p| !p.touching_border) {
        if let Some(specimen) = specimen_of.get(&p.file) {
            groups.entry(specimen).or_default().push(p);
        }
    }
    groups
        .into_iter()
        .map(|(specimen, ps)| (specimen, diameters_of(&ps)))
        .collect()
}

/// The [`FieldParticle`]s of particle-table rows ([`super::particles::PARTICLE_COLUMNS`]).
pub fn field_particles(rows: &[Vec<String>]) -> Vec<FieldParticle> {
    let col = |c: &str| {
        super::particles::PARTICLE_COLUMNS
            .iter()
            .position(|n| *n == c)
            .expect(c)
    };
    let (file, px, um, border) = (
        col("file"),
        col("equivalent_diameter_px"),
        col("equivalent_diameter_um"),
        col("touching_border"),
    );
    rows.iter()
        .map(|r| FieldParticle {
            file: r[file].clone(),
            diameter_px: r[px].parse().unwrap_or(f64::NAN),
            diameter_um: r[um].parse().ok(),
            touching_border: r[border] == "true",
        })
        .collect()
}

impl SpecimenParticles {
    /// The cells of [`SPECIMEN_PARTICLE_COLUMNS`]; empty where undefined.
    pub fn cells(&self) -> Vec<String> {
        let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
        let q = |i: usize| opt(self.equivalent_diameter_p10_p50_p90.map(|d| d[i]));
        vec![
            self.particles.to_string(),
            opt(self.per_um2),
            q(0),
            q(1),
            q(2),
            self.diameter_unit.to_string(),
        ]
    }
}

/// Warnings for specimens whose images differ in magnification (by more than 1 %) or detector:
/// such fields are not comparable. `images` are `(file, acquisition)` pairs.
pub fn acquisition_warnings(
    images: &[(String, semvis_image::acquisition::Acquisition)],
    specimen_of: &SpecimenOf,
) -> Vec<String> {
    let mut groups: std::collections::BTreeMap<String, Vec<&(String, _)>> = Default::default();
    for im in images {
        if let Some(specimen) = specimen_of.get(&im.0) {
            groups.entry(specimen).or_default().push(im);
        }
    }
    let mut out = Vec::new();
    for (specimen, ims) in groups {
        let mags: Vec<(&str, f64)> = ims
            .iter()
            .filter_map(|(f, a)| a.magnification.map(|m| (f.as_str(), m)))
            .collect();
        let (lo, hi) = mags.iter().fold((f64::INFINITY, 0.0f64), |(a, b), (_, m)| {
            (a.min(*m), b.max(*m))
        });
        if mags.len() > 1 && hi > lo * 1.01 {
            let list: Vec<String> = mags.iter().map(|(f, m)| format!("{f} {m}x")).collect();
            out.push(format!(
                "specimen {specimen}: its images differ in magnification ({})",
                list.join(", ")
            ));
        }
        let dets: Vec<(&str, &str)> = ims
            .iter()
            .filter_map(|(f, a)| a.detector.as_deref().map(|d| (f.as_str(), d)))
            .collect();
        if dets.iter().any(|(_, d)| *d != dets[0].1) {
            let list: Vec<String> = dets.iter().map(|(f, d)| format!("{f} {d}")).collect();
            out.push(format!(
                "specimen {specimen}: its images differ in detector ({})",
                list.join(", ")
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_group_by_specimen_and_follow_e562() {
        let f = |n: &str, a, p| (n.to_string(), a, p);
        let fields = [
            f("S2_a.tif", 0.30, 0.25),
            f("S1_a.tif", 0.10, 0.12),
            f("sub/S1-b.png", 0.20, 0.16),
            f("S1.c.tif", 0.15, 0.14),
        ];
        let s = specimen_phase_summaries(&fields, &SpecimenOf::prefix());
        assert_eq!(s.len(), 2);
        let s1 = &s[0];
        assert_eq!(s1.specimen, "S1");
        assert!((s1.area_fraction_mean - 0.15).abs() < 1e-12);
        // Area fractions 0.10, 0.20, 0.15: deviations -0.05, 0.05, 0: s = sqrt(0.005 / 2).
        assert!((s1.area_fraction_sd.unwrap() - 0.05).abs() < 1e-12);
        // Point fractions 0.12, 0.16, 0.14: mean 0.14, s = 0.02, t(0.975, 2) = 4.302653.
        let p = &s1.point_count;
        assert_eq!(p.fields, 3);
        assert!((p.mean - 0.14).abs() < 1e-12);
        let ci = 4.302653 * 0.02 / 3f64.sqrt();
        assert!((p.ci95.unwrap() - ci).abs() < 1e-6);
        let cells = s1.cells();
        assert_eq!(cells.len(), SPECIMEN_COLUMNS.len());
        let low: f64 = cells[7].parse().unwrap();
        assert!((low - (0.14 - ci)).abs() < 1e-6);
        // One field: no scatter, so no interval.
        let s2 = &s[1];
        assert_eq!((s2.specimen.as_str(), s2.point_count.fields), ("S2", 1));
        assert_eq!(s2.cells()[6], "");
    }

    #[test]
    fn particles_pool_over_a_specimens_fields_without_the_border_ones() {
        let p = |file: &str, px: f64, um: Option<f64>, border: bool| FieldParticle {
            file: file.into(),
            diameter_px: px,
            diameter_um: um,
            touching_border: border,
        };
        let fields = vec![
            ("S1_a.tif".to_string(), Some(100.0)),
            ("S1_b.tif".to_string(), Some(50.0)),
            ("S2_a.tif".to_string(), None),
            ("S3_a.tif".to_string(), Some(10.0)),
        ];
        let particles = vec![
            p("S1_a.tif", 10.0, Some(0.1), false),
            p("S1_a.tif", 20.0, Some(0.2), false),
            p("S1_b.tif", 30.0, Some(0.3), false),
            p("S1_b.tif", 99.0, Some(0.99), true),
            p("S2_a.tif", 4.0, None, false),
            p("S2_a.tif", 8.0, None, false),
        ];
        let s = specimen_particle_summaries(&fields, &particles, &SpecimenOf::prefix());
        assert_eq!(s.len(), 3);
        // S1: 3 interior particles over 150 µm²; diameters 0.1, 0.2, 0.3 µm: p10 = 0.1 + 0.2 *
        // 0.1 (NumPy's linear), p50 = 0.2, p90 = 0.2 + 0.8 * 0.1.
        assert_eq!((s[0].specimen.as_str(), s[0].particles), ("S1", 3));
        assert!((s[0].per_um2.unwrap() - 0.02).abs() < 1e-15);
        let [a, b, c] = s[0].equivalent_diameter_p10_p50_p90.unwrap();
        assert!((a - 0.12).abs() < 1e-12 && (b - 0.2).abs() < 1e-12 && (c - 0.28).abs() < 1e-12);
        assert_eq!(s[0].diameter_unit, "um");
        // S2 uncalibrated: pixels, no density; S3 no particles: empty cells.
        assert_eq!((s[1].diameter_unit, s[1].per_um2), ("px", None));
        assert_eq!(s[1].equivalent_diameter_p10_p50_p90.unwrap()[1], 6.0);
        assert_eq!(s[2].cells(), ["0", "0", "", "", "", "um"]);
    }

    #[test]
    fn differing_magnification_or_detector_within_a_specimen_is_warned() {
        use semvis_image::acquisition::Acquisition;
        let a = |mag: f64, det: &str| Acquisition {
            magnification: Some(mag),
            detector: Some(det.into()),
            ..Default::default()
        };
        let images = vec![
            ("S1_a.tif".to_string(), a(1000.0, "InLens")),
            ("S1_b.tif".to_string(), a(1005.0, "InLens")),
            ("S2_a.tif".to_string(), a(1000.0, "SE2")),
            ("S2_b.tif".to_string(), a(2000.0, "InLens")),
            ("S3_a.tif".to_string(), Acquisition::default()),
        ];
        let w = acquisition_warnings(&images, &SpecimenOf::prefix());
        // S1 within 1 %: nothing; S2 both; S3 says nothing to compare.
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].starts_with("specimen S2") && w[0].contains("S2_b.tif 2000x"));
        assert!(w[1].contains("detector") && w[1].contains("S2_a.tif SE2"));
    }
}
