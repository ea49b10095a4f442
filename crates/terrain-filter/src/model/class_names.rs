//! The one class-name rule (docs/limits.md), checked wherever class names
//! enter: a model file ([`Model::validate`](super::Model::validate)) and the
//! class list training takes from the labels ([`crate::training::train`]).
//! So `--replay`, `train` and the daemon accept exactly the same names.
//!
//! Why these limits: the daemon publishes the names joined by commas as one
//! iceoryx2 service attribute, whose value holds at most 256 bytes, each
//! below 128 and not NUL (iceoryx2 0.10 `MAX_ATTRIBUTE_VALUE_LENGTH` and its
//! string type); the estimate CSV writes them into the header
//! (`p_<name>`), where a comma, quote or line break would shift columns;
//! and the timeline prints them padded in a table. Letters, digits,
//! `_ - .` and inner spaces are safe in all of them.

use thiserror::Error;

/// Longest class name, bytes.
pub const MAX_CLASS_NAME_BYTES: usize = 64;
/// Longest class list, bytes: every name plus one comma between two names
/// (the daemon's iceoryx2 attribute value).
pub const MAX_CLASS_NAMES_BYTES: usize = 256;

/// A class list that breaks the rule of [`check_class_names`].
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum ClassNameError {
    /// A name is empty or longer than [`MAX_CLASS_NAME_BYTES`].
    #[error("class {index} {name} has {bytes} bytes; a class name has 1 to {MAX_CLASS_NAME_BYTES}")]
    Length {
        /// Its index in the list.
        index: usize,
        /// The name, quoted (shortened when long).
        name: String,
        /// Its length.
        bytes: usize,
    },
    /// A name has a character outside the alphabet.
    #[error(
        "class {index} {name} has {character:?} at byte {at}; a class name has only ASCII letters, digits, '_', '-', '.' and spaces (not first or last)"
    )]
    Character {
        /// Its index in the list.
        index: usize,
        /// The name, quoted (shortened when long).
        name: String,
        /// The first character outside the alphabet.
        character: char,
        /// Its byte offset.
        at: usize,
    },
    /// Two classes have the same name.
    #[error("class {index} {name} is also class {first}")]
    Duplicate {
        /// The later index.
        index: usize,
        /// The first index.
        first: usize,
        /// The name, quoted.
        name: String,
    },
    /// The names with commas between them are longer than
    /// [`MAX_CLASS_NAMES_BYTES`].
    #[error(
        "{classes} class names join (with commas) to {bytes} bytes; the daemon publishes at most {MAX_CLASS_NAMES_BYTES}"
    )]
    TooLong {
        /// Number of classes.
        classes: usize,
        /// The joined length.
        bytes: usize,
    },
}

/// `name` quoted for a message, cut after 40 characters.
fn shown(name: &str) -> String {
    const SHOWN: usize = 40;
    match name.char_indices().nth(SHOWN) {
        None => format!("{name:?}"),
        Some((cut, _)) => format!("{:?}…", &name[..cut]),
    }
}

fn allowed(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | ' ')
}

/// Checks a class list: every name 1 to [`MAX_CLASS_NAME_BYTES`] bytes of
/// ASCII letters, digits, `_`, `-`, `.` and spaces, no space first or last,
/// no name twice, and all of them with a comma between two at most
/// [`MAX_CLASS_NAMES_BYTES`] bytes. The number of classes is the caller's
/// rule (a model needs two).
///
/// ```
/// use terrain_filter::model::check_class_names;
/// let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
/// assert!(check_class_names(&names(&["ASPHALT", "SANDY_LOAM", "wet grass"])).is_ok());
/// assert!(check_class_names(&names(&["gravel", "gravel,wet"])).is_err());
/// ```
pub fn check_class_names(names: &[String]) -> Result<(), ClassNameError> {
    // Lengths and the total first: they bound the list (at most 128 names),
    // so the duplicate search below is cheap whatever a file holds.
    for (index, name) in names.iter().enumerate() {
        if name.is_empty() || name.len() > MAX_CLASS_NAME_BYTES {
            return Err(ClassNameError::Length {
                index,
                name: shown(name),
                bytes: name.len(),
            });
        }
    }
    let bytes = names.iter().map(String::len).sum::<usize>() + names.len().saturating_sub(1);
    if bytes > MAX_CLASS_NAMES_BYTES {
        return Err(ClassNameError::TooLong {
            classes: names.len(),
            bytes,
        });
    }
    for (index, name) in names.iter().enumerate() {
        let edge = |at: usize, c: char| c == ' ' && (at == 0 || at + 1 == name.len());
        if let Some((at, character)) = name
            .char_indices()
            .find(|&(at, c)| !allowed(c) || edge(at, c))
        {
            return Err(ClassNameError::Character {
                index,
                name: shown(name),
                character,
                at,
            });
        }
        if let Some(first) = names[..index].iter().position(|n| n == name) {
            return Err(ClassNameError::Duplicate {
                index,
                first,
                name: shown(name),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn the_dataset_names_and_the_alphabet_pass() {
        let borealtc = ["ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW", "MIXED"];
        assert_eq!(check_class_names(&names(&borealtc)), Ok(()));
        let every = [
            "abcdefghijklmnopqrstuvwxyz 0123456789_-.",
            "ABCDEFGHIJKLMNOPQRSTUVWXYZ",
        ];
        assert_eq!(check_class_names(&names(&every)), Ok(()));
        assert_eq!(check_class_names(&[]), Ok(()));
    }

    #[test]
    fn length_is_bounded_per_name() {
        let max = "n".repeat(MAX_CLASS_NAME_BYTES);
        assert_eq!(check_class_names(&names(&[&max, "b"])), Ok(()));
        let long = "n".repeat(MAX_CLASS_NAME_BYTES + 1);
        assert!(matches!(
            check_class_names(&names(&["a", &long])),
            Err(ClassNameError::Length {
                index: 1,
                bytes: 65,
                ..
            })
        ));
        assert!(matches!(
            check_class_names(&names(&["a", ""])),
            Err(ClassNameError::Length {
                index: 1,
                bytes: 0,
                ..
            })
        ));
        // Issue #15 row 1: a 70 000-byte name; the message stays short.
        let huge = "x".repeat(70_000);
        let e = check_class_names(&names(&[&huge, "b"])).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("70000 bytes") && text.len() < 200, "{text}");
    }

    #[test]
    fn characters_outside_the_alphabet_are_refused() {
        // Issue #15 row 14: non-ASCII, NUL and commas were accepted by
        // replay and refused by the daemon.
        for (name, bad, at) in [
            ("Schnee\u{e9}", '\u{e9}', 6),
            ("a\0b", '\0', 1),
            ("gravel,wet", ',', 6),
            ("a\"b", '"', 1),
            ("line\nbreak", '\n', 4),
            ("tab\t", '\t', 3),
            (" lead", ' ', 0),
            ("trail ", ' ', 5),
            ("semi;colon", ';', 4),
        ] {
            match check_class_names(&names(&["ok", name])) {
                Err(ClassNameError::Character {
                    index: 1,
                    character,
                    at: a,
                    ..
                }) => assert_eq!((character, a), (bad, at), "{name:?}"),
                other => panic!("{name:?} gave {other:?}"),
            }
        }
        let e = check_class_names(&names(&["a", "b\u{e9}"])).unwrap_err();
        assert!(e.to_string().contains("class 1 \"b\u{e9}\""), "{e}");
    }

    #[test]
    fn duplicates_are_refused() {
        assert_eq!(
            check_class_names(&names(&["a", "b", "a"])),
            Err(ClassNameError::Duplicate {
                index: 2,
                first: 0,
                name: "\"a\"".into()
            })
        );
    }

    #[test]
    fn the_joined_list_fits_the_daemon_attribute() {
        // Three 64-byte names, one of 61 and three commas: exactly 256.
        let n = |c: char, k: usize| c.to_string().repeat(k);
        let at_limit = vec![n('a', 64), n('b', 64), n('c', 64), n('d', 61)];
        assert_eq!(at_limit.join(",").len(), MAX_CLASS_NAMES_BYTES);
        assert_eq!(check_class_names(&at_limit), Ok(()));
        let over = vec![n('a', 64), n('b', 64), n('c', 64), n('d', 62)];
        assert_eq!(
            check_class_names(&over),
            Err(ClassNameError::TooLong {
                classes: 4,
                bytes: 257
            })
        );
    }
}
