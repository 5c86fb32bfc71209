//! The report directory: created when missing; when it exists, the report writes only its own
//! files (the layout of `write.rs`) and leaves everything else in it untouched (it never deletes).

use std::path::Path;

use anyhow::{bail, Context, Result};

/// Makes sure `dir` is a directory the report can write into: creates it (and its parents)
/// when missing; refuses a path that exists but is not a directory.
pub fn prepare(dir: &Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        bail!("--report {}: exists and is not a directory", dir.display());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for sub in ["best", "median"] {
        let p = dir.join(sub);
        if p.exists() && !p.is_dir() {
            bail!(
                "--report {}: {} exists and is not a directory (the report writes its figures there)",
                dir.display(),
                p.display()
            );
        }
        std::fs::create_dir_all(&p).with_context(|| format!("creating {}", p.display()))?;
    }
    Ok(())
}
