//! Seeded mutators of parser inputs, shared by the bounded fuzz tests of each
//! crate (`tests/fuzz.rs`, run by CI) and the long campaign
//! (`benches/src/bin/fuzz_campaign.rs`, issue 15 item 5).
//!
//! Stable Rust has no coverage-guided fuzzer, so the inputs are valid seed
//! files changed the way real damage and hostile edits change them: cut
//! short, bits flipped, length fields set to extremes, spans deleted or
//! repeated ([`mutate_bytes`]); for text formats, tokens replaced by the
//! values that break parsers (NaN, 1e400, 2⁶⁴, empty, very long), lines
//! dropped, repeated or swapped ([`mutate_text`]). Every mutation is a pure
//! function of the seed, so a failing case is replayed by its seed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Byte patterns written over fields: the limits a length or count field
/// can take, as little-endian integers of every width the formats use.
const EXTREME_U64: [u64; 10] = [
    0,
    1,
    0x7f,
    0xff,
    0xffff,
    0x7fff_ffff,
    0xffff_ffff,
    0x1_0000_0000,
    0x7fff_ffff_ffff_ffff,
    u64::MAX,
];

/// Tokens that replace a field of a text format.
const HOSTILE_TOKENS: [&str; 24] = [
    "",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e400",
    "-1e400",
    "1e-400",
    "-0",
    "18446744073709551616",
    "-9223372036854775809",
    "9007199254740993",
    "0x10",
    "1_000",
    "\"",
    "\"\"",
    ",",
    "\u{feff}",
    "\u{0}",
    "é",
    "[",
    "{",
    "null",
    "true",
];

/// The deterministic generator of one case.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// One to four byte-level mutations of `seed` (never more than `max_len`
/// bytes out, so a case cannot exhaust memory by itself).
pub fn mutate_bytes(input: &[u8], seed: u64, max_len: usize) -> Vec<u8> {
    let mut r = rng(seed);
    let mut out = input.to_vec();
    for _ in 0..r.random_range(1..=4) {
        mutate_bytes_once(&mut out, &mut r, max_len);
    }
    out.truncate(max_len);
    out
}

fn mutate_bytes_once(out: &mut Vec<u8>, r: &mut ChaCha8Rng, max_len: usize) {
    if out.is_empty() {
        out.extend((0..r.random_range(1..64)).map(|_| r.random::<u8>()));
        return;
    }
    let at = r.random_range(0..out.len());
    match r.random_range(0..7) {
        // Cut short anywhere: a killed writer, a partial copy.
        0 => out.truncate(at),
        // Flip 1–8 bits.
        1 => {
            for _ in 0..r.random_range(1..=8) {
                let i = r.random_range(0..out.len());
                out[i] ^= 1 << r.random_range(0..8);
            }
        }
        // An integer field of 1, 2, 4 or 8 bytes set to an extreme.
        2 => {
            let width = [1usize, 2, 4, 8][r.random_range(0..4)];
            let v = EXTREME_U64[r.random_range(0..EXTREME_U64.len())].to_le_bytes();
            let end = (at + width).min(out.len());
            out[at..end].copy_from_slice(&v[..end - at]);
        }
        // Delete a span.
        3 => {
            let end = (at + r.random_range(1..=64)).min(out.len());
            out.drain(at..end);
        }
        // Repeat a span.
        4 => {
            let end = (at + r.random_range(1..=256)).min(out.len());
            let span = out[at..end].to_vec();
            if out.len() + span.len() <= max_len {
                out.splice(end..end, span);
            }
        }
        // Insert random bytes.
        5 => {
            let n = r.random_range(1..=16);
            let bytes: Vec<u8> = (0..n).map(|_| r.random()).collect();
            out.splice(at..at, bytes);
        }
        // Random bytes over a span.
        _ => {
            let end = (at + r.random_range(1..=32)).min(out.len());
            for b in &mut out[at..end] {
                *b = r.random();
            }
        }
    }
}

/// One to four text-level mutations of `seed`: lines and separator-delimited
/// tokens (`,`, whitespace, `=`, `:` and JSON/TOML brackets end a token).
/// With a small probability a byte-level mutation is applied on top, so
/// invalid UTF-8 is reached as well; the result is bytes for that reason.
pub fn mutate_text(input: &str, seed: u64, max_len: usize) -> Vec<u8> {
    let mut r = rng(seed);
    let mut lines: Vec<String> = input.lines().map(str::to_string).collect();
    for _ in 0..r.random_range(1..=4) {
        mutate_lines_once(&mut lines, &mut r);
    }
    let mut out = lines.join("\n").into_bytes();
    if r.random_range(0..8) == 0 {
        mutate_bytes_once(&mut out, &mut r, max_len);
    }
    out.truncate(max_len);
    out
}

fn mutate_lines_once(lines: &mut Vec<String>, r: &mut ChaCha8Rng) {
    if lines.is_empty() {
        lines.push(HOSTILE_TOKENS[r.random_range(0..HOSTILE_TOKENS.len())].to_string());
        return;
    }
    let i = r.random_range(0..lines.len());
    match r.random_range(0..8) {
        0 => {
            lines.remove(i);
        }
        1 => {
            let l = lines[i].clone();
            lines.insert(i, l);
        }
        2 => {
            let j = r.random_range(0..lines.len());
            lines.swap(i, j);
        }
        3 => {
            // A very long line (a runaway writer, a missing newline).
            let n = r.random_range(1..=20_000);
            let c = ['9', ',', 'a', '"', ' '][r.random_range(0..5)];
            lines[i].extend(std::iter::repeat_n(c, n));
        }
        4 => {
            // Cut the line.
            let cut = floor_char_boundary(&lines[i], r.random_range(0..=lines[i].len()));
            lines[i].truncate(cut);
        }
        _ => replace_token(&mut lines[i], r),
    }
}

/// Replaces one token of `line` by a hostile token or a changed number.
fn replace_token(line: &mut String, r: &mut ChaCha8Rng) {
    let is_sep = |c: char| c == ',' || c.is_whitespace() || "=:[]{}\"".contains(c);
    let spans: Vec<(usize, usize)> = token_spans(line, is_sep);
    if spans.is_empty() {
        line.push_str(HOSTILE_TOKENS[r.random_range(0..HOSTILE_TOKENS.len())]);
        return;
    }
    let (a, b) = spans[r.random_range(0..spans.len())];
    let token = &line[a..b];
    let new = match (token.parse::<f64>(), r.random_range(0..3)) {
        // A number scaled or negated keeps the file plausible but moves a
        // value out of its range (a dimension, a length, a rate).
        (Ok(v), 0) => format!("{}", v * [-1.0, 0.0, 1e9, 1e-9, 2.0][r.random_range(0..5)]),
        (Ok(v), 1) => format!("{}", (v as i64).wrapping_add(r.random_range(-2..=2))),
        _ => HOSTILE_TOKENS[r.random_range(0..HOSTILE_TOKENS.len())].to_string(),
    };
    line.replace_range(a..b, &new);
}

fn token_spans(line: &str, is_sep: impl Fn(char) -> bool) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut start = None;
    for (i, c) in line.char_indices() {
        match (is_sep(c), start) {
            (true, Some(s)) => {
                spans.push((s, i));
                start = None;
            }
            (false, None) => start = Some(i),
            _ => {}
        }
    }
    if let Some(s) = start {
        spans.push((s, line.len()));
    }
    spans
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mutations_are_deterministic_and_bounded() {
        let seed = b"MCAP0\r\n\x01\x02\x03\x04 some bytes to change".repeat(20);
        for s in 0..500 {
            let a = mutate_bytes(&seed, s, 1000);
            assert_eq!(a, mutate_bytes(&seed, s, 1000));
            assert!(a.len() <= 1000);
        }
        let text = "timestamp_ns,ax,ay,az\n0,0.1,0.2,9.8\n10000000,0.1,0.2,9.8\n";
        let mut changed = 0;
        for s in 0..500 {
            let a = mutate_text(text, s, 4096);
            assert_eq!(a, mutate_text(text, s, 4096));
            assert!(a.len() <= 4096);
            changed += usize::from(a != text.trim_end().as_bytes());
        }
        // Nearly every case differs from its seed (a swap of equal lines
        // or a duplicate-then-delete can give it back).
        assert!(changed > 450, "{changed} of 500 changed");
    }

    #[test]
    fn token_spans_split_on_separators() {
        assert_eq!(
            token_spans("a,bb = 3", |c| c == ',' || c == ' ' || c == '='),
            vec![(0, 1), (2, 4), (7, 8)]
        );
    }
}
