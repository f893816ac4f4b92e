//! Stage 3 of semvis: measures of visibility networks.

/// Density of an undirected simple graph with `nodes` vertices and `edges` edges, the article's
/// eq. (1): q = 2m / (n(n - 1)). `None` for fewer than two nodes, where it is undefined.
pub fn density(nodes: u64, edges: u64) -> Option<f64> {
    (nodes >= 2).then(|| 2.0 * edges as f64 / (nodes as f64 * (nodes as f64 - 1.0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn complete_and_empty_graphs() {
        assert_eq!(density(5, 10), Some(1.0));
        assert_eq!(density(5, 0), Some(0.0));
        assert_eq!(density(4, 3), Some(0.5));
        assert_eq!(density(1, 0), None);
    }
}
