//! Genetic programming: symbolic regression in the sense of Koza (1992), the article's reference \[9\].
//!
//! Programs are expression trees over `+ - × /` (protected division: `a / b = 1` when `|b| < 1e-9`,
//! as Koza's) with the features `x1..xp` and ephemeral random constants in [-1, 1] (3 decimals) as
//! terminals. The initial population is ramped half-and-half over depths 2..6; each new generation is
//! made by reproduction (probability 0.4) and subtree crossover (0.6; crossover points on functions
//! 90 % of the time) of tournament winners (size 7); a child deeper than 10 is replaced by its first
//! parent. These are the article's Table 2 settings. Fitness is the mean squared error after linear
//! scaling (Keijzer 2003): the model is `Y = a + b × tree`, with `a`, `b` the least-squares fit of
//! the tree's outputs to the target, which is the form of the article's equation (3)
//! (`Y = 0.129654 × (...)`). Predictions are clamped to the training range of the target: a program
//! that divides by a nearly-zero difference (x2 - x1 and the like) can otherwise send a held-out row
//! to 1e5 and more, which no carbide content is. Fitness is evaluated in parallel with rayon; every random choice comes
//! from one ChaCha8 generator in a fixed order, so the result depends only on the seed, not on the
//! number of threads. The best program of the whole run is returned.

use crate::data::{Dataset, ModelError};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One node of a program in prefix order.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Node {
    /// a + b
    Add,
    /// a - b
    Sub,
    /// a × b
    Mul,
    /// protected a / b (1 when |b| < 1e-9)
    Div,
    /// The feature with this 0-based index (printed x1, x2, ...).
    Var(usize),
    /// A constant.
    Const(f64),
}

impl Node {
    fn arity(self) -> usize {
        match self {
            Node::Add | Node::Sub | Node::Mul | Node::Div => 2,
            _ => 0,
        }
    }
}

/// Denominators smaller than this in magnitude make a division return 1.
pub const PROTECTED_EPS: f64 = 1e-9;

/// A program: nodes in prefix (Polish) order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tree {
    /// The nodes, root first.
    pub nodes: Vec<Node>,
}

impl Tree {
    /// Evaluates the program on one row of raw features.
    pub fn eval(&self, row: &[f64]) -> f64 {
        eval_at(&self.nodes, &mut 0, row)
    }

    /// Depth (edges on the longest root-to-leaf path; a lone terminal has depth 0).
    pub fn depth(&self) -> usize {
        depth_of(&self.nodes)
    }

    /// Infix text with the features named x1..xp.
    pub fn infix(&self) -> String {
        let mut i = 0;
        infix_at(&self.nodes, &mut i, true)
    }
}

fn eval_at(nodes: &[Node], i: &mut usize, row: &[f64]) -> f64 {
    let node = nodes[*i];
    *i += 1;
    match node {
        Node::Var(j) => row[j],
        Node::Const(c) => c,
        op => {
            let a = eval_at(nodes, i, row);
            let b = eval_at(nodes, i, row);
            match op {
                Node::Add => a + b,
                Node::Sub => a - b,
                Node::Mul => a * b,
                _ => {
                    if b.abs() < PROTECTED_EPS {
                        1.0
                    } else {
                        a / b
                    }
                }
            }
        }
    }
}

fn infix_at(nodes: &[Node], i: &mut usize, top: bool) -> String {
    let node = nodes[*i];
    *i += 1;
    let op = match node {
        Node::Var(j) => return format!("x{}", j + 1),
        Node::Const(c) => {
            return if c < 0.0 {
                format!("({c})")
            } else {
                format!("{c}")
            }
        }
        Node::Add => "+",
        Node::Sub => "-",
        Node::Mul => "×",
        Node::Div => "/",
    };
    let a = infix_at(nodes, i, false);
    let b = infix_at(nodes, i, false);
    if top {
        format!("{a} {op} {b}")
    } else {
        format!("({a} {op} {b})")
    }
}

/// End (exclusive) of the subtree starting at `start`.
fn subtree_end(nodes: &[Node], start: usize) -> usize {
    let mut need = 1usize;
    let mut i = start;
    while need > 0 {
        need = need + nodes[i].arity() - 1;
        i += 1;
    }
    i
}

fn depth_of(nodes: &[Node]) -> usize {
    // Stack of remaining-children counts with the depth of each open function node.
    let mut max = 0;
    let mut stack: Vec<(usize, usize)> = Vec::new();
    for node in nodes {
        let d = stack.len();
        max = max.max(d);
        if let Some(top) = stack.last_mut() {
            top.1 -= 1;
        }
        if node.arity() > 0 {
            stack.push((d, node.arity()));
        }
        while stack.last().is_some_and(|t| t.1 == 0) {
            stack.pop();
        }
    }
    max
}

/// Settings of [`Gp::fit`]; the defaults are the article's Table 2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GpConfig {
    /// Size of the population (500).
    pub population: usize,
    /// Number of generations after the initial one (100).
    pub generations: usize,
    /// Probability that a new organism is a copy of a tournament winner (0.4).
    pub reproduction: f64,
    /// Probability that a new organism is the child of a crossover (0.6).
    pub crossover: f64,
    /// Smallest depth of the initial organisms (2).
    pub init_depth_min: usize,
    /// Largest depth of the initial organisms (6).
    pub init_depth_max: usize,
    /// Largest depth after crossover (10).
    pub max_depth: usize,
    /// Tournament size (7).
    pub tournament: usize,
    /// Seed of the run.
    pub seed: u64,
}

impl Default for GpConfig {
    fn default() -> Self {
        GpConfig {
            population: 500,
            generations: 100,
            reproduction: 0.4,
            crossover: 0.6,
            init_depth_min: 2,
            init_depth_max: 6,
            max_depth: 10,
            tournament: 7,
            seed: 0,
        }
    }
}

/// A fitted program `Y = offset + scale × tree`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gp {
    /// Feature names; `x1` is the first.
    pub features: Vec<String>,
    /// The settings of the run.
    pub config: GpConfig,
    /// The evolved program.
    pub tree: Tree,
    /// Linear-scaling intercept `a` (target units).
    pub offset: f64,
    /// Linear-scaling factor `b`.
    pub scale: f64,
    /// Smallest training target: predictions are clamped to [y_min, y_max] (target units).
    pub y_min: f64,
    /// Largest training target (target units).
    pub y_max: f64,
    /// Training mean squared error of the result (target units squared).
    pub mse: f64,
    /// Generation (0 = initial) in which the result appeared.
    pub found_in_generation: usize,
}

impl Gp {
    /// Runs genetic programming on `data`.
    pub fn fit(data: &Dataset, config: &GpConfig) -> Result<Gp, ModelError> {
        let p = data.features.len();
        if data.len() < 2 || p == 0 {
            return Err(ModelError::Data(
                "genetic programming needs at least 2 rows and 1 feature".into(),
            ));
        }
        if config.population < 2
            || config.tournament == 0
            || config.init_depth_min > config.init_depth_max
        {
            return Err(ModelError::Data(
                "invalid genetic-programming settings".into(),
            ));
        }
        let y_min = data.y.iter().copied().fold(f64::INFINITY, f64::min);
        let y_max = data.y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let mut pop: Vec<Tree> = ramped_half_and_half(&mut rng, config, p);
        let mut best: Option<(f64, usize, Tree, f64, f64)> = None;
        for generation in 0..=config.generations {
            let scored: Vec<(f64, f64, f64)> = pop
                .par_iter()
                .map(|t| fitness(t, data, y_min, y_max))
                .collect();
            for (k, (f, a, b)) in scored.iter().enumerate() {
                let better = match &best {
                    None => f.is_finite(),
                    Some((bf, _, bt, _, _)) => {
                        *f < *bf || (*f == *bf && pop[k].nodes.len() < bt.nodes.len())
                    }
                };
                if better {
                    best = Some((*f, generation, pop[k].clone(), *a, *b));
                }
            }
            if generation == config.generations {
                break;
            }
            let fit: Vec<f64> = scored.iter().map(|s| s.0).collect();
            let mut next = Vec::with_capacity(pop.len());
            while next.len() < pop.len() {
                let r: f64 = rng.gen::<f64>() * (config.reproduction + config.crossover);
                let first = tournament(&mut rng, &fit, config.tournament);
                if r < config.reproduction {
                    next.push(pop[first].clone());
                } else {
                    let second = tournament(&mut rng, &fit, config.tournament);
                    let child = crossover(&mut rng, &pop[first], &pop[second]);
                    if child.depth() > config.max_depth {
                        next.push(pop[first].clone());
                    } else {
                        next.push(child);
                    }
                }
            }
            pop = next;
        }
        let (mse, found_in_generation, tree, offset, scale) = best.ok_or_else(|| {
            ModelError::Numerical("no program had finite outputs on the training data".into())
        })?;
        Ok(Gp {
            features: data.features.clone(),
            config: config.clone(),
            tree,
            offset,
            scale,
            y_min,
            y_max,
            mse,
            found_in_generation,
        })
    }

    /// Predicts one row of raw features (target units).
    pub fn predict_row(&self, row: &[f64]) -> f64 {
        let v = self.offset + self.scale * self.tree.eval(row);
        // NaN (0 × inf) falls to the lower bound rather than escaping.
        if v >= self.y_min {
            v.min(self.y_max)
        } else {
            self.y_min
        }
    }

    /// The formula, written like the article's equation (3), with the clamp to the training range.
    pub fn formula(&self) -> String {
        let sign = if self.scale < 0.0 { '-' } else { '+' };
        format!(
            "Y = {} {sign} {} × ({}), clamped to [{}, {}]",
            self.offset,
            self.scale.abs(),
            self.tree.infix(),
            self.y_min,
            self.y_max
        )
    }
}

/// Mean squared error after linear scaling and clamping to the training range of the target, with
/// the scaling's (a, b); infinite when a program gives a non-finite output on some row.
fn fitness(tree: &Tree, data: &Dataset, y_min: f64, y_max: f64) -> (f64, f64, f64) {
    let out: Vec<f64> = data.x.iter().map(|r| tree.eval(r)).collect();
    if out.iter().any(|v| !v.is_finite() || v.abs() > 1e150) {
        return (f64::INFINITY, 0.0, 0.0);
    }
    let n = out.len() as f64;
    let om = out.iter().sum::<f64>() / n;
    let ym = data.y.iter().sum::<f64>() / n;
    let mut sxy = 0.0;
    let mut sxx = 0.0;
    for (o, y) in out.iter().zip(&data.y) {
        sxy += (o - om) * (y - ym);
        sxx += (o - om) * (o - om);
    }
    // A (numerically) constant program explains nothing: it predicts the mean.
    let b = if sxx > 1e-12 * (1.0 + om * om) * n {
        sxy / sxx
    } else {
        0.0
    };
    let a = ym - b * om;
    let mse = out
        .iter()
        .zip(&data.y)
        .map(|(o, y)| (y - (a + b * o).clamp(y_min, y_max)).powi(2))
        .sum::<f64>()
        / n;
    if mse.is_finite() {
        (mse, a, b)
    } else {
        (f64::INFINITY, 0.0, 0.0)
    }
}

fn tournament(rng: &mut ChaCha8Rng, fit: &[f64], size: usize) -> usize {
    let mut best = rng.gen_range(0..fit.len());
    for _ in 1..size {
        let c = rng.gen_range(0..fit.len());
        if fit[c] < fit[best] {
            best = c;
        }
    }
    best
}

fn random_terminal(rng: &mut ChaCha8Rng, p: usize) -> Node {
    // Constants are one more terminal kind beside the p features.
    let k = rng.gen_range(0..=p);
    if k == p {
        Node::Const((rng.gen_range(-1.0..=1.0f64) * 1000.0).round() / 1000.0)
    } else {
        Node::Var(k)
    }
}

fn random_function(rng: &mut ChaCha8Rng) -> Node {
    [Node::Add, Node::Sub, Node::Mul, Node::Div][rng.gen_range(0..4)]
}

fn grow(
    rng: &mut ChaCha8Rng,
    nodes: &mut Vec<Node>,
    depth: usize,
    max: usize,
    full: bool,
    p: usize,
) {
    // Grow picks among all primitives (4 functions, p + 1 terminal kinds) below the limit.
    let function = depth < max && (full || rng.gen_range(0..p + 5) < 4);
    if function {
        nodes.push(random_function(rng));
        grow(rng, nodes, depth + 1, max, full, p);
        grow(rng, nodes, depth + 1, max, full, p);
    } else {
        nodes.push(random_terminal(rng, p));
    }
}

fn ramped_half_and_half(rng: &mut ChaCha8Rng, config: &GpConfig, p: usize) -> Vec<Tree> {
    let depths = config.init_depth_max - config.init_depth_min + 1;
    (0..config.population)
        .map(|k| {
            let max = config.init_depth_min + (k / 2) % depths;
            let full = k % 2 == 0;
            loop {
                let mut nodes = Vec::new();
                grow(rng, &mut nodes, 0, max, full, p);
                // Grow may stop early; keep only trees that reach the minimum depth.
                let t = Tree { nodes };
                if t.depth() >= config.init_depth_min {
                    break t;
                }
            }
        })
        .collect()
}

fn pick_point(rng: &mut ChaCha8Rng, nodes: &[Node]) -> usize {
    // Koza: crossover points are functions 90 % of the time.
    let functions: Vec<usize> = (0..nodes.len()).filter(|&i| nodes[i].arity() > 0).collect();
    if !functions.is_empty() && rng.gen::<f64>() < 0.9 {
        functions[rng.gen_range(0..functions.len())]
    } else {
        let leaves: Vec<usize> = (0..nodes.len())
            .filter(|&i| nodes[i].arity() == 0)
            .collect();
        leaves[rng.gen_range(0..leaves.len())]
    }
}

/// The first parent with one subtree replaced by a subtree of the second.
fn crossover(rng: &mut ChaCha8Rng, a: &Tree, b: &Tree) -> Tree {
    let i = pick_point(rng, &a.nodes);
    let j = pick_point(rng, &b.nodes);
    let (ie, je) = (subtree_end(&a.nodes, i), subtree_end(&b.nodes, j));
    let mut nodes = Vec::with_capacity(a.nodes.len() - (ie - i) + (je - j));
    nodes.extend_from_slice(&a.nodes[..i]);
    nodes.extend_from_slice(&b.nodes[j..je]);
    nodes.extend_from_slice(&a.nodes[ie..]);
    Tree { nodes }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(nodes: Vec<Node>) -> Tree {
        Tree { nodes }
    }

    #[test]
    fn evaluates_depths_and_prints_by_hand() {
        use Node::*;
        // (x1 × x2) + (x3 / 0) = 2 × 3 + 1 (protected division).
        let tree = t(vec![Add, Mul, Var(0), Var(1), Div, Var(2), Const(0.0)]);
        assert_eq!(tree.eval(&[2.0, 3.0, 5.0]), 7.0);
        assert_eq!(tree.depth(), 2);
        assert_eq!(tree.infix(), "(x1 × x2) + (x3 / 0)");
        assert_eq!(t(vec![Var(0)]).depth(), 0);
        assert_eq!(
            t(vec![Sub, Var(0), Mul, Var(1), Add, Var(0), Const(1.0)]).depth(),
            3
        );
        assert_eq!(subtree_end(&tree.nodes, 1), 4);
    }

    #[test]
    fn initial_population_respects_depths_and_crossover_keeps_trees_valid() {
        let config = GpConfig {
            population: 200,
            ..GpConfig::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let pop = ramped_half_and_half(&mut rng, &config, 3);
        for tree in &pop {
            let d = tree.depth();
            assert!((2..=6).contains(&d), "depth {d}");
            assert_eq!(subtree_end(&tree.nodes, 0), tree.nodes.len());
        }
        for k in 0..100 {
            let c = crossover(&mut rng, &pop[k], &pop[k + 1]);
            assert_eq!(subtree_end(&c.nodes, 0), c.nodes.len());
        }
    }

    #[test]
    fn recovers_x1_x2_plus_x3_and_is_deterministic_across_thread_counts() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let x: Vec<Vec<f64>> = (0..50)
            .map(|_| (0..3).map(|_| rng.gen_range(1.0..5.0)).collect())
            .collect();
        let y: Vec<f64> = x.iter().map(|r| r[0] * r[1] + r[2]).collect();
        let d = Dataset::new(vec!["a".into(), "b".into(), "c".into()], "y", x, y).unwrap();
        let config = GpConfig {
            seed: 2,
            ..GpConfig::default()
        };
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let gp = one.install(|| Gp::fit(&d, &config)).unwrap();
        let gp2 = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap()
            .install(|| Gp::fit(&d, &config))
            .unwrap();
        assert_eq!(gp, gp2);
        // Precision in the article's sense: 100 (1 - mean |m - p| / m).
        let rel: f64 =
            d.x.iter()
                .zip(&d.y)
                .map(|(r, y)| ((y - gp.predict_row(r)) / y).abs())
                .sum::<f64>()
                / 50.0;
        assert!(
            100.0 * (1.0 - rel) > 99.9,
            "{} -> {}",
            gp.formula(),
            100.0 * (1.0 - rel)
        );
    }
}
