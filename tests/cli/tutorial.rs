//! docs/tutorial.md runs as written: every command of its `sh` blocks, in order, in a fresh
//! folder holding the files it names from `data/`.

use crate::common::{root, semvis, stderr, tempdir};

/// The commands of the `sh` blocks of a Markdown text, one per non-empty line, in order.
fn sh_commands(markdown: &str) -> Vec<String> {
    let mut commands = Vec::new();
    let mut inside = false;
    for line in markdown.lines() {
        let fence = line.trim_start();
        if fence.starts_with("```") {
            inside = !inside && fence.trim_start_matches('`').trim() == "sh";
            continue;
        }
        if inside && !line.trim().is_empty() {
            commands.push(line.trim().to_string());
        }
    }
    commands
}

#[test]
fn the_blocks_of_a_markdown_page_are_found_in_order() {
    let page =
        "a\n```sh\nsemvis x\n\nsemvis y\n```\n```text\nsemvis no\n```\n```sh\nsemvis z\n```\n";
    assert_eq!(sh_commands(page), ["semvis x", "semvis y", "semvis z"]);
}

#[test]
fn every_command_of_the_tutorial_runs() {
    let page = std::fs::read_to_string(root().join("docs/tutorial.md")).unwrap();
    let commands = sh_commands(&page);
    assert!(commands.len() >= 15, "{commands:?}");
    let dir = tempdir();
    // The shipped files the tutorial names, at the same relative paths.
    for file in [
        "data/table3.csv",
        "data/table3.csv.protocol.json",
        "data/demo/protocol.toml",
    ] {
        let to = dir.path().join(file);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(root().join(file), &to).unwrap();
    }
    // The pictures it shows exist.
    assert!(root().join("docs/report-summary.png").is_file());
    for command in &commands {
        let words: Vec<&str> = command.split_whitespace().collect();
        assert_eq!(
            words[0], "semvis",
            "a tutorial command is a semvis command: {command}"
        );
        let o = semvis()
            .current_dir(dir.path())
            .args(&words[1..])
            .output()
            .expect("run semvis");
        assert!(o.status.success(), "{command}: {}", stderr(&o));
    }
    // What the page says the commands make.
    let out = dir.path();
    for made in [
        "L01_a.phase.png",
        "L01_a.particles.csv",
        "analysis/report.html",
        "analysis/specimens.csv",
        "predictions_table3.csv",
        "joined.csv",
        "model_lab/model.json",
        "sharded/features.csv",
    ] {
        assert!(out.join(made).is_file(), "{made}");
    }
    let predictions = std::fs::read_to_string(out.join("predictions_table3.csv")).unwrap();
    let header: Vec<&str> = predictions.lines().next().unwrap().split(',').collect();
    let in_domain = header.iter().position(|h| *h == "in_domain").unwrap();
    for row in predictions.lines().skip(1) {
        assert_eq!(row.split(',').nth(in_domain), Some("false"), "{row}");
    }
    // The merged shards hold the rows of the one-run analysis.
    let rows = |p: &str| {
        std::fs::read_to_string(out.join(p))
            .unwrap()
            .lines()
            .count()
    };
    assert_eq!(rows("sharded/features.csv"), rows("analysis/features.csv"));
}
