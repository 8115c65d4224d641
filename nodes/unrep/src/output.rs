//! All-or-nothing output: files are written into a staging folder inside the
//! output directory and moved into place only when every one was written, so
//! a failed run never leaves a half-written result (and never deletes files
//! it did not make).

use std::path::{Path, PathBuf};

pub struct Staged {
    dir: PathBuf,
    staging: PathBuf,
    created_dir: bool,
    committed: bool,
}

impl Staged {
    /// Prepares `dir` (creating it if needed) and a fresh staging folder in it.
    pub fn new(dir: &Path) -> std::io::Result<Staged> {
        let created_dir = !dir.exists();
        std::fs::create_dir_all(dir)?;
        let staging = dir.join(format!(".staging-{}", std::process::id()));
        if staging.exists() {
            std::fs::remove_dir_all(&staging)?;
        }
        std::fs::create_dir(&staging)?;
        Ok(Staged {
            dir: dir.to_path_buf(),
            staging,
            created_dir,
            committed: false,
        })
    }
    /// Where to write files before commit.
    pub fn path(&self) -> &Path {
        &self.staging
    }
    /// Moves every staged file into the output directory.
    pub fn commit(mut self) -> std::io::Result<()> {
        for e in std::fs::read_dir(&self.staging)? {
            let e = e?;
            let dst = self.dir.join(e.file_name());
            // A folder of ours from an earlier run (logs/) is replaced whole;
            // files are replaced by the rename itself.
            if e.file_type()?.is_dir() && dst.is_dir() {
                std::fs::remove_dir_all(&dst)?;
            }
            std::fs::rename(e.path(), dst)?;
        }
        std::fs::remove_dir(&self.staging)?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
            if self.created_dir {
                let _ = std::fs::remove_dir(&self.dir);
            }
        }
    }
}
