//! Bounded fuzzing of the daemon's configuration file (issue 15 item 5). The
//! seed is the repository's `terraind.toml` (every option with its default);
//! each case mutates it (values replaced by NaN, 1e400, 2⁶⁴, negatives,
//! empty strings, quotes; lines dropped, repeated, swapped, cut or made very
//! long; sometimes raw byte damage). The property: parsing and validation end
//! in a configuration or an error, never a panic, and a configuration that
//! validates gives writer and recorder parameters that validate too (what the
//! daemon builds from it before it opens anything). A failing case prints
//! its seed; replay it with `terrain_fuzz::mutate_text(seed_toml, seed, max_len)`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use proptest::prelude::*;
use terrain_daemon::config::Config;

const CASES: u32 = 3000;

fn seed() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../terraind.toml"))
        .unwrap()
}

/// TOML values at and beyond the limits a field can take, by the type of
/// the value they replace (integer, float, string, boolean).
const INTEGERS: [&str; 8] = [
    "0",
    "1",
    "-1",
    "2",
    "4294967296",
    "9223372036854775807",
    "-9223372036854775808",
    "65537",
];
const FLOATS: [&str; 8] = [
    "nan", "inf", "-inf", "0.0", "-0.0", "1e308", "1e-308", "-1.5",
];
const STRINGS: [&str; 8] = [
    "\"\"",
    "\"/\"",
    "\"../../x\"",
    "\"a/b//c\"",
    "\"a b\"",
    "\"\\u0000\"",
    "\"-\"",
    "\"terrain/imu\"",
];
const BOOLS: [&str; 2] = ["true", "false"];

/// The seed with the values of up to three `key = value` lines replaced:
/// nine times in ten by a value of the same type from the lists above (a
/// long string now and then), else by a value of another type. Mostly valid
/// TOML, so the cases reach validation rather than the parser.
fn retyped(seed_n: u64) -> String {
    use rand::Rng;
    let mut r = terrain_fuzz::rng(seed_n);
    let mut lines: Vec<String> = seed().lines().map(str::to_string).collect();
    let keyed: Vec<usize> = (0..lines.len())
        .filter(|&i| !lines[i].starts_with('#') && lines[i].contains(" = "))
        .collect();
    for _ in 0..r.random_range(1..=3) {
        let i = keyed[r.random_range(0..keyed.len())];
        let (key, old) = lines[i].split_once(" = ").unwrap_or_default();
        let same: &[&str] = match old.trim() {
            o if o.starts_with('"') => &STRINGS,
            "true" | "false" => &BOOLS,
            o if o.contains('.') => &FLOATS,
            _ => &INTEGERS,
        };
        let all = [&INTEGERS[..], &FLOATS, &STRINGS, &BOOLS].concat();
        let value = match r.random_range(0..20) {
            0 => format!("\"{}\"", "x".repeat(r.random_range(100..100_000))),
            1 => all[r.random_range(0..all.len())].to_string(),
            _ => same[r.random_range(0..same.len())].to_string(),
        };
        lines[i] = format!("{key} = {value}");
    }
    lines.join("\n")
}

/// What the daemon does with a configuration before it opens anything.
fn check(text: &str) -> Result<(), TestCaseError> {
    if let Ok(config) = Config::from_toml_str(text)
        && config.validate().is_ok()
    {
        let dir = std::env::temp_dir();
        prop_assert!(config.record.writer_params(&dir).validate().is_ok());
        prop_assert!(config.record.recorder_params().validate().is_ok());
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: CASES, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn retyped_config_never_panics(seed_n in any::<u64>()) {
        check(&retyped(seed_n))?;
    }

    #[test]
    fn mutated_config_never_panics(seed_n in any::<u64>()) {
        let bytes = terrain_fuzz::mutate_text(&seed(), seed_n, 1 << 20);
        let Ok(text) = std::str::from_utf8(&bytes) else {
            return Ok(());
        };
        check(text)?;
    }
}

/// The seed is valid, and the mutations reach the parser's and the
/// validation's error paths.
#[test]
fn seed_validates_and_mutations_reach_errors() {
    let config = Config::from_toml_str(&seed()).unwrap();
    config.validate().unwrap();
    let (mut parse, mut invalid) = (0, 0);
    for s in 0..300u64 {
        let bytes = terrain_fuzz::mutate_text(&seed(), s, 1 << 20);
        parse += usize::from(Config::from_toml_str(&String::from_utf8_lossy(&bytes)).is_err());
        invalid += match Config::from_toml_str(&retyped(s)) {
            Err(_) => 0,
            Ok(c) => usize::from(c.validate().is_err()),
        };
    }
    assert!(
        parse > 30 && invalid > 60,
        "{parse} parse errors, {invalid} invalid of 300"
    );
}
