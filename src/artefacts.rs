//! The carbide artefact study of `make validate`: synthetic micrographs (1024 x 768 pixels of
//! 20 nm) with one SEM artefact each, and combined, whose carbide mask is known
//! ([`crate::image::carbides`]); the plain Otsu threshold and the carbide preset measured on them
//! against the truth, beside the peer pipelines of the comparison harness
//! (`benches/peers/carbide.py`, scikit-image) when their results are given.
//!
//! Errors are area-fraction points (measured - true) and particle-count per cent against the
//! particles placed (for recipes that split touching particles, against the clusters' members).

use crate::image::carbides::CarbideSpec;
use crate::image::micrograph::BitDepth;
use crate::measures::phase::{phase_analysis, PhaseOptions, Split};
use crate::pipeline::AnalyzeOptions;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One image of the study: its name, what it shows, and how it is made.
#[derive(Debug, Clone)]
pub struct ArtefactCase {
    /// File stem.
    pub name: &'static str,
    /// The artefacts, in words.
    pub artefacts: &'static str,
    /// The generator's settings.
    pub spec: CarbideSpec,
}

/// Shot noise of the noisy images (share of full scale at full signal; about 20 grey levels of
/// 255 on the matrix, a contrast-to-noise ratio near 6).
pub const STUDY_NOISE: f64 = 0.15;

/// The study's images.
pub fn artefact_cases() -> Vec<ArtefactCase> {
    let base = |fraction: f64, seed: u64| CarbideSpec {
        rows: 768,
        cols: 1024,
        fraction,
        seed,
        noise: 0.01,
        ..CarbideSpec::default()
    };
    let noisy = |fraction, seed| CarbideSpec {
        noise: STUDY_NOISE,
        ..base(fraction, seed)
    };
    vec![
        ArtefactCase {
            name: "clean_03",
            artefacts: "clean, 3 %",
            spec: base(0.03, 11),
        },
        ArtefactCase {
            name: "clean_25",
            artefacts: "clean, 25 %",
            spec: base(0.25, 12),
        },
        ArtefactCase {
            name: "noise_01",
            artefacts: "noise, 1 %",
            spec: noisy(0.01, 13),
        },
        ArtefactCase {
            name: "noise_25",
            artefacts: "noise, 25 %",
            spec: noisy(0.25, 14),
        },
        ArtefactCase {
            name: "gradient_03",
            artefacts: "gradient 40 % + noise, 3 %",
            spec: CarbideSpec {
                gradient: 0.4,
                ..noisy(0.03, 15)
            },
        },
        ArtefactCase {
            name: "vignette_10",
            artefacts: "vignette 30 % + noise, 10 %",
            spec: CarbideSpec {
                vignette: 0.3,
                ..noisy(0.10, 16)
            },
        },
        ArtefactCase {
            name: "touching_10",
            artefacts: "touching clusters + noise, 10 %",
            spec: CarbideSpec {
                touching: 0.3,
                ..noisy(0.10, 17)
            },
        },
        ArtefactCase {
            name: "large_20",
            artefacts: "6 large particles (60-140 px), 20 %",
            spec: CarbideSpec {
                large: 6,
                noise: 0.05,
                ..base(0.20, 18)
            },
        },
        ArtefactCase {
            name: "rims_05",
            artefacts: "SE rims, 5 %",
            spec: CarbideSpec {
                edge_rims: 1.0,
                noise: 0.05,
                ..base(0.05, 19)
            },
        },
        ArtefactCase {
            name: "combined_05",
            artefacts: "gradient, vignette, noise, touching, 5 %",
            spec: CarbideSpec {
                gradient: 0.4,
                vignette: 0.3,
                touching: 0.3,
                ..noisy(0.05, 20)
            },
        },
        ArtefactCase {
            name: "combined_rims_05",
            artefacts: "gradient, vignette, noise, SE rims, 5 %",
            spec: CarbideSpec {
                gradient: 0.4,
                vignette: 0.3,
                edge_rims: 1.0,
                ..noisy(0.05, 21)
            },
        },
    ]
}

/// Writes the study's micrographs into `dir` (`<name>.tif`, 8-bit, FEI databar and metadata,
/// 20 nm pixels) and `truth.csv` (`file,artefacts,area_fraction,particles,members`); returns the
/// image paths.
pub fn write_artefact_set(dir: &Path) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut truth = String::from("file,artefacts,area_fraction,particles,members\n");
    let mut paths = Vec::new();
    for case in artefact_cases() {
        let [tif, _] = crate::pipeline::write_carbide_micrograph(
            dir,
            case.name,
            &case.spec,
            BitDepth::Eight,
            Some(20e-9),
            semvis_image::micrograph::DatabarStyle::FeiBand,
        )
        .map_err(|e| e.to_string())?;
        // The per-image truth CSV is folded into one table.
        let single = tif.with_extension("truth.csv");
        let (_, t) = crate::image::carbides::carbide_mask(&case.spec).map_err(|e| e.to_string())?;
        std::fs::remove_file(&single).map_err(|e| format!("{}: {e}", single.display()))?;
        let _ = writeln!(
            truth,
            "{}.tif,\"{}\",{},{},{}",
            case.name,
            case.artefacts.replace('"', "\"\""),
            t.area_fraction,
            t.particles,
            t.members
        );
        paths.push(tif);
    }
    crate::output::write_atomic(dir.join("truth.csv"), truth.as_bytes())
        .map_err(|e| format!("{}: {e}", dir.join("truth.csv").display()))?;
    Ok(paths)
}

/// One recipe's result on one image.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Measured {
    /// Area fraction, 0..1.
    pub area_fraction: f64,
    /// Particles counted.
    pub particles: usize,
    /// Whether the recipe splits touching particles (its count is scored against the members).
    #[serde(default)]
    pub splits: bool,
}

/// The truth of one image and what each recipe measured.
#[derive(Debug, Clone)]
pub struct ArtefactRow {
    /// The case.
    pub case: ArtefactCase,
    /// True area fraction.
    pub area_fraction: f64,
    /// Particles placed (a cluster once).
    pub particles: usize,
    /// Particles with each cluster counted by its members.
    pub members: usize,
    /// Recipe name -> result, in column order.
    pub measured: Vec<(String, Option<Measured>)>,
}

impl ArtefactRow {
    /// Area-fraction error of a result, points.
    pub fn error_pp(&self, m: &Measured) -> f64 {
        100.0 * (m.area_fraction - self.area_fraction)
    }

    /// Count error of a result, per cent.
    pub fn count_error_pct(&self, m: &Measured) -> f64 {
        let truth = if m.splits {
            self.members
        } else {
            self.particles
        };
        100.0 * (m.particles as f64 - truth as f64) / truth.max(1) as f64
    }
}

/// The peer pipelines' results: `{"pipelines": [names], "results": {"<file>": {"<name>":
/// {"area_fraction": .., "particles": .., "splits": ..}}}}`, as `benches/peers/carbide.py`
/// writes them.
#[derive(Debug, Clone, Default, serde::Deserialize)]
pub struct PeerResults {
    /// Column order.
    pub pipelines: Vec<String>,
    /// Per image file, per pipeline.
    pub results: std::collections::BTreeMap<String, std::collections::BTreeMap<String, Measured>>,
}

/// Plain Otsu and the carbide preset on every image of the set in `dir` (written by
/// [`write_artefact_set`]), with the peers' columns after them.
pub fn run_artefact_study(dir: &Path, peers: &PeerResults) -> Result<Vec<ArtefactRow>, String> {
    let carbide = PhaseOptions {
        preprocess: AnalyzeOptions::carbide().preprocess(),
        ..PhaseOptions::default()
    };
    let recipes = [
        ("semvis Otsu", PhaseOptions::default()),
        ("semvis --preset carbide", carbide),
    ];
    let mut rows = Vec::new();
    for case in artefact_cases() {
        let file = format!("{}.tif", case.name);
        let path = dir.join(&file);
        // Read as `semvis phase` reads it: the databar cropped by the metadata.
        let field = crate::image::read_height_field(&path, &Default::default()).map_err(|e| {
            format!(
                "{}: {e} (write the set with `semvis synth --artefact-set DIR`)",
                path.display()
            )
        })?;
        let z = field.heights;
        let (_, truth) =
            crate::image::carbides::carbide_mask(&case.spec).map_err(|e| e.to_string())?;
        let mut measured = Vec::new();
        for (name, options) in &recipes {
            let r = phase_analysis(&z, field.pixel_size_m, options)
                .map_err(|e| format!("{}: {name}: {e}", path.display()))?;
            measured.push((
                name.to_string(),
                Some(Measured {
                    area_fraction: r.area_fraction,
                    particles: r.particles.count,
                    splits: options.preprocess.split != Split::None,
                }),
            ));
        }
        for p in &peers.pipelines {
            let got = peers.results.get(&file).and_then(|r| r.get(p)).cloned();
            measured.push((p.clone(), got));
        }
        rows.push(ArtefactRow {
            case,
            area_fraction: truth.area_fraction,
            particles: truth.particles,
            members: truth.members,
            measured,
        });
    }
    Ok(rows)
}

/// The study as a Markdown section: one row per image, per recipe the area-fraction error
/// (points) and the count error (per cent), and the worst absolute errors per recipe.
pub fn artefact_markdown(rows: &[ArtefactRow], command: &str) -> String {
    let mut md = String::from("\n## Carbide measurement on SEM artefacts\n\n");
    let _ = writeln!(
        md,
        "Made by `{command}`. {} synthetic carbide micrographs (1024x768 pixels of 20 nm, 8 bit, \
         FEI databar) with a known mask, each artefact alone and combined (generator: \
         `semvis::image::carbides`, noise {STUDY_NOISE} of full scale, gradient 40 % of the phase \
         contrast, vignette 30 %). Per recipe: area-fraction error, points (measured - true), / \
         particle-count error, %: against the particles placed, or for recipes that split \
         touching particles against the clusters' members. The scikit-image columns are \
         `benches/peers/carbide.py` (whole pipelines as a metallurgist would write them; times in \
         `benches/peers/RESULTS.md`).\n",
        rows.len()
    );
    let names: Vec<&str> = rows
        .first()
        .map(|r| r.measured.iter().map(|(n, _)| n.as_str()).collect())
        .unwrap_or_default();
    let _ = write!(md, "| image | true % | particles (members) |");
    for n in &names {
        let _ = write!(md, " {n} |");
    }
    let _ = write!(md, "\n| --- | --- | --- |");
    for _ in &names {
        let _ = write!(md, " --- |");
    }
    md.push('\n');
    let mut worst = vec![(0.0f64, 0.0f64, 0.0f64); names.len()];
    for r in rows {
        let _ = write!(
            md,
            "| {} | {:.2} | {} ({}) |",
            r.case.artefacts,
            100.0 * r.area_fraction,
            r.particles,
            r.members
        );
        for (i, (_, m)) in r.measured.iter().enumerate() {
            match m {
                Some(m) => {
                    let (e, c) = (r.error_pp(m), r.count_error_pct(m));
                    let _ = write!(md, " {e:+.2} / {c:+.0} % |");
                    let rims = r.case.spec.edge_rims > 0.0;
                    let w = &mut worst[i];
                    if rims {
                        w.1 = w.1.max(e.abs());
                    } else {
                        w.0 = w.0.max(e.abs());
                        if r.case.spec.noise >= STUDY_NOISE && r.case.spec.touching == 0.0 {
                            w.2 = w.2.max(c.abs());
                        }
                    }
                }
                None => md.push_str(" - |"),
            }
        }
        md.push('\n');
    }
    let _ = write!(md, "| worst without rims, points | | |");
    for w in &worst {
        let _ = write!(md, " {:.2} |", w.0);
    }
    let _ = write!(md, "\n| worst with rims, points | | |");
    for w in &worst {
        let _ = write!(md, " {:.2} |", w.1);
    }
    let _ = write!(
        md,
        "\n| worst count error, noisy images without clusters, % | | |"
    );
    for w in &worst {
        let _ = write!(md, " {:.0} |", w.2);
    }
    md.push_str("\n\n");
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scores_are_against_placed_particles_or_members() {
        let row = ArtefactRow {
            case: artefact_cases().remove(0),
            area_fraction: 0.03,
            particles: 100,
            members: 150,
            measured: vec![],
        };
        let plain = Measured {
            area_fraction: 0.035,
            particles: 110,
            splits: false,
        };
        assert!((row.error_pp(&plain) - 0.5).abs() < 1e-9);
        assert!((row.count_error_pct(&plain) - 10.0).abs() < 1e-9);
        let split = Measured {
            splits: true,
            ..plain
        };
        assert!((row.count_error_pct(&split) + 26.666_666).abs() < 1e-3);
    }
}
