//! The two storages of rosbag2: MCAP (the default since Iron; Foxglove's `mcap` crate, read as
//! a stream of records so that memory holds one chunk, not the file) and SQLite 3 (the default
//! in Humble; `rusqlite` with its bundled SQLite, opened read-only). Both are walked the same
//! way: every message of the wanted topics is handed to the caller with its receive time.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// How a bag's messages are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    /// MCAP files (`.mcap`).
    Mcap,
    /// SQLite 3 databases (`.db3`).
    Sqlite,
}

impl Storage {
    /// The name rosbag2 gives the storage (`storage_identifier`).
    pub fn name(self) -> &'static str {
        match self {
            Storage::Mcap => "mcap",
            Storage::Sqlite => "sqlite3",
        }
    }

    /// The storage a file's first bytes announce.
    pub fn of_bytes(start: &[u8]) -> Option<Storage> {
        if start.starts_with(mcap::MAGIC) {
            Some(Storage::Mcap)
        } else if start.starts_with(b"SQLite format 3\0") {
            Some(Storage::Sqlite)
        } else {
            None
        }
    }

    /// The storage of a file, from its first bytes.
    pub fn of_file(path: &Path) -> Option<Storage> {
        // Only a regular file is opened: a FIFO would block until a writer comes.
        if !std::fs::metadata(path).is_ok_and(|m| m.is_file()) {
            return None;
        }
        let mut start = [0u8; 16];
        let mut file = std::fs::File::open(path).ok()?;
        let mut read = 0;
        while read < start.len() {
            match file.read(start.get_mut(read..)?) {
                Ok(0) | Err(_) => break,
                Ok(n) => read += n,
            }
        }
        Storage::of_bytes(start.get(..read)?)
    }
}

/// A topic as the bag declares it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topic {
    /// Its name, such as `/tf`.
    pub name: String,
    /// Its message type, such as `tf2_msgs/msg/TFMessage`.
    pub type_name: String,
    /// The serialisation, `cdr` for ROS 2.
    pub encoding: String,
}

/// How many messages a topic had and when (receive times, nanoseconds).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Count {
    /// Messages.
    pub messages: u64,
    /// The first receive time.
    pub first_ns: u64,
    /// The last receive time.
    pub last_ns: u64,
}

impl Count {
    fn add(&mut self, ns: u64) {
        if self.messages == 0 {
            self.first_ns = ns;
            self.last_ns = ns;
        }
        self.first_ns = self.first_ns.min(ns);
        self.last_ns = self.last_ns.max(ns);
        self.messages += 1;
    }
}

/// What a walk through the bag found besides the messages it handed on.
#[derive(Debug, Default)]
pub struct Walk {
    /// Every topic with its counts (all topics, wanted or not).
    pub topics: Vec<(Topic, Count)>,
    /// Where reading stopped early, when a file is damaged (a recording killed mid-write).
    pub damage: Vec<String>,
}

/// What a walk hands each wanted message to: its topic, receive time (ns) and bytes.
pub type Visit<'a> = dyn FnMut(&Topic, u64, &[u8]) -> Result<()> + 'a;

/// The longest MCAP record read (a chunk or a message, decompressed): a chunk of rosbag2 is
/// under 1 MiB unless told otherwise, and a 4K image is 25 MiB. It also bounds what a small
/// compressed chunk may unfold into.
pub const MAX_RECORD_BYTES: usize = 128 << 20;

/// Most topics in a bag: a robot's recording has tens to hundreds.
pub const MAX_TOPICS: usize = 10_000;

/// Walks the files of a bag in order. `want` says once per topic whether its messages are
/// needed; `visit` gets each such message with its receive time in nanoseconds; `progress`
/// gets the bytes (MCAP) or messages (SQLite) done out of the total.
pub fn walk(
    storage: Storage,
    files: &[PathBuf],
    want: &mut dyn FnMut(&Topic) -> bool,
    visit: &mut Visit<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Walk> {
    let mut walk = Walk::default();
    for file in files {
        let one = match storage {
            Storage::Mcap => walk_mcap(file, want, visit, progress)?,
            Storage::Sqlite => walk_sqlite(file, want, visit, progress)?,
        };
        if one.topics.len() > MAX_TOPICS {
            return Err(bag_error(
                file,
                format!(
                    "declares {} topics, more than the {MAX_TOPICS} handeye reads: no robot's \
                     recording has that many",
                    one.topics.len()
                ),
            ));
        }
        // Topics of split bags repeat in every file: their counts add up.
        for (topic, count) in one.topics {
            match walk.topics.iter_mut().find(|(t, _)| *t == topic) {
                Some((_, total)) => {
                    if count.messages > 0 {
                        if total.messages == 0 {
                            *total = count;
                        } else {
                            total.messages += count.messages;
                            total.first_ns = total.first_ns.min(count.first_ns);
                            total.last_ns = total.last_ns.max(count.last_ns);
                        }
                    }
                }
                None => walk.topics.push((topic, count)),
            }
        }
        walk.damage.extend(one.damage);
    }
    Ok(walk)
}

fn bag_error(path: &Path, message: impl Into<String>) -> Error {
    Error::Bag {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn walk_mcap(
    path: &Path,
    want: &mut dyn FnMut(&Topic) -> bool,
    visit: &mut Visit<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Walk> {
    use mcap::records::Record;
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let total = file.metadata().map_err(io)?.len();
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_record_length_limit(MAX_RECORD_BYTES)
            .with_validate_chunk_crcs(true),
    );
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    // Channel id → (topic, wanted, counts).
    let mut channels: BTreeMap<u16, (Topic, bool, Count)> = BTreeMap::new();
    let mut done = 0u64;
    let mut past_data = false;
    let mut damage = None;
    let mut last_progress = 0u64;
    while let Some(event) = reader.next_event() {
        let event = match event {
            Ok(event) => event,
            Err(e) => {
                damage = Some(e.to_string());
                break;
            }
        };
        match event {
            LinearReadEvent::ReadRequest(need) => {
                let n = file.read(reader.insert(need)).map_err(io)?;
                reader.notify_read(n);
                done += n as u64;
                if done - last_progress >= 4 << 20 || n == 0 {
                    last_progress = done;
                    progress(done, total);
                }
            }
            LinearReadEvent::Record { opcode, data } => {
                if opcode == mcap::records::op::DATA_END {
                    past_data = true;
                }
                if past_data {
                    continue;
                }
                let record = match mcap::parse_record(opcode, data) {
                    Ok(record) => record,
                    Err(e) => {
                        damage = Some(e.to_string());
                        break;
                    }
                };
                match record {
                    Record::Schema { header, .. } => {
                        schemas.insert(header.id, header.name);
                    }
                    Record::Channel(channel) => {
                        if channels.len() >= MAX_TOPICS {
                            return Err(bag_error(
                                path,
                                format!(
                                    "declares more than {MAX_TOPICS} topics, the most handeye \
                                     reads: no robot's recording has that many"
                                ),
                            ));
                        }
                        let topic = Topic {
                            name: channel.topic,
                            type_name: schemas.get(&channel.schema_id).cloned().unwrap_or_default(),
                            encoding: channel.message_encoding,
                        };
                        let wanted = want(&topic);
                        channels.insert(channel.id, (topic, wanted, Count::default()));
                    }
                    Record::Message { header, data } => {
                        let Some((topic, wanted, count)) = channels.get_mut(&header.channel_id)
                        else {
                            damage = Some(format!(
                                "a message of channel {} comes before the channel is declared",
                                header.channel_id
                            ));
                            break;
                        };
                        count.add(header.log_time);
                        if *wanted {
                            visit(topic, header.log_time, &data)?;
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    progress(total, total);
    let damage = damage.map(|e| {
        if past_data {
            format!(
                "{}: its index after the messages is damaged ({e}); every message was read",
                path.display()
            )
        } else if done >= total {
            format!(
                "{}: reading stopped at byte {done} of {total} ({e}): the file ends inside a \
                 record, as a recording killed mid-write leaves it; the messages before it are \
                 used",
                path.display()
            )
        } else {
            format!(
                "{}: reading stopped near byte {done} of {total} at a record that cannot be \
                 read ({e}); the messages before it are used",
                path.display()
            )
        }
    });
    Ok(Walk {
        topics: channels.into_values().map(|(t, _, c)| (t, c)).collect(),
        damage: damage.into_iter().collect(),
    })
}

fn walk_sqlite(
    path: &Path,
    want: &mut dyn FnMut(&Topic) -> bool,
    visit: &mut Visit<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Walk> {
    use rusqlite::{Connection, OpenFlags};
    let sql = |e: rusqlite::Error| {
        bag_error(
            path,
            format!(
                "cannot be read as a rosbag2 SQLite database ({e}): the file is damaged (a \
                 recording killed mid-write?) or not a bag"
            ),
        )
    };
    let db = Connection::open_with_flags(
        path,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(sql)?;
    let mut topics: BTreeMap<i64, (Topic, bool, Count)> = BTreeMap::new();
    {
        let mut statement = db
            .prepare("SELECT id, name, type, serialization_format FROM topics")
            .map_err(sql)?;
        let rows = statement
            .query_map([], |row| {
                Ok((
                    row.get::<_, i64>(0)?,
                    Topic {
                        name: row.get(1)?,
                        type_name: row.get(2)?,
                        encoding: row.get(3)?,
                    },
                ))
            })
            .map_err(sql)?;
        for row in rows {
            let (id, topic) = row.map_err(sql)?;
            if topics.len() >= MAX_TOPICS {
                return Err(bag_error(
                    path,
                    format!(
                        "declares more than {MAX_TOPICS} topics, the most handeye reads: no \
                         robot's recording has that many"
                    ),
                ));
            }
            let wanted = want(&topic);
            topics.insert(id, (topic, wanted, Count::default()));
        }
    }
    let mut damage = Vec::new();
    // Counts of every topic: one pass over the rows (rosbag2 indexes only the timestamps),
    // which leaves the blobs in their overflow pages unread.
    {
        let mut statement = db
            .prepare(
                "SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) FROM messages GROUP \
                 BY topic_id",
            )
            .map_err(sql)?;
        let rows = statement
            .query_map([], |row| {
                Ok((
                    row.get::<_, i64>(0)?,
                    row.get::<_, i64>(1)?,
                    row.get::<_, i64>(2)?,
                    row.get::<_, i64>(3)?,
                ))
            })
            .map_err(sql)?;
        for row in rows {
            match row {
                Ok((id, n, first, last)) => {
                    if let Some((_, _, count)) = topics.get_mut(&id) {
                        *count = Count {
                            messages: u64::try_from(n).unwrap_or(0),
                            first_ns: u64::try_from(first).unwrap_or(0),
                            last_ns: u64::try_from(last).unwrap_or(0),
                        };
                    }
                }
                Err(e) => {
                    damage.push(format!(
                        "{}: counting its messages failed: {e}",
                        path.display()
                    ));
                    break;
                }
            }
        }
    }
    let wanted: Vec<i64> = topics
        .iter()
        .filter(|(_, (_, wanted, _))| *wanted)
        .map(|(id, _)| *id)
        .collect();
    if !wanted.is_empty() {
        let total: u64 = topics
            .values()
            .filter(|(_, w, _)| *w)
            .map(|(_, _, c)| c.messages)
            .sum();
        let ids: Vec<String> = wanted.iter().map(i64::to_string).collect();
        // Row order is the order rosbag2 wrote them in, without a sort of the blobs.
        let query = format!(
            "SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({}) ORDER BY id",
            ids.join(",")
        );
        let mut statement = db.prepare(&query).map_err(sql)?;
        let mut rows = statement.query([]).map_err(sql)?;
        let mut done = 0u64;
        let mut unreadable = 0u64;
        loop {
            let row = match rows.next() {
                Ok(Some(row)) => row,
                Ok(None) => break,
                Err(e) => {
                    damage.push(format!(
                        "{}: reading stopped after {done} of {total} messages ({e}); the \
                         messages before it are used",
                        path.display()
                    ));
                    break;
                }
            };
            let (Ok(id), Ok(stamp)) = (row.get::<_, i64>(0), row.get::<_, i64>(1)) else {
                unreadable += 1;
                continue;
            };
            let Some(data) = row.get_ref(2).ok().and_then(|v| v.as_blob().ok()) else {
                unreadable += 1;
                continue;
            };
            if let Some((topic, _, _)) = topics.get(&id) {
                visit(topic, u64::try_from(stamp).unwrap_or(0), data)?;
            }
            done += 1;
            if done.is_multiple_of(4096) {
                progress(done, total);
            }
        }
        progress(total, total);
        if unreadable > 0 {
            damage.push(format!(
                "{}: {unreadable} rows of the wanted topics are not a message (a topic id, \
                 timestamp or data of another type) and were left out",
                path.display()
            ));
        }
    }
    Ok(Walk {
        topics: topics.into_values().map(|(t, _, c)| (t, c)).collect(),
        damage,
    })
}
