//! The program as a whole: a first command on a shipped table, and the error for a
//! missing input.

use crate::common::{data, run, s, semvis, stderr, tempdir};

#[test]
fn summary_of_table3_gives_the_hand_computed_means() {
    let out = semvis()
        .args(["summary", "--json"])
        .arg(data("table3.csv"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // x1: 4 x 1000 + 4 x 1400, twice, then 800, 1400, 2000, 950, 850, 0 -> 25200 / 22.
    let x1 = &json["x1_temperature_c"];
    assert!((x1["mean"].as_f64().unwrap() - 25200.0 / 22.0).abs() < 1e-9);
    assert_eq!(x1["count"], 22);
    assert_eq!(x1["min"], 0.0);
    assert_eq!(x1["max"], 2000.0);
    // The specimen names are text: skipped with a note, not an error.
    assert!(json.get("specimen").is_none());
    assert!(String::from_utf8_lossy(&out.stderr).contains("\"specimen\" is not numeric"));
}

#[test]
fn missing_file_is_a_clear_error() {
    let out = semvis()
        .args(["summary", "no-such-table.csv"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no-such-table.csv") && err.contains("cannot read"),
        "{err}"
    );
}

#[test]
fn completions_and_manual_pages_describe_every_command() {
    // The subcommands clap knows, from the help text.
    let help = String::from_utf8(run(&["--help"]).stdout).unwrap();
    let commands: Vec<&str> = help
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .collect();
    assert!(
        commands.contains(&"analyze") && commands.contains(&"man"),
        "{commands:?}"
    );
    let bash = run(&["completions", "bash"]);
    assert!(bash.status.success());
    let bash = String::from_utf8(bash.stdout).unwrap();
    assert!(
        bash.contains("complete -F _semvis"),
        "bash completion registers itself"
    );
    for c in &commands {
        assert!(bash.contains(&format!("semvis,{c})")), "{c} in bash");
    }
    // The flags of a command are completed (analyze --preset, phase --split).
    assert!(bash.contains("--preset") && bash.contains("--split"));
    let zsh = String::from_utf8(run(&["completions", "zsh"]).stdout).unwrap();
    assert!(
        zsh.starts_with("#compdef semvis"),
        "{}",
        &zsh[..40.min(zsh.len())]
    );
    let fish = String::from_utf8(run(&["completions", "fish"]).stdout).unwrap();
    assert!(fish.contains("complete -c semvis"));
    assert!(!run(&["completions", "tcsh"]).status.success());
    // Manual pages: one per command plus semvis.1, roff with the command's name and flags.
    let dir = tempdir();
    let out = run(&["man", "--out", s(dir.path())]);
    assert!(out.status.success(), "{}", stderr(&out));
    let top = std::fs::read_to_string(dir.path().join("semvis.1")).unwrap();
    assert!(
        top.starts_with(".ie") || top.contains(".TH semvis"),
        "{}",
        &top[..80]
    );
    for c in &commands {
        let page = std::fs::read_to_string(dir.path().join(format!("semvis-{c}.1")))
            .unwrap_or_else(|e| panic!("semvis-{c}.1: {e}"));
        assert!(page.contains(&format!(".TH semvis-{c}")), "{c}");
    }
    let analyze = std::fs::read_to_string(dir.path().join("semvis-analyze.1")).unwrap();
    assert!(analyze.contains("preset"), "the flags are in the page");
    // Without --out: semvis.1 on stdout.
    let stdout = run(&["man"]).stdout;
    assert_eq!(String::from_utf8(stdout).unwrap(), top);
}

#[test]
fn a_european_spreadsheet_export_is_read_and_the_reading_said() {
    let dir = tempdir();
    let eu = crate::common::write_file(
        dir.path(),
        "eu.csv",
        "specimen;x1;y\nS1;1,5;10,25\nS2;2,5;20,75\n",
    );
    let out = run(&["summary", s(&eu), "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("read as ';'-separated, decimal commas"),
        "{}",
        stderr(&out)
    );
    let j = crate::common::json_of(&out);
    assert_eq!(
        (j["x1"]["mean"].as_f64(), j["y"]["mean"].as_f64()),
        (Some(2.0), Some(15.5))
    );
    // A file mixing decimal points into a decimal-comma table is refused naming the cell.
    let mixed = crate::common::write_file(dir.path(), "m.csv", "a;b\n1,5;2\n2.5;3\n");
    let out = run(&["summary", s(&mixed)]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("row 2, column \"a\""),
        "{}",
        stderr(&out)
    );
    // Told explicitly: a ';' file read with --delimiter ';' and decimal points.
    let p = crate::common::write_file(dir.path(), "p.csv", "a;b\n1.5;2\n2.5;4\n");
    let out = run(&["summary", s(&p), "--delimiter", ";", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let j = crate::common::json_of(&out);
    assert_eq!(
        (j["a"]["mean"].as_f64(), j["b"]["mean"].as_f64()),
        (Some(2.0), Some(3.0))
    );
}
