//! Opening input files: only a regular file is opened.
//!
//! Opening a FIFO blocks until a writer comes, and reading a device may never
//! end, so a mistyped path (`--input /dev/stdin`, a named pipe left in a
//! folder) would hang a tool before any signal handler could help. Every
//! input of the data readers, the model file and the configuration goes
//! through [`open_regular`], which refuses anything else up front with an
//! error the caller wraps with the path.

use std::fs::File;
use std::io::{self, Read};
use std::path::Path;

/// The error text of an input that is not a regular file.
pub const NOT_REGULAR: &str = "not a regular file (a FIFO or a device is not read)";

/// Opens `path` for reading if it is a regular file (after symlinks).
pub fn open_regular(path: &Path) -> io::Result<File> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(io::Error::new(io::ErrorKind::InvalidInput, NOT_REGULAR));
    }
    File::open(path)
}

/// Reads the regular file `path` as UTF-8 text.
pub fn read_regular_to_string(path: &Path) -> io::Result<String> {
    let mut text = String::new();
    open_regular(path)?.read_to_string(&mut text)?;
    Ok(text)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn refuses_a_fifo_and_a_directory_without_blocking() {
        let dir = std::env::temp_dir().join(format!("terrain-input-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("pipe.csv");
        let _ = std::fs::remove_file(&fifo);
        let made = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(made.success());
        // Opening the FIFO itself would block this test forever.
        let e = open_regular(&fifo).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        let e = read_regular_to_string(&dir).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        let file = dir.join("ok.csv");
        std::fs::write(&file, "time,ax\n").unwrap();
        assert_eq!(read_regular_to_string(&file).unwrap(), "time,ax\n");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
