//! Hand-written CDR (XCDR1) codecs for `sensor_msgs/msg/Imu` and
//! `sensor_msgs/msg/JointState` ([`decode_joint_state`], [`encode_joint_state`]), the layout the ROS 2
//! default middleware and rosbag2 use.
//!
//! Bytes 0–3 are the encapsulation header: representation id `0x0001` is
//! little endian (CDR_LE), `0x0000` big endian; both decode, anything else is
//! rejected, and the encoder always writes little endian. Every alignment is
//! relative to byte 4: a primitive is aligned to its own size (float64 to 8).
//! A string is a `u32` length that counts the terminating NUL, the bytes, then
//! the NUL. Fixed arrays (`float64[9]`) have no length prefix.
//!
//! With frame id `"imu_link"` a message is 324 bytes (3 pad bytes after the
//! string), with `"imu"` 316 bytes; always 37 doubles.

mod joint_state;

pub use joint_state::{
    F64s, JointState, JointStateOut, Names, decode_joint_state, encode_joint_state,
};

/// Encapsulation header of little-endian CDR.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Time {
    /// Seconds (int32 in ROS 2, so times after 2038-01-19 do not fit).
    pub sec: i32,
    /// Nanoseconds, `0..1_000_000_000`.
    pub nanosec: u32,
}

impl Time {
    /// The time as ns since zero, or `None` when negative or `nanosec` ≥ 1e9.
    pub fn to_ns(self) -> Option<u64> {
        if self.sec < 0 || self.nanosec >= 1_000_000_000 {
            return None;
        }
        Some(self.sec as u64 * 1_000_000_000 + u64::from(self.nanosec))
    }

    /// The time of `ns`, or `None` when the seconds do not fit an `i32`.
    pub fn from_ns(ns: u64) -> Option<Self> {
        let sec = i32::try_from(ns / 1_000_000_000).ok()?;
        Some(Self {
            sec,
            nanosec: (ns % 1_000_000_000) as u32,
        })
    }
}

/// `sensor_msgs/msg/Imu`, with the frame id borrowed from the encoded bytes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Imu<'a> {
    /// `header.stamp`: when the sample was taken.
    pub stamp: Time,
    /// `header.frame_id`.
    pub frame_id: &'a str,
    /// Orientation quaternion x, y, z, w.
    pub orientation: [f64; 4],
    /// Row-major 3×3; element 0 = -1 means "no orientation estimate".
    pub orientation_covariance: [f64; 9],
    /// Angular rate x, y, z, rad/s.
    pub angular_velocity: [f64; 3],
    /// Row-major 3×3; all zeros means "unknown".
    pub angular_velocity_covariance: [f64; 9],
    /// Linear acceleration (specific force) x, y, z, m/s².
    pub linear_acceleration: [f64; 3],
    /// Row-major 3×3; all zeros means "unknown".
    pub linear_acceleration_covariance: [f64; 9],
}

impl<'a> Imu<'a> {
    /// An IMU message with no orientation estimate (identity quaternion,
    /// orientation covariance element 0 = -1) and unknown covariances.
    pub fn from_reading(stamp: Time, frame_id: &'a str, accel: [f64; 3], gyro: [f64; 3]) -> Self {
        let mut orientation_covariance = [0.0; 9];
        orientation_covariance[0] = -1.0;
        Self {
            stamp,
            frame_id,
            orientation: [0.0, 0.0, 0.0, 1.0],
            orientation_covariance,
            angular_velocity: gyro,
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration: accel,
            linear_acceleration_covariance: [0.0; 9],
        }
    }
}

/// Why bytes are not a valid CDR `sensor_msgs/msg/Imu`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CdrError {
    /// The message ends before a field.
    #[error("CDR message too short: {field} needs bytes {start}..{end}, message has {len}")]
    TooShort {
        /// Field being read.
        field: &'static str,
        /// First byte needed (from the start of the message, header included;
        /// saturates at `u32::MAX`, like the other two).
        start: u32,
        /// One past the last byte needed.
        end: u32,
        /// Message length.
        len: u32,
    },
    /// The encapsulation header is not plain CDR.
    #[error(
        "CDR encapsulation {id:#06x} is not supported (expected 0x0001 CDR_LE or 0x0000 CDR_BE)"
    )]
    Encapsulation {
        /// Representation id found (bytes 0–1, big endian).
        id: u16,
    },
    /// The frame id string is malformed.
    #[error("CDR string header.frame_id is malformed: {reason}")]
    FrameId {
        /// What is wrong.
        reason: &'static str,
    },
    /// A joint name (`name[index]` of a JointState) is malformed.
    #[error("CDR string name[{index}] is malformed: {reason}")]
    Name {
        /// Index of the string in `name`.
        index: u32,
        /// What is wrong.
        reason: &'static str,
    },
    /// A sequence length cannot fit the message.
    #[error(
        "CDR sequence {field} claims {count} elements, more than the {len}-byte message can hold"
    )]
    SequenceLength {
        /// The sequence.
        field: &'static str,
        /// The element count found.
        count: u32,
        /// Message length.
        len: u32,
    },
}

/// Appends `msg` as little-endian CDR (header included) to `out`, after clearing it.
pub fn encode_imu(msg: &Imu<'_>, out: &mut Vec<u8>) {
    out.clear();
    // Header, stamp, string length, string + NUL, up to 7 pad bytes, 37 doubles.
    out.reserve(4 + 12 + msg.frame_id.len() + 1 + 7 + 37 * 8);
    out.extend_from_slice(&CDR_LE_HEADER);
    out.extend_from_slice(&msg.stamp.sec.to_le_bytes());
    out.extend_from_slice(&msg.stamp.nanosec.to_le_bytes());
    let len = u32::try_from(msg.frame_id.len() + 1).unwrap_or(u32::MAX);
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(msg.frame_id.as_bytes());
    out.push(0);
    // Pad to 8 relative to byte 4, for the first float64.
    while !(out.len() - 4).is_multiple_of(8) {
        out.push(0);
    }
    let doubles = msg
        .orientation
        .iter()
        .chain(&msg.orientation_covariance)
        .chain(&msg.angular_velocity)
        .chain(&msg.angular_velocity_covariance)
        .chain(&msg.linear_acceleration)
        .chain(&msg.linear_acceleration_covariance);
    for v in doubles {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// Reads CDR primitives, aligning relative to byte 4.
pub(crate) struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    little: bool,
}

impl<'a> Cursor<'a> {
    pub(crate) fn take(
        &mut self,
        n: usize,
        align: usize,
        field: &'static str,
    ) -> Result<&'a [u8], CdrError> {
        let rel = self.pos - 4;
        let start = self.pos + (align - rel % align) % align;
        let end = start.saturating_add(n);
        let chunk = self.bytes.get(start..end).ok_or(CdrError::TooShort {
            field,
            start: saturate(start),
            end: saturate(end),
            len: saturate(self.bytes.len()),
        })?;
        self.pos = end;
        Ok(chunk)
    }

    fn array<const N: usize>(&mut self, field: &'static str) -> Result<[u8; N], CdrError> {
        let mut a = [0; N];
        a.copy_from_slice(self.take(N, N, field)?);
        Ok(a)
    }

    pub(crate) fn u32(&mut self, field: &'static str) -> Result<u32, CdrError> {
        let b = self.array::<4>(field)?;
        Ok(if self.little {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        })
    }

    fn f64s<const N: usize>(&mut self, field: &'static str) -> Result<[f64; N], CdrError> {
        let mut out = [0.0; N];
        for v in &mut out {
            let b = self.array::<8>(field)?;
            *v = if self.little {
                f64::from_le_bytes(b)
            } else {
                f64::from_be_bytes(b)
            };
        }
        Ok(out)
    }
}

pub(crate) fn saturate(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

impl<'a> Cursor<'a> {
    /// A cursor after the encapsulation header, which it checks.
    pub(crate) fn open(bytes: &'a [u8]) -> Result<Self, CdrError> {
        let header = bytes.get(..4).ok_or(CdrError::TooShort {
            field: "encapsulation header",
            start: 0,
            end: 4,
            len: saturate(bytes.len()),
        })?;
        let little = match u16::from_be_bytes([header[0], header[1]]) {
            0x0001 => true,
            0x0000 => false,
            id => return Err(CdrError::Encapsulation { id }),
        };
        Ok(Cursor {
            bytes,
            pos: 4,
            little,
        })
    }

    /// A CDR string: `u32` length counting the NUL, the bytes, the NUL.
    /// `Err` is the reason, for the caller's error variant.
    pub(crate) fn string(
        &mut self,
        len_field: &'static str,
        field: &'static str,
    ) -> Result<Result<&'a str, &'static str>, CdrError> {
        let len = self.u32(len_field)? as usize;
        if len == 0 {
            return Ok(Err("length 0 (it must count the terminating NUL)"));
        }
        let raw = self.take(len, 1, field)?;
        let (text, nul) = raw.split_at(len - 1);
        if nul != [0] {
            return Ok(Err("no terminating NUL"));
        }
        Ok(std::str::from_utf8(text).map_err(|_| "not UTF-8"))
    }

    /// `header.stamp` and `header.frame_id` of a `std_msgs/Header`.
    pub(crate) fn header(&mut self) -> Result<(Time, &'a str), CdrError> {
        let sec = self.u32("header.stamp.sec")? as i32;
        let nanosec = self.u32("header.stamp.nanosec")?;
        let frame_id = self
            .string("header.frame_id length", "header.frame_id")?
            .map_err(|reason| CdrError::FrameId { reason })?;
        Ok((Time { sec, nanosec }, frame_id))
    }
}

/// Appends a `std_msgs/Header` (stamp, frame id) in little-endian CDR; `out`
/// holds the encapsulation header already.
pub(crate) fn put_header(out: &mut Vec<u8>, stamp: Time, frame_id: &str) {
    out.extend_from_slice(&stamp.sec.to_le_bytes());
    out.extend_from_slice(&stamp.nanosec.to_le_bytes());
    put_string(out, frame_id);
}

/// Appends a CDR string (aligned to 4 for its length).
pub(crate) fn put_string(out: &mut Vec<u8>, s: &str) {
    pad_to(out, 4);
    let len = u32::try_from(s.len() + 1).unwrap_or(u32::MAX);
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(s.as_bytes());
    out.push(0);
}

/// Pads `out` with zeros to a multiple of `align` relative to byte 4.
pub(crate) fn pad_to(out: &mut Vec<u8>, align: usize) {
    while !(out.len() - 4).is_multiple_of(align) {
        out.push(0);
    }
}

/// Decodes a CDR `sensor_msgs/msg/Imu` (header included). Never panics.
pub fn decode_imu(bytes: &[u8]) -> Result<Imu<'_>, CdrError> {
    let mut c = Cursor::open(bytes)?;
    let (stamp, frame_id) = c.header()?;
    let (sec, nanosec) = (stamp.sec, stamp.nanosec);
    Ok(Imu {
        stamp: Time { sec, nanosec },
        frame_id,
        orientation: c.f64s("orientation")?,
        orientation_covariance: c.f64s("orientation_covariance")?,
        angular_velocity: c.f64s("angular_velocity")?,
        angular_velocity_covariance: c.f64s("angular_velocity_covariance")?,
        linear_acceleration: c.f64s("linear_acceleration")?,
        linear_acceleration_covariance: c.f64s("linear_acceleration_covariance")?,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn sample(frame_id: &str) -> Imu<'_> {
        let f = |k: usize| -> f64 { 0.1 * k as f64 - 1.7 + 1e-9 * (k * k) as f64 };
        Imu {
            stamp: Time {
                sec: 1_700_000_123,
                nanosec: 456_789_012,
            },
            frame_id,
            orientation: [f(1), f(2), f(3), f(4)],
            orientation_covariance: std::array::from_fn(|i| f(10 + i)),
            angular_velocity: [f(20), f(21), f(22)],
            angular_velocity_covariance: std::array::from_fn(|i| f(30 + i)),
            linear_acceleration: [f(40), f(41), 9.80665],
            linear_acceleration_covariance: std::array::from_fn(|i| f(50 + i)),
        }
    }

    #[test]
    fn round_trip_with_padding_and_without() {
        let mut buf = Vec::new();
        for (frame, len) in [
            ("imu_link", 324),
            ("imu", 316),
            ("", 316),
            ("a-much-longer-frame", 332),
        ] {
            let msg = sample(frame);
            encode_imu(&msg, &mut buf);
            assert_eq!(buf.len(), len, "frame {frame:?}");
            assert_eq!(decode_imu(&buf).unwrap(), msg);
        }
    }

    #[test]
    fn layout_matches_the_rosbag2_offsets() {
        let mut buf = Vec::new();
        encode_imu(&sample("imu_link"), &mut buf);
        assert_eq!(&buf[..4], &CDR_LE_HEADER);
        assert_eq!(&buf[4..8], &1_700_000_123i32.to_le_bytes());
        assert_eq!(&buf[12..16], &9u32.to_le_bytes());
        assert_eq!(&buf[16..25], b"imu_link\0");
        assert_eq!(&buf[25..28], &[0, 0, 0]);
        // linear_acceleration.z at relative offset 224 + 16.
        assert_eq!(&buf[4 + 240..4 + 248], &9.80665f64.to_le_bytes());
    }

    /// A message laid out by hand from the offset table (NOTES-ipc-mcap §5),
    /// independent of the encoder: an oracle for the decoder.
    #[test]
    fn decodes_a_hand_laid_message() {
        let mut bytes = CDR_LE_HEADER.to_vec();
        bytes.extend_from_slice(&7i32.to_le_bytes());
        bytes.extend_from_slice(&5u32.to_le_bytes());
        bytes.extend_from_slice(&4u32.to_le_bytes());
        bytes.extend_from_slice(b"imu\0");
        for i in 0..37 {
            bytes.extend_from_slice(&f64::from(i).to_le_bytes());
        }
        let m = decode_imu(&bytes).unwrap();
        assert_eq!(m.stamp.to_ns(), Some(7_000_000_005));
        assert_eq!(m.frame_id, "imu");
        assert_eq!(m.orientation, [0.0, 1.0, 2.0, 3.0]);
        assert_eq!(m.angular_velocity, [13.0, 14.0, 15.0]);
        assert_eq!(m.linear_acceleration, [25.0, 26.0, 27.0]);
        assert_eq!(m.linear_acceleration_covariance[8], 36.0);
    }

    #[test]
    fn big_endian_decodes_too() {
        let mut bytes = vec![0, 0, 0, 0];
        bytes.extend_from_slice(&3i32.to_be_bytes());
        bytes.extend_from_slice(&9u32.to_be_bytes());
        bytes.extend_from_slice(&1u32.to_be_bytes());
        bytes.push(0);
        bytes.extend_from_slice(&[0; 3]);
        for i in 0..37 {
            bytes.extend_from_slice(&(f64::from(i) * 0.5).to_be_bytes());
        }
        let m = decode_imu(&bytes).unwrap();
        assert_eq!(m.stamp, Time { sec: 3, nanosec: 9 });
        assert_eq!(m.frame_id, "");
        assert_eq!(m.linear_acceleration, [12.5, 13.0, 13.5]);
    }

    #[test]
    fn every_truncation_is_an_error_naming_the_field() {
        let mut buf = Vec::new();
        encode_imu(&sample("imu_link"), &mut buf);
        for cut in 0..buf.len() {
            match decode_imu(&buf[..cut]) {
                Err(CdrError::TooShort { len, end, .. }) => {
                    assert_eq!(len as usize, cut);
                    assert!(end as usize > cut);
                }
                Err(CdrError::FrameId { .. }) => assert!((12..=25).contains(&cut)),
                other => panic!("cut at {cut}: {other:?}"),
            }
        }
        let err = decode_imu(&buf[..100]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "CDR message too short: orientation_covariance needs bytes 100..108, message has 100"
        );
    }

    #[test]
    fn bad_headers_and_strings_are_rejected() {
        let mut buf = Vec::new();
        encode_imu(&sample("imu_link"), &mut buf);
        let mut bad = buf.clone();
        bad[1] = 0x03;
        assert_eq!(
            decode_imu(&bad),
            Err(CdrError::Encapsulation { id: 0x0003 })
        );
        let mut bad = buf.clone();
        bad[24] = b'x'; // the NUL
        assert!(matches!(decode_imu(&bad), Err(CdrError::FrameId { .. })));
        let mut bad = buf.clone();
        bad[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(decode_imu(&bad), Err(CdrError::TooShort { .. })));
        let mut bad = buf.clone();
        bad[12..16].copy_from_slice(&0u32.to_le_bytes());
        assert!(matches!(decode_imu(&bad), Err(CdrError::FrameId { .. })));
        let mut bad = buf;
        bad[16] = 0xff;
        assert!(matches!(
            decode_imu(&bad),
            Err(CdrError::FrameId {
                reason: "not UTF-8"
            })
        ));
    }

    #[test]
    fn time_conversions() {
        assert_eq!(
            Time::from_ns(1_500_000_001),
            Some(Time {
                sec: 1,
                nanosec: 500_000_001
            })
        );
        assert_eq!(Time::from_ns(u64::MAX), None);
        assert_eq!(
            Time {
                sec: -1,
                nanosec: 0
            }
            .to_ns(),
            None
        );
        assert_eq!(
            Time {
                sec: 0,
                nanosec: 1_000_000_000
            }
            .to_ns(),
            None
        );
        let t = Time::from_ns(1_700_000_000_123_456_789).unwrap();
        assert_eq!(t.to_ns(), Some(1_700_000_000_123_456_789));
    }
}
