//! Image visibility graphs (Lacasa & Iacovacci 2017): every pixel of a height field is a node (id =
//! row * cols + col) and visibility is tested only along the lines through it: the row and the column
//! (IVG_4 / IHVG_4), plus the two diagonals (IVG_8 / IHVG_8). Each line is a 1D series and is judged
//! by the 1D criterion of [`crate::series`] with unit spacing between consecutive pixels of the line.
//! Two pixels lie on at most one common line, so the graph is the union of the lines' graphs.

use crate::exact::{plain_is_exact, Cmp, Plain, Robust};
use crate::graph::{Counts, Csr};
use crate::series::{for_each_edge_with, Criterion};
use crate::VisibilityError;
use ndarray::Array2;
use rayon::prelude::*;

/// Which lines through each pixel are searched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Neighbourhood {
    /// Row and column.
    Four,
    /// Row, column and both diagonals.
    Eight,
}

/// The pixel ids along every line of the chosen neighbourhood.
fn lines(rows: usize, cols: usize, nb: Neighbourhood) -> Vec<Vec<u32>> {
    let id = |r: usize, c: usize| (r * cols + c) as u32;
    let mut out: Vec<Vec<u32>> = Vec::new();
    for r in 0..rows {
        out.push((0..cols).map(|c| id(r, c)).collect());
    }
    for c in 0..cols {
        out.push((0..rows).map(|r| id(r, c)).collect());
    }
    if nb == Neighbourhood::Eight {
        // Diagonals (r - c constant) and anti-diagonals (r + c constant), each starting on the border.
        for start in 0..rows + cols - 1 {
            let (r0, c0) = if start < cols {
                (0, cols - 1 - start)
            } else {
                (start - cols + 1, 0)
            };
            let len = (rows - r0).min(cols - c0);
            out.push((0..len).map(|k| id(r0 + k, c0 + k)).collect());
            let (r0, c0) = if start < cols {
                (0, start)
            } else {
                (start - cols + 1, cols - 1)
            };
            let len = (rows - r0).min(c0 + 1);
            out.push((0..len).map(|k| id(r0 + k, c0 - k)).collect());
        }
    }
    out.retain(|l| l.len() >= 2);
    out
}

fn check_field(z: &Array2<f32>) -> Result<(), VisibilityError> {
    let (rows, cols) = z.dim();
    if rows.saturating_mul(cols) > u32::MAX as usize {
        return Err(VisibilityError::TooLarge { rows, cols });
    }
    match z.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(VisibilityError::NonFinite {
            what: "height field",
            index,
        }),
        None => Ok(()),
    }
}

fn line_edges<C: Cmp>(flat: &[f32], line: &[u32], c: Criterion, out: &mut Vec<(u32, u32)>) {
    let y: Vec<f64> = line.iter().map(|&p| flat[p as usize] as f64).collect();
    for_each_edge_with::<C>(&y, c, &mut |i, j| {
        out.push((line[i as usize], line[j as usize]))
    });
}

fn all_edges(z: &Array2<f32>, nb: Neighbourhood, c: Criterion) -> Vec<(u32, u32)> {
    let (rows, cols) = z.dim();
    let flat: Vec<f32> = z.iter().copied().collect();
    let plain = plain_is_exact(flat.iter().map(|&v| v as f64), rows.max(cols) as u64);
    lines(rows, cols, nb)
        .par_iter()
        .fold(Vec::new, |mut acc, line| {
            if plain {
                line_edges::<Plain>(&flat, line, c, &mut acc);
            } else {
                line_edges::<Robust>(&flat, line, c, &mut acc);
            }
            acc
        })
        .reduce(Vec::new, |mut a, mut b| {
            a.append(&mut b);
            a
        })
}

/// The image visibility graph of `z` (IVG_n for [`Criterion::Natural`], IHVG_n for
/// [`Criterion::Horizontal`]); node id = row * cols + col.
pub fn image_visibility_graph(
    z: &Array2<f32>,
    nb: Neighbourhood,
    c: Criterion,
) -> Result<Csr, VisibilityError> {
    check_field(z)?;
    Ok(Csr::from_edges(z.len(), &all_edges(z, nb, c)))
}

/// Degrees and edge count of the image visibility graph of `z`, computed line by line without
/// storing the graph (memory: the degrees plus one line's edges).
pub fn image_visibility_counts(
    z: &Array2<f32>,
    nb: Neighbourhood,
    c: Criterion,
) -> Result<Counts, VisibilityError> {
    check_field(z)?;
    let (rows, cols) = z.dim();
    let flat: Vec<f32> = z.iter().copied().collect();
    let plain = plain_is_exact(flat.iter().map(|&v| v as f64), rows.max(cols) as u64);
    let mut degrees = vec![0u32; z.len()];
    let mut edges = 0u64;
    let mut buf = Vec::new();
    for line in lines(rows, cols, nb) {
        buf.clear();
        if plain {
            line_edges::<Plain>(&flat, &line, c, &mut buf);
        } else {
            line_edges::<Robust>(&flat, &line, c, &mut buf);
        }
        for &(u, v) in &buf {
            degrees[u as usize] += 1;
            degrees[v as usize] += 1;
        }
        edges += buf.len() as u64;
    }
    Ok(Counts { degrees, edges })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_cover_each_pair_once() {
        let (rows, cols) = (3, 4);
        let mut pairs = std::collections::HashSet::new();
        for line in lines(rows, cols, Neighbourhood::Eight) {
            for i in 0..line.len() {
                for j in i + 1..line.len() {
                    assert!(pairs.insert((line[i].min(line[j]), line[i].max(line[j]))));
                }
            }
        }
        // Adjacent (king-move) pairs: 3*3 horizontal + 2*4 vertical + 2*3*2 diagonal = 29.
        let adjacent = pairs
            .iter()
            .filter(|&&(a, b)| {
                let (ra, ca, rb, cb) = (a / 4, a % 4, b / 4, b % 4);
                ra.abs_diff(rb) <= 1 && ca.abs_diff(cb) <= 1
            })
            .count();
        assert_eq!(adjacent, 29);
        assert_eq!(lines(rows, cols, Neighbourhood::Four).len(), 7);
    }

    #[test]
    fn flat_field_connects_neighbours_only() {
        let z = Array2::<f32>::zeros((4, 5));
        for c in [Criterion::Natural, Criterion::Horizontal] {
            let g4 = image_visibility_graph(&z, Neighbourhood::Four, c).unwrap();
            assert_eq!(g4.edge_count(), 4 * 4 + 3 * 5);
            let g8 = image_visibility_graph(&z, Neighbourhood::Eight, c).unwrap();
            assert_eq!(g8.edge_count(), 4 * 4 + 3 * 5 + 2 * 3 * 4);
            assert_eq!(
                image_visibility_counts(&z, Neighbourhood::Eight, c).unwrap(),
                g8.counts()
            );
        }
    }
}
