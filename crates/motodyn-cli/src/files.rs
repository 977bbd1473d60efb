//! Output hygiene: results are staged in a hidden directory beside their destination and
//! moved into place only when complete, so a failed command leaves no half-written file.

use crate::CliError;
use std::fs;
use std::path::{Path, PathBuf};

/// A staging directory inside the output directory.
pub struct Staging {
    /// Final directory.
    pub dest: PathBuf,
    /// Hidden staging directory.
    pub dir: PathBuf,
    created_dest: bool,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> CliError + '_ {
    move |e| CliError::Input(format!("--out {}: {e}", path.display()))
}

impl Staging {
    /// Check `dest` (absent, or an empty directory, or anything with `force`) and create the
    /// staging directory.
    pub fn new(dest: &Path, force: bool) -> Result<Self, CliError> {
        if dest.exists() {
            if !dest.is_dir() {
                return Err(CliError::Input(format!(
                    "--out {}: exists and is not a directory",
                    dest.display()
                )));
            }
            let non_empty = fs::read_dir(dest).map_err(io(dest))?.next().is_some();
            if non_empty && !force {
                return Err(CliError::Input(format!(
                    "--out {}: directory is not empty; pass --force to overwrite the files motodyn writes there",
                    dest.display()
                )));
            }
        }
        let created_dest = !dest.exists();
        fs::create_dir_all(dest).map_err(io(dest))?;
        let dir = dest.join(format!(".motodyn-staging-{}", std::process::id()));
        if let Err(e) = fs::create_dir(&dir) {
            if created_dest {
                let _ = fs::remove_dir(dest);
            }
            return Err(io(dest)(e));
        }
        Ok(Self {
            dest: dest.to_path_buf(),
            dir,
            created_dest,
        })
    }

    /// Path of a file in the staging directory.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Write a staged file.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<(), CliError> {
        fs::write(self.path(name), bytes).map_err(io(&self.dest))
    }

    /// Move every staged file into the destination and remove the staging directory.
    pub fn commit(self) -> Result<Vec<PathBuf>, CliError> {
        let mut moved = Vec::new();
        let mut names: Vec<PathBuf> = fs::read_dir(&self.dir)
            .map_err(io(&self.dest))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        names.sort();
        for p in names {
            let target = self.dest.join(p.file_name().expect("file"));
            if target.is_dir() {
                // a directory motodyn wrote before (e.g. timeseries/ of a sweep), replaced whole
                fs::remove_dir_all(&target).map_err(io(&self.dest))?;
            }
            fs::rename(&p, &target).map_err(io(&self.dest))?;
            moved.push(target);
        }
        fs::remove_dir(&self.dir).map_err(io(&self.dest))?;
        Ok(moved)
    }

    /// Remove everything staged (and the destination if this command created it).
    pub fn abort(self) {
        let _ = fs::remove_dir_all(&self.dir);
        if self.created_dest {
            let _ = fs::remove_dir(&self.dest);
        }
    }
}
