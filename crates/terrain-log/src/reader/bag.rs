//! rosbag2 bag folders and MCAP file detection: [`log_files`],
//! [`is_mcap_file`].

use std::fs::File;
use std::path::{Component, Path, PathBuf};

use crate::error::LogError;

/// The largest `metadata.yaml` of a bag [`log_files`] reads (rosbag2 writes
/// a few kB).
pub const MAX_BAG_METADATA_BYTES: u64 = 1 << 20;

/// The MCAP files of `path`: the file itself, or for a directory (a rosbag2
/// bag) the `relative_file_paths` of its `metadata.yaml` in order, or else
/// its `*.mcap` files sorted by name.
///
/// Every file is a regular file (checked before anything opens it, so that a
/// FIFO or a device never blocks the reader), and a bag's files are inside
/// its folder: an absolute path, a `..` component, or a symlink that
/// resolves outside the folder is [`LogError::BagFile`].
pub fn log_files(path: impl AsRef<Path>) -> Result<Vec<PathBuf>, LogError> {
    let path = path.as_ref();
    let io = |p: &Path, op, error| LogError::Io {
        path: p.to_path_buf(),
        op,
        error,
    };
    let meta = std::fs::metadata(path).map_err(|e| io(path, "stat", e))?;
    if !meta.is_dir() {
        if !meta.is_file() {
            return Err(io(
                path,
                "open",
                std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "not a regular file (a FIFO or a device is not read)",
                ),
            ));
        }
        return Ok(vec![path.to_path_buf()]);
    }
    let bag = std::fs::canonicalize(path).map_err(|e| io(path, "resolve", e))?;
    let metadata = path.join("metadata.yaml");
    match std::fs::metadata(&metadata) {
        Ok(m) => {
            bag_file(path, &bag, Path::new("metadata.yaml"))?;
            if m.len() > MAX_BAG_METADATA_BYTES {
                return Err(LogError::BagFile {
                    bag: path.to_path_buf(),
                    entry: "metadata.yaml".into(),
                    reason: "is larger than 1 MiB",
                });
            }
            let text = std::fs::read_to_string(&metadata).map_err(|e| io(&metadata, "read", e))?;
            let files = relative_file_paths(&text);
            if !files.is_empty() {
                return files
                    .iter()
                    .map(|f| bag_file(path, &bag, Path::new(f)))
                    .collect();
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(io(&metadata, "stat", e)),
    }
    let mut names: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(|e| io(path, "list directory", e))?
        .filter_map(|e| e.ok().map(|e| PathBuf::from(e.file_name())))
        .filter(|n| n.extension().is_some_and(|x| x == "mcap"))
        .collect();
    names.sort();
    names.iter().map(|n| bag_file(path, &bag, n)).collect()
}

/// `entry` of the bag folder `dir` (canonical: `bag`), if it is a regular
/// file inside the folder.
fn bag_file(dir: &Path, bag: &Path, rel: &Path) -> Result<PathBuf, LogError> {
    let refuse = |reason| LogError::BagFile {
        bag: dir.to_path_buf(),
        entry: rel.to_string_lossy().chars().take(64).collect(),
        reason,
    };
    if rel.has_root() || rel.is_absolute() {
        return Err(refuse(
            "is an absolute path; a bag's files are inside its folder",
        ));
    }
    if !rel
        .components()
        .all(|c| matches!(c, Component::Normal(_) | Component::CurDir))
    {
        return Err(refuse("leaves the bag folder (..)"));
    }
    let joined = dir.join(rel);
    // Resolving and stat'ing never open the file, so a FIFO cannot block here.
    let resolved = std::fs::canonicalize(&joined).map_err(|error| LogError::Io {
        path: joined.clone(),
        op: "resolve",
        error,
    })?;
    if !resolved.starts_with(bag) {
        return Err(refuse(
            "resolves (through a symlink) outside the bag folder",
        ));
    }
    let meta = std::fs::metadata(&resolved).map_err(|error| LogError::Io {
        path: joined.clone(),
        op: "stat",
        error,
    })?;
    if !meta.is_file() {
        return Err(refuse(
            "is not a regular file (a FIFO or a device is not read)",
        ));
    }
    Ok(joined)
}

/// Whether `path` is an MCAP file: its extension is `.mcap` (any case), or
/// it is a regular file that starts with the MCAP magic. A folder is not one
/// (a rosbag2 bag folder holds them: see [`log_files`]).
pub fn is_mcap_file(path: impl AsRef<Path>) -> bool {
    let path = path.as_ref();
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
    {
        return true;
    }
    // Only a regular file is opened: opening a FIFO blocks until a writer comes.
    if !std::fs::metadata(path).is_ok_and(|m| m.is_file()) {
        return false;
    }
    let mut magic = [0u8; 8];
    File::open(path)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut magic))
        .is_ok_and(|()| magic == MCAP_MAGIC)
}

/// The 8 bytes every MCAP file starts (and ends) with.
const MCAP_MAGIC: [u8; 8] = *b"\x89MCAP0\r\n";

/// The `relative_file_paths` list of a rosbag2 `metadata.yaml` (block style,
/// as rosbag2 and rosbags write it).
fn relative_file_paths(yaml: &str) -> Vec<String> {
    let mut lines = yaml
        .lines()
        .skip_while(|l| l.trim() != "relative_file_paths:");
    if lines.next().is_none() {
        return Vec::new();
    }
    lines
        .map(str::trim)
        .map_while(|l| l.strip_prefix("- "))
        .map(|f| f.trim().trim_matches(|c| c == '"' || c == '\'').to_string())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_relative_file_paths() {
        let yaml = "rosbag2_bagfile_information:\n  version: 9\n  relative_file_paths:\n  - bag_0.mcap\n  - 'bag_1.mcap'\n  starting_time:\n    nanoseconds_since_epoch: 1\n";
        assert_eq!(relative_file_paths(yaml), ["bag_0.mcap", "bag_1.mcap"]);
        assert!(relative_file_paths("version: 9\n").is_empty());
    }

    #[test]
    fn mcap_files_are_known_by_extension_or_magic() {
        let dir = std::env::temp_dir().join(format!("terrain-log-is-mcap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let magic = dir.join("log.bin");
        std::fs::write(&magic, [&MCAP_MAGIC[..], b"rest"].concat()).unwrap();
        let csv = dir.join("imu.csv");
        std::fs::write(&csv, "time,ax,ay,az\n").unwrap();
        assert!(is_mcap_file(&magic), "by its magic");
        assert!(is_mcap_file(dir.join("missing.MCAP")), "by its extension");
        assert!(!is_mcap_file(&csv));
        assert!(!is_mcap_file(&dir), "a folder is not a file");
        assert!(!is_mcap_file(dir.join("missing.csv")));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// `log_files` on `dir` in a thread: a regression that opens a FIFO
    /// blocks, and then this fails after 20 s instead of hanging the run.
    fn log_files_within(dir: &Path) -> Result<Vec<PathBuf>, LogError> {
        let (tx, rx) = std::sync::mpsc::channel();
        let dir = dir.to_path_buf();
        std::thread::spawn(move || tx.send(log_files(&dir)));
        rx.recv_timeout(std::time::Duration::from_secs(20))
            .expect("log_files blocked (opened a FIFO?)")
    }

    fn bag(name: &str, entries: &[&str]) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("terrain-log-bag-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut yaml =
            String::from("rosbag2_bagfile_information:\n  version: 9\n  relative_file_paths:\n");
        for e in entries {
            yaml.push_str(&format!("  - {e}\n"));
        }
        std::fs::write(dir.join("metadata.yaml"), yaml).unwrap();
        dir
    }

    fn mkfifo(path: &Path) {
        let ok = std::process::Command::new("mkfifo")
            .arg(path)
            .status()
            .unwrap();
        assert!(ok.success(), "mkfifo {}", path.display());
    }

    // Issue #15 row 7: `relative_file_paths` with an absolute path, `../` or
    // a symlink out of the folder, or naming a FIFO, hung the replay in open().
    #[cfg(unix)]
    #[test]
    fn bag_files_are_confined_to_the_folder_and_regular() {
        let dir = bag("ok", &["bag_0.mcap", "./sub/bag_1.mcap"]);
        std::fs::write(dir.join("bag_0.mcap"), b"x").unwrap();
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        std::fs::write(dir.join("sub/bag_1.mcap"), b"x").unwrap();
        assert_eq!(
            log_files_within(&dir).unwrap(),
            [dir.join("bag_0.mcap"), dir.join("./sub/bag_1.mcap")]
        );
        let outside = bag("outside", &[]);
        std::fs::write(outside.join("secret.mcap"), b"x").unwrap();
        let abs = outside.join("secret.mcap");
        for (name, entry, want) in [
            ("abs", abs.to_str().unwrap(), "absolute"),
            ("dotdot", "../outside/secret.mcap", "leaves the bag folder"),
            ("dotdot2", "sub/../../x.mcap", "leaves the bag folder"),
        ] {
            let e = log_files_within(&bag(name, &[entry])).unwrap_err();
            assert!(matches!(e, LogError::BagFile { .. }), "{e}");
            assert!(e.to_string().contains(want), "{e}");
        }
        let dir = bag("link", &["link.mcap"]);
        std::os::unix::fs::symlink(&abs, dir.join("link.mcap")).unwrap();
        let e = log_files_within(&dir).unwrap_err().to_string();
        assert!(e.contains("outside the bag folder"), "{e}");

        let dir = bag("fifo", &["fifo.mcap"]);
        mkfifo(&dir.join("fifo.mcap"));
        let e = log_files_within(&dir).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
        // Without metadata.yaml, a FIFO among the *.mcap files too.
        std::fs::remove_file(dir.join("metadata.yaml")).unwrap();
        let e = log_files_within(&dir).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
        // metadata.yaml itself as a FIFO, and a FIFO given as the input.
        mkfifo(&dir.join("metadata.yaml"));
        let e = log_files_within(&dir).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
        let e = log_files_within(&dir.join("fifo.mcap"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a regular file"), "{e}");
        assert!(
            !is_mcap_file(dir.join("metadata.yaml")),
            "a FIFO is not opened"
        );
    }
}
