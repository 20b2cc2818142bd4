//! Safe output files: checked before anything is written, written to a unique temporary
//! file in the target's folder, renamed over the target only when complete.
//!
//! The rules (docs/guide/errors-and-ranges.md, "Output files"):
//!
//! * only regular files are replaced: a device, FIFO or socket at the path is refused, and
//!   so is a symbolic link (geso does not write through links at a file path; a folder
//!   given to `--out` may be reached through links);
//! * a path that ends in `/` or names an existing folder is a folder: an error where a file
//!   is meant;
//! * the temporary file is `.NAME.geso-PID-K.EXT` beside the target, created exclusively
//!   (an existing file of that name is never touched) and removed when the command fails;
//! * every problem with an output path is bad input (exit 2) and is found before any file
//!   is written;
//! * the files of one command are renamed together at its end ([`Batch`]), so that a
//!   command that fails or is interrupted leaves the earlier results as they were;
//! * Ctrl-C, SIGTERM or SIGHUP removes every temporary file not yet renamed and exits with
//!   130 ([`remove_unfinished_on_signal`]).

use crate::Failure;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// The temporary files of this process that are neither renamed nor removed yet.
static UNFINISHED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn unfinished() -> MutexGuard<'static, Vec<PathBuf>> {
    UNFINISHED.lock().unwrap_or_else(|p| p.into_inner())
}

fn forget(tmp: &Path) {
    unfinished().retain(|p| p != tmp);
}

/// Installs the handler of Ctrl-C, SIGTERM and SIGHUP: it removes every temporary file not
/// yet renamed over its target, says so on stderr, and exits with 130. The lock it takes is
/// kept until the exit, so no file can be reserved after the removal.
pub fn remove_unfinished_on_signal() {
    // a second installation (there is none) would fail; the first one stays
    let _ = ctrlc::set_handler(|| {
        let files = unfinished();
        for f in files.iter() {
            let _ = std::fs::remove_file(f);
        }
        eprintln!(
            "error: interrupted; {} unfinished file{} removed, earlier results left as they were",
            files.len(),
            if files.len() == 1 { "" } else { "s" }
        );
        std::process::exit(130);
    });
}

/// Output files filled one after another and renamed over their targets together, at the
/// end of a command: dropped before [`Batch::commit`] (a failure, an error on the way), it
/// removes them all and the targets stay as they were.
#[derive(Default)]
pub struct Batch {
    filled: Vec<Output>,
}

impl Batch {
    /// An empty batch.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a file whose temporary file is filled.
    pub fn add(&mut self, filled: Output) {
        self.filled.push(filled);
    }

    /// Writes `bytes` into the temporary file of `out` and adds it.
    pub fn fill(&mut self, out: Output, bytes: &[u8]) -> Result<(), Failure> {
        std::fs::write(&out.tmp, bytes).map_err(|e| out.io(e))?;
        self.add(out);
        Ok(())
    }

    /// Renames every file over its target, in the order they were added.
    pub fn commit(self) -> Result<(), Failure> {
        for o in self.filled {
            o.commit()?;
        }
        Ok(())
    }
}

/// A reserved output file: the temporary file exists; [`Output::write`] fills it and renames
/// it over the target. Dropped without writing, it removes the temporary file.
pub struct Output {
    target: PathBuf,
    tmp: PathBuf,
    done: bool,
}

fn bad(flag: &str, path: &Path, rule: &str) -> Failure {
    Failure::usage(format!("{flag} {}: {rule}", path.display()))
}

fn ends_with_separator(path: &Path) -> bool {
    let s = path.as_os_str().to_string_lossy();
    s.ends_with('/') || s.ends_with(std::path::MAIN_SEPARATOR)
}

/// Checks that `path` does not name a folder: it neither ends in `/` nor is one.
pub fn check_not_folder(path: &Path, flag: &str) -> Result<(), Failure> {
    if path.as_os_str().is_empty() {
        return Err(Failure::usage(format!("{flag}: the path is empty")));
    }
    if ends_with_separator(path) {
        return Err(bad(
            flag,
            path,
            "names a folder (it ends in '/'); give a file path",
        ));
    }
    if path.is_dir() {
        return Err(bad(flag, path, "is a folder; give a file path"));
    }
    Ok(())
}

/// Checks that `path` may be written as a file (see module docs); `flag` names the option.
pub fn check_file(path: &Path, flag: &str) -> Result<(), Failure> {
    check_not_folder(path, flag)?;
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => {
            return Err(bad(
                flag,
                path,
                "is a symbolic link; geso does not write through links (give the link's target)",
            ))
        }
        Ok(m) if m.is_dir() => return Err(bad(flag, path, "is a folder; give a file path")),
        Ok(m) if !m.is_file() => return Err(bad(
            flag,
            path,
            "is not a regular file (a device, FIFO or socket); geso only replaces regular files",
        )),
        _ => {}
    }
    let parent = folder_of(path);
    match std::fs::metadata(&parent) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(bad(flag, path, "its folder is not a folder")),
        Err(_) => Err(bad(
            flag,
            path,
            &format!("its folder {} does not exist", parent.display()),
        )),
    }
}

fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Checks that `dir` is a folder or can be made one: if it exists it must be a folder
/// (links followed); otherwise its nearest existing ancestor must be a folder.
pub fn check_folder(dir: &Path, flag: &str) -> Result<(), Failure> {
    if dir.as_os_str().is_empty() {
        return Err(Failure::usage(format!("{flag}: the path is empty")));
    }
    let mut p = dir.to_path_buf();
    loop {
        match std::fs::metadata(&p) {
            Ok(m) if m.is_dir() => return Ok(()),
            Ok(_) if p == dir => {
                return Err(bad(
                    flag,
                    dir,
                    "exists and is not a folder; give a folder for the output files",
                ))
            }
            Ok(_) => return Err(bad(flag, dir, &format!("{} is not a folder", p.display()))),
            Err(_) => match p.parent() {
                Some(q) if !q.as_os_str().is_empty() => p = q.to_path_buf(),
                _ => return Ok(()),
            },
        }
    }
}

impl Output {
    /// Checks `target` ([`check_file`]) and creates its temporary file.
    pub fn reserve(target: &Path, flag: &str) -> Result<Self, Failure> {
        check_file(target, flag)?;
        let name = target
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let ext = target
            .extension()
            .map(|e| format!(".{}", e.to_string_lossy()))
            .unwrap_or_default();
        let folder = folder_of(target);
        let pid = std::process::id();
        for k in 0..1000 {
            let tmp = folder.join(format!(".{name}.geso-{pid}-{k}{ext}"));
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&tmp)
            {
                Ok(_) => {
                    unfinished().push(tmp.clone());
                    return Ok(Self {
                        target: target.to_path_buf(),
                        tmp,
                        done: false,
                    });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => {
                    return Err(bad(
                        flag,
                        target,
                        &format!("cannot write in {}: {e}", folder.display()),
                    ))
                }
            }
        }
        Err(bad(flag, target, "no free temporary name beside it"))
    }

    /// The temporary file, for writers that take a path (the PNG encoder).
    pub fn tmp_path(&self) -> &Path {
        &self.tmp
    }

    /// The final path.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Writes `bytes` to the temporary file and renames it over the target.
    pub fn write(self, bytes: &[u8]) -> Result<(), Failure> {
        std::fs::write(&self.tmp, bytes).map_err(|e| self.io(e))?;
        self.commit()
    }

    /// Renames the (filled) temporary file over the target. The target is checked once
    /// more: something other than a regular file that appeared meanwhile is not replaced.
    pub fn commit(mut self) -> Result<(), Failure> {
        if let Ok(m) = std::fs::symlink_metadata(&self.target) {
            if !m.is_file() {
                return Err(Failure {
                    code: 1,
                    message: format!(
                        "{}: is no longer a regular file; left untouched",
                        self.target.display()
                    ),
                });
            }
        }
        std::fs::rename(&self.tmp, &self.target).map_err(|e| self.io(e))?;
        self.done = true;
        forget(&self.tmp);
        Ok(())
    }

    fn io(&self, e: std::io::Error) -> Failure {
        Failure {
            code: 1,
            message: format!("{}: {e}", self.target.display()),
        }
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.tmp);
            forget(&self.tmp);
        }
    }
}

/// Checks the folder `dir` and the files `names` in it, creates the folder and reserves
/// every file, in that order, so that a bad `--out` is found before anything is written.
pub fn reserve_in(dir: &Path, names: &[String], flag: &str) -> Result<Vec<Output>, Failure> {
    check_folder(dir, flag)?;
    if dir.is_dir() {
        for n in names {
            check_file(&dir.join(n), flag)?;
        }
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| bad(flag, dir, &format!("cannot create the folder: {e}")))?;
    names
        .iter()
        .map(|n| Output::reserve(&dir.join(n), flag))
        .collect()
}

/// The largest input file geso reads (a stage file is about 3 kB).
pub const MAX_INPUT_BYTES: u64 = 1 << 20;

/// Checks that `path` can be read as an input file: a regular file (links followed) of at
/// most [`MAX_INPUT_BYTES`]; a FIFO or device would block or never end.
pub fn check_input(path: &Path, flag: &str) -> Result<(), Failure> {
    check_input_sized(path, flag, MAX_INPUT_BYTES)
}

/// [`check_input`] with another size limit (a trajectory file may be larger).
pub fn check_input_sized(path: &Path, flag: &str, max_bytes: u64) -> Result<(), Failure> {
    match std::fs::metadata(path) {
        Ok(m) if !m.is_file() => Err(bad(
            flag,
            path,
            "is not a regular file (a folder, device, FIFO or socket)",
        )),
        Ok(m) if m.len() > max_bytes => Err(bad(
            flag,
            path,
            &format!("is {} bytes; the limit is {max_bytes}", m.len()),
        )),
        Ok(_) => Ok(()),
        Err(e) => Err(bad(flag, path, &format!("cannot be read: {e}"))),
    }
}
