//! Bounds on what the CSV readers accept, so that a hostile or broken file
//! (a 100 MB header, `/dev/zero` as input, a 100 MB cell) is an error of a
//! few lines rather than an abort on memory (docs/limits.md, "Input files and
//! outputs").
//!
//! - a physical line (bytes between two line ends) is at most
//!   [`MAX_LINE_BYTES`]; a record (a quoted field may span lines) at most
//!   [`MAX_RECORD_BYTES`];
//! - a header has at most [`MAX_HEADER_FIELDS`] columns;
//! - an error quotes at most [`MAX_QUOTED_CHARS`] characters of a value,
//!   then says how long the value was ([`Excerpt`]).
//!
//! The IMU logs these readers are for have lines of about 100 bytes and about
//! ten columns, so valid files are far inside every bound.

use std::fmt;
use std::io;

/// The longest physical line a CSV reader accepts, in bytes (1 MiB).
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// The longest record a CSV reader accepts, in bytes (1 MiB); the same as a
/// line, because a record of IMU data is one line.
pub const MAX_RECORD_BYTES: usize = MAX_LINE_BYTES;

/// The most columns a CSV header may have.
pub const MAX_HEADER_FIELDS: usize = 1024;

/// The most characters of an input value an error message quotes.
pub const MAX_QUOTED_CHARS: usize = 64;

/// A value as an error message shows it: cut after [`MAX_QUOTED_CHARS`]
/// characters and then followed by `… (N bytes)`; in `{:?}` quotes
/// ([`Excerpt::quoted`]) or as it is ([`Excerpt::plain`]).
#[derive(Debug, Clone, Copy)]
pub struct Excerpt<'a> {
    text: &'a str,
    quoted: bool,
}

impl<'a> Excerpt<'a> {
    /// `text` in `{:?}` quotes, cut if long.
    pub fn quoted(text: &'a str) -> Self {
        Self { text, quoted: true }
    }

    /// `text` as it is, cut if long.
    pub fn plain(text: &'a str) -> Self {
        Self {
            text,
            quoted: false,
        }
    }
}

impl fmt::Display for Excerpt<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (shown, cut) = match self.text.char_indices().nth(MAX_QUOTED_CHARS) {
            None => (self.text, false),
            Some((end, _)) => (&self.text[..end], true),
        };
        if self.quoted {
            write!(f, "{shown:?}")?;
        } else {
            f.write_str(shown)?;
        }
        if cut {
            write!(f, "… ({} bytes)", self.text.len())?;
        }
        Ok(())
    }
}

/// The I/O error a [`LineLimit`] returns when a line is too long; the CSV
/// readers find it with [`line_too_long`] to name it in their own error.
#[derive(Debug)]
pub struct LineTooLong {
    /// 1-based number of the long line (`\n` ends a line).
    pub line: u64,
    /// The limit that was passed, bytes.
    pub limit: usize,
}

impl fmt::Display for LineTooLong {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {} is longer than {} bytes", self.line, self.limit)
    }
}

impl std::error::Error for LineTooLong {}

/// The [`LineTooLong`] inside `error`, if that is what it is.
pub fn line_too_long(error: &io::Error) -> Option<&LineTooLong> {
    error
        .get_ref()
        .and_then(|e| e.downcast_ref::<LineTooLong>())
}

/// A reader that fails with [`LineTooLong`] once more than `limit` bytes
/// come without a line end (`\n` or `\r`), so that a reader above it never
/// buffers an endless line. The bytes it passes on are the input's, unchanged.
#[derive(Debug)]
pub struct LineLimit<R> {
    inner: R,
    limit: usize,
    current: usize,
    line: u64,
    failed: bool,
}

impl<R> LineLimit<R> {
    /// Wraps `inner` with lines of at most `limit` bytes.
    pub fn new(inner: R, limit: usize) -> Self {
        Self {
            inner,
            limit,
            current: 0,
            line: 1,
            failed: false,
        }
    }
}

impl<R> LineLimit<R> {
    fn error(&self) -> io::Error {
        io::Error::new(
            io::ErrorKind::InvalidData,
            LineTooLong {
                line: self.line,
                limit: self.limit,
            },
        )
    }
}

impl<R: io::Read> io::Read for LineLimit<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if self.failed {
            return Err(self.error());
        }
        let n = self.inner.read(buf)?;
        for &b in &buf[..n] {
            if b == b'\n' || b == b'\r' {
                self.line += u64::from(b == b'\n');
                self.current = 0;
            } else {
                self.current += 1;
                if self.current > self.limit {
                    self.failed = true;
                    return Err(self.error());
                }
            }
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;

    #[test]
    fn excerpt_quotes_short_values_whole_and_cuts_long_ones() {
        assert_eq!(Excerpt::quoted("abc").to_string(), "\"abc\"");
        assert_eq!(Excerpt::plain("abc").to_string(), "abc");
        let long = "é".repeat(1000);
        let shown = Excerpt::quoted(&long).to_string();
        assert_eq!(shown, format!("{:?}… (2000 bytes)", "é".repeat(64)));
        let shown = Excerpt::plain(&long).to_string();
        assert_eq!(shown, format!("{}… (2000 bytes)", "é".repeat(64)));
        assert_eq!(Excerpt::quoted(&"x".repeat(64)).to_string().len(), 66);
    }

    #[test]
    fn line_limit_passes_short_lines_and_stops_a_long_one() {
        let text = b"ab\ncd\r\nef".to_vec();
        let mut out = Vec::new();
        LineLimit::new(&text[..], 2).read_to_end(&mut out).unwrap();
        assert_eq!(out, text);

        let err = LineLimit::new(io::repeat(b'0'), 1000)
            .read_to_end(&mut Vec::new())
            .unwrap_err();
        let long = line_too_long(&err).unwrap();
        assert_eq!((long.line, long.limit), (1, 1000));
        let err = LineLimit::new(&b"a\nb\nccc\n"[..], 2)
            .read_to_end(&mut Vec::new())
            .unwrap_err();
        assert_eq!(line_too_long(&err).unwrap().line, 3);
        assert!(line_too_long(&io::Error::other("x")).is_none());
    }
}
