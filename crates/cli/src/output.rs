//! How results reach stdout: one JSON object on one line (`--json`, for scripts), or text for
//! people. The hunt summary's text is shared by `swarm sim` and `swarm replay`.

use crate::failure::{CliError, ToolError};
use hfc_core::world::HuntSummary;

/// Prints `report` as one JSON object on one line.
pub fn print_json<T: serde::Serialize>(report: &T) -> Result<(), CliError> {
    println!("{}", to_json(report)?);
    Ok(())
}

/// `report` as one line of JSON.
pub fn to_json<T: serde::Serialize>(report: &T) -> Result<String, CliError> {
    Ok(serde_json::to_string(report).map_err(ToolError::Json)?)
}

/// Prints `report` as one JSON object, or `table` for people.
pub fn json_or_table<T: serde::Serialize>(
    json: bool,
    report: &T,
    table: impl FnOnce() -> String,
) -> Result<(), CliError> {
    if json {
        print_json(report)
    } else {
        print!("{}", table());
        Ok(())
    }
}

/// The readable summary of one hunt.
pub fn print_summary(s: &HuntSummary) {
    println!(
        "hunt seed {} · {} hunters · scenario {} · strategy {} · planner {}",
        s.seed, s.hunters, s.scenario, s.strategy, s.planner
    );
    match (s.capture_iteration, s.capture_position) {
        (Some(i), Some(p)) => println!("captured at iteration {i} at ({:.4}, {:.4})", p[0], p[1]),
        _ => println!("not captured within {} iterations", s.iterations),
    }
    println!(
        "collisions: {} obstacle, {} robot · ticks {}",
        s.collisions.obstacle, s.collisions.robot, s.ticks
    );
    let paths: Vec<String> = s.path_length.iter().map(|l| format!("{l:.2}")).collect();
    println!("path length per robot: [{}] m", paths.join(", "));
    println!("trajectory hash: {}", s.trajectory_hash);
}
