//! Databar removal: what to keep of the stored frame.
//!
//! Detection (`--crop auto` when the metadata does not give the scanned rows): SEM databars,
//! Zeiss's white-framed info box as well as FEI's dark text band, start with a *rule line*: a row
//! that is almost uniform (at least 97 % of its pixels within 2 % of the grey range of the row's
//! median), at an extreme grey level (within 5 % of the image's minimum or maximum), and not the
//! continuation of a uniform area (fewer than half of the row above lie within that 2 % of the
//! line's level; FEI's blank scanned area is uniform black). A candidate counts only if the band
//! from it to the bottom is at least 70 % extreme pixels (within 10 % of the minimum or maximum:
//! white box, black frame, text) and at least 20 % of the band lies at the extreme opposite to the
//! line's (the white box under Zeiss's black frame line, the black band under FEI's white line). The topmost candidate in the bottom 30 % of the rows is the top
//! of the databar; everything from it down is removed. A constant image has no databar.

use ndarray::{s, Array2, ArrayView2};
use std::str::FromStr;

/// How to crop, as given by the user.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CropSpec {
    /// Use the metadata's scanned rows, else detect a databar.
    #[default]
    Auto,
    /// Keep the whole frame.
    None,
    /// Remove this many rows from the bottom.
    Bottom(usize),
    /// Keep the rectangle at column x, row y, of w columns and h rows.
    Rect {
        /// First column kept.
        x: usize,
        /// First row kept.
        y: usize,
        /// Columns kept.
        w: usize,
        /// Rows kept.
        h: usize,
    },
}

impl std::fmt::Display for CropSpec {
    /// The text [`CropSpec::from_str`] parses: `auto`, `none`, `bottom:PX`, `x,y,w,h`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CropSpec::Auto => f.write_str("auto"),
            CropSpec::None => f.write_str("none"),
            CropSpec::Bottom(px) => write!(f, "bottom:{px}"),
            CropSpec::Rect { x, y, w, h } => write!(f, "{x},{y},{w},{h}"),
        }
    }
}

impl FromStr for CropSpec {
    type Err = String;
    /// Parses `auto`, `none`, `bottom:PX` or `x,y,w,h`.
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        match t {
            "auto" => return Ok(CropSpec::Auto),
            "none" => return Ok(CropSpec::None),
            _ => {}
        }
        if let Some(px) = t.strip_prefix("bottom:") {
            return px
                .trim()
                .parse()
                .map(CropSpec::Bottom)
                .map_err(|_| format!("crop {s:?}: bottom:PX needs a whole number of rows"));
        }
        let parts: Vec<_> = t.split(',').map(|p| p.trim().parse::<usize>()).collect();
        match parts.as_slice() {
            [Ok(x), Ok(y), Ok(w), Ok(h)] => Ok(CropSpec::Rect {
                x: *x,
                y: *y,
                w: *w,
                h: *h,
            }),
            _ => Err(format!(
                "crop {s:?}: expected auto, none, bottom:PX or x,y,w,h (whole numbers)"
            )),
        }
    }
}

/// How the kept region was chosen.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum CropMethod {
    /// Nothing removed (by request, or nothing detected).
    #[default]
    None,
    /// Rows below the scanned area as stated by the metadata.
    Metadata,
    /// A databar found by [`detect_databar`].
    Detected,
    /// As given by the user.
    User,
}

impl CropMethod {
    /// Stable lower-case name for JSON.
    pub fn as_str(&self) -> &'static str {
        match self {
            CropMethod::None => "none",
            CropMethod::Metadata => "metadata",
            CropMethod::Detected => "detected",
            CropMethod::User => "user",
        }
    }
}

/// The kept region in pixels of the stored frame, and how it was chosen.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct CropRecord {
    /// How the region was chosen.
    pub method: CropMethod,
    /// First kept column.
    pub x: usize,
    /// First kept row.
    pub y: usize,
    /// Kept columns.
    pub width: usize,
    /// Kept rows.
    pub height: usize,
    /// Rows removed below the kept region (the databar, usually).
    pub removed_bottom_rows: usize,
    /// Words, e.g. "`FEI [Image] ResolutionY = 442: 29 databar rows removed`".
    pub detail: String,
}

/// Index of the first databar row, or `None` if no databar is found (see the module docs).
pub fn detect_databar(img: ArrayView2<f32>) -> Option<usize> {
    let (h, w) = img.dim();
    if h < 4 || w < 2 {
        return None;
    }
    let (lo, hi) = img
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let range = (hi - lo) as f64;
    if range <= 0.0 {
        return None;
    }
    let extreme = |v: f32, frac: f64| {
        let v = v as f64;
        v <= lo as f64 + frac * range || v >= hi as f64 - frac * range
    };
    // Extreme-pixel counts of every row, summed from the bottom for the band test.
    let start = h - (h * 3 / 10).max(2);
    let (lo64, hi64) = (lo as f64, hi as f64);
    let dark = |v: f32| (v as f64) <= lo64 + 0.10 * range;
    let bright = |v: f32| (v as f64) >= hi64 - 0.10 * range;
    // Counts of dark and bright pixels of the rows y.., summed from the bottom.
    let mut band_dark = vec![0usize; h + 1];
    let mut band_bright = vec![0usize; h + 1];
    for y in (start..h).rev() {
        let row = img.row(y);
        band_dark[y] = band_dark[y + 1] + row.iter().filter(|&&v| dark(v)).count();
        band_bright[y] = band_bright[y + 1] + row.iter().filter(|&&v| bright(v)).count();
    }
    let mut row = Vec::with_capacity(w);
    for y in start.max(1)..h - 1 {
        row.clear();
        row.extend(img.row(y).iter().copied());
        // The median by selection, O(w); no full sort needed.
        let med = *row.select_nth_unstable_by(w / 2, f32::total_cmp).1;
        if !extreme(med, 0.05) {
            continue;
        }
        let tol = 0.02 * range;
        let near = row
            .iter()
            .filter(|&&v| ((v - med) as f64).abs() <= tol)
            .count();
        if (near as f64) < 0.97 * w as f64 {
            continue;
        }
        // The row above must not continue the same level (a uniform area is not a line).
        let above = img
            .row(y - 1)
            .iter()
            .filter(|&&v| ((v - med) as f64).abs() <= tol)
            .count();
        if above as f64 >= 0.5 * w as f64 {
            continue;
        }
        let n = ((h - y) * w) as f64;
        let (d, b) = (band_dark[y] as f64 / n, band_bright[y] as f64 / n);
        // Mostly extreme, and holding the other extreme too (box or text), which a dark or
        // bright stretch of specimen does not.
        let other = if bright(med) { d } else { b };
        if d + b >= 0.70 && other >= 0.20 {
            return Some(y);
        }
    }
    None
}

/// Applies a crop; `Err` holds the reason (the caller adds the file name).
pub(crate) fn apply(
    img: &Array2<f32>,
    spec: CropSpec,
    scanned_rows: Option<(usize, String)>,
) -> Result<(Array2<f32>, CropRecord), String> {
    let (h, w) = img.dim();
    let keep = |y0: usize, rows: usize, method: CropMethod, detail: String| {
        let out = img.slice(s![y0..y0 + rows, ..]).to_owned();
        let rec = CropRecord {
            method,
            x: 0,
            y: y0,
            width: w,
            height: rows,
            removed_bottom_rows: h - y0 - rows,
            detail,
        };
        (out, rec)
    };
    Ok(match spec {
        CropSpec::None => keep(0, h, CropMethod::None, "no crop requested".into()),
        CropSpec::Bottom(px) => {
            if px >= h {
                return Err(format!(
                    "crop bottom:{px} removes all {h} rows of the image"
                ));
            }
            keep(
                0,
                h - px,
                CropMethod::User,
                format!("bottom {px} rows removed"),
            )
        }
        CropSpec::Rect { x, y, w: cw, h: ch } => {
            // Checked: a rectangle as typed may reach past usize::MAX.
            let fits = |start: usize, len: usize, side: usize| {
                len > 0 && matches!(start.checked_add(len), Some(end) if end <= side)
            };
            if !(fits(x, cw, w) && fits(y, ch, h)) {
                return Err(format!(
                    "crop {x},{y},{cw},{ch} does not fit inside the {w}x{h} image"
                ));
            }
            let out = img.slice(s![y..y + ch, x..x + cw]).to_owned();
            let rec = CropRecord {
                method: CropMethod::User,
                x,
                y,
                width: cw,
                height: ch,
                removed_bottom_rows: h - y - ch,
                detail: format!("rectangle {cw}x{ch} at ({x}, {y}) kept"),
            };
            (out, rec)
        }
        CropSpec::Auto => match scanned_rows {
            Some((rows, why)) if rows < h => keep(
                0,
                rows,
                CropMethod::Metadata,
                format!("{why}: {} databar rows removed", h - rows),
            ),
            Some((_, why)) => keep(0, h, CropMethod::None, format!("{why}: no databar")),
            None => match detect_databar(img.view()) {
                Some(top) => keep(
                    0,
                    top,
                    CropMethod::Detected,
                    format!("databar detected from row {top}: {} rows removed", h - top),
                ),
                None => keep(0, h, CropMethod::None, "no databar detected".into()),
            },
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_form_and_rejects_junk() {
        assert_eq!("auto".parse(), Ok(CropSpec::Auto));
        assert_eq!("none".parse(), Ok(CropSpec::None));
        assert_eq!("bottom:29".parse(), Ok(CropSpec::Bottom(29)));
        assert_eq!(
            "1,2,30,40".parse(),
            Ok(CropSpec::Rect {
                x: 1,
                y: 2,
                w: 30,
                h: 40
            })
        );
        assert!("bottom:-3".parse::<CropSpec>().is_err());
        assert!("1,2,3".parse::<CropSpec>().is_err());
        assert!("top".parse::<CropSpec>().is_err());
    }

    /// A textured image with a Zeiss-like box: black frame rows, white inside, black "text".
    fn with_box(h: usize, w: usize, top: usize) -> Array2<f32> {
        Array2::from_shape_fn((h, w), |(y, x)| {
            if y < top {
                (60 + (x * 7 + y * 13) % 120) as f32
            } else if y == top || y == h - 1 || x == 0 || x == w - 1 {
                0.0
            } else if (x / 3 + y) % 5 == 0 {
                10.0
            } else {
                245.0
            }
        })
    }

    #[test]
    fn finds_the_box_top_and_nothing_in_plain_images() {
        assert_eq!(detect_databar(with_box(100, 80, 88).view()), Some(88));
        assert_eq!(detect_databar(with_box(100, 80, 75).view()), Some(75));
        let plain = Array2::from_shape_fn((100, 80), |(y, x)| ((x * 7 + y * 13) % 200) as f32);
        assert_eq!(detect_databar(plain.view()), None);
        assert_eq!(detect_databar(Array2::<f32>::zeros((50, 50)).view()), None);
    }

    #[test]
    fn apply_reports_what_was_removed() {
        let img = with_box(100, 80, 88);
        let (out, rec) = apply(&img, CropSpec::Auto, None).unwrap();
        assert_eq!(out.dim(), (88, 80));
        assert_eq!(
            (rec.method, rec.removed_bottom_rows),
            (CropMethod::Detected, 12)
        );
        let (out, rec) = apply(&img, CropSpec::Auto, Some((90, "meta".into()))).unwrap();
        assert_eq!((out.nrows(), rec.method), (90, CropMethod::Metadata));
        let (out, _) = apply(
            &img,
            CropSpec::Rect {
                x: 5,
                y: 6,
                w: 7,
                h: 8,
            },
            None,
        )
        .unwrap();
        assert_eq!(out[[0, 0]], img[[6, 5]]);
        assert!(apply(&img, CropSpec::Bottom(100), None).is_err());
        assert!(apply(
            &img,
            CropSpec::Rect {
                x: 75,
                y: 0,
                w: 10,
                h: 5
            },
            None
        )
        .is_err());
        // A corner near usize::MAX (as typed on the command line) does not wrap around to fit.
        for (x, y) in [(usize::MAX, 0), (0, usize::MAX - 2)] {
            let rect = CropSpec::Rect { x, y, w: 10, h: 5 };
            let err = apply(&img, rect, None).unwrap_err();
            assert!(
                err.contains("does not fit inside the 80x100 image"),
                "{err}"
            );
        }
    }
}
