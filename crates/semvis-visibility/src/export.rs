//! Writing networks: a plain edge list and GraphML.
//!
//! Both write to any `std::io::Write`; the command-line program writes them to files atomically.

use crate::graph::Csr;
use crate::nodes::Node;
use std::io::{self, Write};

/// Writes every edge once as `u v` (u < v, ascending), one per line: the format of
/// `networkx.read_edgelist(path, nodetype=int)`. Node ids are positions in the node list.
pub fn write_edge_list(g: &Csr, out: &mut impl Write) -> io::Result<()> {
    let mut w = io::BufWriter::new(out);
    for (u, v) in g.edges() {
        writeln!(w, "{u} {v}")?;
    }
    w.flush()
}

/// [`write_edge_list`] after `#` comment lines: `header`, then `node <id> <row> <col>` per node
/// (`nodes[id]`), so that the file says where each node lies; readers of edge lists skip `#`
/// lines (networkx's `read_edgelist` among them).
pub fn write_edge_list_with_nodes(
    g: &Csr,
    nodes: &[Node],
    header: &str,
    out: &mut impl Write,
) -> io::Result<()> {
    assert_eq!(nodes.len(), g.node_count(), "one grid point per node");
    let mut w = io::BufWriter::new(out);
    writeln!(w, "# {header}")?;
    for (i, (r, c)) in nodes.iter().enumerate() {
        writeln!(w, "# node {i} {r} {c}")?;
    }
    write_edge_list(g, &mut w)?;
    w.flush()
}

/// Writes the network as GraphML (undirected) with node attributes `x` (column, pixels), `y` (row,
/// pixels) and `z` (height, units of the field). Node `id`s are the node ids as decimal strings,
/// the same numbers as in the edge list. `nodes[u]` and `heights[u]` describe node `u`.
pub fn write_graphml(
    g: &Csr,
    nodes: &[Node],
    heights: &[f32],
    out: &mut impl Write,
) -> io::Result<()> {
    assert_eq!(nodes.len(), g.node_count(), "one grid point per node");
    assert_eq!(heights.len(), g.node_count(), "one height per node");
    let mut w = io::BufWriter::new(out);
    writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#)?;
    writeln!(
        w,
        r#"<graphml xmlns="http://graphml.graphdrawing.org/xmlns" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:schemaLocation="http://graphml.graphdrawing.org/xmlns http://graphml.graphdrawing.org/xmlns/1.0/graphml.xsd">"#
    )?;
    writeln!(
        w,
        r#"  <key id="x" for="node" attr.name="x" attr.type="int"/>"#
    )?;
    writeln!(
        w,
        r#"  <key id="y" for="node" attr.name="y" attr.type="int"/>"#
    )?;
    writeln!(
        w,
        r#"  <key id="z" for="node" attr.name="z" attr.type="double"/>"#
    )?;
    writeln!(w, r#"  <graph id="G" edgedefault="undirected">"#)?;
    for (u, (&(r, c), &h)) in nodes.iter().zip(heights).enumerate() {
        // f32 Display is the shortest text that reads back to the same f32.
        writeln!(
            w,
            r#"    <node id="{u}"><data key="x">{c}</data><data key="y">{r}</data><data key="z">{h}</data></node>"#
        )?;
    }
    for (u, v) in g.edges() {
        writeln!(w, r#"    <edge source="{u}" target="{v}"/>"#)?;
    }
    writeln!(w, "  </graph>")?;
    writeln!(w, "</graphml>")?;
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edge_list_and_graphml_text() {
        let g = Csr::from_edges(3, &[(2, 0), (1, 2)]);
        let mut buf = Vec::new();
        write_edge_list(&g, &mut buf).unwrap();
        assert_eq!(String::from_utf8(buf).unwrap(), "0 2\n1 2\n");
        let mut buf = Vec::new();
        write_edge_list_with_nodes(&g, &[(0, 0), (0, 5), (4, 1)], "three", &mut buf).unwrap();
        assert_eq!(
            String::from_utf8(buf).unwrap(),
            "# three\n# node 0 0 0\n# node 1 0 5\n# node 2 4 1\n0 2\n1 2\n"
        );
        let mut buf = Vec::new();
        write_graphml(&g, &[(0, 0), (0, 5), (4, 1)], &[1.5, 2.0, -0.25], &mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        assert!(text.contains(
            r#"<node id="2"><data key="x">1</data><data key="y">4</data><data key="z">-0.25</data></node>"#
        ));
        assert!(text.contains(r#"<edge source="1" target="2"/>"#));
        assert_eq!(text.matches("<edge ").count(), 2);
        assert!(text.trim_end().ends_with("</graphml>"));
    }
}
