//! `sensor_msgs/msg/JointState` in CDR, the ROS 2 convention for wheel
//! odometry and motor effort (DESIGN.md "Wheel service").
//!
//! Layout after the encapsulation header (alignments relative to byte 4):
//! `std_msgs/Header` (stamp `i32` sec, `u32` nanosec, string frame id), then
//! `string[] name`, `float64[] position`, `float64[] velocity`,
//! `float64[] effort`. A sequence is a `u32` element count (aligned to 4),
//! then its elements: strings each with their own `u32` length (counting the
//! NUL) and NUL, doubles aligned to 8 (only when the count is non-zero).
//!
//! Decoding borrows everything from the message bytes ([`Names`], [`F64s`]),
//! so it allocates nothing; it checks every length and string at once, so
//! iterating afterwards cannot fail.

use super::{CdrError, Cursor, Time, pad_to, put_header, put_string, saturate};

/// The doubles of a decoded `float64[]`, read from the message bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct F64s<'a> {
    bytes: &'a [u8],
    little: bool,
}

impl<'a> F64s<'a> {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.bytes.len() / 8
    }

    /// Whether the sequence is empty.
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    /// Element `i`.
    pub fn get(&self, i: usize) -> Option<f64> {
        let b = self.bytes.get(8 * i..8 * i + 8)?;
        let mut a = [0; 8];
        a.copy_from_slice(b);
        Some(if self.little {
            f64::from_le_bytes(a)
        } else {
            f64::from_be_bytes(a)
        })
    }

    /// The elements in order.
    pub fn iter(&self) -> impl Iterator<Item = f64> + 'a {
        let little = self.little;
        self.bytes.chunks_exact(8).map(move |b| {
            let mut a = [0; 8];
            a.copy_from_slice(b);
            if little {
                f64::from_le_bytes(a)
            } else {
                f64::from_be_bytes(a)
            }
        })
    }
}

/// The strings of a decoded `string[]` (validated: NUL-terminated UTF-8).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Names<'a> {
    /// The whole message (alignment is relative to its byte 4).
    msg: &'a [u8],
    /// Offset of the first string's length.
    start: usize,
    count: u32,
    little: bool,
}

impl<'a> Names<'a> {
    /// Number of strings.
    pub fn len(&self) -> usize {
        self.count as usize
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The strings in order.
    pub fn iter(&self) -> impl Iterator<Item = &'a str> + 'a {
        let mut c = Cursor {
            bytes: self.msg,
            pos: self.start,
            little: self.little,
        };
        // Decoding checked every string, so this yields all `count` of them.
        (0..self.count).map_while(move |_| c.string("name", "name").ok()?.ok())
    }
}

/// A decoded `sensor_msgs/msg/JointState`, borrowed from the message bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JointState<'a> {
    /// `header.stamp`.
    pub stamp: Time,
    /// `header.frame_id`.
    pub frame_id: &'a str,
    /// Joint names.
    pub name: Names<'a>,
    /// Joint positions (rad or m; not used for wheels).
    pub position: F64s<'a>,
    /// Joint velocities (rad/s or m/s).
    pub velocity: F64s<'a>,
    /// Joint efforts (N·m, or a motor current in A).
    pub effort: F64s<'a>,
}

/// A `sensor_msgs/msg/JointState` to encode, from borrowed slices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointStateOut<'a> {
    /// `header.stamp`.
    pub stamp: Time,
    /// `header.frame_id`.
    pub frame_id: &'a str,
    /// Joint names.
    pub name: &'a [&'a str],
    /// Joint positions (empty: unknown).
    pub position: &'a [f64],
    /// Joint velocities (empty: unknown).
    pub velocity: &'a [f64],
    /// Joint efforts (empty: unknown).
    pub effort: &'a [f64],
}

fn put_f64s(out: &mut Vec<u8>, values: &[f64]) {
    pad_to(out, 4);
    let n = u32::try_from(values.len()).unwrap_or(u32::MAX);
    out.extend_from_slice(&n.to_le_bytes());
    if !values.is_empty() {
        pad_to(out, 8);
        for v in values {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
}

/// Writes `msg` as little-endian CDR (header included) into `out`, after
/// clearing it. Allocates only when `out` must grow.
pub fn encode_joint_state(msg: &JointStateOut<'_>, out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(&super::CDR_LE_HEADER);
    put_header(out, msg.stamp, msg.frame_id);
    pad_to(out, 4);
    let n = u32::try_from(msg.name.len()).unwrap_or(u32::MAX);
    out.extend_from_slice(&n.to_le_bytes());
    for name in msg.name {
        put_string(out, name);
    }
    put_f64s(out, msg.position);
    put_f64s(out, msg.velocity);
    put_f64s(out, msg.effort);
}

impl<'a> Cursor<'a> {
    fn f64_seq(&mut self, field: &'static str) -> Result<F64s<'a>, CdrError> {
        let count = self.u32(field)?;
        if count == 0 {
            return Ok(F64s {
                bytes: &[],
                little: self.little,
            });
        }
        // The count alone must not make us look past the end (or overflow).
        let bytes = (count as usize)
            .checked_mul(8)
            .filter(|n| *n <= self.bytes.len())
            .ok_or(CdrError::SequenceLength {
                field,
                count,
                len: saturate(self.bytes.len()),
            })?;
        Ok(F64s {
            bytes: self.take(bytes, 8, field)?,
            little: self.little,
        })
    }
}

/// Decodes a CDR `sensor_msgs/msg/JointState` (header included). Checks
/// every length and string; never panics, never allocates.
pub fn decode_joint_state(bytes: &[u8]) -> Result<JointState<'_>, CdrError> {
    let mut c = Cursor::open(bytes)?;
    let (stamp, frame_id) = c.header()?;
    let count = c.u32("name")?;
    // Each string takes at least 5 bytes (length and NUL).
    if (count as usize).saturating_mul(5) > bytes.len() {
        return Err(CdrError::SequenceLength {
            field: "name",
            count,
            len: saturate(bytes.len()),
        });
    }
    let start = c.pos;
    for index in 0..count {
        c.string("name length", "name")?
            .map_err(|reason| CdrError::Name { index, reason })?;
    }
    let name = Names {
        msg: bytes,
        start,
        count,
        little: c.little,
    };
    Ok(JointState {
        stamp,
        frame_id,
        name,
        position: c.f64_seq("position")?,
        velocity: c.f64_seq("velocity")?,
        effort: c.f64_seq("effort")?,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::cdr::CDR_LE_HEADER;

    fn sample<'a>(names: &'a [&'a str], v: &'a [f64], e: &'a [f64]) -> JointStateOut<'a> {
        JointStateOut {
            stamp: Time {
                sec: 1_700_000_001,
                nanosec: 250_000_000,
            },
            frame_id: "base_link",
            name: names,
            position: &[],
            velocity: v,
            effort: e,
        }
    }

    fn check_equal(a: &JointStateOut<'_>, b: &JointState<'_>) {
        assert_eq!(a.stamp, b.stamp);
        assert_eq!(a.frame_id, b.frame_id);
        assert_eq!(b.name.iter().collect::<Vec<_>>(), a.name);
        assert_eq!(b.position.iter().collect::<Vec<_>>(), a.position);
        assert_eq!(b.velocity.iter().collect::<Vec<_>>(), a.velocity);
        assert_eq!(b.effort.iter().collect::<Vec<_>>(), a.effort);
    }

    #[test]
    fn round_trips_with_every_padding() {
        let mut buf = Vec::new();
        for names in [
            &["left_wheel", "right_wheel"][..],
            &["a", "bb", "ccc", "dddd"],
            &[],
            &[""],
        ] {
            let n = names.len();
            let v: Vec<f64> = (0..n).map(|i| 0.5 * i as f64 - 0.125).collect();
            let e: Vec<f64> = (0..n).map(|i| 10.0 + i as f64).collect();
            for (vel, eff) in [(&v[..], &e[..]), (&[][..], &e[..]), (&v[..], &[][..])] {
                let msg = sample(names, vel, eff);
                encode_joint_state(&msg, &mut buf);
                check_equal(&msg, &decode_joint_state(&buf).unwrap());
            }
        }
    }

    /// Laid out by hand from the layout in the module docs: an oracle for
    /// both directions.
    #[test]
    fn matches_a_hand_laid_message() {
        let mut b = CDR_LE_HEADER.to_vec();
        b.extend_from_slice(&3i32.to_le_bytes()); // sec            rel 0
        b.extend_from_slice(&7u32.to_le_bytes()); // nanosec        rel 4
        b.extend_from_slice(&3u32.to_le_bytes()); // frame_id len  rel 8
        b.extend_from_slice(b"bl\0"); //                            rel 12..15
        b.push(0); // pad to 4                                      rel 15
        b.extend_from_slice(&2u32.to_le_bytes()); // name count    rel 16
        b.extend_from_slice(&2u32.to_le_bytes()); // "L"           rel 20
        b.extend_from_slice(b"L\0"); //                             rel 24..26
        b.extend_from_slice(&[0, 0]); // pad to 4                  rel 26
        b.extend_from_slice(&2u32.to_le_bytes()); // "R"           rel 28
        b.extend_from_slice(b"R\0"); //                             rel 32..34
        b.extend_from_slice(&[0, 0]); //                            rel 34
        b.extend_from_slice(&0u32.to_le_bytes()); // position: 0   rel 36
        b.extend_from_slice(&2u32.to_le_bytes()); // velocity: 2   rel 40
        b.extend_from_slice(&[0; 4]); // pad to 8                   rel 44
        b.extend_from_slice(&1.5f64.to_le_bytes()); //              rel 48
        b.extend_from_slice(&(-2.25f64).to_le_bytes()); //          rel 56
        b.extend_from_slice(&1u32.to_le_bytes()); // effort: 1     rel 64
        b.extend_from_slice(&[0; 4]); // pad to 8                   rel 68
        b.extend_from_slice(&9.0f64.to_le_bytes()); //              rel 72
        let m = decode_joint_state(&b).unwrap();
        assert_eq!(m.stamp, Time { sec: 3, nanosec: 7 });
        assert_eq!(m.frame_id, "bl");
        assert_eq!(m.name.iter().collect::<Vec<_>>(), ["L", "R"]);
        assert!(m.position.is_empty());
        assert_eq!(m.velocity.iter().collect::<Vec<_>>(), [1.5, -2.25]);
        assert_eq!(m.effort.get(0), Some(9.0));
        assert_eq!(m.effort.get(1), None);
        let mut out = Vec::new();
        encode_joint_state(
            &JointStateOut {
                stamp: m.stamp,
                frame_id: "bl",
                name: &["L", "R"],
                position: &[],
                velocity: &[1.5, -2.25],
                effort: &[9.0],
            },
            &mut out,
        );
        assert_eq!(out, b);
    }

    #[test]
    fn big_endian_decodes_too() {
        let mut b = vec![0, 0, 0, 0];
        b.extend_from_slice(&1i32.to_be_bytes());
        b.extend_from_slice(&2u32.to_be_bytes());
        b.extend_from_slice(&1u32.to_be_bytes());
        b.push(0);
        b.extend_from_slice(&[0; 3]);
        b.extend_from_slice(&1u32.to_be_bytes()); // one name
        b.extend_from_slice(&2u32.to_be_bytes());
        b.extend_from_slice(b"w\0");
        b.extend_from_slice(&[0; 2]);
        b.extend_from_slice(&0u32.to_be_bytes()); // position
        b.extend_from_slice(&1u32.to_be_bytes()); // velocity (rel 28)
        b.extend_from_slice(&[0; 4]);
        b.extend_from_slice(&0.75f64.to_be_bytes());
        b.extend_from_slice(&0u32.to_be_bytes()); // effort
        let m = decode_joint_state(&b).unwrap();
        assert_eq!(m.name.iter().collect::<Vec<_>>(), ["w"]);
        assert_eq!(m.velocity.iter().collect::<Vec<_>>(), [0.75]);
        assert!(m.effort.is_empty());
    }

    #[test]
    fn every_truncation_and_bad_length_is_an_error() {
        let mut buf = Vec::new();
        encode_joint_state(
            &sample(&["left_wheel", "right_wheel"], &[0.1, 0.2], &[3.0, 4.0]),
            &mut buf,
        );
        for cut in 0..buf.len() {
            assert!(decode_joint_state(&buf[..cut]).is_err(), "cut at {cut}");
        }
        // A huge name count or double count: refused before any look-ahead.
        let name_count_at = 4 + 12 + "base_link\0".len() + 2;
        let mut bad = buf.clone();
        bad[name_count_at..name_count_at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            decode_joint_state(&bad),
            Err(CdrError::SequenceLength { field: "name", .. })
        ));
        // Relative offsets: frame id 12..22, pad, name count 24, the names
        // 28..60, position count 60, velocity count 64.
        let mut bad = buf.clone();
        let v_at = 4 + 64;
        assert_eq!(&buf[v_at..v_at + 4], &2u32.to_le_bytes());
        bad[v_at..v_at + 4].copy_from_slice(&(u32::MAX / 4).to_le_bytes());
        let e = decode_joint_state(&bad).unwrap_err();
        assert!(
            matches!(
                e,
                CdrError::SequenceLength {
                    field: "velocity",
                    ..
                }
            ),
            "{e}"
        );
        // A name without its NUL.
        let mut bad = buf;
        let first_name = name_count_at + 4 + 4;
        bad[first_name + "left_wheel".len()] = b'x';
        assert_eq!(
            decode_joint_state(&bad).unwrap_err().to_string(),
            "CDR string name[0] is malformed: no terminating NUL"
        );
    }
}
