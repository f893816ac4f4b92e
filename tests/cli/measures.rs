//! End-to-end tests of the measures and statistics commands: triads, stats (with its errors for
//! bad columns), correlate, precision, reproduce.

use crate::common::{json_of, root, run, run_in_root, s, stderr, tempdir, write_file};

#[test]
fn triads_of_a_hand_worked_undirected_graph() {
    let dir = tempdir();
    // Triangle 0-1-2, edge 2-3, node 4 isolated (declared with --nodes 5).
    let f = write_file(
        dir.path(),
        "g.txt",
        "# test graph\n0 1\n1 2\n2 0\n2 3 # pendant\n",
    );
    let out = run_in_root(&["triads", "--edges", s(&f), "--nodes", "5", "--json"]);
    let j = json_of(&out);
    assert_eq!(j["nodes"], 5);
    assert_eq!(j["edges"], 4);
    assert_eq!(j["triangles"], 1);
    assert!((j["density"].as_f64().unwrap() - 0.4).abs() < 1e-15);
    let c = j["triad_census"].as_object().unwrap();
    assert_eq!(c.len(), 16);
    // The printed keys come in the standard MAN order.
    let text = String::from_utf8_lossy(&out.stdout);
    let order = [
        "003", "012", "102", "021D", "021U", "021C", "111D", "111U", "030T", "030C", "201", "120D",
        "120U", "120C", "210", "300",
    ];
    let pos: Vec<usize> = order
        .iter()
        .map(|n| text.find(&format!("\"{n}\"")).unwrap())
        .collect();
    assert!(pos.windows(2).all(|w| w[0] < w[1]), "{text}");
    // Hand count: 003 = 2, 102 = 5, 201 = 2, 300 = 1 (see the library's test for the triples).
    for (name, count) in [("003", 2), ("102", 5), ("201", 2), ("300", 1), ("012", 0)] {
        assert_eq!(c[name], count, "{name}");
    }
    assert_eq!(c.values().map(|v| v.as_u64().unwrap()).sum::<u64>(), 10);
}

#[test]
fn triads_directed_cycle_and_bad_input() {
    let dir = tempdir();
    let f = write_file(dir.path(), "c.txt", "0 1\n1 2\n2 0\n");
    let j = json_of(&run_in_root(&[
        "triads",
        "--edges",
        s(&f),
        "--directed",
        "--json",
    ]));
    assert_eq!(j["edges"], 3);
    assert_eq!(j["triad_census"]["030C"], 1);
    assert_eq!(j["triad_census"]["300"], 0);
    let bad = write_file(dir.path(), "bad.txt", "0 1\n1 two\n");
    let out = run_in_root(&["triads", "--edges", s(&bad)]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.txt") && err.contains("line 2"), "{err}");
}

#[test]
fn stats_of_table5_gives_the_ten_statistics() {
    let out = run_in_root(&["stats", "--csv", "data/table5.csv", "--json"]);
    // The specimen column is text: skipped with a note.
    assert!(String::from_utf8_lossy(&out.stderr).contains("\"specimen\""));
    let j = json_of(&out);
    let edges = j["number_of_edges"].as_object().unwrap();
    assert_eq!(edges.len(), 10);
    // Table 6 prints 7.454659 and 0.1024648 for these.
    assert!((edges["kurtosis"].as_f64().unwrap() - 7.454659).abs() < 1e-6);
    assert!((edges["coefficient_of_dispersion"].as_f64().unwrap() - 0.1024648).abs() < 1e-7);
    assert!(j.get("specimen").is_none());
    let one = json_of(&run_in_root(&[
        "stats",
        "--csv",
        "data/table5.csv",
        "--columns",
        "extreme_number",
        "--json",
    ]));
    assert_eq!(one.as_object().unwrap().len(), 1);
    assert_eq!(one["extreme_number"]["mean"], 121792.0);
    let out = run_in_root(&["stats", "--csv", "data/table5.csv", "--columns", "nope"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no column named \"nope\""));
}

#[test]
fn correlate_and_precision_on_the_article_tables() {
    let j = json_of(&run_in_root(&[
        "correlate",
        "--csv",
        "data/table3.csv",
        "--x",
        "x5_density_3d_vn",
        "--y",
        "y_carbide_content",
        "--json",
    ]));
    // The article's 0.131.
    assert!((j["kendall_tau"].as_f64().unwrap() - 0.131).abs() < 1e-3);
    for key in ["kendall_p", "pearson_r", "spearman_rho"] {
        let v = j[key].as_f64().unwrap();
        assert!((-1.0..=1.0).contains(&v), "{key} {v}");
    }
    let j = json_of(&run_in_root(&[
        "precision",
        "--csv",
        "data/table4.csv",
        "--measured",
        "measured",
        "--predicted",
        "mr,gp",
        "--json",
    ]));
    assert_eq!(j.as_object().unwrap().len(), 2);
    assert!((j["mr"].as_f64().unwrap() - 80.87).abs() < 0.01);
    assert!((j["gp"].as_f64().unwrap() - 85.57).abs() < 0.01);
}

#[test]
fn reproduce_matches_the_article_and_fails_on_a_changed_table() {
    let out = run_in_root(&["reproduce"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("36 of 36 values match"), "{text}");
    // The models section: one row per model, the article's precision beside ours.
    let models = text
        .split("Our models on Table 3")
        .nth(1)
        .unwrap_or_else(|| panic!("no models section: {text}"));
    for (model, article) in [
        ("mr", "80.87"),
        ("nn", "90.57"),
        ("gp", "85.57"),
        ("hybrid", "62.98"),
    ] {
        let row = models
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("{model} ")))
            .unwrap_or_else(|| panic!("no row for {model}: {text}"));
        assert!(row.trim_end().ends_with(article), "{row}");
    }
    let dir = tempdir();
    for f in ["table3.csv", "table4.csv", "table5.csv", "table6.csv"] {
        std::fs::copy(root().join("data").join(f), dir.path().join(f)).unwrap();
    }
    // Change one measured carbide content: the precisions no longer match.
    let t4 = std::fs::read_to_string(dir.path().join("table4.csv")).unwrap();
    std::fs::write(
        dir.path().join("table4.csv"),
        t4.replace("S14,19,", "S14,29,"),
    )
    .unwrap();
    let out = run_in_root(&[
        "reproduce",
        "--no-models",
        "--data",
        dir.path().to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("NO"));
}

const TABLE: &str = "specimen,a,b\nS1,1,2\nS2,NaN,3\nS3,3,4\n";

#[test]
fn stats_named_column_with_nan_is_an_error_naming_row() {
    let dir = tempdir();
    let p = write_file(dir.path(), "nan.csv", TABLE);
    let o = run(&["stats", "--csv", s(&p), "--columns", "a", "--json"]);
    assert!(
        !o.status.success(),
        "stdout {}",
        String::from_utf8_lossy(&o.stdout)
    );
    let e = stderr(&o);
    assert!(
        e.contains("nan.csv") && e.contains("\"a\"") || e.contains("nan.csv") && e.contains(" a"),
        "{e}"
    );
    assert!(e.contains('2'), "row 2 named: {e}");
}

#[test]
fn stats_blank_cell_in_mostly_numeric_column_is_an_error_without_columns() {
    let dir = tempdir();
    let p = write_file(
        dir.path(),
        "blank.csv",
        "specimen,a,b\nS1,1,2\nS2,,3\nS3,3,4\n",
    );
    let o = run(&["stats", "--csv", s(&p), "--json"]);
    assert!(
        !o.status.success(),
        "stdout {}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(stderr(&o).contains("blank.csv"), "{}", stderr(&o));
}

#[test]
fn stats_skips_a_text_column_and_describes_the_numeric_ones() {
    let dir = tempdir();
    let p = write_file(dir.path(), "ok.csv", "specimen,a\nS1,1\nS2,2\nS3,3\n");
    let o = run(&["stats", "--csv", s(&p), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("\"specimen\" is not numeric"));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let m = v.as_object().unwrap();
    assert_eq!(m.keys().collect::<Vec<_>>(), vec!["a"]);
}

#[test]
fn stats_file_without_numeric_column_is_an_error() {
    let dir = tempdir();
    let p = write_file(dir.path(), "text.csv", "name,colour\nx,red\ny,blue\n");
    let o = run(&["stats", "--csv", s(&p), "--json"]);
    assert!(
        !o.status.success(),
        "stdout {}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(stderr(&o).contains("no numeric column"), "{}", stderr(&o));
}
