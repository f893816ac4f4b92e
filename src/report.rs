//! One self-contained HTML page per batch (`semvis report`, `analyze --report`): summary with the
//! features' distributions, a sortable and filterable features table, a section per image
//! (thumbnail with a scale bar, the figures `analyze --figures` wrote, the numbers, warnings), the
//! failed and skipped files, predictions when given, and the definitions.
//!
//! Self-contained: CSS and JavaScript inline, thumbnails inline (PNG, base64), the figures linked
//! beside it in the output folder, no external URL. The page runs a self-test of its sorting when
//! opened with `#selftest` (the browser test reads the result from the DOM).

use crate::figures::scale_bar;
use crate::pipeline::{ImageRecord, FEATURE_COLUMNS};
use base64::Engine;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Longer side of the inline thumbnails, pixels.
pub const THUMBNAIL_PX: usize = 240;

/// Predictions to show: the table `semvis predict` writes, and optionally measured values per
/// specimen.
#[derive(Debug, Clone, Default)]
pub struct PredictionTable {
    /// Column names.
    pub header: Vec<String>,
    /// Rows, cells as text.
    pub rows: Vec<Vec<String>>,
    /// Measured value per specimen (for the measured-vs-predicted figure), if known.
    pub measured: Vec<(String, f64)>,
}

/// What a report shows besides the batch folder.
#[derive(Debug, Clone, Default)]
pub struct ReportOptions {
    /// Page title (default: the folder's name).
    pub title: Option<String>,
    /// Predictions of the batch's specimens.
    pub predictions: Option<PredictionTable>,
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

/// HTML-escapes text.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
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
fn histogram_svg(values: &[f64]) -> String {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return "<span class=muted>no values</span>".into();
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
    let mut s = String::from("<svg width=120 height=36 viewBox='0 0 120 36' role=img>");
    for (i, &c) in counts.iter().enumerate() {
        let bh = 32.0 * c as f64 / top;
        let _ = write!(
            s,
            "<rect x={} y={:.1} width=5 height={:.1} fill='#4a78b5'/>",
            i * 6,
            34.0 - bh,
            bh
        );
    }
    let _ = write!(
        s,
        "<title>{} values, {} .. {}</title></svg>",
        v.len(),
        fmt_num(lo),
        fmt_num(hi)
    );
    s
}

fn fmt_num(x: f64) -> String {
    if x == 0.0 || (x.abs() >= 1e-3 && x.abs() < 1e6) {
        let s = format!("{x:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
        if s.is_empty() || s == "-" {
            "0".into()
        } else {
            s
        }
    } else {
        format!("{x:.3e}")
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
dl{display:grid;grid-template-columns:max-content auto;gap:0 12px;font-size:12px;margin:0}dt{color:#555}dd{margin:0}";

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
    let mut h = String::with_capacity(1 << 20);
    let _ = write!(
        h,
        "<!DOCTYPE html><html lang=en><head><meta charset=utf-8><title>{}</title>\
         <meta name=viewport content='width=device-width'><style>{STYLE}</style></head><body>\
         <h1>{}</h1>",
        esc(&title),
        esc(&title)
    );
    // Summary.
    let first = &recs[0];
    let hashes: std::collections::BTreeSet<&str> =
        recs.iter().map(|r| r.parameter_hash.as_str()).collect();
    let total_s: f64 = ok
        .iter()
        .filter_map(|r| r.result.as_ref())
        .map(|r| r.timings.total_s)
        .sum();
    let _ = write!(
        h,
        "<h2 id=summary>Summary</h2><p>{} images analysed, {} failed, {} other files skipped; \
         analysis time {:.1} s (sum over images); semvis {}; protocol <b>{}</b>, parameter hash \
         <code>{}</code>{}.</p>",
        ok.len(),
        failed.len(),
        skipped.len(),
        total_s,
        esc(&first.semvis_version),
        esc(&first.parameters.protocol()),
        esc(&first.parameter_hash),
        if hashes.len() > 1 {
            format!(
                " <span class=warn>(the results were made with {} different parameter sets)</span>",
                hashes.len()
            )
        } else {
            String::new()
        }
    );
    let params = serde_json::to_value(&first.parameters).unwrap_or_default();
    h.push_str("<details><summary>Parameters</summary><dl>");
    if let Some(map) = params.as_object() {
        for (k, v) in map {
            let _ = write!(h, "<dt>{}</dt><dd>{}</dd>", esc(k), esc(&v.to_string()));
        }
    }
    h.push_str("</dl></details>");
    // The features, per image, as text cells.
    let cells: Vec<Vec<String>> = ok
        .iter()
        .map(|r| r.result.as_ref().expect("filtered").features.cells())
        .collect();
    let columns: Vec<&str> = FEATURE_COLUMNS[1..].to_vec();
    h.push_str("<div>");
    for (j, name) in columns.iter().enumerate() {
        let values: Vec<f64> = cells
            .iter()
            .filter_map(|row| row.get(j).and_then(|c| c.parse().ok()))
            .collect();
        if values.is_empty() {
            continue;
        }
        let _ = write!(
            h,
            "<div class=hist>{}<br>{}</div>",
            esc(name),
            histogram_svg(&values)
        );
    }
    h.push_str("</div>");
    // The table.
    h.push_str(
        "<h2 id=features-table>Features per image</h2><p><label>Filter by file name: <input \
         id=filter type=search></label> <span class=muted>click a column header to sort</span></p>\
         <div class=wide><table id=features class=sortable><thead><tr><th>file</th>",
    );
    for c in &columns {
        let _ = write!(h, "<th>{}</th>", esc(c));
    }
    h.push_str("</tr></thead><tbody>");
    for (i, (r, row)) in ok.iter().zip(&cells).enumerate() {
        let _ = write!(h, "<tr><td><a href='#img-{i}'>{}</a></td>", esc(&r.file));
        for c in row {
            let shown = c.parse::<f64>().map(fmt_num).unwrap_or_else(|_| c.clone());
            let _ = write!(h, "<td data-v='{}'>{}</td>", esc(c), esc(&shown));
        }
        h.push_str("</tr>");
    }
    h.push_str("</tbody></table></div>");
    // Per image.
    h.push_str("<h2 id=images>Images</h2>");
    for (i, r) in ok.iter().enumerate() {
        let res = r.result.as_ref().expect("filtered");
        let _ = write!(
            h,
            "<section id='img-{i}'><h3>{}</h3><div class=img>",
            esc(&r.file)
        );
        h.push_str(&thumbnail_figure(r));
        for fig in &res.figures {
            let p = out.join(fig);
            if p.is_file() {
                let _ = write!(
                    h,
                    "<figure><img src='{}' alt='{}'><figcaption>{}</figcaption></figure>",
                    esc(&relative_link(&p, page_dir)),
                    esc(fig),
                    esc(figure_caption(fig))
                );
            }
        }
        let img = &res.image;
        let f = &res.features;
        let _ = write!(
            h,
            "<dl><dt>size</dt><dd>{}x{} px (of {}x{}; crop {})</dd><dt>pixel size</dt><dd>{}</dd>\
             <dt>instrument</dt><dd>{}</dd><dt>network</dt><dd>{} nodes, {} edges, density {}</dd>\
             <dt>Hurst (R/S, DFA, variogram)</dt><dd>{}, {}, {}</dd><dt>extreme number</dt><dd>{}</dd>\
             <dt>area fraction</dt><dd>{}</dd><dt>time</dt><dd>{:.2} s</dd></dl>",
            img.width,
            img.height,
            img.original_width,
            img.original_height,
            esc(&img.crop_method),
            img.pixel_size_m
                .map(|p| format!("{} nm ({})", fmt_num(p * 1e9), esc(&img.calibration_source)))
                .unwrap_or_else(|| "unknown".into()),
            esc(img.instrument.as_deref().unwrap_or("unknown")),
            f.nodes,
            f.edges,
            f.density.map(fmt_num).unwrap_or_else(|| "-".into()),
            fmt_num(f.hurst_rs),
            fmt_num(f.hurst_dfa),
            fmt_num(f.hurst_variogram),
            f.extreme_number,
            fmt_num(f.area_fraction),
            res.timings.total_s
        );
        h.push_str("</div>");
        if !img.warnings.is_empty() {
            h.push_str("<ul class=warn>");
            for w in &img.warnings {
                let _ = write!(h, "<li>{}</li>", esc(w));
            }
            h.push_str("</ul>");
        }
        h.push_str("</section>");
    }
    // Failures.
    h.push_str("<h2 id=failures>Failed and skipped files</h2>");
    if failed.is_empty() && skipped.is_empty() {
        h.push_str("<p>None.</p>");
    } else {
        h.push_str(
            "<table class=sortable><thead><tr><th>file</th><th>stage</th><th>message</th></tr>\
             </thead><tbody>",
        );
        for r in &failed {
            let e = r.error.as_ref().expect("filtered");
            let _ = write!(
                h,
                "<tr class=bad><td>{}</td><td>{}</td><td style='text-align:left'>{}</td></tr>",
                esc(&r.file),
                esc(e.stage.as_str()),
                esc(&e.message)
            );
        }
        for (file, message) in &skipped {
            let _ = write!(
                h,
                "<tr><td>{}</td><td>skipped</td><td style='text-align:left'>{}</td></tr>",
                esc(file),
                esc(message)
            );
        }
        h.push_str("</tbody></table>");
    }
    if let Some(p) = &opts.predictions {
        h.push_str(&predictions_html(p));
    }
    h.push_str(DEFINITIONS);
    let _ = writeln!(h, "<script>{SCRIPT}</script></body></html>");
    let summary = ReportSummary {
        path: PathBuf::new(),
        bytes: h.len(),
        images: ok.len(),
        failed: failed.len(),
        skipped: skipped.len(),
    };
    Ok((h, summary))
}

fn figure_caption(name: &str) -> &'static str {
    if name.ends_with(".surface.png") {
        "the height field as a shaded surface"
    } else if name.ends_with(".network.png") {
        "the visibility network of a lattice of nodes over the image"
    } else if name.ends_with(".hurst.png") {
        "Hurst log-log fits (R/S, DFA)"
    } else {
        ""
    }
}

/// The inline thumbnail of an image's source file, read as the batch read it (page, crop); a note
/// when the file is no longer there.
fn thumbnail_figure(r: &ImageRecord) -> String {
    let opts = semvis_image::ReadOptions {
        page: r.parameters.page,
        crop: r.parameters.crop,
        pixel_size_m: r.parameters.pixel_size_m,
        max_pixels: r.parameters.max_pixels,
        ..semvis_image::ReadOptions::default()
    };
    match semvis_image::read_height_field(Path::new(&r.path), &opts) {
        Ok(f) => {
            let (png, label) = thumbnail_png(&f.heights, f.pixel_size_m);
            let data = base64::engine::general_purpose::STANDARD.encode(png);
            format!(
                "<figure><img src='data:image/png;base64,{data}' alt='thumbnail'><figcaption>\
                 the micrograph (databar removed){}</figcaption></figure>",
                label
                    .map(|l| format!("; scale bar {}", esc(&l)))
                    .unwrap_or_else(|| "; no pixel size, no scale bar".into())
            )
        }
        Err(e) => format!("<p class=muted>no thumbnail: {}</p>", esc(&e.to_string())),
    }
}

fn predictions_html(p: &PredictionTable) -> String {
    let mut h = String::from("<h2 id=predictions>Predictions</h2>");
    h.push_str(
        "<p>From <code>semvis predict</code>: the prediction with its interval; <code>in_domain\
         </code> false marks a specimen outside the training data (its features out of range or \
         its leverage high), named in <code>outside</code>.</p><div class=wide><table \
         class=sortable id=predictions-table><thead><tr>",
    );
    for c in &p.header {
        let _ = write!(h, "<th>{}</th>", esc(c));
    }
    h.push_str("</tr></thead><tbody>");
    let dom = p.header.iter().position(|c| c == "in_domain");
    for row in &p.rows {
        let out = dom.and_then(|i| row.get(i)).is_some_and(|v| v == "false");
        let _ = write!(h, "<tr{}>", if out { " class=bad" } else { "" });
        for c in row {
            let shown = c.parse::<f64>().map(fmt_num).unwrap_or_else(|_| c.clone());
            let _ = write!(h, "<td data-v='{}'>{}</td>", esc(c), esc(&shown));
        }
        h.push_str("</tr>");
    }
    h.push_str("</tbody></table></div>");
    let (spec, pred) = (
        p.header.iter().position(|c| c == "specimen"),
        p.header.iter().position(|c| c == "prediction"),
    );
    if let (Some(si), Some(pi), false) = (spec, pred, p.measured.is_empty()) {
        let pairs: Vec<(f64, f64)> = p
            .rows
            .iter()
            .filter_map(|r| {
                let m = p
                    .measured
                    .iter()
                    .find(|(s, _)| Some(s) == r.get(si).as_ref().map(|x| *x))?
                    .1;
                Some((m, r.get(pi)?.parse().ok()?))
            })
            .collect();
        if !pairs.is_empty() {
            h.push_str(&measured_vs_predicted_svg(&pairs));
        }
    }
    h
}

/// Measured against predicted, one point per specimen, and the line predicted = measured.
fn measured_vs_predicted_svg(pairs: &[(f64, f64)]) -> String {
    let (lo, hi) = pairs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &(m, p)| {
            (a.min(m).min(p), b.max(m).max(p))
        });
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 1.0 };
    let (lo, hi) = (lo - pad, hi + pad);
    let px = |v: f64| 40.0 + 300.0 * (v - lo) / (hi - lo);
    let py = |v: f64| 320.0 - 300.0 * (v - lo) / (hi - lo);
    let mut s = format!(
        "<figure><svg width=360 height=350 viewBox='0 0 360 350' role=img>\
         <rect x=40 y=20 width=300 height=300 fill=none stroke='#999'/>\
         <line x1={:.1} y1={:.1} x2={:.1} y2={:.1} stroke='#999' stroke-dasharray='4 3'/>",
        px(lo),
        py(lo),
        px(hi),
        py(hi)
    );
    for &(m, p) in pairs {
        let _ = write!(
            s,
            "<circle cx={:.1} cy={:.1} r=4 fill='#d62728'><title>measured {}, predicted {}</title></circle>",
            px(m),
            py(p),
            fmt_num(m),
            fmt_num(p)
        );
    }
    let _ = write!(
        s,
        "<text x=190 y=345 text-anchor=middle font-size=12>measured ({} .. {})</text>\
         <text x=12 y=170 font-size=12 transform='rotate(-90 12 170)' text-anchor=middle>predicted</text>\
         </svg><figcaption>measured against predicted, the dashed line predicted = measured</figcaption></figure>",
        fmt_num(lo),
        fmt_num(hi)
    );
    s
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
<li><b>area fraction</b>: the phase brighter than the Otsu threshold (ASTM E1245), with the E562 point \
fraction and 8-connected particles.</li>\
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
    fn links_and_escapes() {
        assert_eq!(
            esc("<a href=\"x\">&</a>"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&lt;/a&gt;"
        );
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
