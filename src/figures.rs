//! PNG figures drawn with plotters' bitmap backend (no external programs): the height field as a
//! shaded 3D surface (like the article's Fig. 2), a visibility network drawn over the image (Fig. 4),
//! log-log fits of the Hurst estimators, and measured against predicted values per model (Fig. 9).
//!
//! Text (titles, axis labels) is drawn with the font embedded in semvis (DejaVu Sans, subset to
//! Latin, Greek and the signs of units: `data/fonts/`), through plotters' `ab_glyph` backend, so
//! figures read the same on every machine and no fontconfig or freetype is linked. A figure is
//! drawn into memory, encoded as PNG and written atomically: a failed write (a full disk) leaves
//! no partial file.

use ndarray::Array2;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use semvis_fractal::LogLogFit;
use semvis_visibility::graph::Csr;
use semvis_visibility::nodes::Node;
use std::path::{Path, PathBuf};

/// A figure could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// Plotters failed (the message says why).
    #[error("{path}: cannot draw the figure: {message}")]
    Draw {
        /// The PNG being written.
        path: PathBuf,
        /// Plotters' message.
        message: String,
    },
    /// The PNG could not be written (the error says why: no space, no permission, a name too
    /// long).
    #[error("{path}: cannot write the figure: {cause}")]
    Write {
        /// The PNG being written.
        path: PathBuf,
        /// The error.
        cause: std::io::Error,
    },
    /// The data cannot be plotted (empty, not finite, lengths differ).
    #[error("{path}: nothing to plot: {message}")]
    Data {
        /// The PNG being written.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
type DrawResult = Result<(), String>;

/// The embedded font (see the module docs).
const FONT: &[u8] = include_bytes!("../data/fonts/DejaVuSans-subset.ttf");

/// Registers [`FONT`] as plotters' `sans-serif` once per process.
fn register_font() -> Result<(), String> {
    static REGISTERED: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
                .map_err(|_| "the embedded font cannot be read".to_string())
        })
        .clone()
}

/// Draws a `size` figure into memory (on white) and writes it to `path` as a PNG, atomically.
fn render_png(
    path: &Path,
    size: (u32, u32),
    draw: impl Fn(&Area) -> DrawResult,
) -> Result<(), FigureError> {
    let rgb = vec![255u8; size.0 as usize * size.1 as usize * 3];
    render_over(path, size, rgb, draw)
}

/// Draws on the RGB pixels `rgb` (`size`, row by row) and writes them to `path` as a PNG,
/// atomically.
fn render_over(
    path: &Path,
    size: (u32, u32),
    mut rgb: Vec<u8>,
    draw: impl Fn(&Area) -> DrawResult,
) -> Result<(), FigureError> {
    let draw_error = |message: String| FigureError::Draw {
        path: path.to_path_buf(),
        message,
    };
    register_font().map_err(draw_error)?;
    let (w, h) = size;
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        draw(&root).map_err(draw_error)?;
        root.present().map_err(|e| draw_error(e.to_string()))?;
    }
    let img = image::RgbImage::from_raw(w, h, rgb).expect("the buffer is w x h x 3");
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| draw_error(e.to_string()))?;
    crate::output::write_atomic(path, &png).map_err(|cause| FigureError::Write {
        path: path.to_path_buf(),
        cause,
    })
}

fn s<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// A perceptual-ish colour ramp (dark blue -> teal -> yellow) for t in [0, 1].
fn ramp(t: f64) -> (f64, f64, f64) {
    let stops = [
        (0.0, (0.23, 0.11, 0.45)),
        (0.35, (0.13, 0.45, 0.56)),
        (0.7, (0.28, 0.74, 0.43)),
        (1.0, (0.99, 0.91, 0.15)),
    ];
    let t = t.clamp(0.0, 1.0);
    for w in stops.windows(2) {
        let ((t0, c0), (t1, c1)) = (w[0], w[1]);
        if t <= t1 {
            let u = (t - t0) / (t1 - t0);
            return (
                c0.0 + u * (c1.0 - c0.0),
                c0.1 + u * (c1.1 - c0.1),
                c0.2 + u * (c1.2 - c0.2),
            );
        }
    }
    stops[3].1
}

fn min_max(z: &Array2<f32>) -> (f64, f64) {
    z.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v as f64), b.max(v as f64))
        })
}

/// The height field `z[[row, col]]` as a shaded 3D surface seen from above at 45° azimuth and
/// 35° elevation: quads drawn back to front (painter's algorithm), coloured by height and shaded
/// by a Lambertian light. Fields larger than 96 pixels a side are block-averaged first. The
/// vertical scale is 0.35 of the field's width for the full height range.
pub fn surface_3d(
    z: &Array2<f32>,
    extent_m: Option<(f64, f64)>,
    path: &Path,
    title: &str,
) -> Result<(), FigureError> {
    let data_err = |m: &str| FigureError::Data {
        path: path.to_path_buf(),
        message: m.to_string(),
    };
    if z.nrows() < 2 || z.ncols() < 2 || z.iter().any(|v| !v.is_finite()) {
        return Err(data_err("the field needs 2x2 finite heights"));
    }
    let (g, _) = semvis_image::ops::resample_block_mean(z, 96);
    let (rows, cols) = g.dim();
    let (lo, hi) = min_max(&g);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let side = (rows.max(cols) - 1) as f64;
    // World coordinates: x along columns, y along rows, both in [-1, 1] of the longer side.
    let world = |r: usize, c: usize| -> [f64; 3] {
        [
            2.0 * c as f64 / side - (cols - 1) as f64 / side,
            2.0 * r as f64 / side - (rows - 1) as f64 / side,
            0.7 * (g[[r, c]] as f64 - lo) / span,
        ]
    };
    let (az, el) = (45f64.to_radians(), 35f64.to_radians());
    let project = |p: [f64; 3]| -> (f64, f64, f64) {
        let x = p[0] * az.cos() - p[1] * az.sin();
        let y = p[0] * az.sin() + p[1] * az.cos();
        let up = p[2] * el.cos() - y * el.sin();
        let depth = -y * el.cos() - p[2] * el.sin();
        (x, up, depth)
    };
    let mut quads = Vec::with_capacity((rows - 1) * (cols - 1));
    let light = {
        let l = [-0.5f64, -0.8, 1.2];
        let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        [l[0] / n, l[1] / n, l[2] / n]
    };
    let (mut umin, mut umax, mut vmin, mut vmax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for r in 0..rows - 1 {
        for c in 0..cols - 1 {
            let w = [
                world(r, c),
                world(r, c + 1),
                world(r + 1, c + 1),
                world(r + 1, c),
            ];
            let a = [w[2][0] - w[0][0], w[2][1] - w[0][1], w[2][2] - w[0][2]];
            let b = [w[3][0] - w[1][0], w[3][1] - w[1][1], w[3][2] - w[1][2]];
            let mut n = [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ];
            if n[2] < 0.0 {
                n = [-n[0], -n[1], -n[2]];
            }
            let nn = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-12);
            let lambert = ((n[0] * light[0] + n[1] * light[1] + n[2] * light[2]) / nn).max(0.0);
            let shade = 0.5 + 0.5 * lambert;
            let h = (w.iter().map(|p| p[2]).sum::<f64>() / 4.0) / 0.7;
            let (cr, cg, cb) = ramp(h);
            let pts: Vec<(f64, f64, f64)> = w.iter().map(|&p| project(p)).collect();
            for p in &pts {
                umin = umin.min(p.0);
                umax = umax.max(p.0);
                vmin = vmin.min(p.1);
                vmax = vmax.max(p.1);
            }
            let depth = pts.iter().map(|p| p.2).sum::<f64>() / 4.0;
            let colour = RGBColor(
                (255.0 * cr * shade) as u8,
                (255.0 * cg * shade) as u8,
                (255.0 * cb * shade) as u8,
            );
            quads.push((depth, pts, colour));
        }
    }
    // Far quads first.
    quads.sort_by(|a, b| b.0.total_cmp(&a.0));
    let size = (800u32, 640u32);
    render_png(path, size, |root| {
        let top = 50.0;
        let (w, h) = (size.0 as f64 - 40.0, size.1 as f64 - top - 20.0);
        let k = (w / (umax - umin)).min(h / (vmax - vmin));
        let ox = 20.0 + (w - k * (umax - umin)) / 2.0;
        let oy = top + (h - k * (vmax - vmin)) / 2.0;
        let to_px = |p: &(f64, f64, f64)| -> (i32, i32) {
            (
                (ox + k * (p.0 - umin)).round() as i32,
                (oy + k * (vmax - p.1)).round() as i32,
            )
        };
        // The base of the field (height lo) behind the surface, its two front edges labelled with
        // the field's width and height, and a height axis at its left corner.
        let corners: Vec<(i32, i32)> = [(0, 0), (0, cols - 1), (rows - 1, cols - 1), (rows - 1, 0)]
            .iter()
            .map(|&(r, c)| {
                let w = world(r, c);
                to_px(&project([w[0], w[1], 0.0]))
            })
            .collect();
        let frame = RGBColor(90, 90, 90);
        let mut ring = corners.clone();
        ring.push(corners[0]);
        root.draw(&PathElement::new(ring, frame.stroke_width(1)))
            .map_err(s)?;
        let label = |n: usize, metres: Option<f64>| match metres {
            Some(m) => format!("{} µm", crate::output::fmt_num(m * 1e6)),
            None => format!("{n} px"),
        };
        let (x_label, y_label) = (
            label(z.ncols(), extent_m.map(|e| e.0)),
            label(z.nrows(), extent_m.map(|e| e.1)),
        );
        let font = ("sans-serif", 15).into_font();
        // Corner 2 (last row, last column) and 3 (last row, first column) bound the columns' edge;
        // corners 1 and 2 the rows' edge.
        let mid = |a: (i32, i32), b: (i32, i32)| ((a.0 + b.0) / 2, (a.1 + b.1) / 2);
        let (mx, my) = mid(corners[2], corners[3]);
        root.draw(&Text::new(
            format!("x: {x_label}"),
            (mx - 40, my + 14),
            font.clone(),
        ))
        .map_err(s)?;
        let (mx, my) = mid(corners[1], corners[2]);
        root.draw(&Text::new(
            format!("y: {y_label}"),
            (mx + 8, my + 14),
            font.clone(),
        ))
        .map_err(s)?;
        let left = *corners.iter().min_by_key(|p| p.0).expect("four corners");
        let (lr, lc) = [(0, 0), (0, cols - 1), (rows - 1, cols - 1), (rows - 1, 0)]
            [corners.iter().position(|p| *p == left).expect("found")];
        let w = world(lr, lc);
        let top_px = to_px(&project([w[0], w[1], 0.7]));
        root.draw(&PathElement::new(vec![left, top_px], frame.stroke_width(1)))
            .map_err(s)?;
        root.draw(&Text::new(
            format!("{lo:.1}"),
            (left.0 - 6, left.1 + 2),
            font.clone(),
        ))
        .map_err(s)?;
        root.draw(&Text::new(
            format!("{hi:.1} (height, grey level)"),
            (top_px.0 - 6, top_px.1 - 18),
            font,
        ))
        .map_err(s)?;
        for (_, pts, colour) in &quads {
            let poly: Vec<(i32, i32)> = pts.iter().map(to_px).collect();
            root.draw(&Polygon::new(poly.clone(), colour.filled()))
                .map_err(s)?;
            // The outline in the same colour closes hairline gaps between neighbours.
            let mut ring = poly;
            ring.push(ring[0]);
            root.draw(&PathElement::new(ring, *colour)).map_err(s)?;
        }
        root.draw(&Text::new(
            title.to_string(),
            (20, 15),
            ("sans-serif", 22).into_font(),
        ))
        .map_err(s)?;
        Ok(())
    })
}

/// The outline colour of particles inside the field, and of those touching its border.
pub const OVERLAY_COLOURS: [(u8, u8, u8); 2] = [(230, 30, 30), (0, 160, 255)];

/// The overlay's title, two lines: the image; the threshold(s), the area fraction and the
/// particles.
pub fn phase_overlay_title(name: &str, r: &semvis_measures::phase::PhaseReport) -> String {
    let t: Vec<String> = r.thresholds.iter().map(|t| format!("{t:.1}")).collect();
    format!(
        "{name}\nthreshold {}, area fraction {:.2} %, {} particles ({} at the border)",
        t.join(", "),
        100.0 * r.area_fraction,
        r.particles.count,
        r.particles.touching_border
    )
}

/// Height of the overlay's title band (two lines), pixels.
const OVERLAY_TITLE_PX: usize = 46;

/// Narrow fields are drawn enlarged (by a whole factor, up to 8) to at least this width, so that
/// the outlines and the title can be read.
const OVERLAY_MIN_WIDTH: usize = 640;

/// The phase overlay: the micrograph `z` (grey levels stretched) under a title band (lines
/// separated by `\n`), each pixel drawn as a k x k block (k = 1 from 640 pixels wide, up to 8
/// for narrow fields), with each particle's boundary pixels (those with a 4-neighbour outside
/// it) in red, or in blue for particles touching the border, and a scale bar when the pixel size
/// (metres) is known.
pub fn phase_overlay(
    z: &Array2<f32>,
    particles: &semvis_measures::particles::LabelledParticles,
    pixel_size_m: Option<f64>,
    path: &Path,
    title: &str,
) -> Result<(), FigureError> {
    let (rows, cols) = z.dim();
    if rows == 0 || cols == 0 || particles.labels.dim() != (rows, cols) {
        return Err(FigureError::Data {
            path: path.to_path_buf(),
            message: format!(
                "a {rows}x{cols} field with {:?} labels",
                particles.labels.dim()
            ),
        });
    }
    let (lo, hi) = min_max(z);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let k = OVERLAY_MIN_WIDTH.div_ceil(cols).clamp(1, 8);
    let top = OVERLAY_TITLE_PX;
    let (fw, fh) = (cols * k, rows * k + top);
    let mut rgb = vec![255u8; fw * fh * 3];
    let edge = semvis_measures::particles::boundary(&particles.labels);
    for ((y, x), &v) in z.indexed_iter() {
        let l = particles.labels[[y, x]];
        let colour = if edge[[y, x]] {
            let border = particles.particles[l as usize - 1].touching_border;
            OVERLAY_COLOURS[usize::from(border)]
        } else {
            let g = (255.0 * (v as f64 - lo) / span).round().clamp(0.0, 255.0) as u8;
            (g, g, g)
        };
        for yy in y * k + top..(y + 1) * k + top {
            for xx in x * k..(x + 1) * k {
                let i = (yy * fw + xx) * 3;
                rgb[i..i + 3].copy_from_slice(&[colour.0, colour.1, colour.2]);
            }
        }
    }
    render_over(path, (fw as u32, fh as u32), rgb, |root| {
        for (i, line) in title.lines().take(2).enumerate() {
            root.draw(&Text::new(
                line.to_string(),
                (6, 5 + 20 * i as i32),
                ("sans-serif", 16).into_font(),
            ))
            .map_err(s)?;
        }
        let bar = pixel_size_m.and_then(|p| {
            let (length_m, label) = scale_bar(p * cols as f64)?;
            Some(((length_m / p * k as f64).round() as i32, label))
        });
        if let Some((px, label)) = bar.filter(|(px, _)| *px >= 4 && rows * k >= 40) {
            draw_scale_bar(root, (10, fh as i32 - 10), px, label)?;
        }
        Ok(())
    })
}

/// A scale bar `px` pixels long ending at the bottom left corner `(x0, y1)` and its label above
/// it, white on a black box that holds both: readable over any grey level.
fn draw_scale_bar(root: &Area, (x0, y1): (i32, i32), px: i32, label: String) -> DrawResult {
    root.draw(&Rectangle::new(
        [(x0 - 4, y1 - 30), (x0 + px.max(60) + 4, y1 + 4)],
        BLACK.filled(),
    ))
    .map_err(s)?;
    root.draw(&Rectangle::new(
        [(x0, y1 - 6), (x0 + px, y1)],
        WHITE.filled(),
    ))
    .map_err(s)?;
    root.draw(&Text::new(
        label,
        (x0, y1 - 26),
        ("sans-serif", 16).into_font().color(&WHITE),
    ))
    .map_err(s)
}

/// A scale bar for a field `width_m` wide: the largest 1, 2 or 5 times a power of ten not above a
/// fifth of the width, and its label (`nm`, `µm` or `mm`).
pub fn scale_bar(width_m: f64) -> Option<(f64, String)> {
    if !(width_m.is_finite() && width_m > 0.0) {
        return None;
    }
    let target = width_m / 5.0;
    let decade = 10f64.powf(target.log10().floor());
    let length = [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|&l| l <= target * (1.0 + 1e-9))
        .unwrap_or(decade);
    let (value, unit) = if length >= 1e-3 {
        (length * 1e3, "mm")
    } else if length >= 1e-6 {
        (length * 1e6, "µm")
    } else {
        (length * 1e9, "nm")
    };
    let value = (value * 1e6).round() / 1e6;
    Some((length, format!("{value} {unit}")))
}

/// The field `z` as a grey image with the visibility network `graph` over `nodes` (ids = positions
/// in `nodes`, `(row, col)` grid points of `z`) drawn on it: edges as translucent red lines, nodes
/// as dots; with a labelled scale bar (a round length, see [`scale_bar`]) when the
/// pixel size of `z` (metres) is known.
pub fn network_overlay(
    z: &Array2<f32>,
    nodes: &[Node],
    graph: &Csr,
    pixel_size_m: Option<f64>,
    path: &Path,
    title: &str,
) -> Result<(), FigureError> {
    let (rows, cols) = z.dim();
    if rows < 2 || cols < 2 || graph.node_count() != nodes.len() {
        return Err(FigureError::Data {
            path: path.to_path_buf(),
            message: format!(
                "a {cols}x{rows} field with {} nodes and a graph of {}",
                nodes.len(),
                graph.node_count()
            ),
        });
    }
    let k = (640.0 / rows.max(cols) as f64).max(1.0);
    let (lo, hi) = min_max(z);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let img_w = (cols as f64 * k).ceil() as u32;
    let img_h = (rows as f64 * k).ceil() as u32;
    // Two lines above the field: the title, and the degree scale.
    let top = 58u32;
    let size = (img_w + 20, img_h + top + 10);
    render_png(path, size, |root| {
        let (ox, oy) = (10.0, top as f64);
        for r in 0..rows {
            for c in 0..cols {
                // Lightened (the upper half of the grey range), so that nodes and edges stand
                // out on dark and bright parts alike.
                let g = (128.0 + 127.0 * (z[[r, c]] as f64 - lo) / span) as u8;
                let x0 = (ox + c as f64 * k) as i32;
                let y0 = (oy + r as f64 * k) as i32;
                let x1 = (ox + (c + 1) as f64 * k) as i32;
                let y1 = (oy + (r + 1) as f64 * k) as i32;
                root.draw(&Rectangle::new(
                    [(x0, y0), (x1.max(x0 + 1), y1.max(y0 + 1))],
                    RGBColor(g, g, g).filled(),
                ))
                .map_err(s)?;
            }
        }
        let at = |n: Node| -> (i32, i32) {
            (
                (ox + (n.1 as f64 + 0.5) * k) as i32,
                (oy + (n.0 as f64 + 0.5) * k) as i32,
            )
        };
        // Thin edges, the more translucent the more there are, so that a dense network shows
        // its structure rather than a solid mat; nodes on top, coloured by degree.
        let alpha = edge_alpha(graph.edge_count() as usize);
        let edge_style = RGBAColor(230, 40, 20, alpha).stroke_width(1);
        for (u, v) in graph.edges() {
            root.draw(&PathElement::new(
                vec![at(nodes[u as usize]), at(nodes[v as usize])],
                edge_style,
            ))
            .map_err(s)?;
        }
        let degrees = graph.degrees();
        let (dmin, dmax) = degrees
            .iter()
            .fold((u32::MAX, 0u32), |(a, b), &d| (a.min(d), b.max(d)));
        let share = |d: u32| {
            if dmax > dmin {
                (d - dmin) as f64 / (dmax - dmin) as f64
            } else {
                0.5
            }
        };
        for (&n, &d) in nodes.iter().zip(&degrees) {
            root.draw(&Circle::new(at(n), 4, BLACK.filled()))
                .map_err(s)?;
            root.draw(&Circle::new(at(n), 3, viridis(share(d)).filled()))
                .map_err(s)?;
        }
        // The degree scale, under the title.
        let small = ("sans-serif", 14).into_font();
        root.draw(&Text::new(
            format!("degree {dmin}"),
            (10, 34),
            small.clone(),
        ))
        .map_err(s)?;
        let (lx, ly, lw) = (90, 36, 120);
        for i in 0..lw {
            root.draw(&Rectangle::new(
                [(lx + i, ly), (lx + i + 1, ly + 10)],
                viridis(i as f64 / (lw - 1) as f64).filled(),
            ))
            .map_err(s)?;
        }
        root.draw(&Text::new(format!("{dmax}"), (lx + lw + 6, 34), small))
            .map_err(s)?;
        let bar = pixel_size_m.and_then(|p| {
            let (length_m, label) = scale_bar(p * cols as f64)?;
            Some(((length_m / p * k).round() as i32, label))
        });
        if let Some((px, label)) = bar.filter(|(px, _)| *px >= 4) {
            let (x0, y1) = (ox as i32 + 10, oy as i32 + img_h as i32 - 10);
            draw_scale_bar(root, (x0, y1), px, label)?;
        }
        root.draw(&Text::new(
            title.to_string(),
            (10, 8),
            ("sans-serif", 17).into_font(),
        ))
        .map_err(s)?;
        Ok(())
    })
}

/// The opacity of a network figure's edges: 1 over the edge count's share of 300 edges, within
/// [0.06, 0.6] (a few dozen edges show solid, thousands as a haze that shows where they run).
pub fn edge_alpha(edges: usize) -> f64 {
    (300.0 / edges.max(1) as f64).clamp(0.06, 0.6)
}

/// The viridis colour map (matplotlib's) at `t` in [0, 1], by linear interpolation between five
/// of its colours: dark blue-violet (0) to yellow (1), ordered in lightness for any reader.
pub fn viridis(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let mix = |a: f64, b: f64| (a + f * (b - a)).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

const PALETTE: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

fn padded(lo: f64, hi: f64) -> (f64, f64) {
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 };
    (lo - pad, hi + pad)
}

/// Log-log fits (points and fitted lines), one colour per named fit, e.g. R/S and DFA of the
/// Hurst exponent (slopes are the estimates).
pub fn loglog_fits(
    fits: &[(&str, &LogLogFit)],
    fit_range: Option<(f64, f64)>,
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
) -> Result<(), FigureError> {
    let all_x: Vec<f64> = fits.iter().flat_map(|f| f.1.log_scale.clone()).collect();
    let all_y: Vec<f64> = fits.iter().flat_map(|f| f.1.log_value.clone()).collect();
    if all_x.is_empty() || all_x.iter().chain(&all_y).any(|v| !v.is_finite()) {
        return Err(FigureError::Data {
            path: path.to_path_buf(),
            message: "no finite fit points".into(),
        });
    }
    let fold = |v: &[f64]| {
        v.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            })
    };
    let (x0, x1) = padded(fold(&all_x).0, fold(&all_x).1);
    let (y0, y1) = padded(fold(&all_y).0, fold(&all_y).1);
    render_png(path, (800, 600), |root| {
        let mut chart = loglog_chart(root, title, (x0, x1), (y0, y1), (x_label, y_label))?;
        if let Some((a, b2)) = fit_range {
            // The scales the fits use, as a light band behind the points.
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a, y0), (b2, y1)],
                    BLACK.mix(0.08).filled(),
                )))
                .map_err(s)?;
        }
        for (i, (name, fit)) in fits.iter().enumerate() {
            let colour = PALETTE[i % PALETTE.len()];
            let pts: Vec<(f64, f64)> = fit
                .log_scale
                .iter()
                .copied()
                .zip(fit.log_value.iter().copied())
                .collect();
            let series = chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 5, colour.filled())))
                .map_err(s)?;
            series
                .label(format!("{name}: slope {:.3}, R² {:.3}", fit.slope, fit.r2))
                .legend(move |(x, y)| Circle::new((x, y), 5, colour.filled()));
            let (a, b2) = fold(&fit.log_scale);
            chart
                .draw_series(LineSeries::new(
                    [a, b2].map(|x| (x, fit.intercept + fit.slope * x)),
                    colour.stroke_width(2),
                ))
                .map_err(s)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(s)?;
        Ok(())
    })
}

/// The chart of the log-log figures: a title, the axes' ranges and labels, the mesh.
fn loglog_chart<'a, 'b>(
    root: &'a Area<'b>,
    title: &str,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    (x_label, y_label): (&str, &str),
) -> Result<ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>, String>
{
    let mut b = ChartBuilder::on(root);
    b.margin(15);
    b.caption(title, ("sans-serif", 18))
        .x_label_area_size(45)
        .y_label_area_size(60);
    let mut chart = b.build_cartesian_2d(x0..x1, y0..y1).map_err(s)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()
        .map_err(s)?;
    Ok(chart)
}

/// The radial PSD on log-log axes (log10): every ring as a point, the band the slope is fitted
/// over shaded, the fitted line with its Hurst exponent, and, when `d3` is given, a dashed line
/// of the slope `-(8 - 2 d3)` a self-affine surface of that fractal dimension would have, through
/// the fit's centre. `lateral_unit` labels the frequency (`um` or `px`).
pub fn psd_loglog(
    psd: &semvis_fractal::RadialPsd,
    band: (f64, f64),
    d3: Option<f64>,
    lateral_unit: &str,
    path: &Path,
    title: &str,
) -> Result<(), FigureError> {
    let pts: Vec<(f64, f64)> = psd
        .frequency
        .iter()
        .zip(&psd.psd)
        .filter(|(&f, &p)| f > 0.0 && p > 0.0)
        .map(|(&f, &p)| (f.log10(), p.log10()))
        .collect();
    if pts.len() < 2 {
        return Err(FigureError::Data {
            path: path.to_path_buf(),
            message: "fewer than two rings of the PSD with power".into(),
        });
    }
    let fit = psd.slope(band.0, band.1);
    let fold = |v: &mut dyn Iterator<Item = f64>| {
        v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        })
    };
    let (x0, x1) = fold(&mut pts.iter().map(|p| p.0));
    let (y0, y1) = fold(&mut pts.iter().map(|p| p.1));
    let ((x0, x1), (y0, y1)) = (padded(x0, x1), padded(y0, y1));
    let unit = if lateral_unit == "um" { "µm" } else { "px" };
    let labels = (
        format!("log10 radial frequency (1/{unit})"),
        format!("log10 PSD (height² {unit}²)"),
    );
    render_png(path, (800, 600), |root| {
        let mut chart = loglog_chart(root, title, (x0, x1), (y0, y1), (&labels.0, &labels.1))?;
        let (a, b2) = (band.0.log10(), band.1.log10());
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(a.max(x0), y0), (b2.min(x1), y1)],
                BLACK.mix(0.08).filled(),
            )))
            .map_err(s)?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 2, PALETTE[0].filled())))
            .map_err(s)?
            .label("radial PSD")
            .legend(|(x, y)| Circle::new((x, y), 3, PALETTE[0].filled()));
        if let Some(fit) = &fit {
            // The fit is of natural logarithms; on log10 axes the slope is the same and the
            // intercept scales by 1 / ln 10.
            let line =
                |x: f64, slope: f64, through: (f64, f64)| through.1 + slope * (x - through.0);
            let mid = (
                0.5 * (a + b2),
                fit.intercept / std::f64::consts::LN_10 + fit.slope * 0.5 * (a + b2),
            );
            let hurst = -(fit.slope + 2.0) / 2.0;
            chart
                .draw_series(LineSeries::new(
                    [a, b2].map(|x| (x, line(x, fit.slope, mid))),
                    PALETTE[1].stroke_width(2),
                ))
                .map_err(s)?
                .label(format!(
                    "fit: slope {:.3} (H = {:.3}), R² {:.3}",
                    fit.slope, hurst, fit.r2
                ))
                .legend(|(x, y)| {
                    PathElement::new([(x - 8, y), (x + 8, y)], PALETTE[1].stroke_width(2))
                });
            if let Some(d3) = d3 {
                let slope = -(8.0 - 2.0 * d3);
                // Dashes within the plot only (plotters would pin the others to its edge).
                let inside = |p: &(f64, f64)| (y0..=y1).contains(&p.1);
                let dashes: Vec<[(f64, f64); 2]> = (0..20)
                    .map(|i| {
                        let t0 = x0 + (x1 - x0) * i as f64 / 20.0;
                        let t1 = t0 + 0.5 * (x1 - x0) / 20.0;
                        [(t0, line(t0, slope, mid)), (t1, line(t1, slope, mid))]
                    })
                    .filter(|d| d.iter().all(inside))
                    .collect();
                let colour = PALETTE[2];
                for d in &dashes {
                    chart
                        .draw_series(LineSeries::new(d.iter().copied(), colour.stroke_width(2)))
                        .map_err(s)?;
                }
                chart
                    .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                    .map_err(s)?
                    .label(format!("slope -(8 - 2 d3) = {slope:.3} of d3 = {d3:.3}"))
                    .legend(move |(x, y)| {
                        PathElement::new([(x - 8, y), (x + 8, y)], colour.stroke_width(2))
                    });
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(s)?;
        Ok(())
    })
}

/// Measured against predicted values, one panel per model (like the article's Fig. 9): a point per
/// specimen and the line predicted = measured. `held_out` is empty, or holds per model its
/// out-of-fold predictions, drawn as open circles beside the filled in-sample ones.
pub fn measured_vs_predicted(
    measured: &[f64],
    models: &[(&str, &[f64])],
    held_out: &[&[f64]],
    path: &Path,
    title: &str,
) -> Result<(), FigureError> {
    let bad = |m: String| FigureError::Data {
        path: path.to_path_buf(),
        message: m,
    };
    if measured.is_empty() || models.is_empty() {
        return Err(bad("no values or no models".into()));
    }
    if !held_out.is_empty() && held_out.len() != models.len() {
        return Err(bad(format!(
            "{} out-of-fold series for {} models",
            held_out.len(),
            models.len()
        )));
    }
    let series = models
        .iter()
        .map(|(name, p)| (*name, *p))
        .chain(held_out.iter().map(|p| ("out-of-fold", *p)));
    for (name, p) in series {
        if p.len() != measured.len() {
            return Err(bad(format!(
                "model {name} has {} predictions for {} measured values",
                p.len(),
                measured.len()
            )));
        }
    }
    let all: Vec<f64> = measured
        .iter()
        .chain(models.iter().flat_map(|m| m.1.iter()))
        .chain(held_out.iter().flat_map(|p| p.iter()))
        .copied()
        .collect();
    if all.iter().any(|v| !v.is_finite()) {
        return Err(bad("a value is not finite".into()));
    }
    let (lo, hi) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let (lo, hi) = padded(lo, hi);
    let ncols = models.len().min(2);
    let nrows = models.len().div_ceil(ncols);
    let size = (460 * ncols as u32, 420 * nrows as u32 + 40);
    render_png(path, size, |root| {
        let body = root.titled(title, ("sans-serif", 24)).map_err(s)?;
        let panels = body.split_evenly((nrows, ncols));
        for (i, (name, pred)) in models.iter().enumerate() {
            let colour = PALETTE[i % PALETTE.len()];
            let mut b = ChartBuilder::on(&panels[i]);
            b.margin(12);
            b.caption(*name, ("sans-serif", 20))
                .x_label_area_size(40)
                .y_label_area_size(50);
            let mut chart = b.build_cartesian_2d(lo..hi, lo..hi).map_err(s)?;
            chart
                .configure_mesh()
                .x_desc("measured")
                .y_desc("predicted")
                .draw()
                .map_err(s)?;
            chart
                .draw_series(LineSeries::new([(lo, lo), (hi, hi)], BLACK.mix(0.5)))
                .map_err(s)?;
            chart
                .draw_series(
                    measured
                        .iter()
                        .zip(pred.iter())
                        .map(|(&m, &p)| Circle::new((m, p), 5, colour.filled())),
                )
                .map_err(s)?;
            if let Some(oof) = held_out.get(i) {
                chart
                    .draw_series(
                        measured
                            .iter()
                            .zip(oof.iter())
                            .map(|(&m, &p)| Circle::new((m, p), 6, colour.stroke_width(2))),
                    )
                    .map_err(s)?;
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png_size(path: &Path) -> (u32, u32) {
        let b = std::fs::read(path).unwrap();
        assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n");
        (
            u32::from_be_bytes(b[16..20].try_into().unwrap()),
            u32::from_be_bytes(b[20..24].try_into().unwrap()),
        )
    }

    #[test]
    fn viridis_runs_from_violet_to_yellow_and_edges_fade_with_their_number() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(0.5), RGBColor(33, 145, 140));
        // Halfway between the first two stops.
        assert_eq!(viridis(0.125), RGBColor(64, 42, 112));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        let luma = |c: RGBColor| 0.2126 * c.0 as f64 + 0.7152 * c.1 as f64 + 0.0722 * c.2 as f64;
        let l: Vec<f64> = (0..=10).map(|i| luma(viridis(i as f64 / 10.0))).collect();
        assert!(l.windows(2).all(|w| w[1] > w[0]), "lightness rises: {l:?}");
        assert_eq!(edge_alpha(10), 0.6);
        assert_eq!(edge_alpha(3000), 0.1);
        assert_eq!(edge_alpha(1_000_000), 0.06);
    }

    #[test]
    fn scale_bars_are_round_and_at_most_a_fifth() {
        let (l, s) = scale_bar(2.56e-6).unwrap(); // 256 px of 10 nm
        assert_eq!((l, s.as_str()), (5e-7, "500 nm"));
        let (l, s) = scale_bar(1e-4).unwrap();
        assert!((l - 2e-5).abs() < 1e-18);
        assert_eq!(s, "20 µm");
        let (l, s) = scale_bar(0.05).unwrap();
        assert!((l - 0.01).abs() < 1e-15);
        assert_eq!(s, "10 mm");
        assert_eq!(scale_bar(0.0), None);
        assert_eq!(scale_bar(f64::NAN), None);
    }

    #[test]
    fn figures_are_pngs_of_the_stated_size_and_bad_data_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let z = Array2::from_shape_fn((20, 30), |(r, c)| ((r * 7 + c * 3) % 11) as f32);
        let p = dir.path().join("s.png");
        surface_3d(&z, Some((2e-6, 1.5e-6)), &p, "t").unwrap();
        assert_eq!(png_size(&p), (800, 640));
        let nodes = vec![(0u32, 0u32), (5, 5), (10, 20)];
        let g = Csr::from_edges(3, &[(0, 1), (1, 2)]);
        let p = dir.path().join("n.png");
        network_overlay(&z, &nodes, &g, None, &p, "t").unwrap();
        assert!(png_size(&p).0 > 600);
        // With a pixel size of 10 nm the 300 nm wide field gets a 50 nm bar: 5 pixels of the field,
        // drawn white at the bottom left, the only change.
        let q = dir.path().join("n_bar.png");
        network_overlay(&z, &nodes, &g, Some(1e-8), &q, "t").unwrap();
        let (a, b) = (
            image::open(&p).unwrap().to_rgb8(),
            image::open(&q).unwrap().to_rgb8(),
        );
        assert_eq!(a.dimensions(), b.dimensions());
        let k = 640.0f64 / 30.0;
        let (w, h) = b.dimensions();
        let mut changed_white = 0;
        for (x, y, px) in b.enumerate_pixels() {
            if px != a.get_pixel(x, y) {
                assert!(
                    x < w / 2 && y > h / 2,
                    "change at ({x}, {y}) outside the bottom left"
                );
                changed_white += (px.0 == [255, 255, 255]) as usize;
            }
        }
        let bar_px = (5.0 * k).round() as usize;
        assert!(
            changed_white >= bar_px * 4,
            "{changed_white} white pixels for a {bar_px} px bar"
        );
        let fit = LogLogFit::new(vec![1.0, 2.0, 3.0], vec![0.5, 1.1, 1.4]).unwrap();
        let p = dir.path().join("h.png");
        loglog_fits(&[("R/S", &fit)], Some((1.0, 3.0)), &p, "t", "x", "y").unwrap();
        assert_eq!(png_size(&p), (800, 600));
        let p = dir.path().join("m.png");
        let m = [1.0, 2.0, 3.0];
        measured_vs_predicted(
            &m,
            &[("mr", &[1.1, 2.0, 2.9]), ("nn", &[1.0, 2.2, 3.0])],
            &[&[1.3, 1.9, 2.5], &[0.9, 2.4, 3.1]],
            &p,
            "t",
        )
        .unwrap();
        assert_eq!(png_size(&p), (920, 460));
        assert!(matches!(
            measured_vs_predicted(&m, &[("mr", &[1.0, 2.0, 3.0])], &[&[1.0]], &p, "t"),
            Err(FigureError::Data { .. })
        ));
        assert!(matches!(
            measured_vs_predicted(&m, &[("mr", &[1.0])], &[], &p, "t"),
            Err(FigureError::Data { .. })
        ));
        let flat = Array2::from_elem((1, 5), 1.0f32);
        assert!(surface_3d(&flat, None, &p, "t").is_err());
        assert!(network_overlay(&z, &nodes[..2], &g, None, &p, "t").is_err());
    }
}
