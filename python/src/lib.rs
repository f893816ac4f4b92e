//! `semvis._native`: the PyO3 extension behind the Python package `semvis` (python/semvis/).
//! Thin: each function converts its arguments, releases the GIL, calls the library exactly as
//! the command line does, and returns NumPy arrays and JSON text (the same serialisation as the
//! CLI's `--json`); the Python side builds the objects and DataFrames.

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use semvis::image::{read_height_field, CropSpec, ImageError, ReadOptions};
use semvis::visibility::network::{Algorithm, Terrain};
use semvis::visibility::nodes::{Node, NodeSpec};
use semvis::visibility::Criterion;
use std::path::PathBuf;

/// The message of an error and its causes, as the CLI prints them (`a: b: c`).
fn chain(err: &(dyn std::error::Error + 'static)) -> String {
    let mut msg = err.to_string();
    let mut source = err.source();
    while let Some(s) = source {
        msg.push_str(": ");
        msg.push_str(&s.to_string());
        source = s.source();
    }
    msg
}

fn value_error(err: impl std::error::Error + 'static) -> PyErr {
    PyValueError::new_err(chain(&err))
}

/// Files that cannot be read are `OSError`s, everything else `ValueError`s.
fn image_error(err: ImageError) -> PyErr {
    match err {
        ImageError::Io { .. } | ImageError::Empty { .. } => PyOSError::new_err(chain(&err)),
        other => value_error(other),
    }
}

fn parse<T: std::str::FromStr>(what: &str, text: &str) -> PyResult<T>
where
    T::Err: std::fmt::Display,
{
    text.parse()
        .map_err(|e| PyValueError::new_err(format!("{what} {text:?}: {e}")))
}

fn json<T: serde::Serialize>(value: &T) -> String {
    serde_json::to_string(value).expect("plain data serialises")
}

fn criterion(horizontal: bool) -> Criterion {
    if horizontal {
        Criterion::Horizontal
    } else {
        Criterion::Natural
    }
}

/// Reads a micrograph: `(heights float32 (rows, cols), info JSON)` where the info is the body of
/// `semvis heightfield --json` (calibration, crop, instrument, provenance, warnings).
#[pyfunction]
#[pyo3(signature = (path, page=1, crop="auto", max_pixels=semvis::image::DEFAULT_MAX_PIXELS, pixel_size_m=None, resample=None, level=false))]
#[allow(clippy::too_many_arguments)]
fn read_micrograph<'py>(
    py: Python<'py>,
    path: PathBuf,
    page: usize,
    crop: &str,
    max_pixels: u64,
    pixel_size_m: Option<f64>,
    resample: Option<usize>,
    level: bool,
) -> PyResult<(Bound<'py, PyArray2<f32>>, String)> {
    let options = ReadOptions {
        page,
        crop: parse::<CropSpec>("crop", crop)?,
        resample: resample.filter(|&r| r > 0),
        level,
        max_pixels,
        pixel_size_m,
    };
    let field = py
        .detach(|| read_height_field(&path, &options))
        .map_err(image_error)?;
    let mut info = serde_json::to_value(semvis::pipeline::ImageInfo::from(&field))
        .expect("plain data serialises");
    let p = &field.provenance;
    if let Some(map) = info.as_object_mut() {
        map.insert("file".into(), path.display().to_string().into());
        map.insert("beam_voltage_v".into(), p.beam_voltage_v.into());
        map.insert("working_distance_m".into(), p.working_distance_m.into());
        map.insert("scan_height_m".into(), p.scan_height_m.into());
        map.insert("resample_factor".into(), p.resample_factor.into());
    }
    let info = info.to_string();
    Ok((field.heights.into_pyarray(py), info))
}

/// The exact 3D visibility network of a height field over a node set (`random:N`,
/// `lattice:RxC`, `all`, `extrema`): `(edges (m, 2) uint32 or None, degrees uint32, node
/// positions (n, 2) uint32 as (row, col), stats JSON)`.
#[pyfunction]
#[pyo3(signature = (heights, nodes="random:1000", horizontal=false, seed=0, counts_only=false, algorithm="auto"))]
#[allow(clippy::type_complexity)]
fn network<'py>(
    py: Python<'py>,
    heights: PyReadonlyArray2<'py, f32>,
    nodes: &str,
    horizontal: bool,
    seed: u64,
    counts_only: bool,
    algorithm: &str,
) -> PyResult<(
    Option<Bound<'py, PyArray2<u32>>>,
    Bound<'py, PyArray1<u32>>,
    Bound<'py, PyArray2<u32>>,
    String,
)> {
    let spec: NodeSpec = parse("nodes", nodes)?;
    let algorithm: Algorithm = parse("algorithm", algorithm)?;
    let crit = criterion(horizontal);
    // The caller's array itself (a view, no copy); the terrain's own preparation is the first
    // and only copy, as for the library's callers.
    let z = heights.as_array();
    let result = py.detach(|| -> Result<_, String> {
        let node_list: Vec<Node> = spec.build(z, seed).map_err(|e| chain(&e))?;
        let terrain = Terrain::new(z).map_err(|e| chain(&e))?;
        if counts_only {
            let (c, stats) = terrain
                .counts_with(&node_list, crit, algorithm)
                .map_err(|e| chain(&e))?;
            Ok((node_list, None, c, stats))
        } else {
            let (g, stats) = terrain
                .network_with(&node_list, crit, algorithm)
                .map_err(|e| chain(&e))?;
            let c = g.counts();
            Ok((node_list, Some(g), c, stats))
        }
    });
    let (node_list, graph, counts, stats) = result.map_err(PyValueError::new_err)?;
    let n = node_list.len();
    let positions = Array2::from_shape_fn((n, 2), |(i, j)| {
        if j == 0 {
            node_list[i].0
        } else {
            node_list[i].1
        }
    });
    let edges = graph.as_ref().map(edge_array);
    let degrees = Array1::from(counts.degrees.clone());
    let info = serde_json::json!({
        "nodes": n,
        "edges": counts.edges,
        "density": counts.density(),
        "mean_degree": counts.mean_degree(),
        "criterion": if horizontal { "horizontal" } else { "natural" },
        "node_set": spec.to_string(),
        "algorithm": stats.algorithm.to_string(),
        "pairs": stats.pairs,
        "pairs_certified": stats.pairs_certified,
        "pairs_walked": stats.pairs_walked,
        "field_rows": z.nrows(),
        "field_cols": z.ncols(),
    })
    .to_string();
    Ok((
        edges.map(|e| e.into_pyarray(py)),
        degrees.into_pyarray(py),
        positions.into_pyarray(py),
        info,
    ))
}

fn edge_array(g: &semvis::visibility::graph::Csr) -> Array2<u32> {
    let list: Vec<(u32, u32)> = g.edges().collect();
    Array2::from_shape_fn(
        (list.len(), 2),
        |(i, j)| {
            if j == 0 {
                list[i].0
            } else {
                list[i].1
            }
        },
    )
}

/// The block-mean copy of a field whose longer side is `longer_side` (as `--resample`).
#[pyfunction]
fn resample<'py>(
    py: Python<'py>,
    heights: PyReadonlyArray2<'py, f32>,
    longer_side: usize,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    if longer_side == 0 {
        return Err(PyValueError::new_err(
            "resample: the longer side must be at least 1",
        ));
    }
    let z = heights.as_array().to_owned();
    let (out, _) = py.detach(|| semvis::image::ops::resample_block_mean(&z, longer_side));
    Ok(out.into_pyarray(py))
}

/// An edge list `(m, 2)` and the degrees of a graph, as NumPy arrays.
type EdgesAndDegrees<'py> = (Bound<'py, PyArray2<u32>>, Bound<'py, PyArray1<u32>>);

/// The natural (or horizontal) visibility graph of a series: `(edges (m, 2) uint32, degrees)`.
#[pyfunction]
#[pyo3(signature = (series, horizontal=false))]
fn vg1d<'py>(
    py: Python<'py>,
    series: PyReadonlyArray1<'py, f64>,
    horizontal: bool,
) -> PyResult<EdgesAndDegrees<'py>> {
    let y: Vec<f64> = series.as_array().to_vec();
    let g = py
        .detach(|| semvis::visibility::series::visibility_graph(&y, criterion(horizontal)))
        .map_err(value_error)?;
    let degrees = Array1::from(g.degrees());
    Ok((edge_array(&g).into_pyarray(py), degrees.into_pyarray(py)))
}

/// The triadic census of a graph of `n` nodes given by its edges (or arcs): the JSON of
/// `semvis triads --json` (nodes, edges, density, triangles, the 16 counts).
#[pyfunction]
#[pyo3(signature = (edges, n, directed=false))]
fn triad_census(
    py: Python<'_>,
    edges: PyReadonlyArray2<'_, u32>,
    n: usize,
    directed: bool,
) -> PyResult<String> {
    let e = edges.as_array();
    if e.ncols() != 2 {
        return Err(PyValueError::new_err(format!(
            "edges: an (m, 2) array of node ids, got shape {:?}",
            e.shape()
        )));
    }
    let pairs: Vec<(u32, u32)> = e.rows().into_iter().map(|r| (r[0], r[1])).collect();
    if let Some(&(u, v)) = pairs
        .iter()
        .find(|(u, v)| *u as usize >= n || *v as usize >= n)
    {
        return Err(PyValueError::new_err(format!(
            "edge ({u}, {v}) names a node outside 0..{n}"
        )));
    }
    let report = py
        .detach(|| semvis::measures::triads::census_report(n, &pairs, directed))
        .map_err(value_error)?;
    Ok(json(&report))
}

fn series_kind(as_: &str) -> PyResult<semvis::fractal::SeriesKind> {
    match as_ {
        "noise" => Ok(semvis::fractal::SeriesKind::Noise),
        "path" => Ok(semvis::fractal::SeriesKind::Path),
        other => Err(PyValueError::new_err(format!(
            "as_ {other:?}: expected \"noise\" or \"path\""
        ))),
    }
}

/// Hurst exponents of a series by R/S, DFA and the variogram (the JSON of `semvis hurst --json`).
#[pyfunction]
#[pyo3(signature = (x, as_="noise"))]
fn hurst_series(py: Python<'_>, x: PyReadonlyArray1<'_, f64>, as_: &str) -> PyResult<String> {
    use semvis::fractal::input::summarise_series;
    use semvis::fractal::{Estimator, HurstOptions};
    let kind = series_kind(as_)?;
    let x: Vec<f64> = x.as_array().to_vec();
    let s = py
        .detach(|| summarise_series(&x, kind, Estimator::Rs, &HurstOptions::default()))
        .map_err(value_error)?;
    Ok(json(&s))
}

/// Hurst exponents of a surface, rows laid end to end (the article's method; `semvis hurst`).
#[pyfunction]
#[pyo3(signature = (z, as_="noise"))]
fn hurst_surface(py: Python<'_>, z: PyReadonlyArray2<'_, f32>, as_: &str) -> PyResult<String> {
    use semvis::fractal::input::summarise_surface;
    use semvis::fractal::{Estimator, HurstOptions, Order};
    let kind = series_kind(as_)?;
    let z = z.as_array().to_owned();
    let s = py
        .detach(|| {
            summarise_surface(
                &z,
                kind,
                Order::Rows,
                Estimator::Rs,
                &HurstOptions::default(),
            )
        })
        .map_err(value_error)?;
    Ok(json(&s))
}

/// Box-counting dimension of a binarised image and differential box counting (the JSON of
/// `semvis fractal --json`).
#[pyfunction]
#[pyo3(signature = (image, threshold=None, invert=false))]
fn box_counting(
    py: Python<'_>,
    image: PyReadonlyArray2<'_, f32>,
    threshold: Option<f64>,
    invert: bool,
) -> PyResult<String> {
    use semvis::fractal::input::summarise_fractal;
    use semvis::fractal::BoxOptions;
    let z = image.as_array().to_owned();
    let opt = BoxOptions {
        threshold,
        invert,
        ..BoxOptions::default()
    };
    let s = py
        .detach(|| summarise_fractal(&z, &opt))
        .map_err(value_error)?;
    Ok(json(&s))
}

/// The surface texture of a height field (the JSON of `semvis surface --json`) and its radial
/// PSD as (frequency, psd, samples) arrays.
#[pyfunction]
#[pyo3(signature = (z, pixel_size_m=None, level="plane"))]
#[allow(clippy::type_complexity)]
fn surface<'py>(
    py: Python<'py>,
    z: PyReadonlyArray2<'_, f32>,
    pixel_size_m: Option<f64>,
    level: &str,
) -> PyResult<(
    String,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<u64>>,
)> {
    let levelling: semvis::fractal::Levelling = level
        .parse()
        .map_err(|e: semvis::fractal::FractalError| PyValueError::new_err(e.to_string()))?;
    let z = z.as_array().to_owned();
    let t = py
        .detach(|| semvis::fractal::surface_texture(&z, pixel_size_m, levelling))
        .map_err(value_error)?;
    let r = &t.radial_psd;
    let samples: Vec<u64> = r.samples.iter().map(|&n| n as u64).collect();
    Ok((
        json(&t),
        PyArray1::from_slice(py, &r.frequency),
        PyArray1::from_slice(py, &r.psd),
        PyArray1::from_vec(py, samples),
    ))
}

/// The phase analysis of a grey field (the JSON of `semvis phase --json`) and its particle table
/// (the CSV of `semvis phase --particles`, file column `name`).
#[pyfunction]
#[pyo3(signature = (image, name, pixel_size_m=None, threshold="otsu", invert=false, grid=None,
    background="none", denoise="none", fill_holes=false, min_area="0", split="none"))]
#[allow(clippy::too_many_arguments)]
fn phase(
    py: Python<'_>,
    image: PyReadonlyArray2<'_, f32>,
    name: &str,
    pixel_size_m: Option<f64>,
    threshold: &str,
    invert: bool,
    grid: Option<(usize, usize)>,
    background: &str,
    denoise: &str,
    fill_holes: bool,
    min_area: &str,
    split: &str,
) -> PyResult<(String, String)> {
    use semvis::measures::phase::{
        phase_analysis_with_particles, PhaseOptions, PhaseThreshold, Preprocess,
    };
    let z = image.as_array().to_owned();
    let bad = |what: &'static str| move |e: String| PyValueError::new_err(format!("{what} {e}"));
    let options = PhaseOptions {
        threshold: threshold
            .parse::<PhaseThreshold>()
            .map_err(bad("threshold"))?,
        invert,
        grid,
        preprocess: Preprocess {
            background: background.parse().map_err(bad("background"))?,
            denoise: denoise.parse().map_err(bad("denoise"))?,
            fill_holes,
            min_area: min_area.parse().map_err(bad("min_area"))?,
            split: split.parse().map_err(bad("split"))?,
        },
    };
    let run = || -> Result<(String, Vec<u8>), PyErr> {
        let (r, table) =
            phase_analysis_with_particles(&z, pixel_size_m, &options).map_err(value_error)?;
        let rows = semvis::pipeline::particle_rows(name, pixel_size_m, &table.particles);
        Ok((json(&r), semvis::pipeline::particles_csv(&rows)))
    };
    let (report, csv) = py.detach(run)?;
    Ok((report, String::from_utf8(csv).expect("CSV of UTF-8 cells")))
}

/// Analyses micrographs (files or folders) into `out` as `semvis analyze` does; returns the
/// paths of features.csv and errors.csv and the batch's counts as JSON. `options` is the JSON of
/// an `AnalyzeOptions` (from a preset, with the caller's changes).
#[pyfunction]
#[pyo3(signature = (paths, out, options_json, jobs=0, recursive=false, force=false, follow_links=false, specimen_from="prefix"))]
#[allow(clippy::too_many_arguments)]
fn analyze(
    py: Python<'_>,
    paths: Vec<PathBuf>,
    out: PathBuf,
    options_json: &str,
    jobs: usize,
    recursive: bool,
    force: bool,
    follow_links: bool,
    specimen_from: &str,
) -> PyResult<(String, String, String)> {
    use semvis::pipeline::{analyze_batch, AnalyzeOptions, BatchOptions};
    let options: AnalyzeOptions = serde_json::from_str(options_json)
        .map_err(|e| PyValueError::new_err(format!("analyze options: {e}")))?;
    let batch = BatchOptions {
        jobs,
        recursive,
        follow_links,
        force,
        specimen_from: specimen_from
            .parse()
            .map_err(|e: String| PyValueError::new_err(format!("specimen_from {e}")))?,
    };
    let summary = py
        .detach(|| analyze_batch(&paths, &out, &options, &batch, &|_| {}))
        .map_err(|e| match e {
            semvis::pipeline::BatchError::Input { .. }
            | semvis::pipeline::BatchError::Output { .. } => PyOSError::new_err(chain(&e)),
            other => value_error(other),
        })?;
    let counts = serde_json::json!({
        "images": summary.images,
        "done": summary.done,
        "up_to_date": summary.up_to_date,
        "failed": summary.failed,
        "not_images": summary.not_images,
        "elapsed_s": summary.elapsed_s,
        "notes": summary.notes,
    })
    .to_string();
    Ok((
        summary.features_csv.display().to_string(),
        summary.errors_csv.display().to_string(),
        counts,
    ))
}

/// The options of `preset` with the caller's options (`given_json`, an object by option name)
/// laid over it by the library's one precedence rule, as JSON.
#[pyfunction]
fn layered_options(preset: &str, given_json: &str) -> PyResult<String> {
    let given: serde_json::Map<String, serde_json::Value> = serde_json::from_str(given_json)
        .map_err(|e| PyValueError::new_err(format!("analyze options: {e}")))?;
    let o = semvis::pipeline::AnalyzeOptions::layered(preset, &given)
        .map_err(|e| PyValueError::new_err(format!("analyze: {e}")))?;
    Ok(json(&o))
}

/// The options of a preset (`default`, `article`) as JSON.
#[pyfunction]
fn preset_options(name: &str) -> PyResult<String> {
    let o = semvis::pipeline::AnalyzeOptions::preset(name).ok_or_else(|| {
        PyValueError::new_err(format!(
            "preset {name:?}: expected one of {:?}",
            semvis::pipeline::PRESETS
        ))
    })?;
    Ok(json(&o))
}

/// Predictions of the models saved in `model_dir` for the rows of the CSV file `table`: the CSV
/// text `semvis predict` writes (no libtorch: a saved network predicts in plain Rust).
#[pyfunction]
fn predict(py: Python<'_>, model_dir: PathBuf, table: PathBuf) -> PyResult<String> {
    use semvis::models::eval::Trained;
    use semvis::stats::Table;
    let run = || -> Result<Vec<u8>, PyErr> {
        let trained = Trained::load(&model_dir).map_err(value_error)?;
        let t = Table::read(&table).map_err(value_error)?;
        let rows = trained.predict_table(&t).map_err(value_error)?;
        let with_specimen = rows.iter().any(|p| p.specimen.is_some());
        let refs: Vec<_> = rows.iter().collect();
        Ok(semvis::pipeline::predictions_csv(&refs, with_specimen))
    };
    let bytes = py.detach(run)?;
    Ok(String::from_utf8(bytes).expect("CSV of UTF-8 cells"))
}

/// The crate's version (the workspace's).
#[pyfunction]
fn version() -> &'static str {
    semvis::VERSION
}

/// The git commit of the build (`unknown` outside a git checkout).
#[pyfunction]
fn commit() -> &'static str {
    semvis::COMMIT
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_micrograph, m)?)?;
    m.add_function(wrap_pyfunction!(network, m)?)?;
    m.add_function(wrap_pyfunction!(resample, m)?)?;
    m.add_function(wrap_pyfunction!(vg1d, m)?)?;
    m.add_function(wrap_pyfunction!(triad_census, m)?)?;
    m.add_function(wrap_pyfunction!(hurst_series, m)?)?;
    m.add_function(wrap_pyfunction!(hurst_surface, m)?)?;
    m.add_function(wrap_pyfunction!(box_counting, m)?)?;
    m.add_function(wrap_pyfunction!(surface, m)?)?;
    m.add_function(wrap_pyfunction!(phase, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(preset_options, m)?)?;
    m.add_function(wrap_pyfunction!(layered_options, m)?)?;
    m.add_function(wrap_pyfunction!(predict, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add_function(wrap_pyfunction!(commit, m)?)?;
    Ok(())
}
