//! End-to-end tests of `semvis network` and `semvis vg1d`.

use crate::common::{json_of, run, semvis, tempdir, write_npy_f32, write_npy_f64, write_npy_i64};

fn run_json(args: &[&str]) -> serde_json::Value {
    json_of(&run(args))
}

/// The 3x3 field 1 0 1 / 0 5 0 / 1 0 1 as `dir/z.npy`.
fn hand_worked_3x3(dir: &std::path::Path) -> std::path::PathBuf {
    write_npy_f32(dir, "z.npy", &[3, 3], &[1., 0., 1., 0., 5., 0., 1., 0., 1.])
}

#[test]
fn network_of_the_hand_worked_3x3_field() {
    let dir = tempdir();
    // 1 0 1 / 0 5 0 / 1 0 1: the 20 pairs of 8-neighbours plus the 4 corner pairs along the sides.
    let z = hand_worked_3x3(dir.path());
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
fn network_algorithms_agree_and_report_their_pairs() {
    let dir = tempdir();
    // The hand-worked 3x3 field again (24 edges of 36 pairs), with each algorithm, both outputs.
    let z = hand_worked_3x3(dir.path());
    for algorithm in ["pairwise", "sweep", "lanes", "auto"] {
        for counts_only in [false, true] {
            let mut args = vec![
                "network",
                z.to_str().unwrap(),
                "--json",
                "--algorithm",
                algorithm,
            ];
            if counts_only {
                args.push("--counts-only");
            }
            let j = run_json(&args);
            assert_eq!(j["edges"], 24, "{algorithm}");
            assert_eq!(j["pairs"], 36);
            let (certified, walked) = (
                j["pairs_certified"].as_u64().unwrap(),
                j["pairs_walked"].as_u64().unwrap(),
            );
            assert_eq!(certified + walked, 36, "{algorithm}");
            // Integer heights: auto runs the lanes, which name their vector level.
            let ran = match algorithm {
                "pairwise" | "sweep" => algorithm,
                _ => "lanes",
            };
            assert_eq!(j["algorithm"], ran);
            assert_eq!(j["simd"].is_string(), ran == "lanes", "{j}");
        }
    }
    // The text output names the split too.
    let out = run(&["network", z.to_str().unwrap(), "--algorithm", "sweep"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("pairs: 36 (sweep):"), "{text}");
    // An unknown algorithm is refused by name.
    let out = semvis()
        .args(["network", z.to_str().unwrap(), "--algorithm", "fastest"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown algorithm"));
}

#[test]
fn network_matches_the_library_for_node_sets_and_kinds() {
    let dir = tempdir();
    let (rows, cols) = (30, 41);
    // A deterministic rough field (integer grey levels).
    let values: Vec<f32> = (0..rows * cols)
        .map(|i| ((i * 7919) % 251) as f32)
        .collect();
    let z_path = write_npy_f32(dir.path(), "z.npy", &[rows, cols], &values);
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
    let list = write_npy_i64(dir.path(), "n.npy", &[3, 2], &[0, 0, 0, 2, 29, 40]);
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
    let dir = tempdir();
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
    let npy = write_npy_f64(dir.path(), "s.npy", &[5], &[3.0, 1.0, 2.0, 4.0, 1.0]);
    let j = run_json(&["vg1d", npy.to_str().unwrap(), "--horizontal", "--json"]);
    assert_eq!(j["edges"], 6);
}

#[test]
fn bad_input_gives_clear_errors() {
    let dir = tempdir();
    let z = write_npy_f32(dir.path(), "z.npy", &[3, 3], &[0.0; 9]);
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
