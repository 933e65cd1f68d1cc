//! The ROS 2 messages handeye reads from a bag, decoded from their CDR bytes with
//! `cdr-encoding` (serde): tf2's `TFMessage`, geometry_msgs' `PoseStamped`,
//! `PoseWithCovarianceStamped` and `TransformStamped`, and nav_msgs' `Odometry`. Only the
//! leading fields a pose needs are declared; CDR lays fields out in order, so the covariances
//! and twists after them are never read.

use byteorder::{BigEndian, LittleEndian};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;

/// The message types that carry a pose, by their ROS 2 names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `tf2_msgs/msg/TFMessage`: the transforms on `/tf` and `/tf_static`.
    TfMessage,
    /// `geometry_msgs/msg/PoseStamped`.
    PoseStamped,
    /// `geometry_msgs/msg/PoseWithCovarianceStamped`.
    PoseWithCovarianceStamped,
    /// `geometry_msgs/msg/TransformStamped`.
    TransformStamped,
    /// `nav_msgs/msg/Odometry`.
    Odometry,
}

impl Kind {
    /// Every kind, for messages that list them.
    pub const ALL: [Kind; 5] = [
        Kind::TfMessage,
        Kind::PoseStamped,
        Kind::PoseWithCovarianceStamped,
        Kind::TransformStamped,
        Kind::Odometry,
    ];

    /// The ROS 2 type name.
    pub fn name(self) -> &'static str {
        match self {
            Kind::TfMessage => "tf2_msgs/msg/TFMessage",
            Kind::PoseStamped => "geometry_msgs/msg/PoseStamped",
            Kind::PoseWithCovarianceStamped => "geometry_msgs/msg/PoseWithCovarianceStamped",
            Kind::TransformStamped => "geometry_msgs/msg/TransformStamped",
            Kind::Odometry => "nav_msgs/msg/Odometry",
        }
    }

    /// The kind of a type name as bags write it (`pkg/msg/Name`, or ROS 1 style `pkg/Name`).
    pub fn of(type_name: &str) -> Option<Kind> {
        let short = type_name.replace("/msg/", "/");
        Kind::ALL
            .into_iter()
            .find(|k| k.name().replace("/msg/", "/") == short)
    }
}

/// One pose a message holds: `parent_from_child` at the header's stamp.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// The header's stamp, seconds since the epoch of the recording's clock.
    pub stamp_s: f64,
    /// Whether the header's stamp was zero (a publisher that does not stamp).
    pub unstamped: bool,
    /// `header.frame_id`.
    pub parent: String,
    /// `child_frame_id`, empty for the pose messages, which have none.
    pub child: String,
    /// The translation as published, metres.
    pub translation: [f64; 3],
    /// The quaternion as published, `x y z w`, not yet checked to be a unit.
    pub rotation: [f64; 4],
}

impl Sample {
    /// The pose, or why it is none: a quaternion far from unit length (all zero from a
    /// publisher that filled nothing in), or numbers that are not finite.
    pub fn pose(&self) -> std::result::Result<Isometry3<f64>, String> {
        let [x, y, z, w] = self.rotation;
        let q = Quaternion::new(w, x, y, z);
        let norm = q.norm();
        if !norm.is_finite() || (norm - 1.0).abs() > 1e-3 {
            return Err(format!(
                "its quaternion (x y z w) = ({x} {y} {z} {w}) is not a rotation"
            ));
        }
        let t = Vector3::from(self.translation);
        if !t
            .iter()
            .all(|v| v.is_finite() && v.abs() <= crate::pose::MAX_TRANSLATION)
        {
            return Err(format!(
                "its translation ({} {} {}) is not a position",
                t.x, t.y, t.z
            ));
        }
        Ok(Isometry3::from_parts(
            Translation3::from(t),
            UnitQuaternion::from_quaternion(q),
        ))
    }
}

#[derive(Deserialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

#[derive(Deserialize)]
struct Header {
    stamp: Time,
    frame_id: String,
}

#[derive(Deserialize)]
struct Vec3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Deserialize)]
struct Quat {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Deserialize)]
struct Transform {
    translation: Vec3,
    rotation: Quat,
}

#[derive(Deserialize)]
struct TransformStamped {
    header: Header,
    child_frame_id: String,
    transform: Transform,
}

#[derive(Deserialize)]
struct TfMessage {
    transforms: Vec<TransformStamped>,
}

#[derive(Deserialize)]
struct Pose {
    position: Vec3,
    orientation: Quat,
}

/// `PoseStamped`, and the leading fields of `PoseWithCovarianceStamped` (whose
/// `PoseWithCovariance` starts with its pose).
#[derive(Deserialize)]
struct PoseStamped {
    header: Header,
    pose: Pose,
}

/// The leading fields of `Odometry` (its `PoseWithCovariance` starts with the pose).
#[derive(Deserialize)]
struct Odometry {
    header: Header,
    child_frame_id: String,
    pose: Pose,
}

fn sample(header: Header, child: String, translation: Vec3, rotation: Quat) -> Sample {
    let Time { sec, nanosec } = header.stamp;
    Sample {
        stamp_s: f64::from(sec) + f64::from(nanosec) * 1e-9,
        unstamped: sec == 0 && nanosec == 0,
        parent: header.frame_id,
        child,
        translation: [translation.x, translation.y, translation.z],
        rotation: [rotation.x, rotation.y, rotation.z, rotation.w],
    }
}

fn from_transform(t: TransformStamped) -> Sample {
    sample(
        t.header,
        t.child_frame_id,
        t.transform.translation,
        t.transform.rotation,
    )
}

/// Decodes one serialised message (with its 4-byte encapsulation header) into the poses it
/// holds, or says why it cannot.
pub fn decode(kind: Kind, data: &[u8]) -> std::result::Result<Vec<Sample>, String> {
    let Some((header, body)) = data.split_first_chunk::<4>() else {
        return Err(format!(
            "{} bytes are no CDR message (it starts with a 4-byte header)",
            data.len()
        ));
    };
    // Alignment counts from the end of the encapsulation header, so the body is decoded alone.
    match header[..2] {
        [0, 1] => decode_body::<LittleEndian>(kind, body),
        [0, 0] => decode_body::<BigEndian>(kind, body),
        [a, b] => Err(format!(
            "its encapsulation {a:#04x}{b:02x} is not plain CDR (0x0000 or 0x0001): XCDR2 and \
             other encodings are not read; record with the default rmw (Fast DDS or Cyclone DDS)"
        )),
        _ => Err("no encapsulation header".into()),
    }
}

fn decode_body<B: byteorder::ByteOrder>(
    kind: Kind,
    body: &[u8],
) -> std::result::Result<Vec<Sample>, String> {
    fn read<'de, T: Deserialize<'de>, B: byteorder::ByteOrder>(
        body: &'de [u8],
        kind: Kind,
    ) -> std::result::Result<T, String> {
        cdr_encoding::from_bytes::<T, B>(body)
            .map(|(value, _)| value)
            .map_err(|e| format!("is not a {}: {e}", kind.name()))
    }
    Ok(match kind {
        Kind::TfMessage => read::<TfMessage, B>(body, kind)?
            .transforms
            .into_iter()
            .map(from_transform)
            .collect(),
        Kind::TransformStamped => vec![from_transform(read::<TransformStamped, B>(body, kind)?)],
        Kind::PoseStamped | Kind::PoseWithCovarianceStamped => {
            let p = read::<PoseStamped, B>(body, kind)?;
            vec![sample(
                p.header,
                String::new(),
                p.pose.position,
                p.pose.orientation,
            )]
        }
        Kind::Odometry => {
            let o = read::<Odometry, B>(body, kind)?;
            vec![sample(
                o.header,
                o.child_frame_id,
                o.pose.position,
                o.pose.orientation,
            )]
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `geometry_msgs/msg/PoseStamped` as rosbags 0.11.9 serialises it (little endian):
    /// stamp 1700000000.5 s, frame "cam", position (1, -2, 0.5), orientation (0 0 0.6 0.8).
    const POSE_STAMPED: &[u8] = &[
        0x00, 0x01, 0x00, 0x00, // encapsulation: CDR little endian
        0x00, 0xf1, 0x53, 0x65, // sec = 1700000000
        0x00, 0x65, 0xcd, 0x1d, // nanosec = 500000000
        0x04, 0x00, 0x00, 0x00, b'c', b'a', b'm', 0x00, // frame_id "cam" with its NUL
        0, 0, 0, 0, 0, 0, 0xf0, 0x3f, // x = 1
        0, 0, 0, 0, 0, 0, 0x00, 0xc0, // y = -2
        0, 0, 0, 0, 0, 0, 0xe0, 0x3f, // z = 0.5
        0, 0, 0, 0, 0, 0, 0, 0, // qx = 0
        0, 0, 0, 0, 0, 0, 0, 0, // qy = 0
        0x33, 0x33, 0x33, 0x33, 0x33, 0x33, 0xe3, 0x3f, // qz = 0.6
        0x9a, 0x99, 0x99, 0x99, 0x99, 0x99, 0xe9, 0x3f, // qw = 0.8
    ];

    #[test]
    fn a_pose_stamped_decodes_to_its_numbers() {
        let samples = decode(Kind::PoseStamped, POSE_STAMPED).unwrap();
        assert_eq!(samples.len(), 1);
        let s = &samples[0];
        assert_eq!(s.stamp_s, 1_700_000_000.5);
        assert_eq!(s.parent, "cam");
        assert_eq!(s.child, "");
        assert_eq!(s.translation, [1.0, -2.0, 0.5]);
        assert_eq!(s.rotation, [0.0, 0.0, 0.6, 0.8]);
        let pose = s.pose().unwrap();
        assert!((pose.rotation.angle() - 2.0 * 0.6f64.atan2(0.8)).abs() < 1e-12);
    }

    #[test]
    fn cut_and_foreign_bytes_are_errors_not_panics() {
        for n in 0..POSE_STAMPED.len() {
            assert!(
                decode(Kind::PoseStamped, &POSE_STAMPED[..n]).is_err(),
                "{n} bytes"
            );
        }
        let mut xcdr2 = POSE_STAMPED.to_vec();
        xcdr2[1] = 0x07;
        let e = decode(Kind::PoseStamped, &xcdr2).unwrap_err();
        assert!(e.contains("XCDR2"), "{e}");
        // A TFMessage claiming four billion transforms in a few bytes.
        let huge = [0, 1, 0, 0, 0xff, 0xff, 0xff, 0xff, 0, 0, 0, 0];
        assert!(decode(Kind::TfMessage, &huge).is_err());
    }

    #[test]
    fn a_zero_quaternion_is_no_pose() {
        let mut s = decode(Kind::PoseStamped, POSE_STAMPED).unwrap().remove(0);
        s.rotation = [0.0; 4];
        assert!(s.pose().unwrap_err().contains("not a rotation"));
    }

    #[test]
    fn type_names_are_found_in_both_spellings() {
        assert_eq!(Kind::of("tf2_msgs/msg/TFMessage"), Some(Kind::TfMessage));
        assert_eq!(Kind::of("nav_msgs/Odometry"), Some(Kind::Odometry));
        assert_eq!(Kind::of("sensor_msgs/msg/Image"), None);
    }
}
