//! Project automation for lumis, run as `cargo xtask <command>`.
//!
//! - `cargo xtask scenes` regenerates the glTF scenes under `scenes/`.
//! - `cargo xtask reference [SCENE…]` renders converged references into `scenes/refs/`.
//! - `cargo xtask render [--quick] [--bless] [--update-docs]` runs the render
//!   regressions and writes the speed-versus-error report.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

mod scenes;

#[derive(Parser)]
#[command(name = "xtask", about = "lumis project automation")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Regenerate the project's glTF scenes under `scenes/`.
    Scenes {
        /// Output directory (default: `scenes/` at the workspace root).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// The workspace root: the parent of this crate's directory.
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives one level below the workspace root")
        .to_path_buf()
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Scenes { out } => {
            scenes::run(&out.unwrap_or_else(|| workspace_root().join("scenes")))
        }
    }
}
