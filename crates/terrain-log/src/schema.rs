//! Topics, schema names and schema texts of the channels we write.

/// Default topic of the IMU channel (the usual ROS 2 name).
pub const IMU_TOPIC: &str = "/imu/data";
/// Window features (JSON, [`crate::FeaturesRecord`]).
pub const FEATURES_TOPIC: &str = "/terrain/features";
/// Terrain estimates (JSON, [`crate::EstimateRecord`]).
pub const ESTIMATE_TOPIC: &str = "/terrain/estimate";
/// Daemon status (JSON, [`crate::StatusRecord`]).
pub const STATUS_TOPIC: &str = "/terrain/status";
/// Terrain labels (JSON, [`crate::LabelRecord`]).
pub const LABEL_TOPIC: &str = "/terrain/label";
/// Cluster assignments (JSON, [`crate::ClusterRecord`]).
pub const CLUSTER_TOPIC: &str = "/terrain/cluster";
/// Default topic of the wheel channel (the ROS 2 convention for joint states).
pub const WHEEL_TOPIC: &str = "/joint_states";

/// Schema name of the IMU channel.
pub const IMU_SCHEMA_NAME: &str = "sensor_msgs/msg/Imu";
/// Schema name of the wheel channel.
pub const JOINT_STATE_SCHEMA_NAME: &str = "sensor_msgs/msg/JointState";
/// Schema encoding of the IMU and wheel channels.
pub const ROS2MSG_ENCODING: &str = "ros2msg";
/// Message encoding of the IMU and wheel channels.
pub const CDR_ENCODING: &str = "cdr";
/// Schema encoding of the JSON channels.
pub const JSONSCHEMA_ENCODING: &str = "jsonschema";
/// Message encoding of the JSON channels.
pub const JSON_ENCODING: &str = "json";
/// MCAP profile of our files (the rosbag2 one, so ROS 2 tools accept them).
pub const PROFILE: &str = "ros2";

/// The `std_msgs/Header` and `builtin_interfaces/Time` dependency texts, the
/// tail of every schema that has a header (as rosbag2 appends them).
macro_rules! header_dependencies {
    () => {
        "\
================================================================================
MSG: std_msgs/Header
# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id

================================================================================
MSG: builtin_interfaces/Time
# This message communicates ROS Time defined here:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 1e9), to be added to the seconds component.
# e.g.
# The time -1.7 seconds is represented as {sec: -2, nanosec: 3e8}
# The time 1.7 seconds is represented as {sec: 1, nanosec: 7e8}
uint32 nanosec
"
    };
}

/// The complete `ros2msg` definition of `sensor_msgs/msg/Imu` as rosbag2's
/// `LocalMessageDefinitionSource` builds it: the `.msg` file text, then each
/// dependency (sorted by name, depth first, each once) after a line of 80 `=`
/// and `MSG: <type>`. The texts are those of ROS 2 common_interfaces and
/// rcl_interfaces as installed with Humble and Jazzy.
pub const IMU_SCHEMA_TEXT: &str = concat!(
    "\
# This is a message to hold data from an IMU (Inertial Measurement Unit)
#
# Accelerations should be in m/s^2 (not in g's), and rotational velocity should be in rad/sec
#
# If the covariance of the measurement is known, it should be filled in (if all you know is the
# variance of each measurement, e.g. from the datasheet, just put those along the diagonal)
# A covariance matrix of all zeros will be interpreted as \"covariance unknown\", and to use the
# data a covariance will have to be assumed or gotten from some other source
#
# If you have no estimate for one of the data elements (e.g. your IMU doesn't produce an
# orientation estimate), please set element 0 of the associated covariance matrix to -1
# If you are interpreting this message, please check for a value of -1 in the first element of each
# covariance matrix, and disregard the associated estimate.

std_msgs/Header header

geometry_msgs/Quaternion orientation
float64[9] orientation_covariance # Row major about x, y, z axes

geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance # Row major about x, y, z axes

geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance # Row major x, y z

================================================================================
MSG: geometry_msgs/Quaternion
# This represents an orientation in free space in quaternion form.

float64 x 0
float64 y 0
float64 z 0
float64 w 1

================================================================================
MSG: geometry_msgs/Vector3
# This represents a vector in free space.

# This is semantically different than a point.
# A vector is always anchored at the origin.
# When a transform is applied to a vector, only the rotational component is applied.

float64 x
float64 y
float64 z

",
    header_dependencies!()
);

/// The complete `ros2msg` definition of `sensor_msgs/msg/JointState` as
/// rosbag2 builds it (see [`IMU_SCHEMA_TEXT`]): the `.msg` text of ROS 2
/// common_interfaces, then `std_msgs/Header` and `builtin_interfaces/Time`.
pub const JOINT_STATE_SCHEMA_TEXT: &str = concat!(
    "\
# This is a message that holds data to describe the state of a set of torque controlled joints.
#
# The state of each joint (revolute or prismatic) is defined by:
#  * the position of the joint (rad or m),
#  * the velocity of the joint (rad/s or m/s) and
#  * the effort that is applied in the joint (Nm or N).
#
# Each joint is uniquely identified by its name
# The header specifies the time at which the joint states were recorded. All the joint states
# in one message have to be recorded at the same time.
#
# This message consists of a multiple arrays, one for each part of the joint state.
# The goal is to make each of the fields optional. When e.g. your joints have no
# effort associated with them, you can leave the effort array empty.
#
# All arrays in this message should have the same size, or be empty.
# This is the only way to uniquely associate the joint name with the correct
# states.

std_msgs/Header header

string[] name
float64[] position
float64[] velocity
float64[] effort

",
    header_dependencies!()
);

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn imu_schema_has_the_rosbag2_structure() {
        let parts: Vec<&str> = IMU_SCHEMA_TEXT
            .split(&format!("\n{}\n", "=".repeat(80)))
            .collect();
        let names: Vec<&str> = parts[1..]
            .iter()
            .map(|p| p.lines().next().unwrap())
            .collect();
        assert_eq!(
            names,
            [
                "MSG: geometry_msgs/Quaternion",
                "MSG: geometry_msgs/Vector3",
                "MSG: std_msgs/Header",
                "MSG: builtin_interfaces/Time"
            ]
        );
        // Each .msg file ends with a newline, so a blank line precedes each delimiter.
        assert!(parts[..4].iter().all(|p| p.ends_with('\n')));
        assert!(IMU_SCHEMA_TEXT.ends_with("uint32 nanosec\n"));
    }

    #[test]
    fn joint_state_schema_has_the_rosbag2_structure() {
        let parts: Vec<&str> = JOINT_STATE_SCHEMA_TEXT
            .split(&format!("\n{}\n", "=".repeat(80)))
            .collect();
        let names: Vec<&str> = parts[1..]
            .iter()
            .map(|p| p.lines().next().unwrap())
            .collect();
        assert_eq!(
            names,
            ["MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]
        );
        assert!(parts[0].ends_with("float64[] effort\n"));
        assert!(
            IMU_SCHEMA_TEXT.ends_with(parts[1..].join(&format!("\n{}\n", "=".repeat(80))).as_str())
        );
    }
}
