//! The stages of one image, each a function returning its part of the record: read -> network ->
//! measures -> fractal -> figures (see the module docs of [`crate::pipeline`]).

use super::options::{image_seed, AnalyzeOptions};
use super::record::{
    Features, FractalInfo, ImageInfo, ImageResult, NetworkInfo, Stage, StageError, Timings,
};
use crate::figures;
use semvis_fractal::{
    box_dimension, differential_box_counting, surface_hurst, BoxOptions, Estimator, HurstOptions,
    Order,
};
use semvis_image::{height_field_from_bytes, read_image_bytes, HeightField, ReadOptions};
use semvis_measures::particles::LabelledParticles;
use semvis_measures::phase::{
    phase_analysis, phase_analysis_with_particles, PhaseError, PhaseOptions, PhaseReport,
    PhaseThreshold, Preprocess,
};
use semvis_measures::triads::undirected_census_from_triangles;
use semvis_measures::{extreme_number, measure, ExtremeNumber};
use semvis_visibility::graph::Csr;
use semvis_visibility::network::{Algorithm, PairStats, Terrain};
use semvis_visibility::nodes::{Node, NodeSpec};
use std::cell::Cell;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

/// Where an image's figures and edge list go: the output folder and the file stem.
#[derive(Debug, Clone, Copy)]
pub struct OutputPlace<'a> {
    /// Output folder.
    pub dir: &'a Path,
    /// File stem of this image's files (`<stem>.surface.png`, `<stem>.edges`).
    pub stem: &'a str,
}

/// Analyses one micrograph with the seed of its file name (see [`image_seed`]); no files written.
pub fn analyze_image(path: &Path, options: &AnalyzeOptions) -> Result<ImageResult, StageError> {
    let name = file_name(path);
    analyze_image_named(path, &name, None, options)
}

/// Analyses one micrograph called `name` (which gives its seed); with `out`, writes its figures
/// and edge list there when the options ask for them.
pub fn analyze_image_named(
    path: &Path,
    name: &str,
    out: Option<OutputPlace>,
    options: &AnalyzeOptions,
) -> Result<ImageResult, StageError> {
    options
        .validate()
        .map_err(|e| StageError::new(Stage::Read, path, e))?;
    let bytes = read_image_bytes(path, options.max_pixels)
        .map_err(|e| StageError::new(Stage::Read, path, e))?;
    analyze_bytes(path, &bytes, name, out, options)
}

/// Analyses a micrograph already in memory (`path` names it in messages and is where sidecar
/// metadata is looked for). The options must have passed [`AnalyzeOptions::validate`].
pub fn analyze_bytes(
    path: &Path,
    bytes: &[u8],
    name: &str,
    out: Option<OutputPlace>,
    options: &AnalyzeOptions,
) -> Result<ImageResult, StageError> {
    analyze_bytes_reusing(path, bytes, name, out, options, None)
}

/// [`analyze_bytes`], taking from `previous` (the result of the same input and options but for
/// `stages`, by this build) the stages it ran instead of running them again; the result lists
/// them in `reused_stages`.
pub fn analyze_bytes_reusing(
    path: &Path,
    bytes: &[u8],
    name: &str,
    out: Option<OutputPlace>,
    options: &AnalyzeOptions,
    previous: Option<&ImageResult>,
) -> Result<ImageResult, StageError> {
    // A panic in a stage (a bug) fails this image at that stage; the batch goes on.
    let stage = Cell::new(Stage::Read);
    let run = std::panic::AssertUnwindSafe(|| {
        run_stages(path, bytes, name, out, options, previous, &stage)
    });
    match std::panic::catch_unwind(run) {
        Ok(r) => r,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(StageError::new(
                stage.get(),
                path,
                format!("internal error (a bug in semvis; please report it): {what}"),
            ))
        }
    }
}

fn run_stages(
    path: &Path,
    bytes: &[u8],
    name: &str,
    out: Option<OutputPlace>,
    options: &AnalyzeOptions,
    previous: Option<&ImageResult>,
    stage: &Cell<Stage>,
) -> Result<ImageResult, StageError> {
    let t_all = Instant::now();
    let seed = image_seed(options.seed, name);
    let mut timings = Timings::default();
    let stages = options.stages;
    let mut reused: Vec<String> = Vec::new();
    // Each stage's errors carry its name.
    let at = |s: Stage| move |e: String| StageError::new(s, path, e);

    stage.set(Stage::Read);
    let t = Instant::now();
    let field = read_stage(path, bytes, options).map_err(at(Stage::Read))?;
    let mut image = ImageInfo::from(&field);
    timings.read_s = t.elapsed().as_secs_f64();

    // The figures draw the network itself, which a result file does not hold: with them the
    // network is built again.
    let figures = stages.has("figures") && options.figures && out.is_some();
    let earlier_network = previous
        .filter(|p| !figures && p.features.ran.has("measures"))
        .and_then(|p| Some((p.network.clone()?, p)));
    stage.set(Stage::Network);
    let t = Instant::now();
    let net = if stages.has("network") && earlier_network.is_none() {
        Some(network_stage(&field, options, seed).map_err(at(Stage::Network))?)
    } else {
        None
    };
    timings.network_s = t.elapsed().as_secs_f64();

    // The floating-point stages run on one thread, so their sums do not depend on --jobs.
    let single = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| StageError::new(Stage::Measures, path, e))?;

    stage.set(Stage::Measures);
    let t = Instant::now();
    let (network, extrema) = match (&net, earlier_network) {
        (Some(net), _) => {
            let (n, e) = single.install(|| measures_stage(&field, net, options));
            (Some(n), Some(e))
        }
        (None, Some((network, p))) if stages.has("network") => {
            reused.extend(["network".to_string(), "measures".to_string()]);
            let e = ExtremeNumber {
                total: p.features.extreme_number,
                maxima: p.features.extrema_maxima,
                minima: p.features.extrema_minima,
            };
            (Some(network), Some(e))
        }
        _ => (None, None),
    };
    timings.measures_s = t.elapsed().as_secs_f64();

    stage.set(Stage::Fractal);
    let t = Instant::now();
    let earlier_fractal = previous.and_then(|p| p.fractal.clone());
    let fractal = if !stages.has("fractal") {
        None
    } else if let (Some(f), Some(p)) = (earlier_fractal, previous) {
        reused.push("fractal".into());
        // Its warnings: the earlier ones that neither the read stage (run again) nor the phase
        // raised.
        let phase_warnings = p
            .phase
            .as_ref()
            .map(|ph| ph.warnings.clone())
            .unwrap_or_default();
        let mine: Vec<String> = p
            .image
            .warnings
            .iter()
            .filter(|w| !image.warnings.contains(w) && !phase_warnings.contains(w))
            .cloned()
            .collect();
        image.warnings.extend(mine);
        Some(f)
    } else {
        Some(
            single
                .install(|| fractal_stage(&field, options, &mut image.warnings))
                .map_err(at(Stage::Fractal))?,
        )
    };
    timings.fractal_s = t.elapsed().as_secs_f64();

    stage.set(Stage::Texture);
    let t = Instant::now();
    let texture = if !stages.has("texture") {
        None
    } else if let Some(earlier) = previous
        .filter(|_| !figures)
        .and_then(|p| p.texture.clone())
    {
        // With figures the PSD is drawn, which a result file does not hold: measured again.
        reused.push("texture".into());
        Some(earlier)
    } else {
        Some(
            single
                .install(|| texture_stage(&field, options))
                .map_err(at(Stage::Texture))?,
        )
    };
    timings.texture_s = t.elapsed().as_secs_f64();

    // After the fractal stage, which names a blank (constant) image first; its time counts to the
    // measures.
    stage.set(Stage::Measures);
    let t = Instant::now();
    // With figures the overlay needs the particle table itself: the phase is measured again.
    let earlier_phase = previous
        .filter(|p| !figures && p.features.ran.has("phase"))
        .and_then(|p| Some((p.phase.clone()?, p.particles_file.clone())));
    let (phase, phase_particles, earlier_particles) = if !stages.has("phase") {
        (None, None, None)
    } else if let Some((phase, file)) = earlier_phase {
        reused.push("phase".into());
        image.warnings.extend(phase.warnings.iter().cloned());
        (Some(phase), None, file)
    } else {
        // Without the fractal stage, Otsu's threshold of the phase's own (the box counting's
        // is the same histogram's).
        let box_threshold = fractal.as_ref().and_then(|f| f.box_threshold);
        let (phase, table) = phase_stage(&field, options, box_threshold, out.is_some())
            .map_err(at(Stage::Measures))?;
        image.warnings.extend(phase.warnings.iter().cloned());
        (Some(phase), table, None)
    };
    timings.measures_s += t.elapsed().as_secs_f64();

    stage.set(Stage::Figures);
    let t = Instant::now();
    let mut particles_file = earlier_particles;
    let (mut figure_files, mut edge_list) = (Vec::new(), None);
    if let (Some(place), Some(table)) = (out, &phase_particles) {
        // The particles as counted, for the table and the overlay.
        let file_name = format!("{}.particles.csv", place.stem);
        let file = place.dir.join(&file_name);
        let rows = super::particles::particle_rows(name, field.pixel_size_m, &table.particles);
        crate::output::write_atomic(&file, &super::particles::particles_csv(&rows))
            .map_err(|e| StageError::write(&file, &e))?;
        particles_file = Some(file_name);
        if let (true, Some(net), Some(fractal), Some(phase)) = (figures, &net, &fractal, &phase) {
            (figure_files, edge_list) = figures_stage(
                path,
                place,
                options,
                seed,
                net,
                fractal,
                (&field, phase, table),
            )?;
        }
    }
    if let (true, Some(place), Some(t)) = (figures, out, &texture) {
        let name = format!("{}.psd.png", place.stem);
        let title = format!(
            "{}: radial PSD ({} levelling)",
            file_name(path),
            t.texture.levelling
        );
        figures::psd_loglog(
            &t.radial_psd,
            (t.psd_band[0], t.psd_band[1]),
            fractal.as_ref().map(|f| f.d3),
            &t.lateral_unit,
            &place.dir.join(&name),
            &title,
        )
        .map_err(|e| match e {
            figures::FigureError::Write { path, cause } => StageError::write(&path, &cause),
            other => StageError::new(Stage::Figures, path, other),
        })?;
        figure_files.push(name);
    }
    timings.figures_s = t.elapsed().as_secs_f64();
    timings.total_s = t_all.elapsed().as_secs_f64();

    let features = Features::new(
        &image,
        network.as_ref(),
        extrema,
        fractal.as_ref(),
        phase.as_ref(),
        texture.is_some(),
    );
    Ok(ImageResult {
        image_seed: seed,
        image,
        network,
        fractal,
        features,
        phase,
        texture,
        figures: figure_files,
        edge_list,
        particles_file,
        timings,
        reused_stages: reused,
    })
}

/// Texture: the ISO 25178-2 parameters and the radial PSD of the full-resolution field after the
/// batch's form removal (`texture_level`), lengths in µm when calibrated.
pub fn texture_stage(
    field: &HeightField,
    options: &AnalyzeOptions,
) -> Result<semvis_fractal::SurfaceTexture, String> {
    semvis_fractal::surface_texture(&field.heights, field.pixel_size_m, options.texture_level)
        .map_err(|e| format!("surface texture: {e}"))
}

/// Read: decodes, calibrates and crops the micrograph at full resolution (optionally levelled).
pub fn read_stage(
    path: &Path,
    bytes: &[u8],
    options: &AnalyzeOptions,
) -> Result<HeightField, String> {
    let read = ReadOptions {
        page: options.page,
        crop: options.crop,
        resample: None,
        level: options.level,
        max_pixels: options.max_pixels,
        pixel_size_m: options.pixel_size_m,
    };
    height_field_from_bytes(path, bytes, &read).map_err(|e| e.to_string())
}

/// What the network stage builds: the field it is built on, its nodes, terrain and graph.
pub struct NetworkStage {
    /// The block-mean resampled field (the whole field without resampling).
    pub field: HeightField,
    /// The node set as used (a `random:N` asking for every pixel or more becomes `all`).
    pub spec: NodeSpec,
    /// Grid points of the nodes, `(row, col)`, in node-id order.
    pub nodes: Vec<Node>,
    /// The terrain of `field`, for further line-of-sight tests.
    pub terrain: Terrain,
    /// The exact 3D visibility network over `nodes`.
    pub graph: Csr,
    /// How its pairs were decided (algorithm, vector level, pairs walked).
    pub stats: PairStats,
}

/// Network: the exact 3D visibility network over the node set, on the resampled field (in
/// parallel: its results are integer counts, exact whatever the threads).
pub fn network_stage(
    field: &HeightField,
    options: &AnalyzeOptions,
    seed: u64,
) -> Result<NetworkStage, String> {
    let mut small = field.clone();
    if let Some(target) = options.resample {
        small.resample(target);
    }
    let mut spec = options.nodes;
    // A fixed default such as random:1000 must not fail on a small image: with fewer pixels than
    // asked for, every pixel is a node (the count used is the network's `nodes`).
    if let NodeSpec::Random { count } = spec {
        if count >= small.heights.len() {
            spec = NodeSpec::All;
        }
    }
    let nodes = spec
        .build(&small.heights, seed)
        .map_err(|e| e.to_string())?;
    let terrain = Terrain::new(&small.heights).map_err(|e| e.to_string())?;
    let (graph, stats) = terrain
        .network_with(&nodes, options.criterion, Algorithm::Auto)
        .map_err(|e| e.to_string())?;
    Ok(NetworkStage {
        field: small,
        spec,
        nodes,
        terrain,
        graph,
        stats,
    })
}

/// Measures: the network's measures and undirected triadic census (from the same triangle
/// count), and the extreme number of the full-resolution field.
pub fn measures_stage(
    field: &HeightField,
    net: &NetworkStage,
    options: &AnalyzeOptions,
) -> (NetworkInfo, ExtremeNumber) {
    let measures = measure(&net.graph);
    let census = undirected_census_from_triangles(&net.graph, measures.triangles);
    let triad_census: BTreeMap<String, u128> = census
        .iter()
        .filter(|(n, _)| ["003", "102", "201", "300"].contains(n))
        .map(|(n, c)| (n.to_string(), c))
        .collect();
    let network = NetworkInfo {
        node_set: options.nodes.to_string(),
        criterion: options.criterion.name().to_string(),
        field_width: net.field.width(),
        field_height: net.field.height(),
        resample_factor: net.field.provenance.resample_factor,
        measures,
        triad_census,
        algorithm: Some(net.stats.algorithm.name().to_string()),
        simd: net.stats.simd.map(|s| s.name().to_string()),
    };
    (network, extreme_number(&field.heights))
}

/// Phase: area fraction, E562 point count and particles of the bright phase (dark with
/// `invert`) of the full-resolution field, and with `particles` its particle table as counted
/// (labelled once for both). Without filters it is binarised as box counting binarised it: at `box_threshold`, the threshold the fractal stage
/// used (Otsu's unless one was given), so the histogram is not built twice; with the phase's
/// filters ([`AnalyzeOptions::preprocess`]) at the given threshold, else Otsu's of the filtered
/// field.
pub fn phase_stage(
    field: &HeightField,
    options: &AnalyzeOptions,
    box_threshold: Option<f64>,
    particles: bool,
) -> Result<(PhaseReport, Option<LabelledParticles>), String> {
    let preprocess = options.preprocess();
    let shared = if preprocess == Preprocess::default() {
        box_threshold
    } else {
        None
    };
    let threshold = shared
        .or(options.threshold)
        .map_or(PhaseThreshold::Otsu, PhaseThreshold::Value);
    let phase_options = PhaseOptions {
        threshold,
        invert: options.invert,
        grid: None,
        preprocess,
    };
    let e = |e: PhaseError| e.to_string();
    if particles {
        phase_analysis_with_particles(&field.heights, field.pixel_size_m, &phase_options)
            .map(|(r, t)| (r, Some(t)))
            .map_err(e)
    } else {
        phase_analysis(&field.heights, field.pixel_size_m, &phase_options)
            .map(|r| (r, None))
            .map_err(e)
    }
}

/// Fractal: the article's 3D Hurst method on the rows laid end to end (calibrated R/S, DFA-1,
/// variogram; `d3 = 3 - H(R/S)`), box counting of the binarised image and differential box
/// counting, on the full-resolution field. Estimates out of range are kept, with a warning
/// pushed to `warnings`.
pub fn fractal_stage(
    field: &HeightField,
    options: &AnalyzeOptions,
    warnings: &mut Vec<String>,
) -> Result<FractalInfo, String> {
    let box_opts = BoxOptions {
        threshold: options.threshold,
        invert: options.invert,
        ..Default::default()
    };
    let max_window = options.hurst_max_window.samples(field.width());
    let mut hurst_options = HurstOptions::default();
    hurst_options.rs.max_window = max_window;
    hurst_options.dfa.max_scale = max_window;
    let hurst = surface_hurst(
        &field.heights,
        options.hurst_as,
        Order::Rows,
        Estimator::Rs,
        &hurst_options,
    )
    .map_err(|e| e.to_string())?;
    let boxes = box_dimension(&field.heights, &box_opts).map_err(|e| e.to_string())?;
    let dbc = differential_box_counting(&field.heights, None).ok();
    for (dir, d) in [("rows", &hurst.rows), ("columns", &hurst.columns)] {
        if let Some(d) = d {
            for w in d.concatenated.range_warnings() {
                warnings.push(format!("hurst ({dir}): {w}"));
            }
        }
    }
    let rows = hurst.rows.as_ref().ok_or("no row estimate")?;
    let rep = &rows.concatenated;
    let (curvature_rs, curvature_dfa) = (rep.rs.fit.curvature(), rep.dfa.fit.curvature());
    for (name, c) in [("R/S", curvature_rs), ("DFA", curvature_dfa)] {
        if let Some(c) = c.filter(|c| c.abs() > CURVATURE_WARNING) {
            warnings.push(format!(
                "hurst (rows): the {name} log-log points bend (curvature {c:.3} per ln-scale^2, \
                 more than {CURVATURE_WARNING}): one straight fit mixes regimes; a smaller \
                 largest window (such as half a row) keeps the fit within the rows"
            ));
        }
    }
    let fractal = FractalInfo {
        hurst_as: options.hurst_as.to_string(),
        hurst_rs: rep.rs.hurst,
        hurst_rs_raw: rep.rs.hurst_raw,
        hurst_dfa: rep.dfa.hurst,
        hurst_variogram: rep.variogram.hurst,
        d3: hurst.d3,
        hurst_rs_per_row: rows.per_line.as_ref().map(|p| p.hurst_rs),
        fit_rs: rep.rs.fit.clone(),
        fit_dfa: rep.dfa.fit.clone(),
        hurst_max_window: max_window,
        fit_rs_curvature: curvature_rs,
        fit_dfa_curvature: curvature_dfa,
        d2_box: boxes.dimension,
        box_threshold: boxes.threshold,
        box_foreground_fraction: boxes.foreground_fraction,
        fit_box: boxes.fit,
        d_dbc: dbc.map(|d| d.dimension),
    };
    let numbers = [
        fractal.hurst_rs,
        fractal.hurst_dfa,
        fractal.hurst_variogram,
        fractal.d3,
        fractal.d2_box,
    ];
    if numbers.iter().any(|v| !v.is_finite()) {
        return Err("an estimator returned a non-finite value".into());
    }
    Ok(fractal)
}

/// The |curvature| of a Hurst log-log fit (quadratic coefficient, per squared ln unit) above
/// which it is warned about: the within-row fits of the shared Zeiss micrographs stay below 0.05,
/// the all-window fit of the 2048-column one, whose points plateau at the row length, is -0.09.
pub const CURVATURE_WARNING: f64 = 0.05;

/// Figures and edge list: the PNGs (surface, network, Hurst fits, and the phase overlay of the
/// full-resolution `field` as `phase` counted it) and `<stem>.edges` the options ask for,
/// written atomically into `place`; returns the names written. A file that cannot be written fails the image at
/// stage `write` (with [`StageError::storage_full`] set when the disk is full); anything else
/// at stage `figures`.
pub fn figures_stage(
    path: &Path,
    place: OutputPlace,
    options: &AnalyzeOptions,
    seed: u64,
    net: &NetworkStage,
    fractal: &FractalInfo,
    (field, phase, table): (&HeightField, &PhaseReport, &LabelledParticles),
) -> Result<(Vec<String>, Option<String>), StageError> {
    let OutputPlace { dir, stem } = place;
    let title = file_name(path);
    let mut figure_files = Vec::new();
    let s = |e: figures::FigureError| match e {
        figures::FigureError::Write { path, cause } => StageError::write(&path, &cause),
        other => StageError::new(Stage::Figures, path, other),
    };
    let other = |e: String| StageError::new(Stage::Figures, path, e);
    if options.figures {
        let heights = &net.field.heights;
        let name = format!("{stem}.surface.png");
        let extent = net
            .field
            .pixel_size_m
            .map(|p| (p * heights.ncols() as f64, p * heights.nrows() as f64));
        figures::surface_3d(
            heights,
            extent,
            &dir.join(&name),
            &format!("{title} height field"),
        )
        .map_err(s)?;
        figure_files.push(name);

        let name = format!("{stem}.network.png");
        // A field coarser than the lattice (the article preset's 16 pixels) gets every pixel.
        let k = options.figure_lattice;
        let side = |n: usize| k.min(u32::try_from(n).unwrap_or(u32::MAX));
        let (kr, kc) = (side(heights.nrows()), side(heights.ncols()));
        let lattice = NodeSpec::Lattice { rows: kr, cols: kc }
            .build(heights, seed)
            .map_err(|e| other(e.to_string()))?;
        let g = net
            .terrain
            .network(&lattice, options.criterion)
            .map_err(|e| other(e.to_string()))?;
        let caption = format!(
            "{title}: a {kr}x{kc} lattice of nodes on the {}x{} network field, {} edges",
            heights.ncols(),
            heights.nrows(),
            g.edge_count()
        );
        figures::network_overlay(
            heights,
            &lattice,
            &g,
            net.field.pixel_size_m,
            &dir.join(&name),
            &caption,
        )
        .map_err(s)?;
        figure_files.push(name);

        let name = format!("{stem}.hurst.png");
        // The band: the windows of the R/S fit (the estimate behind d3).
        let scales = &fractal.fit_rs.log_scale;
        let band = scales.first().zip(scales.last()).map(|(a, b)| (*a, *b));
        let window = |v: Option<&f64>| v.map_or(0.0, |x| x.exp().round());
        let curvature = fractal
            .fit_rs_curvature
            .map_or("n/a".into(), |c| format!("{c:.3}"));
        let caption = format!(
            "{title}: H(R/S) {:.3}, H(DFA) {:.3}; R/S fit {}-{} (band), curv. {curvature}",
            fractal.hurst_rs,
            fractal.hurst_dfa,
            window(scales.first()),
            window(scales.last()),
        );
        figures::loglog_fits(
            &[("R/S", &fractal.fit_rs), ("DFA-1", &fractal.fit_dfa)],
            band,
            &dir.join(&name),
            &caption,
            "ln window (samples)",
            "ln statistic",
        )
        .map_err(s)?;
        figure_files.push(name);

        // The phase as counted: the full-resolution field with the particles' outlines.
        let name = format!("{stem}.phase.png");
        let title = figures::phase_overlay_title(&title, phase);
        figures::phase_overlay(
            &field.heights,
            table,
            field.pixel_size_m,
            &dir.join(&name),
            &title,
        )
        .map_err(s)?;
        figure_files.push(name);
    }
    let mut edge_list = None;
    if options.edges {
        let name = format!("{stem}.edges");
        let header = format!(
            "semvis {} visibility network of {title}: {} nodes (row col per node id below), {} edges",
            crate::VERSION,
            net.nodes.len(),
            net.graph.edge_count()
        );
        let mut text = Vec::new();
        semvis_visibility::export::write_edge_list_with_nodes(
            &net.graph, &net.nodes, &header, &mut text,
        )
        .map_err(|e| other(e.to_string()))?;
        let edges_path = dir.join(&name);
        crate::output::write_atomic(&edges_path, &text)
            .map_err(|e| StageError::write(&edges_path, &e))?;
        edge_list = Some(name);
    }
    Ok((figure_files, edge_list))
}

/// The file name of `path` (the whole path if it has none).
pub(crate) fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}
