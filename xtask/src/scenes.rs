//! Generator of the project's glTF scenes (owned by the scene work).

use std::path::Path;

pub fn run(_out: &Path) -> anyhow::Result<()> {
    anyhow::bail!("scene generation is not written yet")
}
