//! Output files that never destroy data (docs/limits.md, "Input files and
//! outputs").
//!
//! - an output path that exists (a file, a directory, a symlink, even a
//!   dangling one) is refused unless the caller passes
//!   [`Overwrite::Replace`] (the tools' `--force`);
//! - an output that is one of the inputs is refused always: the same file
//!   after symlinks and hard links (same device and inode), or an existing
//!   file inside an input folder;
//! - the data goes to a temporary file in the output's folder, which
//!   [`OutputFile::commit`] renames onto the output when it is complete. An
//!   interrupted write (an error, a panic, a signal that ends the process
//!   after unwinding) leaves the old file or nothing; dropping an
//!   [`OutputFile`] without committing removes the temporary file. A symlink
//!   at the output path is replaced by the file, never written through.
//!
//! ```no_run
//! use std::io::Write;
//! use std::path::Path;
//! use terrain_eval::output_file::{OutputFile, Overwrite};
//! let input = Path::new("drive.csv");
//! let mut out = OutputFile::create(Path::new("features.csv"), Overwrite::Refuse, &[input])?;
//! writeln!(out, "a,b")?;
//! out.commit()?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fs::{self, File};
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use thiserror::Error;

/// Whether an output may replace an existing file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Overwrite {
    /// An existing output path is an error (the default).
    #[default]
    Refuse,
    /// An existing output file is replaced (`--force`); never an input.
    Replace,
}

impl Overwrite {
    /// [`Overwrite::Replace`] if `force`, else [`Overwrite::Refuse`].
    pub fn from_force(force: bool) -> Self {
        if force { Self::Replace } else { Self::Refuse }
    }
}

/// Why an output cannot be written.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum OutputError {
    /// The output path exists and replacing was not asked for.
    #[error("{}: the output exists; it is replaced only with --force", path.display())]
    Exists {
        /// The output path.
        path: PathBuf,
    },
    /// The output is one of the inputs (or a file inside an input folder).
    #[error(
        "{}: the output is the input {}; it would destroy the input",
        path.display(),
        input.display()
    )]
    IsInput {
        /// The output path.
        path: PathBuf,
        /// The input it resolves to.
        input: PathBuf,
    },
    /// The output path is a directory.
    #[error("{}: the output is a directory", path.display())]
    IsDirectory {
        /// The output path.
        path: PathBuf,
    },
    /// Creating, writing or renaming failed.
    #[error("{}: cannot {op}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done ("create", "write", "rename onto the output").
        op: &'static str,
        /// The I/O error.
        error: io::Error,
    },
}

impl From<OutputError> for io::Error {
    fn from(e: OutputError) -> Self {
        let kind = match &e {
            OutputError::Exists { .. } | OutputError::IsInput { .. } => {
                io::ErrorKind::AlreadyExists
            }
            OutputError::IsDirectory { .. } => io::ErrorKind::InvalidInput,
            OutputError::Io { error, .. } => error.kind(),
        };
        io::Error::new(kind, e)
    }
}

/// The identity of a file after symlinks: (device, inode) on Unix, the
/// canonical path elsewhere.
#[cfg(unix)]
fn identity(meta: &fs::Metadata, _path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    Some((meta.dev(), meta.ino()))
}

#[cfg(not(unix))]
fn identity(_meta: &fs::Metadata, path: &Path) -> Option<PathBuf> {
    fs::canonicalize(path).ok()
}

/// Checks that `path` may be written as an output of a command that reads
/// `inputs`, under `overwrite`; nothing is created. Tools call it before
/// their work so that a refused output costs nothing.
///
/// # Errors
///
/// [`OutputError::IsInput`] if `path` exists and is one of `inputs` (after
/// symlinks and hard links) or an existing file inside an input folder,
/// whatever `overwrite` says; [`OutputError::IsDirectory`] if it is a
/// directory; [`OutputError::Exists`] if it exists and `overwrite` is
/// [`Overwrite::Refuse`].
pub fn check_output<P: AsRef<Path>>(
    path: &Path,
    overwrite: Overwrite,
    inputs: &[P],
) -> Result<(), OutputError> {
    // `symlink_metadata` so that a dangling symlink counts as existing.
    if fs::symlink_metadata(path).is_err() {
        return Ok(());
    }
    if let Ok(meta) = fs::metadata(path) {
        let own = identity(&meta, path);
        let canonical = fs::canonicalize(path).ok();
        for input in inputs {
            let input = input.as_ref();
            let Ok(input_meta) = fs::metadata(input) else {
                continue;
            };
            let same = own.is_some() && identity(&input_meta, input) == own;
            let inside = input_meta.is_dir()
                && match (&canonical, fs::canonicalize(input)) {
                    (Some(out), Ok(dir)) => out.starts_with(dir),
                    _ => false,
                };
            if same || inside {
                return Err(OutputError::IsInput {
                    path: path.to_path_buf(),
                    input: input.to_path_buf(),
                });
            }
        }
        if meta.is_dir() {
            return Err(OutputError::IsDirectory {
                path: path.to_path_buf(),
            });
        }
    }
    match overwrite {
        Overwrite::Refuse => Err(OutputError::Exists {
            path: path.to_path_buf(),
        }),
        Overwrite::Replace => Ok(()),
    }
}

/// A temporary path next to `path`, unique within this process.
fn temp_path(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.{}.{n}.partial", std::process::id()))
}

/// Renames `temp` (a complete file) onto `path` under `overwrite`: with
/// [`Overwrite::Refuse`] the path is checked again first, in case it was
/// created meanwhile. For writers that make their own temporary file (the
/// MCAP log writer); [`OutputFile::commit`] uses it too.
///
/// # Errors
///
/// [`OutputError::Exists`] if `path` exists and `overwrite` is
/// [`Overwrite::Refuse`]; [`OutputError::Io`] if the rename fails. `temp` is
/// left in place on error.
pub fn rename_onto(temp: &Path, path: &Path, overwrite: Overwrite) -> Result<(), OutputError> {
    if overwrite == Overwrite::Refuse && fs::symlink_metadata(path).is_ok() {
        return Err(OutputError::Exists {
            path: path.to_path_buf(),
        });
    }
    fs::rename(temp, path).map_err(|error| OutputError::Io {
        path: path.to_path_buf(),
        op: "rename onto the output",
        error,
    })
}

/// A buffered output file written to a temporary file next to its path and
/// renamed onto it by [`OutputFile::commit`] (see the module docs).
#[derive(Debug)]
pub struct OutputFile {
    path: PathBuf,
    temp: PathBuf,
    overwrite: Overwrite,
    writer: Option<BufWriter<File>>,
}

impl OutputFile {
    /// Checks `path` as [`check_output`] does and creates its temporary file.
    ///
    /// # Errors
    ///
    /// Those of [`check_output`], and [`OutputError::Io`] if the temporary
    /// file cannot be created (e.g. the folder does not exist).
    pub fn create<P: AsRef<Path>>(
        path: &Path,
        overwrite: Overwrite,
        inputs: &[P],
    ) -> Result<Self, OutputError> {
        check_output(path, overwrite, inputs)?;
        let temp = temp_path(path);
        // `create_new`: never opens an existing file or follows a symlink.
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(&temp)
            .map_err(|error| OutputError::Io {
                path: temp.clone(),
                op: "create",
                error,
            })?;
        Ok(Self {
            path: path.to_path_buf(),
            temp,
            overwrite,
            writer: Some(BufWriter::with_capacity(1 << 20, file)),
        })
    }

    /// The output path (not the temporary file).
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn writer(&mut self) -> io::Result<&mut BufWriter<File>> {
        self.writer
            .as_mut()
            .ok_or_else(|| io::Error::other("output file already committed"))
    }

    /// Flushes, syncs and renames the temporary file onto the output path.
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`] if writing, syncing or renaming fails, and
    /// [`OutputError::Exists`] if the path was created meanwhile and
    /// replacing was not asked for; the temporary file is removed then.
    pub fn commit(mut self) -> Result<(), OutputError> {
        let io_err = |op, error| OutputError::Io {
            path: self.temp.clone(),
            op,
            error,
        };
        let Some(writer) = self.writer.take() else {
            return Ok(());
        };
        let file = writer
            .into_inner()
            .map_err(|e| io_err("write", e.into_error()))?;
        file.sync_all().map_err(|e| io_err("sync", e))?;
        drop(file);
        let result = rename_onto(&self.temp, &self.path, self.overwrite);
        if result.is_ok() {
            // Renamed: nothing left for `Drop` to remove.
            self.temp = PathBuf::new();
        }
        result
    }
}

impl Write for OutputFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer()?.write(buf)
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.writer()?.write_all(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.writer()?.flush()
    }
}

impl Seek for OutputFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.writer()?.seek(pos)
    }
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        if !self.temp.as_os_str().is_empty() {
            // Not committed: the output keeps its old content (or stays absent).
            drop(self.writer.take());
            let _ = fs::remove_file(&self.temp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("terrain-output-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    fn entries(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    const NO_INPUTS: [&Path; 0] = [];

    #[test]
    fn the_output_appears_only_at_commit() {
        let d = dir("commit");
        let out = d.join("out.csv");
        let mut f = OutputFile::create(&out, Overwrite::Refuse, &NO_INPUTS).unwrap();
        f.write_all(b"a,b\n").unwrap();
        f.flush().unwrap();
        assert!(!out.exists());
        assert_eq!(entries(&d).len(), 1, "only the temporary file");
        f.commit().unwrap();
        assert_eq!(fs::read(&out).unwrap(), b"a,b\n");
        assert_eq!(entries(&d), ["out.csv"]);
    }

    #[test]
    fn an_uncommitted_output_leaves_the_old_file_or_nothing() {
        let d = dir("drop");
        let out = d.join("out.csv");
        let mut f = OutputFile::create(&out, Overwrite::Refuse, &NO_INPUTS).unwrap();
        f.write_all(b"half").unwrap();
        drop(f);
        assert!(entries(&d).is_empty());

        fs::write(&out, b"old").unwrap();
        let mut f = OutputFile::create(&out, Overwrite::Replace, &NO_INPUTS).unwrap();
        f.write_all(b"new, half").unwrap();
        drop(f);
        assert_eq!(fs::read(&out).unwrap(), b"old");
        assert_eq!(entries(&d), ["out.csv"]);
    }

    #[test]
    fn an_existing_output_is_refused_unless_replace() {
        let d = dir("exists");
        let out = d.join("out.csv");
        fs::write(&out, b"old").unwrap();
        let e = OutputFile::create(&out, Overwrite::Refuse, &NO_INPUTS).unwrap_err();
        assert!(matches!(e, OutputError::Exists { .. }), "{e}");
        assert!(e.to_string().contains("--force"), "{e}");
        assert_eq!(fs::read(&out).unwrap(), b"old");
        let mut f = OutputFile::create(&out, Overwrite::Replace, &NO_INPUTS).unwrap();
        f.write_all(b"new").unwrap();
        f.commit().unwrap();
        assert_eq!(fs::read(&out).unwrap(), b"new");
        // Created meanwhile: the commit refuses and removes its temporary file.
        let late = d.join("late.csv");
        let f = OutputFile::create(&late, Overwrite::Refuse, &NO_INPUTS).unwrap();
        fs::write(&late, b"theirs").unwrap();
        assert!(matches!(f.commit(), Err(OutputError::Exists { .. })));
        assert_eq!(fs::read(&late).unwrap(), b"theirs");
        assert_eq!(entries(&d), ["late.csv", "out.csv"]);
        // A directory is never an output.
        let e = check_output(&d, Overwrite::Replace, &NO_INPUTS).unwrap_err();
        assert!(matches!(e, OutputError::IsDirectory { .. }), "{e}");
    }

    #[test]
    fn an_output_that_is_an_input_is_refused_even_with_replace() {
        let d = dir("input");
        let input = d.join("in.csv");
        fs::write(&input, b"data").unwrap();
        for overwrite in [Overwrite::Refuse, Overwrite::Replace] {
            let e = check_output(&input, overwrite, &[&input]).unwrap_err();
            assert!(matches!(e, OutputError::IsInput { .. }), "{e}");
            // Another spelling of the same path.
            let other = d.join(".").join("in.csv");
            assert!(matches!(
                check_output(&other, overwrite, &[&input]),
                Err(OutputError::IsInput { .. })
            ));
            // An existing file inside an input folder.
            assert!(matches!(
                check_output(&input, overwrite, &[&d]),
                Err(OutputError::IsInput { .. })
            ));
        }
        // A new file inside an input folder is fine.
        check_output(&d.join("new.csv"), Overwrite::Refuse, &[&d]).unwrap();
        assert_eq!(fs::read(&input).unwrap(), b"data");
    }

    #[cfg(unix)]
    #[test]
    fn symlinks_and_hard_links_to_an_input_are_refused_and_others_replaced() {
        let d = dir("links");
        let input = d.join("in.csv");
        fs::write(&input, b"data").unwrap();
        let soft = d.join("soft.csv");
        std::os::unix::fs::symlink(&input, &soft).unwrap();
        let hard = d.join("hard.csv");
        fs::hard_link(&input, &hard).unwrap();
        for link in [&soft, &hard] {
            let e = OutputFile::create(link, Overwrite::Replace, &[&input]).unwrap_err();
            assert!(matches!(e, OutputError::IsInput { .. }), "{e}");
        }
        // A symlink to a file that is no input is replaced, not written through.
        let other = d.join("other.csv");
        fs::write(&other, b"keep").unwrap();
        let link = d.join("link.csv");
        std::os::unix::fs::symlink(&other, &link).unwrap();
        assert!(matches!(
            OutputFile::create(&link, Overwrite::Refuse, &[&input]),
            Err(OutputError::Exists { .. })
        ));
        let mut f = OutputFile::create(&link, Overwrite::Replace, &[&input]).unwrap();
        f.write_all(b"new").unwrap();
        f.commit().unwrap();
        assert_eq!(fs::read(&other).unwrap(), b"keep");
        assert!(
            !fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(fs::read(&link).unwrap(), b"new");
        // A dangling symlink exists too.
        let dangling = d.join("dangling.csv");
        std::os::unix::fs::symlink(d.join("nowhere"), &dangling).unwrap();
        assert!(matches!(
            check_output(&dangling, Overwrite::Refuse, &NO_INPUTS),
            Err(OutputError::Exists { .. })
        ));
        assert_eq!(fs::read(&input).unwrap(), b"data");
    }
}
