//! Reading a 1 GB ROS 2 bag (issue 19): 37 s of a robot and a camera, /tf at 100 Hz, the
//! marker detector's /aruco/pose at 30 Hz and the camera's 640 × 480 RGB images at 30 Hz (the
//! bulk of the bytes, never decoded), in MCAP (uncompressed chunks, as `ros2 bag record` writes
//! them by default) and in SQLite 3. The bags are written once into target/bench-bags/ and
//! reused; docs/PERFORMANCE.md records the throughput and the peak memory of
//! `handeye calibrate --bag` on them (`/usr/bin/time -v`).

use std::path::{Path, PathBuf};
use std::time::Duration;

use byteorder::LittleEndian;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use handeye::bag::{Bag, Source};
use serde::Serialize;

#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Seconds recorded: 37 (1 GB) under `cargo bench`; 1 when `cargo test --all-targets` runs
/// the bench once as a test (criterion's test mode, without `--bench`), so that a test run
/// does not write gigabytes.
fn seconds() -> f64 {
    if std::env::args().any(|a| a == "--bench") {
        37.0
    } else {
        1.0
    }
}
const IMAGE_BYTES: usize = 640 * 480 * 3;

#[derive(Serialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

#[derive(Serialize)]
struct Header {
    stamp: Time,
    frame_id: String,
}

#[derive(Serialize)]
struct Vec3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize)]
struct Quat {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Serialize)]
struct TransformStamped {
    header: Header,
    child_frame_id: String,
    translation: Vec3,
    rotation: Quat,
}

#[derive(Serialize)]
struct TfMessage {
    transforms: Vec<TransformStamped>,
}

#[derive(Serialize)]
struct PoseStamped {
    header: Header,
    position: Vec3,
    orientation: Quat,
}

#[derive(Serialize)]
struct Image {
    header: Header,
    height: u32,
    width: u32,
    encoding: String,
    is_bigendian: u8,
    step: u32,
    data: serde_bytes_like::Bytes,
}

/// A byte sequence serialised as CDR's `sequence<uint8>` (length, then the bytes).
mod serde_bytes_like {
    pub struct Bytes(pub Vec<u8>);
    impl serde::Serialize for Bytes {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            s.serialize_bytes(&self.0)
        }
    }
}

fn cdr<T: Serialize>(value: &T) -> Vec<u8> {
    let mut out = vec![0, 1, 0, 0];
    out.extend(cdr_encoding::to_vec::<T, LittleEndian>(value).unwrap());
    out
}

fn header(t: f64, frame: &str) -> Header {
    let ns = (t * 1e9) as u64;
    Header {
        stamp: Time {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        },
        frame_id: frame.into(),
    }
}

fn quat(angle: f64) -> Quat {
    let (s, c) = (angle / 2.0).sin_cos();
    let n = (1.0f64 + 0.25 + 0.09).sqrt();
    Quat {
        x: s / n,
        y: 0.5 * s / n,
        z: 0.3 * s / n,
        w: c,
    }
}

/// The bag's messages in receive order: (topic index, receive ns, CDR bytes).
fn messages() -> impl Iterator<Item = (usize, u64, Vec<u8>)> {
    let start = 1_700_000_000.0;
    let mut noise = 0x2545_f491_4f6c_dd1du64;
    let mut image = vec![0u8; IMAGE_BYTES];
    let tf = (0..(seconds() * 100.0) as usize).map(move |k| {
        let t = start + k as f64 * 0.01;
        let message = TfMessage {
            transforms: vec![
                TransformStamped {
                    header: header(t, "base_link"),
                    child_frame_id: "link_3".into(),
                    translation: Vec3 {
                        x: 0.0,
                        y: 0.0,
                        z: 0.3,
                    },
                    rotation: quat((k as f64 * 0.013).sin()),
                },
                TransformStamped {
                    header: header(t, "link_3"),
                    child_frame_id: "tool0".into(),
                    translation: Vec3 {
                        x: 0.4,
                        y: 0.1,
                        z: 0.2,
                    },
                    rotation: quat((k as f64 * 0.007).cos()),
                },
            ],
        };
        (t, 1usize, cdr(&message))
    });
    let camera = (0..(seconds() * 30.0) as usize).flat_map(move |k| {
        let t = start + k as f64 / 30.0;
        let pose = PoseStamped {
            header: header(t, "camera_optical_frame"),
            position: Vec3 {
                x: 0.1,
                y: -0.05,
                z: 0.6 + 0.1 * (k as f64 * 0.05).sin(),
            },
            orientation: quat(0.5 * (k as f64 * 0.021).sin()),
        };
        // Pixels that do not compress: a camera's noise.
        for byte in image.iter_mut() {
            noise ^= noise << 13;
            noise ^= noise >> 7;
            noise ^= noise << 17;
            *byte = noise as u8;
        }
        let frame = Image {
            header: header(t, "camera_optical_frame"),
            height: 480,
            width: 640,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: 640 * 3,
            data: serde_bytes_like::Bytes(image.clone()),
        };
        [
            (t + 0.03, 2usize, cdr(&pose)),
            (t + 0.02, 3usize, cdr(&frame)),
        ]
    });
    let mut all: Vec<(f64, usize, Vec<u8>)> = tf.collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The images are made lazily: merged by time with the (small) tf messages.
    let mut tf = all.into_iter().peekable();
    let mut camera = camera.peekable();
    let statics = std::iter::once((
        0usize,
        (start * 1e9) as u64,
        cdr(&TfMessage {
            transforms: vec![TransformStamped {
                header: header(start, "world"),
                child_frame_id: "base_link".into(),
                translation: Vec3 {
                    x: 1.0,
                    y: 0.0,
                    z: 0.0,
                },
                rotation: quat(0.0),
            }],
        }),
    ));
    statics.chain(std::iter::from_fn(move || {
        let next_tf = tf.peek().map(|m| m.0);
        let next_camera = camera.peek().map(|m| m.0);
        let (t, topic, data) = match (next_tf, next_camera) {
            (Some(a), Some(b)) if a <= b => tf.next()?,
            (Some(_), None) => tf.next()?,
            (_, Some(_)) => camera.next()?,
            (None, None) => return None,
        };
        Some((topic, (t * 1e9) as u64, data))
    }))
}

const TOPICS: [(&str, &str); 4] = [
    ("/tf_static", "tf2_msgs/msg/TFMessage"),
    ("/tf", "tf2_msgs/msg/TFMessage"),
    ("/aruco/pose", "geometry_msgs/msg/PoseStamped"),
    ("/camera/image", "sensor_msgs/msg/Image"),
];

fn write_mcap(path: &Path) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut writer = mcap::WriteOptions::new()
        .compression(None)
        .profile("ros2")
        .create(file)
        .unwrap();
    let channels: Vec<u16> = TOPICS
        .iter()
        .map(|(topic, kind)| {
            let schema = writer.add_schema(kind, "ros2msg", b"").unwrap();
            writer
                .add_channel(schema, topic, "cdr", &Default::default())
                .unwrap()
        })
        .collect();
    for (sequence, (topic, ns, data)) in messages().enumerate() {
        let header = mcap::records::MessageHeader {
            channel_id: channels[topic],
            sequence: sequence as u32,
            log_time: ns,
            publish_time: ns,
        };
        writer.write_to_known_channel(&header, &data).unwrap();
    }
    writer.finish().unwrap();
}

fn write_sqlite(path: &Path) {
    let mut db = rusqlite::Connection::open(path).unwrap();
    db.execute_batch(
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
         serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL); \
         CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp \
         INTEGER NOT NULL, data BLOB NOT NULL); \
         CREATE INDEX timestamp_idx ON messages (timestamp ASC);",
    )
    .unwrap();
    let tx = db.transaction().unwrap();
    for (id, (topic, kind)) in TOPICS.iter().enumerate() {
        tx.execute(
            "INSERT INTO topics VALUES (?1, ?2, ?3, 'cdr', '')",
            rusqlite::params![id as i64 + 1, topic, kind],
        )
        .unwrap();
    }
    for (topic, ns, data) in messages() {
        tx.execute(
            "INSERT INTO messages (topic_id, timestamp, data) VALUES (?1, ?2, ?3)",
            rusqlite::params![topic as i64 + 1, ns as i64, data],
        )
        .unwrap();
    }
    tx.commit().unwrap();
}

/// The bench's bag in `storage`, written when it is not there yet.
fn bag(name: &str, write: fn(&Path)) -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-bags");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    if !path.exists() {
        let partial = dir.join(format!("{name}.partial"));
        let _ = std::fs::remove_file(&partial);
        write(&partial);
        std::fs::rename(&partial, &path).unwrap();
    }
    path
}

fn read(c: &mut Criterion) {
    let mut group = c.benchmark_group("bag");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(30));
    let hand = Source::Tf {
        parent: "base_link".into(),
        child: "tool0".into(),
    };
    let eye = Source::Topic("/aruco/pose".into());
    for (storage, write) in [("mcap", write_mcap as fn(&Path)), ("db3", write_sqlite)] {
        let name = format!("robot_{}s.{storage}", seconds());
        let path = bag(&name, write);
        let bag = Bag::open(&path).unwrap();
        let messages = bag.info(&mut |_, _| {}).unwrap().messages();
        // Messages walked per second (every message of the bag, the images skipped).
        group.throughput(Throughput::Elements(messages));
        group.bench_function(format!("read tf and a pose topic, {name}"), |b| {
            b.iter(|| {
                let read = bag.read(&hand, &eye, &mut |_, _| {}).unwrap();
                assert_eq!(read.eye.poses.len(), (seconds() * 30.0) as usize);
                read
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    // Criterion's plots need a system font this machine need not have.
    config = Criterion::default().without_plots();
    targets = read
}
criterion_main!(benches);
