//! `swarm config`: print the full default configuration (`--print-default`, one comment per
//! key) or check a config file (`--check FILE`) and report its first problem.
//!
//! Exit codes: 0 for a valid file or the printed default; 2 for an unreadable or invalid file,
//! or when neither flag is given.

use crate::failure::CliError;
use hfc_core::config::{Config, ConfigError, DEFAULT_CONFIG_TOML};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Print the full default configuration, one comment per key.
    #[arg(long)]
    print_default: bool,
    /// Check a config file and report the first problem.
    #[arg(long, value_name = "FILE")]
    check: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<(), CliError> {
    if let Some(path) = args.check {
        let cfg = Config::from_file(&path)?;
        cfg.validate()?;
        println!("{}: ok", path.display());
    } else if args.print_default {
        print!("{DEFAULT_CONFIG_TOML}");
    } else {
        return Err(ConfigError::Parse {
            origin: None,
            message: "`swarm config` needs --print-default or --check FILE".into(),
        }
        .into());
    }
    Ok(())
}
