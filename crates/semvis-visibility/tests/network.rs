//! The exact 3D visibility network against an independent brute-force reference and the invariants
//! of its definition.

use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use semvis_visibility::graph::Csr;
use semvis_visibility::network::{visibility_counts, visibility_network, Terrain};
use semvis_visibility::nodes::{self, Node};
use semvis_visibility::series;
use semvis_visibility::Criterion::{self, Horizontal, Natural};

/// An exact rational `n / d`, `d > 0`, in i128.
#[derive(Clone, Copy, Debug)]
struct Q(i128, i128);

impl Q {
    fn new(n: i128, d: i128) -> Q {
        assert!(d != 0);
        if d < 0 {
            Q(-n, -d)
        } else {
            Q(n, d)
        }
    }
    fn int(n: i128) -> Q {
        Q(n, 1)
    }
    fn add(self, o: Q) -> Q {
        Q(self.0 * o.1 + o.0 * self.1, self.1 * o.1)
    }
    fn sub(self, o: Q) -> Q {
        Q(self.0 * o.1 - o.0 * self.1, self.1 * o.1)
    }
    fn mul(self, o: Q) -> Q {
        Q(self.0 * o.0, self.1 * o.1)
    }
    fn ge(self, o: Q) -> bool {
        self.0 * o.1 >= o.0 * self.1
    }
    fn floor(self) -> i128 {
        self.0.div_euclid(self.1)
    }
    fn ceil(self) -> i128 {
        -(-self.0).div_euclid(self.1)
    }
}

/// Brute force on integer heights `h`: list every crossing of the segment with a column line and a
/// row line strictly between the ends (a crossing at a grid node appears twice, harmlessly), and
/// block if any terrain height reaches the segment (or, horizontally, min(Z_a, Z_b)).
fn brute_visible(h: &Array2<i64>, a: Node, b: Node, c: Criterion) -> bool {
    let (ya, xa, yb, xb) = (a.0 as i128, a.1 as i128, b.0 as i128, b.1 as i128);
    let (za, zb) = (
        h[[a.0 as usize, a.1 as usize]] as i128,
        h[[b.0 as usize, b.1 as usize]] as i128,
    );
    let z = |y: i128, x: i128| Q::int(h[[y as usize, x as usize]] as i128);
    let seg = |t: Q| match c {
        Natural => Q::int(za).add(Q::int(zb - za).mul(t)),
        Horizontal => Q::int(za.min(zb)),
    };
    let mut crossings: Vec<(Q, Q)> = Vec::new(); // (t, terrain height)
    for x in xa.min(xb) + 1..xa.max(xb) {
        let t = Q::new(x - xa, xb - xa);
        let y = Q::int(ya).add(Q::int(yb - ya).mul(t));
        let (y0, y1) = (y.floor(), y.ceil());
        let frac = y.sub(Q::int(y0));
        crossings.push((t, z(y0, x).add(z(y1, x).sub(z(y0, x)).mul(frac))));
    }
    for y in ya.min(yb) + 1..ya.max(yb) {
        let t = Q::new(y - ya, yb - ya);
        let x = Q::int(xa).add(Q::int(xb - xa).mul(t));
        let (x0, x1) = (x.floor(), x.ceil());
        let frac = x.sub(Q::int(x0));
        crossings.push((t, z(y, x0).add(z(y, x1).sub(z(y, x0)).mul(frac))));
    }
    crossings.iter().all(|&(t, terrain)| !terrain.ge(seg(t)))
}

fn brute_network(h: &Array2<i64>, nodes: &[Node], c: Criterion) -> Vec<(u32, u32)> {
    let mut e = Vec::new();
    for u in 0..nodes.len() {
        for v in u + 1..nodes.len() {
            if brute_visible(h, nodes[u], nodes[v], c) {
                e.push((u as u32, v as u32));
            }
        }
    }
    e
}

fn edges(g: &Csr) -> Vec<(u32, u32)> {
    g.edges().collect()
}

fn as_f32(h: &Array2<i64>, scale: f32) -> Array2<f32> {
    h.mapv(|v| v as f32 * scale)
}

#[test]
fn brute_force_agrees_on_random_fields() {
    let mut rng = ChaCha8Rng::seed_from_u64(2018);
    for trial in 0..160 {
        let (rows, cols) = (rng.gen_range(1..=12), rng.gen_range(1..=12));
        // Few levels give many exact ties; many levels give generic positions.
        let levels = if trial % 3 == 0 { 3 } else { 1000 };
        let h = Array2::from_shape_fn((rows, cols), |_| rng.gen_range(0..levels) as i64);
        let all = nodes::all(rows, cols).unwrap();
        let count = rng.gen_range(1..=rows * cols);
        let some = nodes::random(rows, cols, count, trial).unwrap();
        // Scaled by 2^-3 the heights stay exact and the plain arithmetic applies; a tiny value in one
        // corner (and in the reference, scaled accordingly) forces the robust arithmetic.
        for robust in [false, true] {
            let (mut hz, mut z) = (h.clone(), as_f32(&h, 0.125));
            if robust {
                // Heights in units of 2^-55: the corner becomes 2^-55 (exact in f32).
                hz.mapv_inplace(|v| v << 52);
                hz[[0, 0]] = 1;
                z[[0, 0]] = 2f32.powi(-55);
            }
            let others_zero = h.iter().skip(1).all(|&v| v == 0);
            assert_eq!(
                Terrain::new(&z).unwrap().uses_plain_arithmetic(),
                !robust || others_zero
            );
            for c in [Natural, Horizontal] {
                for ns in [&all, &some] {
                    let g = visibility_network(&z, ns, c).unwrap();
                    let want = brute_network(&hz, ns, c);
                    if edges(&g) != want {
                        let got = edges(&g);
                        let only_got: Vec<_> = got
                            .iter()
                            .filter(|e| !want.contains(e))
                            .map(|&(u, v)| (ns[u as usize], ns[v as usize]))
                            .collect();
                        let only_want: Vec<_> = want
                            .iter()
                            .filter(|e| !got.contains(e))
                            .map(|&(u, v)| (ns[u as usize], ns[v as usize]))
                            .collect();
                        panic!("{rows}x{cols} {c:?} robust={robust}\n{h:?}\nonly fast {only_got:?}\nonly brute {only_want:?}");
                    }
                    let counts = visibility_counts(&z, ns, c).unwrap();
                    assert_eq!(counts, g.counts());
                }
            }
        }
    }
}

#[test]
fn larger_random_fields_agree_with_brute_force() {
    // Exercises the max-pyramid on long segments: smooth terrain with valleys, 40x40.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..3 {
        let n = 40;
        let h = Array2::from_shape_fn((n, n), |(r, c)| {
            let (x, y) = (c as i64 - 20, r as i64 - 20);
            x * x + y * y + rng.gen_range(0..60)
        });
        let ns = nodes::random(n, n, 150, 9).unwrap();
        for c in [Natural, Horizontal] {
            let g = visibility_network(&as_f32(&h, 1.0), &ns, c).unwrap();
            assert!(edges(&g) == brute_network(&h, &ns, c), "{c:?}");
        }
    }
}

#[test]
fn smooth_hills_agree_with_brute_force() {
    // Broad hills and plateaus (many ties) over 70x90: long segments that the max/min pyramid
    // clears or blocks whole runs of.
    let (rows, cols) = (70usize, 90usize);
    let h = Array2::from_shape_fn((rows, cols), |(r, c)| {
        let v = 40.0 * ((r as f64) / 9.0).sin() * ((c as f64) / 13.0).cos() + 0.02 * (r * c) as f64;
        (v / 4.0).round() as i64
    });
    let ns = nodes::random(rows, cols, 160, 21).unwrap();
    for c in [Natural, Horizontal] {
        let g = visibility_network(&as_f32(&h, 1.0), &ns, c).unwrap();
        assert!(g.edge_count() > 0);
        assert!(edges(&g) == brute_network(&h, &ns, c), "{c:?}");
    }
}

#[test]
fn nodes_on_one_row_give_the_1d_graph_of_that_row() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let z = Array2::from_shape_fn((7, 40), |_| rng.gen_range(0..6) as f32);
    let row: Vec<Node> = (0..40).map(|c| (3, c)).collect();
    let y: Vec<f64> = (0..40).map(|c| z[[3, c]] as f64).collect();
    for c in [Natural, Horizontal] {
        let g = visibility_network(&z, &row, c).unwrap();
        assert_eq!(g, series::visibility_graph(&y, c).unwrap(), "{c:?}");
        // And a 1-row field with all nodes.
        let line = Array2::from_shape_vec((1, 40), y.iter().map(|&v| v as f32).collect()).unwrap();
        let g1 = visibility_network(&line, &nodes::all(1, 40).unwrap(), c).unwrap();
        assert_eq!(g1, g);
    }
}

#[test]
fn planes_and_scalings_leave_the_network_unchanged() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (rows, cols) = (10, 11);
    let h = Array2::from_shape_fn((rows, cols), |_| rng.gen_range(0..8) as i64);
    let z = as_f32(&h, 1.0);
    let all = nodes::all(rows, cols).unwrap();
    let nat = visibility_network(&z, &all, Natural).unwrap();
    let hor = visibility_network(&z, &all, Horizontal).unwrap();
    assert!(nat.edge_count() > hor.edge_count());
    // Every horizontal edge is a natural edge.
    assert!(hor.edges().all(|(u, v)| nat.has_edge(u, v)));
    for (a, b, c0) in [(3i64, -2i64, 7i64), (-5, 4, 0), (0, 1, -100)] {
        let tilted = Array2::from_shape_fn((rows, cols), |(r, c)| {
            (h[[r, c]] + a * c as i64 + b * r as i64 + c0) as f32
        });
        assert_eq!(visibility_network(&tilted, &all, Natural).unwrap(), nat);
    }
    for s in [0.25f32, 3.0, 1000.0] {
        let scaled = z.mapv(|v| v * s);
        assert_eq!(visibility_network(&scaled, &all, Natural).unwrap(), nat);
        let shifted = z.mapv(|v| v * s - 17.0);
        assert_eq!(visibility_network(&shifted, &all, Horizontal).unwrap(), hor);
    }
}

/// The 8 symmetries of the square, as maps of `(row, col)` in an `n x n` grid.
fn symmetries(n: u32) -> Vec<Box<dyn Fn(Node) -> Node>> {
    let m = n - 1;
    vec![
        Box::new(|(r, c)| (r, c)),
        Box::new(move |(r, c)| (c, m - r)),
        Box::new(move |(r, c)| (m - r, m - c)),
        Box::new(move |(r, c)| (m - c, r)),
        Box::new(move |(r, c)| (r, m - c)),
        Box::new(move |(r, c)| (m - r, c)),
        Box::new(|(r, c)| (c, r)),
        Box::new(move |(r, c)| (m - c, m - r)),
    ]
}

#[test]
fn rotations_and_mirrors_map_the_network_onto_itself() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let n = 9u32;
    let z = Array2::from_shape_fn((n as usize, n as usize), |_| rng.gen_range(0..5) as f32);
    let all = nodes::all(n as usize, n as usize).unwrap();
    let id = |p: Node| p.0 * n + p.1;
    for c in [Natural, Horizontal] {
        let g = visibility_network(&z, &all, c).unwrap();
        for f in symmetries(n) {
            let mut moved = Array2::<f32>::zeros(z.dim());
            for &p in &all {
                let q = f(p);
                moved[[q.0 as usize, q.1 as usize]] = z[[p.0 as usize, p.1 as usize]];
            }
            let gm = visibility_network(&moved, &all, c).unwrap();
            let mapped: Vec<(u32, u32)> = g
                .edges()
                .map(|(u, v)| {
                    let (a, b) = (id(f(all[u as usize])), id(f(all[v as usize])));
                    (a.min(b), a.max(b))
                })
                .collect();
            assert_eq!(Csr::from_edges(all.len(), &mapped), gm, "{c:?}");
        }
    }
}

#[test]
fn convex_bowl_is_complete_and_concave_dome_sees_only_neighbours() {
    for (rows, cols) in [(9usize, 9usize), (6, 13)] {
        let all = nodes::all(rows, cols).unwrap();
        let n = all.len() as u64;
        let bowl = Array2::from_shape_fn((rows, cols), |(r, c)| {
            let (x, y) = (c as f32 - 4.0, r as f32 - 3.0);
            x * x + y * y
        });
        let g = visibility_network(&bowl, &all, Natural).unwrap();
        assert_eq!(g.edge_count(), n * (n - 1) / 2);
        let dome = bowl.mapv(|v| 1000.0 - v);
        let g = visibility_network(&dome, &all, Natural).unwrap();
        let want: Vec<(u32, u32)> = brute_pairs_without_crossing(&all);
        assert_eq!(edges(&g), want);
    }
}

fn brute_pairs_without_crossing(all: &[Node]) -> Vec<(u32, u32)> {
    let mut e = Vec::new();
    for u in 0..all.len() {
        for v in u + 1..all.len() {
            let (a, b) = (all[u], all[v]);
            if a.0.abs_diff(b.0) <= 1 && a.1.abs_diff(b.1) <= 1 {
                e.push((u as u32, v as u32));
            }
        }
    }
    e
}

#[test]
fn hand_worked_3x3() {
    // 1 0 1
    // 0 5 0
    // 1 0 1
    // The centre sees everyone (all 8-neighbours). The corners: (0,0)-(0,2) over the 0: joined;
    // (0,0)-(2,2) through the centre node (5 >= 1): blocked; (0,0)-(1,2) crosses column 1 at y = 0.5,
    // terrain (0 + 5) / 2 = 2.5 >= segment 0.5: blocked; (0,1)-(2,1) blocked by the centre;
    // (0,1)-(1,2)... neighbours. Edge (0,1)-(2,0): crosses row 1 at x = 0.5, terrain 2.5: blocked.
    let z = Array2::from_shape_vec((3, 3), vec![1., 0., 1., 0., 5., 0., 1., 0., 1.]).unwrap();
    let all = nodes::all(3, 3).unwrap();
    let g = visibility_network(&z, &all, Natural).unwrap();
    // 8-neighbour pairs: 20; plus the four corner-to-corner pairs along the sides.
    let mut want = brute_pairs_without_crossing(&all);
    want.extend([(0, 2), (0, 6), (2, 8), (6, 8)]);
    want.sort_unstable();
    assert_eq!(edges(&g), want);
    // Horizontally the same corner pairs see over the zeros (0 < min(1, 1)).
    assert_eq!(
        edges(&visibility_network(&z, &all, Horizontal).unwrap()),
        want
    );
    // Lower the centre to 0.5: now (0,0)-(2,2) passes over it (0.5 < 1) and (0,0)-(1,2) too:
    // terrain at column 1, y = 0.5 is (0 + 0.5) / 2 = 0.25 < segment 1 + (0 - 1) / 2 = 0.5.
    let mut z2 = z.clone();
    z2[[1, 1]] = 0.5;
    let t = Terrain::new(&z2).unwrap();
    assert!(t.line_of_sight((0, 0), (2, 2), Natural));
    assert!(t.line_of_sight((0, 0), (1, 2), Natural));
    // ... but only just: at centre height exactly 1 the diagonal is blocked (a tie blocks).
    z2[[1, 1]] = 1.0;
    let t = Terrain::new(&z2).unwrap();
    assert!(!t.line_of_sight((0, 0), (2, 2), Natural));
    // At (0,0)-(1,2) with centre 1: terrain (0 + 1) / 2 = 0.5 = segment 0.5: blocked.
    assert!(!t.line_of_sight((0, 0), (1, 2), Natural));
    assert!(!t.line_of_sight((1, 2), (0, 0), Natural));
}

#[test]
fn hand_worked_4x4() {
    // Heights (row-major):
    //  0 0 0 6
    //  0 2 0 0
    //  0 0 0 0
    //  3 0 0 0
    // (3,0)=3 to (0,3)=6: anti-diagonal through grid nodes (2,1)=0 and (1,2)=0, segment at 4 and 5:
    // joined. (0,0)=0 to (1,3)=0: crosses columns 1 and 2 at y = 1/3 and 2/3: terrain at column 1 is
    // 0 + (2 - 0)/3 = 2/3 >= 0: blocked; horizontal blocked too. (0,0) to (3,3): through (1,1)=2,
    // blocked. (1,1)=2 to (3,0)=3: crosses row 2 at x = 0.5: terrain 0 < segment 2.5: joined.
    // (0,3)=6 to (3,1)=0: crosses row 1 at x = 7/3, terrain at row 1 between x=2 (0) and 3 (0) = 0;
    // row 2 at x = 5/3 between (2,1)=0 and (2,2)=0 = 0; column 2 at y = 1.5, terrain 0: joined.
    let z = Array2::from_shape_vec(
        (4, 4),
        vec![
            0., 0., 0., 6., 0., 2., 0., 0., 0., 0., 0., 0., 3., 0., 0., 0.,
        ],
    )
    .unwrap();
    let t = Terrain::new(&z).unwrap();
    assert!(t.line_of_sight((3, 0), (0, 3), Natural));
    assert!(!t.line_of_sight((0, 0), (1, 3), Natural));
    assert!(!t.line_of_sight((0, 0), (1, 3), Horizontal));
    assert!(!t.line_of_sight((0, 0), (3, 3), Natural));
    assert!(t.line_of_sight((1, 1), (3, 0), Natural));
    assert!(t.line_of_sight((0, 3), (3, 1), Natural));
    // Horizontally (3,0)-(0,3) is joined (0 < 3), (1,1)-(3,0) too (0 < 2), (0,3)-(3,1) is not
    // (min is 0, terrain 0 is not below it).
    assert!(t.line_of_sight((3, 0), (0, 3), Horizontal));
    assert!(t.line_of_sight((1, 1), (3, 0), Horizontal));
    assert!(!t.line_of_sight((0, 3), (3, 1), Horizontal));
    // Degree of the 6-peak against the brute force, all nodes.
    let h = z.mapv(|v| v as i64);
    let all = nodes::all(4, 4).unwrap();
    assert_eq!(
        edges(&visibility_network(&z, &all, Natural).unwrap()),
        brute_network(&h, &all, Natural)
    );
}

#[test]
fn bad_input_is_refused() {
    let mut z = Array2::<f32>::zeros((3, 3));
    z[[1, 2]] = f32::NAN;
    assert!(Terrain::new(&z).is_err());
    let z = Array2::<f32>::zeros((3, 3));
    assert!(visibility_network(&z, &[(0, 0), (3, 0)], Natural).is_err());
    assert!(visibility_network(&z, &[(0, 0), (0, 0)], Natural).is_err());
}
