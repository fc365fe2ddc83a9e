//! `swarm plot` on a recording writes every figure of the paper (8–17) as PNG and SVG,
//! non-empty and of the documented size, and for a hunt of two targets draws both paths and
//! labels both captures with their iterations; `swarm plot --eval` draws the histograms of a
//! `swarm eval --compare --json` file.

mod common;

use common::run;
use hfc_plot::{self as plot, CHART_SIZE, MAP_SIZE};
use std::time::Duration;

const T: Duration = Duration::from_secs(120);

fn check(path: &std::path::Path, size: (u32, u32)) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(bytes.len() > 1000, "{} is nearly empty", path.display());
    match path.extension().and_then(|e| e.to_str()) {
        Some("png") => assert_eq!(plot::png_size(&bytes), Some(size), "{}", path.display()),
        Some("svg") => {
            let text = String::from_utf8(bytes).expect("svg is text");
            assert_eq!(plot::svg_size(&text), Some(size), "{}", path.display());
            assert!(text.contains("<text"), "{} has no text", path.display());
        }
        _ => panic!("unexpected file {}", path.display()),
    }
}

#[test]
fn every_figure_of_a_recording_is_written_with_its_size() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("paper.mcap");
    let out = dir.path().join("figs");
    let f = file.to_str().unwrap();
    let sim = run("swarm", &["sim", "--scenario", "paper", "--record", f], T);
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let res = run("swarm", &["plot", f, "--out", out.to_str().unwrap()], T);
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    let listed: Vec<String> = String::from_utf8_lossy(&res.stdout)
        .lines()
        .map(String::from)
        .collect();
    let names = plot::figures::figure_names(4);
    assert_eq!(names.len(), 10, "Figs. 8–12, 13–16 and 17");
    assert_eq!(listed.len(), 2 * names.len());
    for name in &names {
        let size = if name.contains("cost") {
            CHART_SIZE
        } else {
            MAP_SIZE
        };
        for ext in ["png", "svg"] {
            let path = out.join(format!("{name}.{ext}"));
            assert!(
                listed.contains(&path.display().to_string()),
                "{}",
                path.display()
            );
            check(&path, size);
        }
    }
    // The figures differ from each other (each draws something of its own).
    let a = std::fs::read(out.join("fig13_hunter1_path.png")).unwrap();
    let b = std::fs::read(out.join("fig14_hunter2_path.png")).unwrap();
    assert_ne!(a, b);
}

#[test]
fn a_two_target_hunt_is_plotted_with_both_captures() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("two.mcap");
    let out = dir.path().join("figs");
    let f = file.to_str().unwrap();
    let sim = run(
        "swarm",
        &[
            "sim",
            "--seed",
            "3",
            "--hunters",
            "8",
            "--targets",
            "2",
            "--json",
            "--record",
            f,
        ],
        T,
    );
    let summary = common::json_of(&sim);
    let captures: Vec<u64> = summary["captures"]
        .as_array()
        .expect("captures")
        .iter()
        .map(|c| c.as_u64().expect("both caught"))
        .collect();
    let res = run("swarm", &["plot", f, "--out", out.to_str().unwrap()], T);
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    for name in ["fig09_target_path", "fig10_paths", "fig11_capture"] {
        check(&out.join(format!("{name}.png")), MAP_SIZE);
        let svg = std::fs::read_to_string(out.join(format!("{name}.svg"))).unwrap();
        assert!(
            svg.contains("target T1") || name == "fig11_capture",
            "{name}"
        );
        assert!(
            svg.contains("target T2") || name == "fig11_capture",
            "{name}"
        );
        for (k, i) in captures.iter().enumerate() {
            let label = format!("T{} caught, iteration {i}", k + 1);
            assert!(svg.contains(&label), "{name} lacks {label:?}");
        }
    }
    assert!(out.join("fig20_hunter8_path.png").exists());
}

#[test]
fn the_eval_histograms_are_drawn_from_a_comparison() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("figs");
    let res = run(
        "swarm",
        &[
            "eval",
            "--compare",
            "--episodes",
            "4",
            "--seed",
            "3",
            "--json",
        ],
        T,
    );
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    let json = dir.path().join("compare.json");
    std::fs::write(&json, &res.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_slice(&res.stdout).expect("one JSON object");
    let rows = v["rows"].as_array().expect("rows");
    assert!(rows.len() >= 10, "every strategy with straight and apf");
    for r in rows {
        assert_eq!(r["capture_iterations"].as_array().map(|a| a.len()), Some(4));
        assert!(r["capture_rate_ci95"].is_array());
    }
    let plot_res = run(
        "swarm",
        &[
            "plot",
            "--eval",
            json.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        T,
    );
    assert!(
        plot_res.status.success(),
        "{}",
        String::from_utf8_lossy(&plot_res.stderr)
    );
    let lines = rows.len().div_ceil(5) as u32;
    for ext in ["png", "svg"] {
        check(
            &out.join(format!("{}.{ext}", plot::histogram::HISTOGRAM_NAME)),
            (1400, 120 + 260 * lines),
        );
    }
}
