//! One self-contained HTML page per batch (`semvis report`, `analyze --report`): summary with the
//! features' distributions, a sortable and filterable features table, a section per image
//! (thumbnail with a scale bar, the figures `analyze --figures` wrote, the numbers, warnings), the
//! failed and skipped files, predictions when given, and the definitions.
//!
//! Self-contained: CSS and JavaScript inline, thumbnails inline (PNG, base64), the figures linked
//! beside it in the output folder, no external URL. The page runs a self-test of its sorting when
//! opened with `#selftest` (the browser test reads the result from the DOM).
//!
//! Text from outside (file names, metadata, warnings, error messages, specimen names, prediction
//! cells) cannot change the page: the HTML is written by `maud`'s templates, which escape every
//! interpolated value for element text and (double-quoted) attributes at compile time; links to
//! files are percent-encoded path segments ([`url_path`]); and a `Content-Security-Policy`
//! allows only the page's own inline script and style (by SHA-256), images from its folder and
//! `data:` thumbnails, and nothing else (no inline event handlers, no other scripts, no
//! network).

use crate::figures::scale_bar;
use crate::output::fmt_num;
use crate::pipeline::{ImageRecord, FEATURE_COLUMNS};
use base64::Engine;
use maud::{html, Markup, PreEscaped, DOCTYPE};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Longer side of the inline thumbnails, pixels.
pub const THUMBNAIL_PX: usize = 240;

/// Predictions to show: the table `semvis predict` writes.
#[derive(Debug, Clone, Default)]
pub struct PredictionTable {
    /// Column names.
    pub header: Vec<String>,
    /// Rows, cells as text.
    pub rows: Vec<Vec<String>>,
}

/// Carbide contents known independently of the batch (a lab's reference measurement, or the
/// truth of synthetic micrographs), per specimen, in percent.
#[derive(Debug, Clone, Default)]
pub struct ReferenceValues {
    /// Where they come from (the specimen table's column), for the page's labels.
    pub column: String,
    /// (specimen, carbide content %).
    pub values: Vec<(String, f64)>,
}

impl ReferenceValues {
    /// The value of `specimen`, if known.
    pub fn of(&self, specimen: &str) -> Option<f64> {
        self.values
            .iter()
            .find(|(s, _)| s == specimen)
            .map(|(_, v)| *v)
    }
}

/// What a report shows besides the batch folder.
#[derive(Debug, Clone, Default)]
pub struct ReportOptions {
    /// Page title (default: the folder's name).
    pub title: Option<String>,
    /// Predictions of the batch's specimens.
    pub predictions: Option<PredictionTable>,
    /// Reference carbide contents of the specimens: shown beside the batch's measurement
    /// (specimens.csv) and against the predictions.
    pub reference: Option<ReferenceValues>,
}

/// What a report holds.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReportSummary {
    /// The page.
    pub path: PathBuf,
    /// Its size, bytes.
    pub bytes: usize,
    /// Images with a result.
    pub images: usize,
    /// Failed images.
    pub failed: usize,
    /// Skipped files.
    pub skipped: usize,
}

/// Why no report was written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The folder holds no batch.
    #[error("{path}: {message}")]
    Input {
        /// The folder or file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The page could not be written.
    #[error("{path}: {cause}")]
    Output {
        /// The page.
        path: PathBuf,
        /// Why.
        cause: std::io::Error,
    },
}

/// The bytes of a path segment that a URL carries as they are: RFC 3986's unreserved
/// characters; everything else (`%`, `#`, `?`, quotes, spaces, non-ASCII) is percent-encoded.
const SEGMENT: &percent_encoding::AsciiSet = &percent_encoding::NON_ALPHANUMERIC
    .remove(b'-')
    .remove(b'.')
    .remove(b'_')
    .remove(b'~');

/// A relative URL of a `/`-separated relative path: each segment percent-encoded (UTF-8), so
/// that `it's #1.tif.surface.png` links to that file and not to a fragment.
pub fn url_path(relative: &str) -> String {
    relative
        .split('/')
        .map(|seg| percent_encoding::utf8_percent_encode(seg, SEGMENT).to_string())
        .collect::<Vec<_>>()
        .join("/")
}

/// `'sha256-...'`: a CSP source of an inline script or style.
fn csp_hash(text: &str) -> String {
    format!(
        "'sha256-{}'",
        base64::engine::general_purpose::STANDARD.encode(Sha256::digest(text.as_bytes()))
    )
}

/// The page's Content-Security-Policy: its own inline script and style, images of its folder
/// and `data:`; nothing else.
pub fn content_security_policy() -> String {
    format!(
        "default-src 'none'; script-src {}; style-src {}; img-src 'self' data:; base-uri 'none'; \
         form-action 'none'",
        csp_hash(SCRIPT),
        csp_hash(STYLE)
    )
}

/// The thumbnail of a height field as PNG bytes: block-mean reduced to [`THUMBNAIL_PX`], grey levels
/// stretched to 0..255, with a white scale bar (black outline) at the bottom left when the pixel
/// size (metres) is known; returns the bar's label too.
pub fn thumbnail_png(
    z: &ndarray::Array2<f32>,
    pixel_size_m: Option<f64>,
) -> (Vec<u8>, Option<String>) {
    let (rows, cols) = z.dim();
    let step = rows.max(cols).div_ceil(THUMBNAIL_PX).max(1);
    let (h, w) = (rows.div_ceil(step), cols.div_ceil(step));
    let mut small = vec![0f64; h * w];
    for r in 0..h {
        for c in 0..w {
            let (mut sum, mut n) = (0.0, 0.0);
            for rr in r * step..((r + 1) * step).min(rows) {
                for cc in c * step..((c + 1) * step).min(cols) {
                    sum += z[[rr, cc]] as f64;
                    n += 1.0;
                }
            }
            small[r * w + c] = sum / n;
        }
    }
    let (lo, hi) = small
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let span = if hi > lo { hi - lo } else { 1.0 };
    let mut img = image::GrayImage::from_fn(w as u32, h as u32, |x, y| {
        image::Luma([(255.0 * (small[y as usize * w + x as usize] - lo) / span).round() as u8])
    });
    let mut label = None;
    if let Some((length_m, text)) = pixel_size_m.and_then(|p| scale_bar(p * cols as f64)) {
        let px = (length_m / (pixel_size_m.unwrap_or(1.0) * step as f64)).round() as i64;
        let (x0, y1) = (6i64, h as i64 - 6);
        let thick = 4i64;
        if px >= 2 && x0 + px + 1 < w as i64 && y1 - thick - 1 > 0 {
            for y in (y1 - thick - 1)..=y1 {
                for x in (x0 - 1)..=(x0 + px) {
                    let inner = y > y1 - thick - 1 && y < y1 && x >= x0 && x < x0 + px;
                    img.put_pixel(
                        x as u32,
                        y as u32,
                        image::Luma([if inner { 255 } else { 0 }]),
                    );
                }
            }
            label = Some(text);
        }
    }
    let mut png = Vec::new();
    image::DynamicImage::ImageLuma8(img)
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .expect("PNG encoding in memory");
    (png, label)
}

/// A small inline SVG histogram of `values` (20 bins).
fn histogram_svg(values: &[f64]) -> Markup {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return html! { span.muted { "no values" } };
    }
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let bins = 20usize;
    let mut counts = vec![0usize; bins];
    for &x in &v {
        let i = if hi > lo {
            (((x - lo) / (hi - lo)) * bins as f64).floor() as usize
        } else {
            bins / 2
        };
        counts[i.min(bins - 1)] += 1;
    }
    let top = *counts.iter().max().unwrap_or(&1) as f64;
    html! {
        svg width="120" height="36" viewBox="0 0 120 36" role="img" {
            @for (i, &c) in counts.iter().enumerate() {
                @let bh = 32.0 * c as f64 / top;
                rect x=(i * 6) y=(format!("{:.1}", 34.0 - bh)) width="5"
                    height=(format!("{bh:.1}")) fill="#4a78b5" {}
            }
            title { (v.len()) " values, " (fmt_num(lo)) " .. " (fmt_num(hi)) }
        }
    }
}

/// A path to `target` as seen from folder `from` (both made absolute), with `/` separators.
fn relative_link(target: &Path, from: &Path) -> String {
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let (t, f) = (abs(target), abs(from));
    let tc: Vec<_> = t.components().collect();
    let fc: Vec<_> = f.components().collect();
    let common = tc.iter().zip(&fc).take_while(|(a, b)| a == b).count();
    let mut parts: Vec<String> = vec!["..".into(); fc.len() - common];
    parts.extend(
        tc[common..]
            .iter()
            .map(|c| c.as_os_str().to_string_lossy().into_owned()),
    );
    parts.join("/")
}

/// The batch's records: results and failures, by file name.
fn records(out: &Path) -> Result<Vec<ImageRecord>, ReportError> {
    let listing = std::fs::read_dir(out).map_err(|e| ReportError::Input {
        path: out.to_path_buf(),
        message: format!("cannot list: {e}"),
    })?;
    let mut recs: Vec<ImageRecord> = listing
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|x| x == "json")
                && !p.to_string_lossy().ends_with(".protocol.json")
        })
        .filter_map(|p| serde_json::from_slice::<ImageRecord>(&std::fs::read(&p).ok()?).ok())
        .collect();
    recs.sort_by(|a, b| a.file.cmp(&b.file));
    Ok(recs)
}

/// The skipped files of errors.csv (stage `skipped`): (file, message).
fn skipped(out: &Path) -> Vec<(String, String)> {
    let Ok(mut r) = csv::Reader::from_path(out.join("errors.csv")) else {
        return Vec::new();
    };
    r.records()
        .filter_map(Result::ok)
        .filter(|row| row.get(1) == Some("skipped"))
        .map(|row| {
            (
                row.get(0).unwrap_or("").to_string(),
                row.get(2).unwrap_or("").to_string(),
            )
        })
        .collect()
}

const STYLE: &str = "body{font:14px/1.45 system-ui,sans-serif;margin:0 auto;max-width:1200px;padding:0 16px;color:#222}\
h1{font-size:22px}h2{font-size:18px;border-bottom:1px solid #ccc;padding-bottom:4px;margin-top:28px}\
table{border-collapse:collapse;font-size:12px}th,td{border:1px solid #ddd;padding:2px 6px;text-align:right}\
th{background:#f2f4f8;cursor:pointer;position:sticky;top:0}td:first-child,th:first-child{text-align:left}\
.wide{overflow-x:auto;max-height:480px}.muted{color:#888}.warn{color:#a34a00}.bad{background:#fde8e8}\
.hist{display:inline-block;margin:4px 12px 4px 0;vertical-align:top;font-size:11px}\
.img{display:flex;flex-wrap:wrap;gap:12px;align-items:flex-start}.img figure{margin:0}\
.img img{max-width:360px;border:1px solid #ccc}figcaption{font-size:11px;color:#555}\
dl{display:grid;grid-template-columns:max-content auto;gap:0 12px;font-size:12px;margin:0}dt{color:#555}dd{margin:0}\
td.left{text-align:left}";

const SCRIPT: &str = r#"
(function(){
  function cellValue(td){var t=td.getAttribute('data-v');if(t===null)t=td.textContent;var x=parseFloat(t);return isNaN(x)?t.toLowerCase():x;}
  function sortBy(table,col,dir){
    var body=table.tBodies[0],rows=Array.prototype.slice.call(body.rows);
    rows.sort(function(a,b){var x=cellValue(a.cells[col]),y=cellValue(b.cells[col]);
      if(typeof x===typeof y){return (x<y?-1:x>y?1:0)*dir;} return (typeof x==='number'?-1:1)*dir;});
    rows.forEach(function(r){body.appendChild(r);});
    table.setAttribute('data-sorted',col+':'+dir);
  }
  document.querySelectorAll('table.sortable').forEach(function(t){
    Array.prototype.forEach.call(t.tHead.rows[0].cells,function(th,i){
      th.title='click to sort';
      th.addEventListener('click',function(){var s=t.getAttribute('data-sorted');
        sortBy(t,i,s===i+':1'?-1:1);});
    });
  });
  var f=document.getElementById('filter');
  if(f){f.addEventListener('input',function(){var q=f.value.toLowerCase();
    document.querySelectorAll('#features tbody tr').forEach(function(r){
      r.style.display=r.cells[0].textContent.toLowerCase().indexOf(q)>=0?'':'none';});});}
  if(location.hash==='#selftest'){window.addEventListener('load',selftest);}
  function selftest(){
    var t=document.getElementById('features'),out=[];
    var n=t?t.tBodies[0].rows.length:0;out.push('rows='+n);
    if(t&&n>0){
      var col=-1;Array.prototype.forEach.call(t.tHead.rows[0].cells,function(th,i){if(th.textContent==='hurst_rs')col=i;});
      var ok=col>=0;
      [1,-1].forEach(function(dir){
        t.tHead.rows[0].cells[col].click();
        var v=Array.prototype.map.call(t.tBodies[0].rows,function(r){return cellValue(r.cells[col]);});
        for(var i=1;i<v.length;i++){if((v[i]-v[i-1])*dir<0)ok=false;}
      });
      out.push('sorted='+(ok?'yes':'no'));
    }
    var imgs=document.images,broken=0;
    for(var k=0;k<imgs.length;k++){if(!imgs[k].complete||imgs[k].naturalWidth===0)broken++;}
    out.push('images='+imgs.length);out.push('broken='+broken);
    var p=document.createElement('pre');p.id='selftest-result';p.textContent='selftest '+out.join(' ');
    document.body.appendChild(p);
  }
})();
"#;

/// The report page of the batch in `out`, with links relative to `page_dir` (see the module docs).
pub fn report_html(
    out: &Path,
    page_dir: &Path,
    opts: &ReportOptions,
) -> Result<(String, ReportSummary), ReportError> {
    let recs = records(out)?;
    if recs.is_empty() {
        return Err(ReportError::Input {
            path: out.to_path_buf(),
            message: "no result files (<name>.json) of `semvis analyze` here".into(),
        });
    }
    let ok: Vec<&ImageRecord> = recs.iter().filter(|r| r.result.is_some()).collect();
    let failed: Vec<&ImageRecord> = recs.iter().filter(|r| r.error.is_some()).collect();
    let skipped = skipped(out);
    let title = opts.title.clone().unwrap_or_else(|| {
        format!(
            "semvis report: {}",
            out.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| out.display().to_string())
        )
    });
    let first = &recs[0];
    let hashes: std::collections::BTreeSet<&str> =
        recs.iter().map(|r| r.parameter_hash.as_str()).collect();
    let builds: std::collections::BTreeSet<(&str, &str)> = recs
        .iter()
        .map(|r| (r.semvis_version.as_str(), r.semvis_commit.as_str()))
        .collect();
    let total_s: f64 = ok
        .iter()
        .filter_map(|r| r.result.as_ref())
        .map(|r| r.timings.total_s)
        .sum();
    let params = serde_json::to_value(&first.parameters).unwrap_or_default();
    let params: Vec<(String, String)> = params
        .as_object()
        .map(|m| m.iter().map(|(k, v)| (k.clone(), v.to_string())).collect())
        .unwrap_or_default();
    // The features, per image, as text cells.
    let specimen_of = specimens_of(out);
    let cells: Vec<Vec<String>> = ok
        .iter()
        .map(|r| {
            let result = r.result.as_ref().expect("filtered");
            let mut row = result.features.cells();
            row.extend(crate::pipeline::record::group_cells(
                specimen_of.get(&r.file).as_deref(),
                &result.image.acquisition,
            ));
            row.extend(crate::pipeline::record::texture_cells(
                result.texture.as_ref(),
            ));
            row
        })
        .collect();
    let mut columns: Vec<&str> = FEATURE_COLUMNS[1..].to_vec();
    columns.extend(crate::pipeline::GROUP_COLUMNS);
    columns.extend(crate::pipeline::TEXTURE_COLUMNS);
    let histograms: Vec<(&str, Vec<f64>)> = columns
        .iter()
        .enumerate()
        .map(|(j, name)| {
            let values: Vec<f64> = cells
                .iter()
                .filter_map(|row| row.get(j).and_then(|c| c.parse().ok()))
                .collect();
            (*name, values)
        })
        .filter(|(_, v)| !v.is_empty())
        .collect();
    let shown = |c: &str| {
        c.parse::<f64>()
            .map(fmt_num)
            .unwrap_or_else(|_| c.to_string())
    };
    let page = html! {
        (DOCTYPE)
        html lang="en" {
            head {
                meta charset="utf-8";
                meta http-equiv="Content-Security-Policy" content=(content_security_policy());
                title { (title) }
                meta name="viewport" content="width=device-width";
                style { (PreEscaped(STYLE)) }
            }
            body {
                h1 { (title) }
                h2 #summary { "Summary" }
                p {
                    (ok.len()) " images analysed, " (failed.len()) " failed, " (skipped.len())
                    " other files skipped; analysis time " (format!("{total_s:.1}"))
                    " s (sum over images); semvis " (first.semvis_version)
                    @if !first.semvis_commit.is_empty() { " (commit " (first.semvis_commit) ")" }
                    "; protocol " b { (first.parameters.protocol()) } ", parameter hash "
                    code { (first.parameter_hash) }
                    @if hashes.len() > 1 {
                        " " span.warn {
                            "(the results were made with " (hashes.len()) " different parameter sets)"
                        }
                    }
                    @if builds.len() > 1 {
                        " " span.warn { "(the results were made by " (builds.len()) " builds of semvis)" }
                    }
                    "."
                }
                details {
                    summary { "Parameters" }
                    dl { @for (k, v) in &params { dt { (k) } dd { (v) } } }
                }
                div {
                    @for (name, values) in &histograms {
                        div.hist { (name) br; (histogram_svg(values)) }
                    }
                }
                h2 #features-table { "Features per image" }
                p {
                    label { "Filter by file name: " input #filter type="search"; }
                    " " span.muted { "click a column header to sort" }
                }
                div.wide {
                    table #features .sortable {
                        thead { tr { th { "file" } @for c in &columns { th { (c) } } } }
                        tbody {
                            @for (i, (r, row)) in ok.iter().zip(&cells).enumerate() {
                                tr {
                                    td { a href=(format!("#img-{i}")) { (r.file) } }
                                    @for c in row { td data-v=(c) { (shown(c)) } }
                                }
                            }
                        }
                    }
                }
                h2 #images { "Images" }
                @for (i, r) in ok.iter().enumerate() {
                    (image_section(i, r, out, page_dir))
                }
                h2 #failures { "Failed and skipped files" }
                @if failed.is_empty() && skipped.is_empty() {
                    p { "None." }
                } @else {
                    table.sortable {
                        thead { tr { th { "file" } th { "stage" } th { "message" } } }
                        tbody {
                            @for r in &failed {
                                @let e = r.error.as_ref().expect("filtered");
                                tr.bad { td { (r.file) } td { (e.stage.as_str()) } td.left { (e.message) } }
                            }
                            @for (file, message) in &skipped {
                                tr { td { (file) } td { "skipped" } td.left { (message) } }
                            }
                        }
                    }
                }
                (specimens_html(out, opts.reference.as_ref()))
                (particle_distributions(out))
                @if let Some(p) = &opts.predictions { (predictions_html(p, opts.reference.as_ref())) }
                (PreEscaped(DEFINITIONS))
                script { (PreEscaped(SCRIPT)) }
            }
        }
    };
    let h = page.into_string();
    let summary = ReportSummary {
        path: PathBuf::new(),
        bytes: h.len(),
        images: ok.len(),
        failed: failed.len(),
        skipped: skipped.len(),
    };
    Ok((h, summary))
}

/// The section of image `i`: its thumbnail, figures, numbers and warnings.
fn image_section(i: usize, r: &ImageRecord, out: &Path, page_dir: &Path) -> Markup {
    let res = r.result.as_ref().expect("images with a result");
    let img = &res.image;
    let f = &res.features;
    let figures: Vec<(&String, String)> = res
        .figures
        .iter()
        .filter_map(|fig| {
            let p = out.join(fig);
            p.is_file()
                .then(|| (fig, url_path(&relative_link(&p, page_dir))))
        })
        .collect();
    let pixel_size = img
        .pixel_size_m
        .map(|p| format!("{} nm ({})", fmt_num(p * 1e9), img.calibration_source))
        .unwrap_or_else(|| "unknown".into());
    html! {
        section id=(format!("img-{i}")) {
            h3 { (r.file) }
            div.img {
                (thumbnail_figure(r))
                @for (fig, url) in &figures {
                    figure { img src=(url) alt=(fig); figcaption { (figure_caption(fig)) } }
                }
                dl {
                    dt { "size" }
                    dd {
                        (img.width) "x" (img.height) " px (of " (img.original_width) "x"
                        (img.original_height) "; crop " (img.crop_method) ")"
                    }
                    dt { "pixel size" } dd { (pixel_size) }
                    dt { "instrument" } dd { (img.instrument.as_deref().unwrap_or("unknown")) }
                    dt { "network" }
                    dd {
                        (f.nodes) " nodes, " (f.edges) " edges, density "
                        (f.density.map(fmt_num).unwrap_or_else(|| "-".into()))
                    }
                    dt { "Hurst (R/S, DFA, variogram)" }
                    dd { (fmt_num(f.hurst_rs)) ", " (fmt_num(f.hurst_dfa)) ", " (fmt_num(f.hurst_variogram)) }
                    dt { "extreme number" } dd { (f.extreme_number) }
                    dt { "area fraction" } dd { (fmt_num(f.area_fraction)) }
                    dt { "time" } dd { (format!("{:.2}", res.timings.total_s)) " s" }
                }
            }
            @if !img.warnings.is_empty() {
                ul.warn { @for w in &img.warnings { li { (w) } } }
            }
        }
    }
}

/// The batch's images' specimens as its features.csv's specimen column says (the run's
/// `--specimen-from`), else by the file-name prefix.
fn specimens_of(out: &Path) -> crate::pipeline::SpecimenOf {
    semvis_stats::Table::read(out.join("features.csv"))
        .map(|t| crate::pipeline::SpecimenOf::of_table(&t))
        .unwrap_or_default()
}

/// Per specimen, the distribution of its particles' equivalent diameters (those not touching a
/// field's border, from `particles.csv`); nothing when the batch has no particle table.
fn particle_distributions(out: &Path) -> Markup {
    let Ok(mut r) = csv::Reader::from_path(out.join("particles.csv")) else {
        return html! {};
    };
    let rows: Vec<Vec<String>> = r
        .records()
        .filter_map(Result::ok)
        .map(|row| row.iter().map(str::to_string).collect())
        .filter(|row: &Vec<String>| row.len() == crate::pipeline::PARTICLE_COLUMNS.len())
        .collect();
    let groups = crate::pipeline::specimen_diameters(
        &crate::pipeline::field_particles(&rows),
        &specimens_of(out),
    );
    if groups.is_empty() {
        return html! {};
    }
    html! {
        h2 #particles { "Particles per specimen" }
        p {
            "Equivalent-circle diameters of the particles not touching a field's border, all of a \
             specimen's fields together (" code { "particles.csv" } " lists every particle)."
        }
        div {
            @for (specimen, (d, unit)) in &groups {
                div.hist {
                    (specimen) ": " (d.len()) " particles, diameter (" (if *unit == "um" { "µm" } else { "px" }) ")"
                    br;
                    (histogram_svg(d))
                }
            }
        }
    }
}

fn figure_caption(name: &str) -> &'static str {
    if name.ends_with(".surface.png") {
        "the height field as a shaded surface"
    } else if name.ends_with(".network.png") {
        "the visibility network of a lattice of nodes over the image"
    } else if name.ends_with(".hurst.png") {
        "Hurst log-log fits (R/S, DFA)"
    } else if name.ends_with(".psd.png") {
        "the radial power spectral density, its fitted slope and the slope of d3 (dashed)"
    } else if name.ends_with(".phase.png") {
        "the phase as counted: particles outlined (red; blue where they touch the border)"
    } else {
        ""
    }
}

/// The inline thumbnail of an image's source file, read as the batch read it (page, crop); a note
/// when the file is no longer there.
fn thumbnail_figure(r: &ImageRecord) -> Markup {
    let opts = semvis_image::ReadOptions {
        page: r.parameters.page,
        crop: r.parameters.crop,
        pixel_size_m: r.parameters.pixel_size_m,
        max_pixels: r.parameters.max_pixels,
        ..semvis_image::ReadOptions::default()
    };
    match semvis_image::read_height_field(&r.source_path(), &opts) {
        Ok(f) => {
            let (png, label) = thumbnail_png(&f.heights, f.pixel_size_m);
            let data = base64::engine::general_purpose::STANDARD.encode(png);
            html! {
                figure {
                    img src=(format!("data:image/png;base64,{data}")) alt="thumbnail";
                    figcaption {
                        "the micrograph (databar removed)"
                        @match label {
                            Some(l) => { "; scale bar " (l) },
                            None => { "; no pixel size, no scale bar" },
                        }
                    }
                }
            }
        }
        Err(e) => html! { p.muted { "no thumbnail: " (e.to_string()) } },
    }
}

fn predictions_html(p: &PredictionTable, reference: Option<&ReferenceValues>) -> Markup {
    let dom = p.header.iter().position(|c| c == "in_domain");
    let shown = |c: &str| {
        c.parse::<f64>()
            .map(fmt_num)
            .unwrap_or_else(|_| c.to_string())
    };
    let (spec, pred) = (
        p.header.iter().position(|c| c == "specimen"),
        p.header.iter().position(|c| c == "prediction"),
    );
    let pairs: Vec<(f64, f64)> = match (spec, pred, reference) {
        (Some(si), Some(pi), Some(reference)) => p
            .rows
            .iter()
            .filter_map(|r| Some((reference.of(r.get(si)?)?, r.get(pi)?.parse().ok()?)))
            .collect(),
        _ => Vec::new(),
    };
    html! {
        h2 #predictions { "Predictions" }
        p {
            "From " code { "semvis predict" } ": the prediction with its interval; " code { "in_domain" }
            " false marks a specimen outside the training data (its features out of range or its \
             leverage high), named in " code { "outside" } "."
        }
        div.wide {
            table.sortable #predictions-table {
                thead { tr { @for c in &p.header { th { (c) } } } }
                tbody {
                    @for row in &p.rows {
                        @let out = dom.and_then(|i| row.get(i)).is_some_and(|v| v == "false");
                        tr class=[out.then_some("bad")] {
                            @for c in row { td data-v=(c) { (shown(c)) } }
                        }
                    }
                }
            }
        }
        @if let (false, Some(r)) = (pairs.is_empty(), reference) {
            (identity_scatter_svg(&pairs, &Axes {
                x: &r.column,
                y: "predicted",
                caption: &format!("{} against the prediction, the dashed line predicted = {}", r.column, r.column),
            }))
        }
    }
}

/// The labels of an [`identity_scatter_svg`].
struct Axes<'a> {
    x: &'a str,
    y: &'a str,
    caption: &'a str,
}

/// One point per specimen `(x, y)` on equal axes, and the dashed line y = x; each point's
/// tooltip names both values.
fn identity_scatter_svg(pairs: &[(f64, f64)], axes: &Axes) -> Markup {
    let (lo, hi) = pairs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &(m, p)| {
            (a.min(m).min(p), b.max(m).max(p))
        });
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 1.0 };
    let (lo, hi) = (lo - pad, hi + pad);
    let px = |v: f64| format!("{:.1}", 40.0 + 300.0 * (v - lo) / (hi - lo));
    let py = |v: f64| format!("{:.1}", 320.0 - 300.0 * (v - lo) / (hi - lo));
    html! {
        figure {
            svg width="360" height="350" viewBox="0 0 360 350" role="img" {
                rect x="40" y="20" width="300" height="300" fill="none" stroke="#999" {}
                line x1=(px(lo)) y1=(py(lo)) x2=(px(hi)) y2=(py(hi)) stroke="#999"
                    stroke-dasharray="4 3" {}
                @for &(m, p) in pairs {
                    circle cx=(px(m)) cy=(py(p)) r="4" fill="#d62728" {
                        title { (axes.x) " " (fmt_num(m)) ", " (axes.y) " " (fmt_num(p)) }
                    }
                }
                text x="190" y="345" text-anchor="middle" font-size="12" {
                    (axes.x) " (" (fmt_num(lo)) " .. " (fmt_num(hi)) ")"
                }
                text x="12" y="170" font-size="12" transform="rotate(-90 12 170)"
                    text-anchor="middle" { (axes.y) }
            }
            figcaption { (axes.caption) }
        }
    }
}

/// The batch's carbide measurement per specimen (OUT/specimens.csv, as `analyze` wrote it), with
/// the reference values beside it and against it when known.
fn specimens_html(out: &Path, reference: Option<&ReferenceValues>) -> Markup {
    let Ok(mut table) = csv::Reader::from_path(out.join("specimens.csv")) else {
        return html! {};
    };
    let Ok(header) = table.headers().cloned() else {
        return html! {};
    };
    let col = |name: &str| header.iter().position(|c| c == name);
    let (Some(si), Some(fi), Some(ai), Some(sdi), Some(pi), Some(ci), Some(ni)) = (
        col("specimen"),
        col("fields"),
        col("area_fraction_mean"),
        col("area_fraction_sd"),
        col("point_fraction_mean"),
        col("point_fraction_ci95"),
        col("particles"),
    ) else {
        return html! {};
    };
    let rows: Vec<csv::StringRecord> = table.records().filter_map(Result::ok).collect();
    if rows.is_empty() {
        return html! {};
    }
    let pct = |row: &csv::StringRecord, i: usize| -> Option<f64> {
        row.get(i)?.parse::<f64>().ok().map(|v| 100.0 * v)
    };
    let cell = |v: Option<f64>| v.map(fmt_num).unwrap_or_default();
    let pairs: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| Some((reference?.of(r.get(si)?)?, pct(r, ai)?)))
        .collect();
    html! {
        h2 #specimens { "Carbide content per specimen" }
        p {
            "The batch's measurement (" code { "specimens.csv" } "): the mean area fraction of a \
             specimen's fields with its field-to-field standard deviation, the ASTM E562 point \
             count with its 95 % confidence interval, and the particles not touching a border."
            @if let Some(r) = reference {
                " Beside it the reference values of the specimen table's column " code { (r.column) }
                " (in %) and the difference measured - reference, in points."
            }
        }
        div.wide {
            table.sortable #specimens-table {
                thead {
                    tr {
                        th { "specimen" } th { "fields" } th { "area %" } th { "sd" }
                        th { "point count %" } th { "95 % CI" } th { "particles" }
                        @if let Some(r) = reference { th { (r.column) } th { "difference" } }
                    }
                }
                tbody {
                    @for row in &rows {
                        @let specimen = row.get(si).unwrap_or_default();
                        @let area = pct(row, ai);
                        tr {
                            td data-v=(specimen) { (specimen) }
                            td data-v=(row.get(fi).unwrap_or_default()) { (row.get(fi).unwrap_or_default()) }
                            td data-v=(cell(area)) { (cell(area)) }
                            td data-v=(cell(pct(row, sdi))) { (cell(pct(row, sdi))) }
                            td data-v=(cell(pct(row, pi))) { (cell(pct(row, pi))) }
                            td { @if let Some(c) = pct(row, ci) { "± " (fmt_num(c)) } }
                            td data-v=(row.get(ni).unwrap_or_default()) { (row.get(ni).unwrap_or_default()) }
                            @if let Some(r) = reference {
                                @let known = r.of(specimen);
                                @let diff = known.zip(area).map(|(k, a)| a - k);
                                td data-v=(cell(known)) { (cell(known)) }
                                td data-v=(cell(diff)) { (cell(diff)) }
                            }
                        }
                    }
                }
            }
        }
        @if let (false, Some(r)) = (pairs.is_empty(), reference) {
            (identity_scatter_svg(&pairs, &Axes {
                x: &r.column,
                y: "measured area %",
                caption: &format!("the batch's area fraction against {}, the dashed line measured = reference", r.column),
            }))
        }
    }
}

const DEFINITIONS: &str = "<h2 id=definitions>How these numbers are computed</h2><ul>\
<li><b>Height field</b>: the grey levels of the micrograph, databar removed, read as heights; the pixel \
size comes from the instrument's metadata (or <code>--pixel-size</code>).</li>\
<li><b>3D visibility network</b>: nodes are grid points (a random sample, a lattice, all, or the strict \
local extrema); two are joined when the straight segment between them passes strictly above the \
linearly interpolated terrain at every grid-line crossing between them; decided exactly.</li>\
<li><b>density</b>: edges / (n (n - 1) / 2) (the article's eq. 1); <b>triadic census</b>: the count of \
node triples with 0, 1, 2 or 3 edges among them; <b>extreme number</b>: strict local maxima plus \
minima of the full-resolution field.</li>\
<li><b>Hurst exponent</b>: of the rows laid end to end, by rescaled range (calibrated R/S), DFA-1 and \
the variogram; <b>d3</b> = 3 - H(R/S); <b>box-counting dimension</b> of the Otsu-binarised image and \
differential box counting.</li>\
<li><b>area fraction</b>: the phase brighter than the threshold (ASTM E1245; Otsu's, after the \
protocol's background correction, denoising, hole filling, minimum area and split), with the E562 \
point fraction and 8-connected particles.</li>\
<li><b>Surface texture</b> (ISO 25178-2, after the batch's form removal): Sa, Sq, Ssk, Sku, Sp, Sv, \
Sz in grey levels; Sdq, Sdr (percent of developed area); Sal (µm when calibrated), Str and Std \
(degrees) from the autocorrelation and the angular spectrum; the radial PSD's slope and its Hurst \
exponent, -(slope + 2) / 2.</li>\
<li><b>Predictions</b>: multiple regression, a neural network, genetic programming and their hybrid, \
trained on the article's Table 3; intervals from cross-validated errors; the domain from the training \
ranges and the leverage.</li></ul>";

/// Writes the report of the batch in `out` to `page` atomically.
pub fn write_report(
    out: &Path,
    page: &Path,
    opts: &ReportOptions,
) -> Result<ReportSummary, ReportError> {
    let dir = match page.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let (html, mut summary) = report_html(out, &dir, opts)?;
    crate::output::write_atomic(page, html.as_bytes()).map_err(|cause| ReportError::Output {
        path: page.to_path_buf(),
        cause,
    })?;
    summary.path = page.to_path_buf();
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thumbnails_are_small_and_carry_the_bar() {
        let z = ndarray::Array2::from_shape_fn((480, 640), |(r, c)| ((r * 7 + c * 3) % 256) as f32);
        let (png, label) = thumbnail_png(&z, Some(1e-8));
        let img = image::load_from_memory(&png).unwrap().to_luma8();
        assert_eq!(img.dimensions(), (214, 160)); // 640/3 rounded up, 480/3
        assert_eq!(label.as_deref(), Some("1 µm")); // 6.4 µm wide: a fifth is 1.28 µm
                                                    // The bar: 1 µm = 100 px of the field = 33 px of the thumbnail, white inside black.
        assert_eq!(img.get_pixel(6, 152).0, [255]);
        assert_eq!(img.get_pixel(6 + 32, 152).0, [255]);
        assert_eq!(img.get_pixel(6 + 33, 152).0, [0]);
        let (_, none) = thumbnail_png(&z, None);
        assert_eq!(none, None);
    }

    #[test]
    fn links_are_percent_encoded_and_relative() {
        assert_eq!(
            url_path("it's #1.tif.surface.png"),
            "it%27s%20%231.tif.surface.png"
        );
        assert_eq!(url_path("50% \"best\".tif"), "50%25%20%22best%22.tif");
        assert_eq!(url_path("sub/ü.png"), "sub/%C3%BC.png");
        assert_eq!(url_path("../a-b_c~d.png"), "../a-b_c~d.png");
        assert_eq!(
            relative_link(Path::new("/a/b/c.png"), Path::new("/a/d")),
            "../b/c.png"
        );
        assert_eq!(
            relative_link(Path::new("/a/b/c.png"), Path::new("/a/b")),
            "c.png"
        );
    }
}
