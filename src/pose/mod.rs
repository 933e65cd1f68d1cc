//! Poses as read from files, the conventions they are given in, and the pairing of a hand
//! stream with an eye stream into frames for calibration.

mod matrix;
mod pair;
mod read;
mod table;
mod text;
mod truth;
mod write;
mod yaml;

pub(crate) use matrix::isometry_from_rows;
pub(crate) use pair::check_time_units;
pub use pair::{Frames, Pairing, PairingMethod, interpolate_pose, pair_streams};
pub(crate) use read::BAG_AS_TEXT;
pub use read::{parse_file_text, parse_poses, parse_poses_with, read_poses, read_poses_with};
pub(crate) use text::finish;
pub use text::{
    AngleUnit, Format, MAX_FILE_BYTES, MAX_ROTATION_VECTOR, MAX_TIMESTAMP, MAX_TRANSLATION,
    PoseStream, QuatOrder, ReadOptions, Role, SCALE_LIMITS, StampedPose, check_scale, printable,
    read_bounded, read_bounded_bytes, read_bounded_to, read_text_file, text_from_bytes,
};
pub use truth::{
    length_unit, parse_truth, parse_truth_and_unit, read_truth, truth_from_json, truth_in_unit,
};
pub use write::{write_poses, write_samples};

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

/// Which way the hand poses in a file point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum HandConvention {
    /// Robot base (or tracker) ← gripper (or marker): OpenCV's `gripper2base`.
    #[default]
    BaseFromGripper,
    /// The inverse: gripper ← base.
    GripperFromBase,
}

impl HandConvention {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            HandConvention::BaseFromGripper => "base_from_gripper",
            HandConvention::GripperFromBase => "gripper_from_base",
        }
    }

    /// The other direction.
    pub fn inverted(self) -> HandConvention {
        match self {
            HandConvention::BaseFromGripper => HandConvention::GripperFromBase,
            HandConvention::GripperFromBase => HandConvention::BaseFromGripper,
        }
    }
}

/// Which way the eye poses in a file point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum EyeConvention {
    /// Camera ← calibration pattern: OpenCV's `target2cam`.
    #[default]
    CameraFromTarget,
    /// The inverse: pattern ← camera.
    TargetFromCamera,
}

impl EyeConvention {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            EyeConvention::CameraFromTarget => "camera_from_target",
            EyeConvention::TargetFromCamera => "target_from_camera",
        }
    }

    /// The other direction.
    pub fn inverted(self) -> EyeConvention {
        match self {
            EyeConvention::CameraFromTarget => EyeConvention::TargetFromCamera,
            EyeConvention::TargetFromCamera => EyeConvention::CameraFromTarget,
        }
    }
}

/// Where the camera is mounted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Setup {
    /// Camera on the gripper, pattern fixed in the world; the result is `gripper_from_camera`.
    #[default]
    EyeInHand,
    /// Camera fixed in the world, pattern on the gripper; the result is `base_from_camera`.
    EyeToHand,
}

impl Setup {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Setup::EyeInHand => "eye-in-hand",
            Setup::EyeToHand => "eye-to-hand",
        }
    }

    /// The name of the transform this setup solves for.
    pub fn result_name(self) -> &'static str {
        match self {
            Setup::EyeInHand => "gripper_from_camera",
            Setup::EyeToHand => "base_from_camera",
        }
    }

    /// The name of the inverse of the result.
    pub fn inverse_name(self) -> &'static str {
        match self {
            Setup::EyeInHand => "camera_from_gripper",
            Setup::EyeToHand => "camera_from_base",
        }
    }
}

/// The pose conventions of a pair of input files and the mounting of the camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct Conventions {
    /// Direction of the hand poses in the file.
    pub hand_poses: HandConvention,
    /// Direction of the eye poses in the file.
    pub eye_poses: EyeConvention,
    /// Camera on the gripper or fixed in the world.
    pub setup: Setup,
}

impl Conventions {
    /// Turns a hand pose as stored in the file into the `base_from_gripper` the pipeline works
    /// with. For eye-to-hand the roles of base and gripper swap, so that `A X = X B` holds with
    /// `X = base_from_camera` and the rest of the pipeline needs no special case.
    pub fn hand_to_internal(&self, pose: Isometry3<f64>) -> Isometry3<f64> {
        let base_from_gripper = match self.hand_poses {
            HandConvention::BaseFromGripper => pose,
            HandConvention::GripperFromBase => pose.inverse(),
        };
        match self.setup {
            Setup::EyeInHand => base_from_gripper,
            Setup::EyeToHand => base_from_gripper.inverse(),
        }
    }

    /// Turns an eye pose as stored in the file into `camera_from_target`.
    pub fn eye_to_internal(&self, pose: Isometry3<f64>) -> Isometry3<f64> {
        match self.eye_poses {
            EyeConvention::CameraFromTarget => pose,
            EyeConvention::TargetFromCamera => pose.inverse(),
        }
    }
}
