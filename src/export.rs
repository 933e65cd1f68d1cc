//! X in the files robots load: a ROS 2 `static_transform_publisher` command and launch file, a
//! URDF joint, easy_handeye2's calibration file, OpenCV FileStorage YAML and a
//! TransformStamped in YAML. Each names the parent and child frames the user gives; ROS
//! formats are in metres, so they need the poses' length unit.

use nalgebra::{Isometry3, Matrix4};

use crate::error::{Error, Result};
use crate::pose::Setup;

/// A file format X can be written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `ros2 run tf2_ros static_transform_publisher …` with ROS 2's named arguments.
    Ros2Static,
    /// A Python launch file starting that publisher (what MoveIt 2's calibration writes).
    Ros2Launch,
    /// A URDF fixed `<joint>` with `<origin xyz rpy>`.
    Urdf,
    /// easy_handeye2's `.calib` YAML.
    EasyHandeye2,
    /// OpenCV FileStorage YAML: the 4 × 4 matrix, its rotation and translation.
    Opencv,
    /// geometry_msgs/TransformStamped in YAML, as `ros2 topic echo` prints it.
    Moveit,
}

impl Format {
    /// Every format, in the order they are offered.
    pub const ALL: [Format; 6] = [
        Format::Ros2Static,
        Format::Ros2Launch,
        Format::Urdf,
        Format::EasyHandeye2,
        Format::Opencv,
        Format::Moveit,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Format::Ros2Static => "ros2-static",
            Format::Ros2Launch => "ros2-launch",
            Format::Urdf => "urdf",
            Format::EasyHandeye2 => "easy-handeye2",
            Format::Opencv => "opencv",
            Format::Moveit => "moveit",
        }
    }

    /// What the format is, in a few words.
    pub fn describe(self) -> &'static str {
        match self {
            Format::Ros2Static => "a ROS 2 static_transform_publisher command",
            Format::Ros2Launch => "a ROS 2 Python launch file publishing X",
            Format::Urdf => "a URDF fixed joint with <origin xyz rpy>",
            Format::EasyHandeye2 => "easy_handeye2's calibration file",
            Format::Opencv => "OpenCV FileStorage YAML",
            Format::Moveit => "a TransformStamped in YAML",
        }
    }

    /// A file name for it.
    pub fn file_name(self) -> &'static str {
        match self {
            Format::Ros2Static => "handeye_tf.sh",
            Format::Ros2Launch => "handeye_tf.launch.py",
            Format::Urdf => "handeye_joint.urdf",
            Format::EasyHandeye2 => "handeye.calib",
            Format::Opencv => "handeye_opencv.yml",
            Format::Moveit => "handeye_tf.yaml",
        }
    }

    /// Whether the format holds metres (every ROS one); OpenCV's keeps the poses' unit.
    pub fn in_metres(self) -> bool {
        self != Format::Opencv
    }
}

/// Every exported file names what it holds with this, in its first lines: how handeye knows
/// its own exports when asked to replace a file.
pub const MARK: &str = "(handeye's ";

/// Exports are a few hundred bytes; a longer file is something else.
const MAX_EXPORT_BYTES: usize = 4096;

/// Whether `bytes` are a whole export of handeye's: short, with [`MARK`] in the first three
/// lines. A robot's URDF with an exported joint pasted into it is not one, and is not replaced.
pub fn is_export(bytes: &[u8]) -> bool {
    bytes.len() <= MAX_EXPORT_BYTES
        && String::from_utf8_lossy(bytes)
            .lines()
            .take(3)
            .any(|line| line.contains(MARK))
}

/// The longest frame name taken: tf's names are short paths.
pub const MAX_FRAME_NAME: usize = 256;

/// The frames X maps between: `parent_from_child` is X.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameNames {
    /// The frame X maps into.
    pub parent: String,
    /// The frame X maps from.
    pub child: String,
}

impl FrameNames {
    /// The names, checked: they go into shell commands, Python, XML and YAML, so only tf2's
    /// names are taken: ASCII letters, digits, `_`, `-` and `.` in segments joined by `/`, the
    /// first starting with a letter, digit or `_` (tf2 refuses a leading `/`; a leading `-`
    /// would be read as an option), no segment `.` or `..`, and no `--` (an XML comment cannot
    /// hold it).
    pub fn new(parent: &str, child: &str) -> Result<FrameNames> {
        check_name("parent", parent)?;
        check_name("child", child)?;
        if parent == child {
            return Err(Error::InvalidParameter(format!(
                "the parent and child frames are both {parent:?}: X maps between two different \
                 frames"
            )));
        }
        Ok(FrameNames {
            parent: parent.to_string(),
            child: child.to_string(),
        })
    }

    /// The frames X maps between when the user names none: the tool's own names for X
    /// (`gripper_from_camera`, `base_from_camera`).
    pub fn default_for(setup: Setup) -> FrameNames {
        let parent = match setup {
            Setup::EyeInHand => "gripper",
            Setup::EyeToHand => "base",
        };
        FrameNames {
            parent: parent.into(),
            child: "camera".into(),
        }
    }
}

/// Checks one frame name (`which`: "parent" or "child"), as [`FrameNames::new`] does.
pub fn check_name(which: &str, name: &str) -> Result<()> {
    match frame_name_problem(name) {
        Some(problem) => Err(Error::InvalidParameter(format!(
            "the {which} frame {name:?}: {problem}; a frame name is ASCII letters, digits, '_', \
             '-' and '.', in parts joined by '/', such as tool0 or robot1/camera_link"
        ))),
        None => Ok(()),
    }
}

/// What is wrong with a frame name, if anything (see [`FrameNames::new`]).
fn frame_name_problem(name: &str) -> Option<String> {
    let allowed = |c: char| c.is_ascii_alphanumeric() || "_-./".contains(c);
    if name.is_empty() {
        return Some("it is empty".into());
    }
    if name.len() > MAX_FRAME_NAME {
        return Some(format!("it is longer than {MAX_FRAME_NAME} characters"));
    }
    if let Some(c) = name.chars().find(|&c| !allowed(c)) {
        return Some(format!("{c:?} is not allowed"));
    }
    if !name.starts_with(|c: char| c.is_ascii_alphanumeric() || c == '_') {
        return Some("it must start with a letter, a digit or '_'".into());
    }
    if name.contains("--") {
        return Some("it holds \"--\"".into());
    }
    if name
        .split('/')
        .any(|part| part.is_empty() || part == "." || part == "..")
    {
        return Some("a part between '/' is empty, \".\" or \"..\"".into());
    }
    None
}

/// The launch file's node name: one per frame pair, so that two exported launch files run side by
/// side; ROS node names hold only letters, digits and '_'.
fn node_name(parent: &str, child: &str) -> String {
    let plain = |name: &str| -> String {
        name.chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect()
    };
    format!("handeye_{}_to_{}", plain(parent), plain(child))
}

/// What a writer needs besides X.
#[derive(Debug, Clone)]
pub struct Target {
    /// Where the camera is, which decides what X is (`Setup::result_name`).
    pub setup: Setup,
    /// The poses' length unit ("m", "mm"), `None` when unknown.
    pub unit: Option<&'static str>,
    /// The frames the file names.
    pub frames: FrameNames,
}

/// The poses' units per metre.
fn per_metre(unit: Option<&str>, format: Format) -> Result<f64> {
    match unit {
        Some("m") => Ok(1.0),
        Some("mm") => Ok(1000.0),
        other => Err(Error::InvalidParameter(format!(
            "{} files hold metres, and the poses' length unit is {}: give --hand-units and \
             --eye-units",
            format.name(),
            other.map_or("not known".to_string(), |u| format!("{u:?}"))
        ))),
    }
}

/// A number as every reader takes it as a float: the shortest decimal that reads back to the
/// same f64, never in exponent form (PyYAML reads `1e-07` as a string) and always with a point
/// (rclpy refuses an integer where a message field is a float).
fn number(v: f64) -> String {
    let text = format!("{v}");
    if text.contains('.') {
        text
    } else {
        format!("{text}.0")
    }
}

/// Whether X can be written in `format` for `target`: a ROS format needs the poses' unit.
pub fn check(format: Format, target: &Target) -> Result<()> {
    if format.in_metres() {
        per_metre(target.unit, format)?;
    }
    Ok(())
}

/// X written in `format`. `x` is `parent_from_child`, in the poses' unit.
pub fn write(format: Format, x: &Isometry3<f64>, target: &Target) -> Result<String> {
    let finite = x.translation.vector.iter().all(|v| v.is_finite())
        && x.rotation.coords.iter().all(|v| v.is_finite());
    if !finite {
        return Err(Error::InvalidParameter(
            "X is not finite: there is nothing to export".into(),
        ));
    }
    // Divided rather than multiplied by 1e-3, which is not exact: 95.28907 mm is then written
    // 0.09528907 m, not 0.09528907000000001.
    let divisor = if format.in_metres() {
        per_metre(target.unit, format)?
    } else {
        1.0
    };
    let t = (x.translation.vector / divisor).map(number);
    let q = x.rotation.into_inner().coords.map(number);
    let (parent, child) = (&target.frames.parent, &target.frames.child);
    let unit = if format.in_metres() {
        "m"
    } else {
        target.unit.unwrap_or("the poses' unit")
    };
    let about = format!(
        "{parent}_from_{child} {MARK}{}), translation in {unit}",
        target.setup.result_name()
    );
    let arguments = [
        ("--x", &t.x),
        ("--y", &t.y),
        ("--z", &t.z),
        ("--qx", &q.x),
        ("--qy", &q.y),
        ("--qz", &q.z),
        ("--qw", &q.w),
        ("--frame-id", parent),
        ("--child-frame-id", child),
    ];
    let transform = |indent: &str| {
        vec![
            format!("{indent}translation:"),
            format!("{indent}  x: {}", t.x),
            format!("{indent}  y: {}", t.y),
            format!("{indent}  z: {}", t.z),
            format!("{indent}rotation:"),
            format!("{indent}  x: {}", q.x),
            format!("{indent}  y: {}", q.y),
            format!("{indent}  z: {}", q.z),
            format!("{indent}  w: {}", q.w),
        ]
    };
    let lines: Vec<String> = match format {
        Format::Ros2Static => {
            let mut line = String::from("ros2 run tf2_ros static_transform_publisher");
            for (flag, value) in arguments {
                line.push_str(&format!(" {flag} {value}"));
            }
            vec![format!("# {about}"), line]
        }
        Format::Ros2Launch => {
            let mut lines = vec![
                format!("\"\"\"Publishes the hand-eye calibration: {about}.\"\"\""),
                "from launch import LaunchDescription".into(),
                "from launch_ros.actions import Node".into(),
                String::new(),
                String::new(),
                "def generate_launch_description():".into(),
                "    return LaunchDescription([".into(),
                "        Node(".into(),
                "            package=\"tf2_ros\",".into(),
                "            executable=\"static_transform_publisher\",".into(),
                format!("            name=\"{}\",", node_name(parent, child)),
                "            arguments=[".into(),
            ];
            for (flag, value) in arguments {
                lines.push(format!("                \"{flag}\", \"{value}\","));
            }
            lines.extend(["            ],", "        ),", "    ])"].map(String::from));
            lines
        }
        Format::Urdf => {
            let (roll, pitch, yaw) = x.rotation.euler_angles();
            let [roll, pitch, yaw] = [roll, pitch, yaw].map(number);
            vec![
                format!(
                    "<!-- {about}; rpy: roll about x, then pitch about y, then yaw about z, fixed axes -->"
                ),
                format!("<joint name=\"{parent}_to_{child}\" type=\"fixed\">"),
                format!("  <parent link=\"{parent}\"/>"),
                format!("  <child link=\"{child}\"/>"),
                format!(
                    "  <origin xyz=\"{} {} {}\" rpy=\"{roll} {pitch} {yaw}\"/>",
                    t.x, t.y, t.z
                ),
                "</joint>".into(),
            ]
        }
        Format::EasyHandeye2 => {
            // easy_handeye2 publishes the transform from the effector (eye-in-hand) or the
            // robot's base (eye-on-base) to the tracking system's base, the camera; it reads
            // the other two frames only while sampling.
            let (kind, base, effector, placeholder) = match target.setup {
                Setup::EyeInHand => ("eye_in_hand", "base", parent.as_str(), "robot_base_frame"),
                Setup::EyeToHand => (
                    "eye_on_base",
                    parent.as_str(),
                    "gripper",
                    "robot_effector_frame",
                ),
            };
            let mut lines = vec![
                format!("# {about}"),
                format!(
                    "# {placeholder} and tracking_marker_frame are placeholders: easy_handeye2 \
                     reads them only while sampling"
                ),
                "parameters:".into(),
                "  name: handeye".into(),
                format!("  calibration_type: {kind}"),
                format!("  robot_base_frame: \"{base}\""),
                format!("  robot_effector_frame: \"{effector}\""),
                format!("  tracking_base_frame: \"{child}\""),
                "  tracking_marker_frame: \"marker\"".into(),
                "  freehand_robot_movement: true".into(),
                "  move_group_namespace: /".into(),
                "  move_group: manipulator".into(),
                "transform:".into(),
            ];
            lines.extend(transform("  "));
            lines
        }
        Format::Opencv => {
            let m: Matrix4<f64> = x.to_homogeneous();
            let matrix = |rows: usize, cols: usize, value: &dyn Fn(usize, usize) -> String| {
                let data: Vec<String> = (0..rows)
                    .flat_map(|i| (0..cols).map(move |j| (i, j)))
                    .map(|(i, j)| value(i, j))
                    .collect();
                [
                    format!("   rows: {rows}"),
                    format!("   cols: {cols}"),
                    "   dt: d".into(),
                    format!("   data: [ {} ]", data.join(", ")),
                ]
            };
            let mut lines = vec![
                "%YAML:1.0".into(),
                "---".into(),
                format!("# {about}"),
                // Frame names may hold '/' and '.', which FileStorage's keys may not.
                format!("parent_frame: \"{parent}\""),
                format!("child_frame: \"{child}\""),
                format!("{}: !!opencv-matrix", target.setup.result_name()),
            ];
            lines.extend(matrix(4, 4, &|i, j| number(m[(i, j)])));
            lines.push("rotation: !!opencv-matrix".into());
            lines.extend(matrix(3, 3, &|i, j| number(m[(i, j)])));
            lines.push("translation: !!opencv-matrix".into());
            lines.extend(matrix(3, 1, &|i, _| number(m[(i, 3)])));
            lines.push(format!("translation_unit: \"{unit}\""));
            lines
        }
        Format::Moveit => {
            let mut lines = vec![
                format!("# {about}"),
                "header:".into(),
                format!("  frame_id: \"{parent}\""),
                format!("child_frame_id: \"{child}\""),
                "transform:".into(),
            ];
            lines.extend(transform("  "));
            lines
        }
    };
    Ok(lines.join("\n") + "\n")
}
