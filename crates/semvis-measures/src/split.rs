//! Separating touching particles: the Euclidean distance transform of the phase, its h-maxima as
//! markers (one per particle core), and a marker-controlled watershed of the distance flooded
//! from them; a one-pixel cut is then removed where two basins meet, so that the parts are
//! separate 8-connected particles.
//!
//! The cut pixels leave the particle mask only: the area fraction is measured before the split.

use ndarray::Array2;
use semvis_image::morphology::squared_distance_transform;
use std::collections::VecDeque;

/// Default dynamic of the markers, pixels: a neck must be this much narrower (in distance to the
/// background) than both cores it joins to be cut (ImageJ's watershed uses 0.5).
pub const DEFAULT_H_PX: f64 = 0.5;

const NEIGHBOURS: [(isize, isize); 8] = [
    (-1, -1),
    (-1, 0),
    (-1, 1),
    (0, -1),
    (0, 1),
    (1, -1),
    (1, 0),
    (1, 1),
];

fn neighbours(
    (y, x): (usize, usize),
    (h, w): (usize, usize),
) -> impl Iterator<Item = (usize, usize)> {
    NEIGHBOURS.iter().filter_map(move |&(dy, dx)| {
        let (yy, xx) = (y as isize + dy, x as isize + dx);
        (yy >= 0 && xx >= 0 && (yy as usize) < h && (xx as usize) < w)
            .then_some((yy as usize, xx as usize))
    })
}

/// The Euclidean distance, pixels, from each phase pixel to the nearest pixel outside the phase
/// (0 outside; the border of the field is not background).
pub fn distance_transform(mask: &Array2<bool>) -> Array2<f64> {
    squared_distance_transform(mask).mapv(f64::sqrt)
}

/// Morphological reconstruction by dilation of `marker` under `mask_values` (`marker <=
/// mask_values`), 8-connected, within `domain`: the greatest `r <= mask_values` whose every
/// value is reached from a marker value along a path that never dips below it. Vincent's hybrid
/// algorithm: a forward and a backward raster scan, then a FIFO for what the scans left, so
/// `O(1)` per pixel on distance maps.
fn reconstruct(
    marker: &Array2<f64>,
    mask_values: &Array2<f64>,
    domain: &Array2<bool>,
) -> Array2<f64> {
    let (h, w) = marker.dim();
    let mut r = marker.clone();
    let idx = |y: usize, x: usize| (y, x);
    // Raster-order predecessors (up-left, up, up-right, left) and successors.
    const BEFORE: [(isize, isize); 4] = [(-1, -1), (-1, 0), (-1, 1), (0, -1)];
    const AFTER: [(isize, isize); 4] = [(1, 1), (1, 0), (1, -1), (0, 1)];
    let at = |y: usize, x: usize, (dy, dx): (isize, isize)| {
        let (yy, xx) = (y as isize + dy, x as isize + dx);
        (yy >= 0 && xx >= 0 && (yy as usize) < h && (xx as usize) < w)
            .then_some((yy as usize, xx as usize))
    };
    for y in 0..h {
        for x in 0..w {
            if !domain[idx(y, x)] {
                continue;
            }
            let mut m = r[[y, x]];
            for o in BEFORE {
                if let Some(q) = at(y, x, o) {
                    if domain[q] {
                        m = m.max(r[q]);
                    }
                }
            }
            r[[y, x]] = m.min(mask_values[[y, x]]);
        }
    }
    let mut queue = VecDeque::new();
    for y in (0..h).rev() {
        for x in (0..w).rev() {
            if !domain[idx(y, x)] {
                continue;
            }
            let mut m = r[[y, x]];
            for o in AFTER {
                if let Some(q) = at(y, x, o) {
                    if domain[q] {
                        m = m.max(r[q]);
                    }
                }
            }
            let v = m.min(mask_values[[y, x]]);
            r[[y, x]] = v;
            // A successor this value can still raise: continue from here.
            let raises = AFTER.iter().any(|&o| {
                at(y, x, o).is_some_and(|q| domain[q] && r[q] < v && r[q] < mask_values[q])
            });
            if raises {
                queue.push_back((y, x));
            }
        }
    }
    while let Some(p) = queue.pop_front() {
        let v = r[p];
        for q in neighbours(p, (h, w)) {
            if domain[q] && r[q] < v && r[q] != mask_values[q] {
                r[q] = v.min(mask_values[q]);
                queue.push_back(q);
            }
        }
    }
    r
}

/// Markers of the particle cores: the regional maxima (8-connected plateaus with no higher
/// neighbour) of the h-maxima transform of the distance `d` within `domain`, labelled 1, 2, ...
/// in raster order of their first pixel; 0 elsewhere. Returns the labels and their count.
pub fn h_maxima_markers(d: &Array2<f64>, domain: &Array2<bool>, h: f64) -> (Array2<u32>, u32) {
    let dim = d.dim();
    let lowered = Array2::from_shape_fn(dim, |p| if domain[p] { d[p] - h } else { d[p] });
    let hm = reconstruct(&lowered, d, domain);
    let mut labels = Array2::<u32>::zeros(dim);
    let mut count = 0u32;
    maximal_plateaus(&hm, domain, |plateau| {
        count += 1;
        for &p in plateau {
            labels[p] = count;
        }
        true
    });
    (labels, count)
}

/// Marker-controlled watershed within `domain` of a priority `level` (an integer that orders
/// the pixels as the distance does, e.g. the squared distance): every pixel joins the basin of
/// the marker that floods it first, highest level first (a hierarchical queue: one FIFO per
/// level, a neighbour queued at the lower of its level and the current one); pixels no marker
/// reaches stay 0. `O(1)` per pixel plus the levels.
pub fn watershed(level: &Array2<u32>, markers: &Array2<u32>, domain: &Array2<bool>) -> Array2<u32> {
    let dim = level.dim();
    let mut labels = markers.clone();
    let top = level.iter().copied().max().unwrap_or(0) as usize;
    let mut buckets: Vec<Vec<(usize, usize)>> = vec![Vec::new(); top + 1];
    for (p, &l) in markers.indexed_iter() {
        if l > 0 {
            buckets[level[p] as usize].push(p);
        }
    }
    for current in (0..=top).rev() {
        let mut i = 0;
        while i < buckets[current].len() {
            let at = buckets[current][i];
            i += 1;
            let l = labels[at];
            for q in neighbours(at, dim) {
                if domain[q] && labels[q] == 0 {
                    labels[q] = l;
                    let lq = (level[q] as usize).min(current);
                    buckets[lq].push(q);
                }
            }
        }
        buckets[current] = Vec::new();
    }
    labels
}

/// The phase `mask` with touching particles separated: distance transform, markers of dynamic
/// `h_px` ([`h_maxima_markers`]), [`watershed`] by the squared distance, and every pixel that has
/// an 8-neighbour of a lower basin label removed, so no two basins stay 8-connected. A particle
/// with one core is left whole.
///
/// Each particle is split on its own bounding box (one pixel of margin), in parallel: the same
/// result as over the whole field (a pixel's nearest matrix pixel lies within its particle's
/// box plus one, and particles share no 8-neighbour), at the cost of the particles' pixels rather
/// than the field's. Particles of fewer than [`SPLIT_MIN_AREA_PX`] pixels have no two cores of
/// dynamic 0.5 px or more and are skipped when `h_px >= 0.5`.
pub fn split_touching(mask: &Array2<bool>, h_px: f64) -> Array2<bool> {
    use rayon::prelude::*;
    let (blobs, runs) = crate::phase::label_runs(mask);
    let mut per: Vec<Vec<(usize, usize, usize)>> = vec![Vec::new(); blobs.len()];
    for &(y, start, end, b) in &runs {
        per[b as usize].push((y, start, end));
    }
    let (h, w) = mask.dim();
    let cuts: Vec<Vec<(usize, usize)>> = per
        .par_iter()
        .zip(blobs.par_iter())
        .filter(|(_, blob)| h_px < 0.5 || blob.area >= SPLIT_MIN_AREA_PX)
        .map(|(runs, _)| {
            let y0 = runs
                .iter()
                .map(|r| r.0)
                .min()
                .expect("a particle has a run");
            let y1 = runs
                .iter()
                .map(|r| r.0)
                .max()
                .expect("a particle has a run");
            let x0 = runs
                .iter()
                .map(|r| r.1)
                .min()
                .expect("a particle has a run");
            let x1 = runs
                .iter()
                .map(|r| r.2)
                .max()
                .expect("a particle has a run");
            // One pixel of matrix around the particle (outside the field too: the field's
            // border is not matrix, so no margin where the box meets it).
            let (oy, ox) = (y0.saturating_sub(1), x0.saturating_sub(1));
            let (ey, ex) = ((y1 + 2).min(h), (x1 + 1).min(w));
            let mut sub = Array2::from_elem((ey - oy, ex - ox), false);
            for &(y, start, end) in runs {
                sub.slice_mut(ndarray::s![y - oy, start - ox..end - ox])
                    .fill(true);
            }
            let Some(kept) = split_particle(&sub, h_px) else {
                return Vec::new();
            };
            sub.indexed_iter()
                .filter(|&(p, &m)| m && !kept[p])
                .map(|((y, x), _)| (y + oy, x + ox))
                .collect()
        })
        .collect();
    let mut out = mask.clone();
    for p in cuts.into_iter().flatten() {
        out[p] = false;
    }
    out
}

/// Particles smaller than this have no two cores of dynamic 0.5 px or more: a core of distance 2
/// or more (a dynamic of 0.5 over a saddle of at least 1) needs a 3x3 block of the phase, and the
/// distances below 2 are 1 and sqrt 2.
pub const SPLIT_MIN_AREA_PX: usize = 9;

/// [`split_touching`] over one field (used per particle box): the mask with its cuts removed, or
/// `None` when nothing is cut.
fn split_particle(mask: &Array2<bool>, h_px: f64) -> Option<Array2<bool>> {
    let dim = mask.dim();
    let d2 = squared_distance_transform(mask);
    if d2.iter().any(|v| v.is_infinite()) {
        return None; // no matrix pixel: one particle, nothing to cut
    }
    // Every h-maximum holds a regional maximum of the distance: with one of those (most
    // particles) there is one marker and nothing to cut, so skip the reconstruction and the
    // flooding.
    if regional_maxima(&d2, mask) <= 1 {
        return None;
    }
    // Squared distances are integers: their ranks order the flooding as the distance does,
    // exactly, with one queue per distinct value.
    let mut values: Vec<u64> = d2
        .iter()
        .zip(mask.iter())
        .filter(|(_, &m)| m)
        .map(|(&v, _)| v as u64)
        .collect();
    values.sort_unstable();
    values.dedup();
    let level = d2.mapv(|v| values.binary_search(&(v as u64)).unwrap_or(0) as u32);
    let d = d2.mapv(f64::sqrt);
    let (markers, _) = h_maxima_markers(&d, mask, h_px);
    let basins = watershed(&level, &markers, mask);
    Some(Array2::from_shape_fn(dim, |p| {
        mask[p] && !neighbours(p, dim).any(|q| basins[q] != 0 && basins[q] < basins[p])
    }))
}

/// The number of regional maxima of `v` within `domain` ([`maximal_plateaus`]), counting stops
/// at two.
fn regional_maxima(v: &Array2<f64>, domain: &Array2<bool>) -> usize {
    let mut count = 0;
    maximal_plateaus(v, domain, |_| {
        count += 1;
        count < 2
    });
    count
}

/// Calls `found` with each regional maximum of `v` within `domain` (an 8-connected plateau of
/// equal values with no higher neighbour), in raster order of its first pixel, until `found`
/// returns false.
fn maximal_plateaus(
    v: &Array2<f64>,
    domain: &Array2<bool>,
    mut found: impl FnMut(&[(usize, usize)]) -> bool,
) {
    let dim = v.dim();
    let mut seen = Array2::from_elem(dim, false);
    let mut plateau = Vec::new();
    let mut queue = VecDeque::new();
    for (p, &m) in domain.indexed_iter() {
        if !m || seen[p] {
            continue;
        }
        // Only a pixel with no higher neighbour can be on a maximal plateau (and the first pixel
        // of a maximal plateau, in raster order, is reached first).
        let value = v[p];
        if neighbours(p, dim).any(|q| domain[q] && v[q] > value) {
            continue;
        }
        plateau.clear();
        queue.push_back(p);
        seen[p] = true;
        let mut maximal = true;
        while let Some(a) = queue.pop_front() {
            plateau.push(a);
            for q in neighbours(a, dim) {
                if !domain[q] {
                    continue;
                }
                if v[q] > value {
                    maximal = false;
                } else if v[q] == value && !seen[q] {
                    seen[q] = true;
                    queue.push_back(q);
                }
            }
        }
        if maximal && !found(&plateau) {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::particle_table;

    fn disc(mask: &mut Array2<bool>, cy: f64, cx: f64, r: f64) -> usize {
        let mut n = 0;
        for ((y, x), m) in mask.indexed_iter_mut() {
            if (y as f64 - cy).powi(2) + (x as f64 - cx).powi(2) <= r * r {
                n += usize::from(!*m);
                *m = true;
            }
        }
        n
    }

    #[test]
    fn two_touching_discs_become_two_particles_of_their_areas() {
        // Discs of radius 10 and 7 whose centres are 15 apart overlap in a lens; the watershed
        // cut lies in the neck, so each part keeps about its disc minus half the lens.
        let mut mask = Array2::from_elem((40, 60), false);
        let a = disc(&mut mask, 20.0, 18.0, 10.0);
        let both = a + disc(&mut mask, 20.0, 33.0, 7.0);
        let mut alone = Array2::from_elem((40, 60), false);
        assert_eq!(disc(&mut alone, 20.0, 33.0, 7.0), 149);
        assert_eq!(particle_table(&mask).particles.len(), 1);
        let split = split_touching(&mask, DEFAULT_H_PX);
        let mut areas: Vec<usize> = particle_table(&split)
            .particles
            .iter()
            .map(|p| p.area_px)
            .collect();
        areas.sort();
        assert_eq!(areas.len(), 2, "{areas:?}");
        // Disc areas by pixel count: 317 and 149, overlapping in a lens of 9 pixels. The
        // discs' circles cross at x = 18 + 9.2, y = +-3.9: the cut follows that chord (about 8
        // pixels, one line). Each part keeps its disc less at most the lens, and the cut's
        // pixels come out of one of them.
        let b = 149;
        let lens = a + b - both;
        assert_eq!(lens, 9);
        let cut = both - areas.iter().sum::<usize>();
        assert!((7..=11).contains(&cut), "cut {cut}");
        assert!((a - lens..=a).contains(&areas[1]), "{areas:?}");
        assert!((b - lens - cut..=b).contains(&areas[0]), "{areas:?}");
        // Only split pixels leave; nothing is added.
        assert!(split.iter().zip(mask.iter()).all(|(s, m)| !s | m));
    }

    #[test]
    fn particle_by_particle_equals_the_whole_field() {
        // Random blobs of discs, some touching, some at the border: the per-particle boxes give
        // the whole-field split exactly, at every dynamic.
        let mut st = 5u64;
        let mut next = || {
            st = st
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (st >> 33) as f64 / (1u64 << 31) as f64
        };
        for trial in 0..6 {
            let (h, w) = (50 + 7 * trial, 70);
            let mut mask = Array2::from_elem((h, w), false);
            for _ in 0..14 {
                let (cy, cx, r) = (next() * h as f64, next() * w as f64, 1.0 + 6.0 * next());
                disc(&mut mask, cy, cx, r);
            }
            for hd in [0.25, 0.5, 1.0] {
                assert_eq!(
                    split_touching(&mask, hd),
                    split_particle(&mask, hd).unwrap_or_else(|| mask.clone()),
                    "trial {trial}, h {hd}"
                );
            }
        }
    }

    #[test]
    fn one_disc_and_a_square_stay_whole() {
        let mut mask = Array2::from_elem((30, 30), false);
        disc(&mut mask, 10.0, 10.0, 6.0);
        for y in 20..28 {
            for x in 18..28 {
                mask[[y, x]] = true;
            }
        }
        assert_eq!(split_touching(&mask, DEFAULT_H_PX), mask);
    }

    #[test]
    fn markers_and_basins_by_hand() {
        // A 1x7 strip whose distances are 1 2 1 2 3 2 1 (two bumps): with h = 0.5 both tops are
        // markers, and the watershed splits at the dip.
        let d = Array2::from_shape_vec((1, 7), vec![1.0, 2.0, 1.0, 2.0, 3.0, 2.0, 1.0]).unwrap();
        let domain = Array2::from_elem((1, 7), true);
        let (m, n) = h_maxima_markers(&d, &domain, 0.5);
        assert_eq!(n, 2);
        assert_eq!(m.as_slice().unwrap(), &[0, 1, 0, 0, 2, 0, 0]);
        let level = d.mapv(|v| (v * v) as u32);
        let b = watershed(&level, &m, &domain);
        assert_eq!(b[[0, 0]], 1);
        assert_eq!(&b.as_slice().unwrap()[3..], &[2, 2, 2, 2]);
        // With h = 1.5 the dip (1 below the lower top) is too shallow: one marker, at the top.
        let (m, n) = h_maxima_markers(&d, &domain, 1.5);
        assert_eq!(n, 1);
        assert_eq!(m[[0, 4]], 1);
        // Exact distances: a 3x3 block in 5x5: centre 2, edges 1.
        let mut block = Array2::from_elem((5, 5), false);
        block.slice_mut(ndarray::s![1..4, 1..4]).fill(true);
        let dt = distance_transform(&block);
        assert_eq!(dt[[2, 2]], 2.0);
        assert_eq!(dt[[1, 2]], 1.0);
        assert_eq!(dt[[0, 0]], 0.0);
    }
}
