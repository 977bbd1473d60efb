//! Output hygiene: results are staged in a hidden directory beside their destination and
//! moved into place only when complete, all or nothing, so a failed or interrupted command
//! leaves neither a half-written file nor a mix of old and new ones.
//!
//! - **Only motodyn's own files are replaced.** Every commit records what it wrote in
//!   `.motodyn-manifest`; `--force` may replace those, and refuses (naming it) anything else
//!   that is in the way — a user's file is never deleted.
//! - **All or nothing.** The old files are first moved aside into the staging directory, then
//!   the new ones into place; if any rename fails, everything is moved back.
//! - **One writer at a time.** `.motodyn-lock` carries an exclusive lock of the operating
//!   system (`flock`, `LockFileEx`) for as long as the command writes, with its PID in it for
//!   the message; a second command writing into the same directory is refused. A killed
//!   command's lock is released by the operating system, so its leftover file is simply locked
//!   again: no process has to judge another one's lock stale.
//! - **Interrupts clean up.** SIGINT and SIGTERM remove the staging directory and the lock
//!   (and the destination if the command created it) before the process exits; staging left
//!   by a killed process (`kill -9`, power loss) is removed by the next command.

use crate::CliError;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The record of the files the last commit wrote (relative paths, one per line).
pub const MANIFEST: &str = ".motodyn-manifest";
/// The lock of a command writing into the directory (its PID).
pub const LOCK: &str = ".motodyn-lock";
const STAGING_PREFIX: &str = ".motodyn-staging-";

/// What an interrupt must remove: (staging directory, lock file, destination if created).
type Cleanup = (PathBuf, PathBuf, Option<PathBuf>);

/// Staging areas alive in this process, for the signal handler.
static ACTIVE: Mutex<Vec<Cleanup>> = Mutex::new(Vec::new());

/// Install the SIGINT/SIGTERM handler (once, at start-up): it removes every active staging
/// directory and lock, then exits with 128 + the signal number.
pub fn install_interrupt_cleanup() {
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
            return;
        };
        std::thread::spawn(move || {
            if let Some(sig) = signals.forever().next() {
                let list = ACTIVE.lock().map(|l| l.clone()).unwrap_or_default();
                for (dir, lock, created) in list {
                    let _ = fs::remove_dir_all(&dir);
                    let _ = fs::remove_file(&lock);
                    if let Some(d) = created {
                        let _ = fs::remove_dir(&d);
                    }
                }
                eprintln!("interrupted: nothing was written");
                std::process::exit(128 + sig);
            }
        });
    }
}

/// A staging directory inside the output directory.
pub struct Staging {
    /// Final directory.
    pub dest: PathBuf,
    /// Hidden staging directory.
    pub dir: PathBuf,
    lock: PathBuf,
    /// The open lock file: the lock is held while it is open.
    _held: same_file::Handle,
    created_dest: bool,
    done: bool,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> CliError + '_ {
    move |e| CliError::Input(format!("--out {}: {e}", path.display()))
}

/// Whether a process with this PID exists.
fn alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        let Ok(p) = i32::try_from(pid) else {
            return false;
        };
        // SAFETY: kill with signal 0 only checks for the process; it sends nothing
        let r = unsafe { libc::kill(p, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// The files a previous commit recorded (relative paths).
fn read_manifest(dest: &Path) -> Vec<String> {
    fs::read_to_string(dest.join(MANIFEST))
        .map(|t| t.lines().map(str::to_string).collect())
        .unwrap_or_default()
}

/// Every file and directory under `root`, as paths relative to it (directories end in `/`).
fn tree(root: &Path, rel: &str, out: &mut Vec<String>) {
    if let Ok(rd) = fs::read_dir(root.join(rel)) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let r = if rel.is_empty() {
                name
            } else {
                format!("{rel}/{name}")
            };
            if e.path().is_dir() && !e.path().is_symlink() {
                out.push(format!("{r}/"));
                tree(root, &r, out);
            } else {
                out.push(r);
            }
        }
    }
}

impl Staging {
    /// Check `dest` (absent, or an empty directory, or anything with `force`), take its
    /// lock, clear stale staging, and create the staging directory.
    pub fn new(dest: &Path, force: bool) -> Result<Self, CliError> {
        if let Ok(meta) = fs::symlink_metadata(dest) {
            if meta.file_type().is_symlink() && !dest.exists() {
                let target = fs::read_link(dest)
                    .map(|t| t.display().to_string())
                    .unwrap_or_else(|_| "?".into());
                return Err(CliError::Input(format!(
                    "--out {}: a symbolic link to {target}, which does not exist; create the directory it points to, remove the link, or give another --out",
                    dest.display()
                )));
            }
        }
        if dest.exists() {
            if !dest.is_dir() {
                return Err(CliError::Input(format!(
                    "--out {}: exists and is not a directory",
                    dest.display()
                )));
            }
            let visible = fs::read_dir(dest).map_err(io(dest))?.flatten().any(|e| {
                let n = e.file_name().to_string_lossy().into_owned();
                !(n.starts_with(STAGING_PREFIX) || n == LOCK)
            });
            if visible && !force {
                return Err(CliError::Input(format!(
                    "--out {}: directory is not empty; pass --force to overwrite the files motodyn writes there",
                    dest.display()
                )));
            }
        }
        let created_dest = !dest.exists();
        fs::create_dir_all(dest).map_err(io(dest))?;
        let lock = dest.join(LOCK);
        let undo_dest = |e: CliError| {
            if created_dest {
                let _ = fs::remove_dir(dest);
            }
            e
        };
        let held = take_lock(dest, &lock).map_err(undo_dest)?;
        // staging of processes that are gone (killed, or this PID reused in a container)
        if let Ok(rd) = fs::read_dir(dest) {
            for e in rd.flatten() {
                let n = e.file_name().to_string_lossy().into_owned();
                if let Some(pid) = n.strip_prefix(STAGING_PREFIX) {
                    let stale = pid
                        .parse::<u32>()
                        .map_or(true, |p| p == std::process::id() || !alive(p));
                    if stale {
                        let _ = fs::remove_dir_all(e.path());
                    }
                }
            }
        }
        let dir = dest.join(format!("{STAGING_PREFIX}{}", std::process::id()));
        if let Err(e) = fs::create_dir(&dir) {
            let _ = fs::remove_file(&lock);
            return Err(undo_dest(io(dest)(e)));
        }
        if let Ok(mut l) = ACTIVE.lock() {
            l.push((
                dir.clone(),
                lock.clone(),
                created_dest.then(|| dest.to_path_buf()),
            ));
        }
        Ok(Self {
            dest: dest.to_path_buf(),
            dir,
            lock,
            _held: held,
            created_dest,
            done: false,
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

    /// Move every staged file into the destination, all or nothing, replacing only files a
    /// previous commit recorded; record the new ones; remove the staging directory.
    pub fn commit(self) -> Result<Vec<PathBuf>, CliError> {
        self.commit_with(|a, b| fs::rename(a, b))
    }

    /// [`Staging::commit`] with the rename given (tests inject failures).
    fn commit_with(
        mut self,
        rename: impl Fn(&Path, &Path) -> std::io::Result<()>,
    ) -> Result<Vec<PathBuf>, CliError> {
        let mut names: Vec<String> = fs::read_dir(&self.dir)
            .map_err(io(&self.dest))?
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        // pre-flight: everything in the way must be motodyn's own, recorded by the manifest
        let ours = read_manifest(&self.dest);
        for name in &names {
            let target = self.dest.join(name);
            if fs::symlink_metadata(&target).is_err() {
                continue;
            }
            let mut inside = Vec::new();
            let is_dir = target.is_dir() && !target.is_symlink();
            let key = if is_dir {
                tree(&self.dest, name, &mut inside);
                format!("{name}/")
            } else {
                name.clone()
            };
            let foreign = std::iter::once(key)
                .chain(inside)
                .find(|p| !ours.contains(p));
            if let Some(p) = foreign {
                let e = CliError::Input(format!(
                    "--out {}: {p} is in the way and was not written by motodyn; nothing was replaced \
                     (move it, or choose another --out)",
                    self.dest.display()
                ));
                self.clean_up();
                return Err(e);
            }
        }
        // move the old files aside, then the new ones in; undo everything on the first failure
        let aside = self.dir.join(".replaced");
        let mut moved_aside: Vec<(PathBuf, PathBuf)> = Vec::new();
        let mut placed: Vec<(PathBuf, PathBuf)> = Vec::new();
        let mut failure = None;
        for name in &names {
            let from = self.dir.join(name);
            let target = self.dest.join(name);
            if fs::symlink_metadata(&target).is_ok() {
                if let Err(e) = fs::create_dir_all(&aside) {
                    failure = Some(e);
                    break;
                }
                let old = aside.join(name);
                if let Err(e) = rename(&target, &old) {
                    failure = Some(e);
                    break;
                }
                moved_aside.push((target.clone(), old));
            }
            if let Err(e) = rename(&from, &target) {
                failure = Some(e);
                break;
            }
            placed.push((target, from));
        }
        if let Some(e) = failure {
            for (target, from) in placed.iter().rev() {
                let _ = fs::rename(target, from);
            }
            for (target, old) in moved_aside.iter().rev() {
                let _ = fs::rename(old, target);
            }
            self.clean_up();
            return Err(io(&self.dest)(e));
        }
        // record what this commit wrote, then drop the replaced files and the staging
        let mut written = Vec::new();
        for name in &names {
            let target = self.dest.join(name);
            if target.is_dir() && !target.is_symlink() {
                written.push(format!("{name}/"));
                tree(&self.dest, name, &mut written);
            } else {
                written.push(name.clone());
            }
        }
        let mut keep: Vec<String> = ours
            .into_iter()
            .filter(|p| {
                let top = p.split('/').next().unwrap_or("");
                !names.iter().any(|n| n == top) && fs::symlink_metadata(self.dest.join(p)).is_ok()
            })
            .collect();
        keep.extend(written);
        let tmp = self.dir.join(".manifest");
        let ok = fs::File::create(&tmp)
            .and_then(|mut f| f.write_all((keep.join("\n") + "\n").as_bytes()))
            .and_then(|_| fs::rename(&tmp, self.dest.join(MANIFEST)));
        let moved = names.iter().map(|n| self.dest.join(n)).collect();
        self.done = true;
        let _ = fs::remove_dir_all(&self.dir);
        let _ = fs::remove_file(&self.lock);
        self.forget();
        ok.map_err(io(&self.dest))?;
        Ok(moved)
    }

    /// Remove everything staged (and the destination if this command created it).
    pub fn abort(mut self) {
        self.clean_up();
    }

    fn clean_up(&mut self) {
        if self.done {
            return;
        }
        self.done = true;
        let _ = fs::remove_dir_all(&self.dir);
        let _ = fs::remove_file(&self.lock);
        if self.created_dest {
            let _ = fs::remove_dir(&self.dest);
        }
        self.forget();
    }

    fn forget(&self) {
        if let Ok(mut l) = ACTIVE.lock() {
            l.retain(|(d, _, _)| d != &self.dir);
        }
    }
}

impl Drop for Staging {
    /// A staging that was neither committed nor aborted (an early error return) is removed.
    fn drop(&mut self) {
        self.clean_up();
    }
}

/// Take the lock of `dest`: open (or create) the lock file and lock it exclusively, without
/// waiting; the returned handle holds the lock until it is closed (an exit or a kill closes it).
///
/// The path is removed by its holder when the command ends, while it still holds the lock; a
/// competitor may by then have opened the removed file and lock it once released, so after
/// locking the file is checked to still be the one at the path (else the open is retried).
/// Only then is the PID written into it, for the refusal message of others.
fn take_lock(dest: &Path, lock: &Path) -> Result<same_file::Handle, CliError> {
    for _ in 0..8 {
        let file = fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(lock)
            .map_err(io(dest))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                let holder = fs::read_to_string(lock)
                    .ok()
                    .and_then(|t| t.trim().parse::<u32>().ok())
                    .map_or(String::new(), |p| format!(" (PID {p})"));
                return Err(CliError::Input(format!(
                    "--out {}: another motodyn{holder} is writing into this directory; wait for it or choose another --out",
                    dest.display()
                )));
            }
            Err(fs::TryLockError::Error(e)) => {
                return Err(CliError::Input(format!(
                    "--out {}: cannot lock {}: {e}",
                    dest.display(),
                    lock.display()
                )))
            }
        }
        // the identity of the open file (device and inode on Unix, volume and file index on
        // Windows), compared with that of the file now at the path
        let held = same_file::Handle::from_file(file).map_err(io(dest))?;
        if !same_file::Handle::from_path(lock).is_ok_and(|at_path| at_path == held) {
            continue;
        }
        // written over what a killed holder left, then cut to its own length: never cut to
        // zero, because ext4 writes out a file truncated to zero when it is closed (its
        // replace-by-truncate heuristic, `auto_da_alloc`), and that close cost 0.3-0.5 ms of a
        // 7 ms `motodyn run` (docs/performance.md). Padded to one width, so a reader between
        // the write and the cut sees no digits of the old PID behind the new one.
        let pid = format!("{:<10}\n", std::process::id());
        held.as_file()
            .write_all(pid.as_bytes())
            .and_then(|_| held.as_file().set_len(pid.len() as u64))
            .map_err(io(dest))?;
        return Ok(held);
    }
    Err(CliError::Input(format!(
        "--out {}: cannot take the lock {} (it was replaced 8 times while being taken)",
        dest.display(),
        lock.display()
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mutual exclusion under contention: eight threads (each its own open file, so their
    /// locks conflict as two processes' do) take the lock over and over, starting from a
    /// killed run's leftover lock file; a holder removes the path before releasing, as a
    /// command does when it ends — the case where a competitor locks the removed file and
    /// must notice. Never two holders at once, and every thread gets it in the end.
    #[test]
    fn the_lock_has_one_holder_at_a_time() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        let root = std::env::temp_dir().join(format!("motodyn-lock-{}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        fs::create_dir_all(&root).unwrap_or_else(|_| panic!("mkdir"));
        let lock = root.join(LOCK);
        fs::write(&lock, "2147483647").unwrap_or_else(|_| panic!("stale lock"));
        let holders = AtomicUsize::new(0);
        let most = AtomicUsize::new(0);
        let taken = AtomicUsize::new(0);
        std::thread::scope(|s| {
            for _ in 0..8 {
                s.spawn(|| {
                    let mut mine = 0;
                    let start = std::time::Instant::now();
                    while mine < 25 && start.elapsed().as_secs() < 20 {
                        if let Ok(f) = take_lock(&root, &lock) {
                            let now = holders.fetch_add(1, Ordering::SeqCst) + 1;
                            most.fetch_max(now, Ordering::SeqCst);
                            std::thread::sleep(std::time::Duration::from_micros(200));
                            holders.fetch_sub(1, Ordering::SeqCst);
                            let _ = fs::remove_file(&lock);
                            drop(f);
                            mine += 1;
                            taken.fetch_add(1, Ordering::SeqCst);
                        }
                    }
                });
            }
        });
        let _ = fs::remove_dir_all(&root);
        assert_eq!(most.load(Ordering::SeqCst), 1, "two holders at once");
        assert_eq!(taken.load(Ordering::SeqCst), 8 * 25);
    }

    /// The lock file holds the holder's PID alone, whatever a killed holder left in it (a
    /// longer text, or a longer PID: the file is overwritten and cut, not emptied first).
    #[test]
    fn the_lock_file_names_its_holder_over_a_leftover() {
        let root = std::env::temp_dir().join(format!("motodyn-pid-{}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        fs::create_dir_all(&root).unwrap_or_else(|_| panic!("mkdir"));
        let lock = root.join(LOCK);
        for leftover in ["", "7", "4194304", "2147483647 and some words after it\n"] {
            fs::write(&lock, leftover).unwrap_or_else(|_| panic!("leftover"));
            let held = take_lock(&root, &lock).unwrap_or_else(|_| panic!("lock"));
            let text = fs::read_to_string(&lock).unwrap_or_else(|_| panic!("read"));
            assert_eq!(
                text.trim().parse::<u32>().ok(),
                Some(std::process::id()),
                "{text:?}"
            );
            assert_eq!(text.len(), 11, "{text:?}");
            drop(held);
        }
        let _ = fs::remove_dir_all(&root);
    }

    #[test]
    fn a_failed_rename_rolls_the_commit_back() {
        let root = std::env::temp_dir().join(format!("motodyn-commit-{}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        // a first commit: a.txt and b.txt, recorded in the manifest
        let s = Staging::new(&root, false).unwrap_or_else(|_| panic!("staging"));
        s.write("a.txt", b"old a")
            .unwrap_or_else(|_| panic!("write"));
        s.write("b.txt", b"old b")
            .unwrap_or_else(|_| panic!("write"));
        assert!(s.commit().is_ok());
        // a second commit whose second rename into place fails
        let s = Staging::new(&root, true).unwrap_or_else(|_| panic!("staging"));
        s.write("a.txt", b"new a")
            .unwrap_or_else(|_| panic!("write"));
        s.write("b.txt", b"new b")
            .unwrap_or_else(|_| panic!("write"));
        let staging_dir = s.dir.clone();
        let r = s.commit_with(|from, to| {
            if to.ends_with("b.txt")
                && from.starts_with(&staging_dir)
                && !from.ends_with(".replaced/b.txt")
            {
                Err(std::io::Error::other("injected"))
            } else {
                fs::rename(from, to)
            }
        });
        assert!(r.is_err());
        assert_eq!(fs::read_to_string(root.join("a.txt")).unwrap(), "old a");
        assert_eq!(fs::read_to_string(root.join("b.txt")).unwrap(), "old b");
        assert!(!staging_dir.exists(), "staging removed");
        assert!(!root.join(LOCK).exists(), "lock released");
        let _ = fs::remove_dir_all(&root);
    }
}
