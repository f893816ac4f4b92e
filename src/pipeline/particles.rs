//! The particle table as CSV (`semvis phase --particles`): one row per particle of
//! [`semvis_measures::particles::particle_table`], lengths in pixels and, when the pixel size
//! is known, in micrometres.

use semvis_measures::particles::Particle;

/// The columns of a particle table.
pub const PARTICLE_COLUMNS: [&str; 19] = [
    "file",
    "id",
    "centroid_x_px",
    "centroid_y_px",
    "centroid_x_um",
    "centroid_y_um",
    "area_px",
    "area_um2",
    "equivalent_diameter_px",
    "equivalent_diameter_um",
    "feret_max_px",
    "feret_max_um",
    "feret_min_px",
    "feret_min_um",
    "aspect_ratio",
    "perimeter_px",
    "perimeter_um",
    "circularity",
    "touching_border",
];

/// The rows of `particles` of image `file` (`pixel_size_m`: metres per pixel, if known; the
/// micrometre cells are empty otherwise).
pub fn particle_rows(
    file: &str,
    pixel_size_m: Option<f64>,
    particles: &[Particle],
) -> Vec<Vec<String>> {
    let um = pixel_size_m.map(|p| p * 1e6);
    let scaled = |v: f64, power: i32| um.map_or(String::new(), |u| (v * u.powi(power)).to_string());
    particles
        .iter()
        .map(|p| {
            vec![
                file.to_string(),
                p.id.to_string(),
                p.centroid_x_px.to_string(),
                p.centroid_y_px.to_string(),
                scaled(p.centroid_x_px, 1),
                scaled(p.centroid_y_px, 1),
                p.area_px.to_string(),
                scaled(p.area_px as f64, 2),
                p.equivalent_diameter_px.to_string(),
                scaled(p.equivalent_diameter_px, 1),
                p.feret_max_px.to_string(),
                scaled(p.feret_max_px, 1),
                p.feret_min_px.to_string(),
                scaled(p.feret_min_px, 1),
                p.aspect_ratio.to_string(),
                p.perimeter_px.to_string(),
                scaled(p.perimeter_px, 1),
                p.circularity.map_or(String::new(), |c| c.to_string()),
                p.touching_border.to_string(),
            ]
        })
        .collect()
}

/// The CSV bytes of particle `rows` (see [`particle_rows`]) under [`PARTICLE_COLUMNS`].
pub fn particles_csv(rows: &[Vec<String>]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(PARTICLE_COLUMNS).expect("in memory");
    for r in rows {
        w.write_record(r).expect("in memory");
    }
    w.into_inner().expect("in memory")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_scale_lengths_and_areas_and_quote_names() {
        let m = ndarray::Array2::from_shape_fn((6, 6), |(y, x)| {
            (1..4).contains(&y) && (1..4).contains(&x)
        });
        let t = semvis_measures::particles::particle_table(&m);
        let rows = particle_rows("a, \"b\".tif", Some(2e-8), &t.particles);
        assert_eq!(rows.len(), 1);
        let r = &rows[0];
        assert_eq!(r.len(), PARTICLE_COLUMNS.len());
        let col = |c: &str| &r[PARTICLE_COLUMNS.iter().position(|n| *n == c).unwrap()];
        assert_eq!(col("area_px"), "9");
        // 9 px of (0.02 µm)^2.
        assert!((col("area_um2").parse::<f64>().unwrap() - 9.0 * 4e-4).abs() < 1e-15);
        assert!((col("perimeter_um").parse::<f64>().unwrap() - 8.0 * 0.02).abs() < 1e-15);
        assert_eq!(col("touching_border"), "false");
        let text = String::from_utf8(particles_csv(&rows)).unwrap();
        assert!(text.contains("\"a, \"\"b\"\".tif\",1,"), "{text}");
        let bare = particle_rows("x", None, &t.particles);
        assert_eq!(bare[0][7], "", "no µm² without a pixel size");
    }
}
