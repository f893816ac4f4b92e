//! The demo set of `make demo`: a small lab's carbide micrographs with a known answer. Eight
//! laser-hardened specimens ([`DEMO_PROCESS`], carbide content after the ground-truth study's
//! law, [`demo_carbide_pct`]), three fields each, 768 x 576 pixels of 20 nm with an
//! FEI databar and metadata (L01, L03, ...) or a Zeiss data zone and CZ_SEM records (L02, L04,
//! ...), 8- and 16-bit in turn, with the artefacts of a good lab image
//! (shot noise, a mild illumination gradient and vignetting, some touching particles), and a
//! specimens table with the process parameters and the true carbide content.

use semvis_image::carbides::{carbide_mask, CarbideSpec};
use semvis_image::micrograph::{BitDepth, DatabarStyle};
use std::fmt::Write as _;
use std::path::Path;

/// The demo specimens' laser-hardening temperature (°C) and speed (mm/s), spread over the
/// ground-truth study's ranges so that a model can tell the two apart.
pub const DEMO_PROCESS: [(f64, f64); 8] = [
    (1000.0, 2.0),
    (1100.0, 4.0),
    (1200.0, 3.0),
    (1300.0, 5.0),
    (1400.0, 2.0),
    (1000.0, 5.0),
    (1200.0, 4.0),
    (1300.0, 3.0),
];

/// The demo specimens' carbide content, percent: the ground-truth study's law
/// ([`crate::validation::study_specimens`]: 22.5 - 0.06 (T - 1200) + 3.5 (v - 3.5)) and a
/// specimen-to-specimen scatter of a few points.
pub fn demo_carbide_pct(k: usize) -> f64 {
    const SCATTER: [f64; 8] = [1.2, -0.8, 2.1, -1.5, 0.4, -2.2, 0.9, 1.6];
    let (t, v) = DEMO_PROCESS[k];
    (22.5 - 0.06 * (t - 1200.0) + 3.5 * (v - 3.5) + SCATTER[k]).clamp(5.0, 40.0)
}
/// Fields (micrographs) per specimen.
pub const DEMO_FIELDS: usize = 3;

/// The micrograph of field `j` of a specimen of `fraction` (0..1) whose particles have a median
/// equivalent diameter of `median_px`, with a good lab image's artefacts.
fn field_spec(fraction: f64, median_px: f64, seed: u64) -> CarbideSpec {
    CarbideSpec {
        rows: 576,
        cols: 768,
        fraction,
        median_diameter_px: median_px,
        seed,
        noise: 0.05,
        gradient: 0.15,
        vignette: 0.1,
        touching: 0.1,
        ..CarbideSpec::default()
    }
}

/// What [`write_demo_lab`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoSet {
    /// The micrographs, in order (`L01_a.tif`, ..., in `micrographs/`).
    pub micrographs: Vec<String>,
    /// Per specimen: name and true carbide content, percent (the mean of its fields' exact area
    /// fractions).
    pub specimens: Vec<(String, f64)>,
}

/// Writes the demo set into `dir`: the micrographs into `dir/micrographs/`, `specimens.csv` (`specimen,
/// x1_temperature_c, x2_speed_mm_s, x6_carbides, true_carbide_pct`; x6 as most of the article's
/// Table 3 specimens, so that its models apply) and `truth.csv` (per field: file, specimen,
/// true area fraction, particles placed). Deterministic.
pub fn write_demo_lab(dir: &Path) -> Result<DemoSet, String> {
    use rayon::prelude::*;
    let mut jobs = Vec::new();
    for (k, &(temperature, _)) in DEMO_PROCESS.iter().enumerate() {
        for j in 0..DEMO_FIELDS {
            // Fields of one specimen differ a little, as real fields do.
            let jitter = [0.97, 1.0, 1.03][j % 3];
            let fraction = (demo_carbide_pct(k) / 100.0 * jitter).clamp(0.02, 0.5);
            let median = 7.0 + 4.0 * (temperature - 1000.0) / 400.0;
            let name = format!("L{:02}", k + 1);
            let stem = format!("{name}_{}", (b'a' + j as u8) as char);
            let bits = if (k + j) % 2 == 0 {
                BitDepth::Eight
            } else {
                BitDepth::Sixteen
            };
            let seed = 500 + (k * 10 + j) as u64;
            // Two instruments in the lab: odd specimens on the FEI, even ones on the Zeiss.
            let style = if k % 2 == 0 {
                DatabarStyle::FeiBand
            } else {
                DatabarStyle::ZeissBox
            };
            jobs.push((stem, name, field_spec(fraction, median, seed), bits, style));
        }
    }
    let images = dir.join("micrographs");
    let truths: Vec<(String, String, f64, usize)> = jobs
        .par_iter()
        .map(|(stem, name, spec, bits, style)| {
            let [_, truth_csv] = crate::pipeline::write_carbide_micrograph(
                &images,
                stem,
                spec,
                *bits,
                Some(20e-9),
                *style,
            )
            .map_err(|e| e.to_string())?;
            let _ = std::fs::remove_file(truth_csv);
            let (_, truth) = carbide_mask(spec).map_err(|e| e.to_string())?;
            Ok((
                format!("{stem}.tif"),
                name.clone(),
                truth.area_fraction,
                truth.particles,
            ))
        })
        .collect::<Result<_, String>>()?;
    let mut truth = String::from("file,specimen,true_area_fraction,particles\n");
    for (file, specimen, fraction, particles) in &truths {
        let _ = writeln!(truth, "{file},{specimen},{fraction},{particles}");
    }
    let mut table =
        String::from("specimen,x1_temperature_c,x2_speed_mm_s,x6_carbides,true_carbide_pct\n");
    let mut per = Vec::new();
    for (k, &(temperature, speed)) in DEMO_PROCESS.iter().enumerate() {
        let name = format!("L{:02}", k + 1);
        let mine: Vec<f64> = truths.iter().filter(|t| t.1 == name).map(|t| t.2).collect();
        let pct = 100.0 * mine.iter().sum::<f64>() / mine.len() as f64;
        let _ = writeln!(
            table,
            "{name},{temperature},{speed},85,{}",
            (pct * 1000.0).round() / 1000.0
        );
        per.push((name, pct));
    }
    let write = |name: &str, text: &str| {
        let path = dir.join(name);
        crate::output::write_atomic(&path, text.as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))
    };
    write("truth.csv", &truth)?;
    write("specimens.csv", &table)?;
    Ok(DemoSet {
        micrographs: truths.into_iter().map(|t| t.0).collect(),
        specimens: per,
    })
}
