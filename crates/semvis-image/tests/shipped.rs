//! The synthetic micrographs in data/micrographs/ are exactly what the generator makes, and read
//! back with their databar removed and their pixel size.

use semvis_image::micrograph::{micrograph_grey, shipped};
use semvis_image::{read_height_field, CropMethod, CropSpec, ReadOptions};
use std::path::PathBuf;

#[test]
fn shipped_micrographs_match_the_generator() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/micrographs");
    let list = shipped();
    assert_eq!(list.len(), 4);
    for (name, spec, _) in list {
        let p = dir.join(name);
        let meta = std::fs::metadata(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(meta.len() < 200_000, "{name} stays small");
        let full = read_height_field(
            &p,
            &ReadOptions {
                crop: CropSpec::None,
                ..Default::default()
            },
        )
        .unwrap();
        let grey = micrograph_grey(&spec).unwrap().mapv(f32::from);
        // Exact but for rounding: an FFT on another CPU may move a value across a .5 boundary.
        assert_eq!(full.heights.dim(), grey.dim(), "{name}");
        let diff: Vec<f32> = full
            .heights
            .iter()
            .zip(&grey)
            .map(|(a, b)| (a - b).abs())
            .collect();
        let off = diff.iter().filter(|&&d| d > 0.0).count();
        assert!(
            diff.iter().all(|&d| d <= 1.0) && off * 1000 <= diff.len(),
            "{name}: {off} grey levels differ; regenerate with the make_micrographs example"
        );
        let f = read_height_field(&p, &ReadOptions::default()).unwrap();
        assert_eq!((f.width(), f.height()), (spec.cols, spec.rows), "{name}");
        let want = if spec.databar_rows > 0 {
            CropMethod::Detected
        } else {
            CropMethod::None
        };
        assert_eq!(f.provenance.crop.method, want, "{name}");
        match spec.pixel_size_m {
            Some(px) => assert!((f.pixel_size_m.unwrap() - px).abs() / px < 1e-8, "{name}"),
            None => assert_eq!(f.pixel_size_m, None, "{name}"),
        }
    }
}
