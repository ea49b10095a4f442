//! Wheel readings on `/joint_states` (`sensor_msgs/msg/JointState`): the
//! joint names we write, and how a JointState of any robot becomes a
//! [`WheelRecord`].
//!
//! **Order.** A wheel reading lists its sides or wheels left first
//! (DESIGN.md "Wheel service"): two entries are `[left, right]` (the two
//! sides of a skid-steer robot), four are `[front_left, front_right,
//! rear_left, rear_right]`, so an even index is a left wheel and an odd one a
//! right wheel. We write the joint names of [`wheel_joint_names`]
//! (`left_wheel`, `right_wheel`; `front_left_wheel`, `front_right_wheel`,
//! `rear_left_wheel`, `rear_right_wheel`; `wheel_0`… for 1 or 3).
//!
//! **Reading any robot's JointState.** The entries are put in that order by
//! name when the names say it ([`wheel_order`]): for 2 joints, one name
//! containing `left` and the other `right` (any case); for 4, each of
//! front-left, front-right, rear-left, rear-right named exactly once (`front`
//! or `rear`/`back`, and `left` or `right`). Otherwise the message order is
//! kept ([`WheelRecord::by_name`] says which). A JointState is refused
//! ([`WheelError`]) when it has no joint or more than [`MAX_WHEELS`], when a
//! non-empty `position`, `velocity` or `effort` has another length than
//! `name`, or when both `velocity` and `effort` are empty. Non-finite values
//! are kept as they are, like the IMU's: the consumer's checks count them
//! (the engine refuses such a reading), so that a replay sees what the live
//! daemon saw.

use crate::cdr::JointState;

/// Most wheels (or sides) a reading carries (as `terrain_msgs::WheelState`).
pub const MAX_WHEELS: usize = 4;

/// A wheel reading decoded from `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelRecord {
    /// `header.stamp`, ns: when the reading was taken.
    pub timestamp_ns: u64,
    /// MCAP log time, ns: when it was recorded.
    pub log_time_ns: u64,
    /// Velocity of each side or wheel (m/s or rad/s as the robot reports
    /// it), in the order of the module docs; entries past `n_wheels` are 0.
    pub velocity: [f64; MAX_WHEELS],
    /// Effort of each (motor current A, or torque N·m), same order.
    pub effort: [f64; MAX_WHEELS],
    /// Entries used, `1..=4`.
    pub n_wheels: u32,
    /// `velocity` was present in the message.
    pub velocity_valid: bool,
    /// `effort` was present in the message.
    pub effort_valid: bool,
    /// The order came from the joint names (else: the message order).
    pub by_name: bool,
}

/// Why a JointState is not a wheel reading.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum WheelError {
    /// No joint, or more than [`MAX_WHEELS`].
    #[error("{joints} joints in name; a wheel reading has 1..=4 (one per side or wheel)")]
    JointCount {
        /// Joints found.
        joints: u32,
    },
    /// A non-empty array has another length than `name`.
    #[error(
        "{field} has {len} entries but name has {joints} (each non-empty array has one per joint)"
    )]
    Length {
        /// The array (`position`, `velocity`, `effort`).
        field: &'static str,
        /// Its length.
        len: u32,
        /// Joints in `name`.
        joints: u32,
    },
    /// Neither velocity nor effort.
    #[error("velocity and effort are both empty; a wheel reading needs at least one")]
    Empty,
}

/// The joint names we write for `n` wheels (see the module docs); empty for
/// 0 or more than 4.
pub fn wheel_joint_names(n: usize) -> &'static [&'static str] {
    match n {
        1 => &["wheel_0"],
        2 => &["left_wheel", "right_wheel"],
        3 => &["wheel_0", "wheel_1", "wheel_2"],
        4 => &[
            "front_left_wheel",
            "front_right_wheel",
            "rear_left_wheel",
            "rear_right_wheel",
        ],
        _ => &[],
    }
}

/// Which side a name says, if exactly one.
fn side(name: &str) -> Option<usize> {
    let n = name.to_ascii_lowercase();
    match (n.contains("left"), n.contains("right")) {
        (true, false) => Some(0),
        (false, true) => Some(1),
        _ => None,
    }
}

/// Which axle a name says, if exactly one.
fn axle(name: &str) -> Option<usize> {
    let n = name.to_ascii_lowercase();
    match (
        n.contains("front"),
        n.contains("rear") || n.contains("back"),
    ) {
        (true, false) => Some(0),
        (false, true) => Some(1),
        _ => None,
    }
}

/// The message index of each output entry when the names say the order
/// (module docs), else `None`. `names` has at most 4 entries.
pub fn wheel_order<'a>(names: impl Iterator<Item = &'a str>) -> Option<[usize; MAX_WHEELS]> {
    let mut slot = [None::<usize>; MAX_WHEELS];
    let mut n = 0;
    let mut position = [usize::MAX; MAX_WHEELS];
    for (i, name) in names.enumerate() {
        if i >= MAX_WHEELS {
            return None;
        }
        n = i + 1;
        position[i] = side(name)?;
        slot[i] = axle(name);
    }
    let mut order = [usize::MAX; MAX_WHEELS];
    match n {
        2 => {
            // One left and one right.
            for i in 0..2 {
                order[position[i]] = i;
            }
        }
        4 => {
            for i in 0..4 {
                let a = slot[i]?;
                order[2 * a + position[i]] = i;
            }
        }
        _ => return None,
    }
    // Each output entry filled exactly once.
    order[..n].iter().all(|&i| i < n).then_some(order)
}

/// The wheel reading of a decoded JointState (module docs), with the given
/// times (`timestamp_ns` from its stamp, checked by the caller).
pub fn wheel_record(
    js: &JointState<'_>,
    timestamp_ns: u64,
    log_time_ns: u64,
) -> Result<WheelRecord, WheelError> {
    let joints = js.name.len();
    let count = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
    if joints == 0 || joints > MAX_WHEELS {
        return Err(WheelError::JointCount {
            joints: count(joints),
        });
    }
    for (field, len) in [
        ("position", js.position.len()),
        ("velocity", js.velocity.len()),
        ("effort", js.effort.len()),
    ] {
        if len != 0 && len != joints {
            return Err(WheelError::Length {
                field,
                len: count(len),
                joints: count(joints),
            });
        }
    }
    if js.velocity.is_empty() && js.effort.is_empty() {
        return Err(WheelError::Empty);
    }
    let by_name = wheel_order(js.name.iter());
    let order = by_name.unwrap_or([0, 1, 2, 3]);
    let mut r = WheelRecord {
        timestamp_ns,
        log_time_ns,
        velocity: [0.0; MAX_WHEELS],
        effort: [0.0; MAX_WHEELS],
        n_wheels: joints as u32,
        velocity_valid: !js.velocity.is_empty(),
        effort_valid: !js.effort.is_empty(),
        by_name: by_name.is_some(),
    };
    for (k, &i) in order.iter().take(joints).enumerate() {
        r.velocity[k] = js.velocity.get(i).unwrap_or(0.0);
        r.effort[k] = js.effort.get(i).unwrap_or(0.0);
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::cdr::{JointStateOut, Time, decode_joint_state, encode_joint_state};

    fn record(names: &[&str], v: &[f64], e: &[f64]) -> Result<WheelRecord, WheelError> {
        let mut buf = Vec::new();
        encode_joint_state(
            &JointStateOut {
                stamp: Time { sec: 1, nanosec: 0 },
                frame_id: "",
                name: names,
                position: &[],
                velocity: v,
                effort: e,
            },
            &mut buf,
        );
        wheel_record(&decode_joint_state(&buf).unwrap(), 1, 2)
    }

    #[test]
    fn our_names_map_back_to_their_own_order() {
        for n in 1..=4 {
            let names = wheel_joint_names(n);
            let v: Vec<f64> = (0..n).map(|i| i as f64 + 0.5).collect();
            let e: Vec<f64> = (0..n).map(|i| -(i as f64)).collect();
            let r = record(names, &v, &e).unwrap();
            assert_eq!(&r.velocity[..n], &v[..], "{names:?}");
            assert_eq!(&r.effort[..n], &e[..]);
            assert_eq!(r.by_name, n == 2 || n == 4, "{names:?}");
            assert!(r.velocity_valid && r.effort_valid);
        }
        assert!(wheel_joint_names(5).is_empty());
    }

    #[test]
    fn a_robots_names_set_the_order() {
        let r = record(&["RightWheelJoint", "LeftWheelJoint"], &[2.0, 1.0], &[]).unwrap();
        assert_eq!(&r.velocity[..2], &[1.0, 2.0]);
        assert!(r.by_name && r.velocity_valid && !r.effort_valid);
        let names = ["rear_right", "front_left", "back_left", "front_right"];
        let r = record(&names, &[4.0, 1.0, 3.0, 2.0], &[40.0, 10.0, 30.0, 20.0]).unwrap();
        assert_eq!(r.velocity, [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(r.effort, [10.0, 20.0, 30.0, 40.0]);
        // Names that do not say it: message order.
        for names in [
            &["wheel_a", "wheel_b"][..],
            &["left_1", "left_2"],
            &["left_right", "x"],
            &["front_left", "front_right", "rear_left", "left"],
        ] {
            let n = names.len();
            let v: Vec<f64> = (0..n).map(|i| i as f64).collect();
            let r = record(names, &v, &[]).unwrap();
            assert!(!r.by_name, "{names:?}");
            assert_eq!(&r.velocity[..n], &v[..]);
        }
    }

    #[test]
    fn malformed_joint_states_are_refused_naming_the_field() {
        let e = record(&[], &[], &[]).unwrap_err();
        assert_eq!(e, WheelError::JointCount { joints: 0 });
        let five = ["a", "b", "c", "d", "e"];
        let e = record(&five, &[0.0; 5], &[]).unwrap_err();
        assert!(e.to_string().contains("5 joints"), "{e}");
        let e = record(&["l", "r"], &[1.0], &[]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "velocity has 1 entries but name has 2 (each non-empty array has one per joint)"
        );
        let e = record(&["l", "r"], &[], &[1.0, 2.0, 3.0]).unwrap_err();
        assert!(matches!(
            e,
            WheelError::Length {
                field: "effort",
                ..
            }
        ));
        assert_eq!(
            record(&["l", "r"], &[], &[]).unwrap_err(),
            WheelError::Empty
        );
        // NaN is kept for the consumer's checks.
        let r = record(&["l", "r"], &[f64::NAN, 1.0], &[]).unwrap();
        assert!(r.velocity[0].is_nan());
    }
}
