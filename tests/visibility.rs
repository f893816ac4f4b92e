//! End-to-end tests of `semvis network` and `semvis vg1d`.

use std::path::Path;
use std::process::Command;

fn semvis() -> Command {
    Command::new(env!("CARGO_BIN_EXE_semvis"))
}

/// A little-endian NumPy v1.0 file: `descr` such as "<f4", C order.
fn write_npy(path: &Path, descr: &str, shape: &[usize], data: &[u8]) {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_text = if shape.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_text}, }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    bytes.extend_from_slice(data);
    std::fs::write(path, bytes).unwrap();
}

fn f32_field(path: &Path, rows: usize, cols: usize, values: &[f32]) {
    let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    write_npy(path, "<f4", &[rows, cols], &data);
}

fn run_json(args: &[&str]) -> serde_json::Value {
    let out = semvis().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn network_of_the_hand_worked_3x3_field() {
    let dir = tempfile::tempdir().unwrap();
    let z = dir.path().join("z.npy");
    // 1 0 1 / 0 5 0 / 1 0 1: the 20 pairs of 8-neighbours plus the 4 corner pairs along the sides.
    f32_field(&z, 3, 3, &[1., 0., 1., 0., 5., 0., 1., 0., 1.]);
    let (edges, graphml) = (dir.path().join("e.txt"), dir.path().join("g.graphml"));
    let j = run_json(&[
        "network",
        z.to_str().unwrap(),
        "--json",
        "--edges",
        edges.to_str().unwrap(),
        "--graphml",
        graphml.to_str().unwrap(),
    ]);
    assert_eq!(j["nodes"], 9);
    assert_eq!(j["edges"], 24);
    assert_eq!(j["kind"], "3d");
    assert_eq!(j["criterion"], "natural");
    assert!((j["density"].as_f64().unwrap() - 24.0 / 36.0).abs() < 1e-12);
    assert!((j["mean_degree"].as_f64().unwrap() - 48.0 / 9.0).abs() < 1e-12);
    assert_eq!(j["max_degree"], 8); // the centre
                                    // Census by hand: the centre sees all 8, so 16 triangles through it plus 8 among the ring
                                    // (0-1-2, 0-1-3, 0-3-6, 1-2-5, 2-5-8, 3-6-7, 5-7-8, 6-7-8); degrees 8 and eight 5s give
                                    // 108 wedges = 3*24 + 36; edges x (n - 2) = 168 = 3*24 + 2*36 + 24; C(9,3) = 84 leaves 0.
    let census = &j["triad_census"];
    assert_eq!(
        (
            &census["300"],
            &census["201"],
            &census["102"],
            &census["003"]
        ),
        (&24.into(), &36.into(), &24.into(), &0.into())
    );
    assert_eq!(j["triangles"], 24);
    // The only interior pixel, the centre, is a strict maximum.
    assert_eq!(j["extreme_number"]["maxima"], 1);
    assert_eq!(j["extreme_number"]["minima"], 0);
    assert_eq!(j["extreme_number"]["total"], 1);
    let text = std::fs::read_to_string(&edges).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 24);
    assert!(lines.contains(&"0 2") && lines.contains(&"6 8") && !lines.contains(&"0 8"));
    let g = std::fs::read_to_string(&graphml).unwrap();
    assert!(g.contains(
        r#"<node id="4"><data key="x">1</data><data key="y">1</data><data key="z">5</data></node>"#
    ));
    assert_eq!(g.matches("<edge ").count(), 24);
    // Counts only: the same edges, no adjacency kept and so no census.
    let j = run_json(&["network", z.to_str().unwrap(), "--json", "--counts-only"]);
    assert_eq!(j["edges"], 24);
    assert!(j["triad_census"].is_null());
    // Horizontal: the same 24 here (0 < min of the corners).
    let j = run_json(&["network", z.to_str().unwrap(), "--json", "--horizontal"]);
    assert_eq!(
        (j["edges"].clone(), j["criterion"].clone()),
        (24.into(), "horizontal".into())
    );
}

#[test]
fn network_matches_the_library_for_node_sets_and_kinds() {
    let dir = tempfile::tempdir().unwrap();
    let z_path = dir.path().join("z.npy");
    let (rows, cols) = (30, 41);
    // A deterministic rough field (integer grey levels).
    let values: Vec<f32> = (0..rows * cols)
        .map(|i| ((i * 7919) % 251) as f32)
        .collect();
    f32_field(&z_path, rows, cols, &values);
    let z = ndarray::Array2::from_shape_vec((rows, cols), values).unwrap();
    let t = semvis::visibility::network::Terrain::new(&z).unwrap();
    let ns = semvis::visibility::nodes::random(rows, cols, 200, 4).unwrap();
    let want = t
        .counts(&ns, semvis::visibility::Criterion::Natural)
        .unwrap();
    let j = run_json(&[
        "network",
        z_path.to_str().unwrap(),
        "--nodes",
        "random:200",
        "--seed",
        "4",
        "--json",
    ]);
    assert_eq!(j["nodes"], 200);
    assert_eq!(j["edges"], want.edges);
    assert_eq!(j["max_degree"], want.max_degree());
    // Node list from a file: ids follow its order.
    let list = dir.path().join("n.npy");
    let data: Vec<u8> = [0i64, 0, 0, 2, 29, 40]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    write_npy(&list, "<i8", &[3, 2], &data);
    let j = run_json(&[
        "network",
        z_path.to_str().unwrap(),
        "--nodes-npy",
        list.to_str().unwrap(),
        "--json",
    ]);
    let want = t
        .counts(
            &[(0, 0), (0, 2), (29, 40)],
            semvis::visibility::Criterion::Natural,
        )
        .unwrap();
    assert_eq!(
        (j["nodes"].clone(), j["edges"].clone()),
        (3.into(), want.edges.into())
    );
    // IVG_8 / IVG_4 of all pixels.
    use semvis::visibility::ivg::{image_visibility_counts, Neighbourhood};
    for (kind, nb) in [
        ("ivg8", Neighbourhood::Eight),
        ("ivg4", Neighbourhood::Four),
    ] {
        let want =
            image_visibility_counts(&z, nb, semvis::visibility::Criterion::Horizontal).unwrap();
        let j = run_json(&[
            "network",
            z_path.to_str().unwrap(),
            "--kind",
            kind,
            "--horizontal",
            "--json",
        ]);
        assert_eq!(j["kind"], kind);
        assert_eq!(j["nodes"], rows * cols);
        assert_eq!(j["edges"], want.edges);
    }
}

#[test]
fn vg1d_of_text_and_npy_series() {
    let dir = tempfile::tempdir().unwrap();
    let txt = dir.path().join("s.txt");
    std::fs::write(&txt, "3\n1\n2\n4\n1\n").unwrap();
    // NVG of 3 1 2 4 1: 01 02 03 12 13 23 34; HVG drops 1-3.
    let edges = dir.path().join("e.txt");
    let j = run_json(&[
        "vg1d",
        txt.to_str().unwrap(),
        "--json",
        "--edges",
        edges.to_str().unwrap(),
    ]);
    assert_eq!(j["nodes"], 5);
    assert_eq!(j["edges"], 7);
    assert!((j["density"].as_f64().unwrap() - 0.7).abs() < 1e-12);
    assert!((j["mean_degree"].as_f64().unwrap() - 2.8).abs() < 1e-12);
    assert_eq!(
        std::fs::read_to_string(&edges).unwrap(),
        "0 1\n0 2\n0 3\n1 2\n1 3\n2 3\n3 4\n"
    );
    let npy = dir.path().join("s.npy");
    let data: Vec<u8> = [3.0f64, 1.0, 2.0, 4.0, 1.0]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    write_npy(&npy, "<f8", &[5], &data);
    let j = run_json(&["vg1d", npy.to_str().unwrap(), "--horizontal", "--json"]);
    assert_eq!(j["edges"], 6);
}

#[test]
fn bad_input_gives_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let z = dir.path().join("z.npy");
    f32_field(&z, 3, 3, &[0.0; 9]);
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "network".into(),
                z.display().to_string(),
                "--nodes".into(),
                "lattice:9".into(),
            ],
            "lattice:9",
        ),
        (
            vec![
                "network".into(),
                z.display().to_string(),
                "--nodes".into(),
                "random:10".into(),
            ],
            "random:10",
        ),
        (
            vec![
                "network".into(),
                z.display().to_string(),
                "--kind".into(),
                "ivg8".into(),
                "--nodes".into(),
                "random:2".into(),
            ],
            "every pixel",
        ),
        (
            vec![
                "network".into(),
                dir.path().join("missing.npy").display().to_string(),
            ],
            "missing.npy",
        ),
        (
            vec![
                "vg1d".into(),
                dir.path().join("none.txt").display().to_string(),
            ],
            "none.txt",
        ),
    ];
    for (args, needle) in cases {
        let out = semvis().args(&args).output().unwrap();
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    let bad = dir.path().join("bad.txt");
    std::fs::write(&bad, "1\nNaN\n").unwrap();
    let out = semvis()
        .args(["vg1d", bad.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.txt"));
}
