//! `sensor_msgs/Imu` from MCAP recordings, in the ROS 1 (`ros1`) or ROS 2 (`cdr`) message
//! encoding. ROS 2 records MCAP natively; a ROS 1 bag (`rosbag record /mavros/imu/data`)
//! converts with `mcap convert in.bag out.mcap` (the MCAP CLI), which keeps the ROS 1
//! encoding. The crate reads no ROS 1 bag directly: the Rust bag reader (`rosbag`) sits on
//! old compression crates with few releases, while `mcap` is maintained by Foxglove.
//!
//! Stamps are the messages' header stamps (the sensor's clock), not the recorder's log times.
//!
//! The samples are plain [`ImuSample`]s (slam-allan's `ImuRecord::from_samples` makes a record
//! for noise analysis of them).

use std::path::Path;

use mcap::sans_io::{LinearReaderOptions, MessageReadEvent, MessageReader};
use nalgebra::Vector3;
use slam_preint::ImuSample;

use crate::error::{Error, Result};

/// Reads the only `sensor_msgs/Imu` topic of an MCAP file. See [`read_mcap_with`].
pub fn read_mcap(path: impl AsRef<Path>) -> Result<Vec<ImuSample>> {
    read_mcap_with(path, None, |_, _| {})
}

/// Reads the IMU messages of `topic` (or of the only topic whose schema is `sensor_msgs/Imu` /
/// `sensor_msgs/msg/Imu` when `None`) from an MCAP file, with `progress(messages, 0)` called
/// every 10 000 messages. The samples come in message order, repeated stamps included. Errors
/// name the file and the message: no or several IMU topics, an unknown encoding, a truncated
/// message, a stamp earlier than the previous one or not finite.
pub fn read_mcap_with(
    path: impl AsRef<Path>,
    topic: Option<&str>,
    mut progress: impl FnMut(u64, u64),
) -> Result<Vec<ImuSample>> {
    let path = path.as_ref();
    let error = |message: String| Error::Mcap {
        path: path.to_path_buf(),
        message,
    };
    let bytes = std::fs::read(path).map_err(Error::io(path))?;
    check_uncompressed_chunks(&bytes).map_err(error)?;
    let is_imu = |channel: &mcap::Channel| {
        channel
            .schema
            .as_ref()
            .is_some_and(|s| s.name == "sensor_msgs/Imu" || s.name == "sensor_msgs/msg/Imu")
    };
    let topic = match topic {
        Some(t) => t.to_string(),
        None => {
            let mut topics = std::collections::BTreeSet::new();
            for message in messages(&bytes) {
                let message = message.map_err(|e| error(e.to_string()))?;
                if is_imu(&message.channel) {
                    topics.insert(message.channel.topic.clone());
                }
            }
            match topics.len() {
                1 => topics.into_iter().next().unwrap_or_default(),
                0 => return Err(error("no sensor_msgs/Imu topic".into())),
                _ => return Err(error(format!("several IMU topics, choose one: {topics:?}"))),
            }
        }
    };
    let mut samples: Vec<ImuSample> = Vec::new();
    let mut count = 0_u64;
    for message in messages(&bytes) {
        let message = message.map_err(|e| error(e.to_string()))?;
        if message.channel.topic != topic {
            continue;
        }
        let context = |m: String| error(format!("message {count} on {topic}: {m}"));
        let sample = match message.channel.message_encoding.as_str() {
            "ros1" => decode(&message.data, Layout::Ros1),
            "cdr" => decode(&message.data, Layout::Cdr),
            other => Err(format!("unsupported message encoding {other:?}")),
        }
        .map_err(context)?;
        let previous = samples.last().map_or(f64::NEG_INFINITY, |s| s.t);
        if !(sample.t.is_finite() && sample.t >= previous) {
            return Err(context(format!(
                "stamp {} s is before the previous one ({previous} s) or not finite",
                sample.t
            )));
        }
        samples.push(sample);
        count += 1;
        if count.is_multiple_of(10_000) {
            progress(count, 0);
        }
    }
    if count == 0 {
        return Err(error(format!("no message on {topic}")));
    }
    progress(count, 0);
    Ok(samples)
}

/// MCAP's opcode of a chunk record.
const CHUNK_OPCODE: u8 = 0x06;

/// Refuses an uncompressed chunk whose records run past its declared end. `mcap`'s linear
/// reader subtracts each record's length from what is left of the chunk unchecked: such a
/// record overflowed it (a panic with overflow checks, a read past the chunk without; fuzz
/// findings). A chunk cut short by the end of the file is checked as far as it goes (the
/// reader streams it, and meets the record before the end); the walk ends there.
fn check_uncompressed_chunks(bytes: &[u8]) -> std::result::Result<(), String> {
    const MAGIC: usize = 8;
    let mut at = MAGIC;
    while let Some(len) = length_at(bytes, at + 1) {
        let start = at + RECORD_HEADER;
        let end = start.saturating_add(len);
        let body = bytes.get(start..end.min(bytes.len())).unwrap_or_default();
        if bytes[at] == CHUNK_OPCODE {
            check_chunk(body).map_err(|e| format!("chunk at byte {at}: {e}"))?;
        }
        if end >= bytes.len() {
            break;
        }
        at = end;
    }
    Ok(())
}

/// Opcode (1 byte) and length (u64) of an MCAP record.
const RECORD_HEADER: usize = 9;

/// The little-endian u64 at `at` of `data` as a length, if there.
fn length_at(data: &[u8], at: usize) -> Option<usize> {
    let raw: [u8; 8] = data.get(at..at.checked_add(8)?)?.try_into().ok()?;
    usize::try_from(u64::from_le_bytes(raw)).ok()
}

/// The records of an uncompressed chunk's `body` (possibly cut short by the end of the file)
/// each within the chunk's declared records length (see [`check_uncompressed_chunks`]); a
/// compressed chunk is left to `mcap`.
fn check_chunk(body: &[u8]) -> std::result::Result<(), String> {
    // Start and end time, uncompressed size (u64 each), uncompressed CRC (u32).
    let compression_at = 28;
    let Some(name_len) = body
        .get(compression_at..compression_at + 4)
        .and_then(|b| b.try_into().ok())
        .map(u32::from_le_bytes)
        .and_then(|n| usize::try_from(n).ok())
    else {
        return Ok(());
    };
    let records_at = compression_at + 4 + name_len;
    let (Some(compression), Some(declared_len)) = (
        body.get(compression_at + 4..records_at),
        length_at(body, records_at),
    ) else {
        return Ok(());
    };
    if !compression.is_empty() {
        return Ok(());
    }
    let records = body.get(records_at + 8..).unwrap_or_default();
    let mut at = 0;
    while let Some(len) = length_at(records, at + 1) {
        let end = (at + RECORD_HEADER).checked_add(len);
        let Some(end) = end.filter(|end| *end <= declared_len) else {
            return Err(format!(
                "a record at byte {at} of its {declared_len} bytes of records declares {len} bytes"
            ));
        };
        at = end;
    }
    Ok(())
}

/// The most a record inside a chunk may declare, unless the file itself is larger: enough for
/// any message of a real recording (a 4K RGB image is 25 MB).
const MAX_RECORD_BYTES: usize = 256 << 20;

/// The messages of an MCAP file in file order, with their channels, as `mcap::MessageStream`
/// gives them, but refusing a record inside a chunk longer than [`MAX_RECORD_BYTES`] before
/// reserving it: `MessageStream` reserves whatever length such a record declares, so a corrupt
/// length aborted the process (a fuzz finding).
fn messages(bytes: &[u8]) -> impl Iterator<Item = mcap::McapResult<mcap::Message<'static>>> + '_ {
    let options =
        LinearReaderOptions::default().with_record_length_limit(bytes.len().max(MAX_RECORD_BYTES));
    let mut reader = MessageReader::new_with_options(options);
    let mut rest = bytes;
    std::iter::from_fn(move || {
        loop {
            match reader.next_event()? {
                Ok(MessageReadEvent::ReadRequest(wanted)) => {
                    let n = wanted.min(rest.len());
                    reader.insert(n).copy_from_slice(&rest[..n]);
                    reader.notify_read(n);
                    rest = &rest[n..];
                }
                Ok(MessageReadEvent::Message(message)) => return Some(Ok(message)),
                Err(e) => return Some(Err(e)),
            }
        }
    })
}

#[derive(Clone, Copy)]
enum Layout {
    /// ROS 1 serialization: little-endian, packed, `Header` with a leading `seq`.
    Ros1,
    /// ROS 2 CDR: a 4-byte encapsulation header, then fields aligned to their size.
    Cdr,
}

/// Decodes `sensor_msgs/Imu` to a sample at its header stamp.
fn decode(data: &[u8], layout: Layout) -> std::result::Result<ImuSample, String> {
    let mut reader = Reader {
        data,
        pos: 0,
        origin: 0,
        little: true,
    };
    if let Layout::Cdr = layout {
        let header = reader.take(4)?;
        reader.little = match header[1] {
            0 | 2 => false,
            1 | 3 => true,
            kind => return Err(format!("unknown CDR encapsulation {kind}")),
        };
        reader.origin = 4;
    }
    if let Layout::Ros1 = layout {
        reader.u32()?; // seq
    }
    let sec = reader.u32()?;
    let nsec = reader.u32()?;
    let frame_id_length = reader.u32()? as usize;
    reader.take(frame_id_length)?;
    // orientation (4), its covariance (9), then angular_velocity (3).
    for _ in 0..13 {
        reader.f64()?;
    }
    let gyro = Vector3::new(reader.f64()?, reader.f64()?, reader.f64()?);
    for _ in 0..9 {
        reader.f64()?;
    }
    let accel = Vector3::new(reader.f64()?, reader.f64()?, reader.f64()?);
    // ROS 2's stamp seconds are signed; ROS 1's unsigned.
    let seconds = match layout {
        Layout::Ros1 => sec as f64,
        Layout::Cdr => sec as i32 as f64,
    };
    Ok(ImuSample::new(seconds + nsec as f64 * 1e-9, gyro, accel))
}

struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    /// Where CDR alignment counts from (after the encapsulation header); ROS 1 is packed.
    origin: usize,
    little: bool,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> std::result::Result<&[u8], String> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        let end = end.ok_or_else(|| {
            format!(
                "truncated: {} bytes, {} needed",
                self.data.len(),
                self.pos + n
            )
        })?;
        let bytes = &self.data[self.pos..end];
        self.pos = end;
        Ok(bytes)
    }

    fn align(&mut self, size: usize) {
        if self.origin > 0 {
            let offset = self.pos - self.origin;
            self.pos += (size - offset % size) % size;
        }
    }

    /// The next `N` bytes after aligning to `N`, in little-endian order.
    fn little_endian<const N: usize>(&mut self) -> std::result::Result<[u8; N], String> {
        self.align(N);
        let mut b: [u8; N] = self.take(N)?.try_into().map_err(|_| "short read")?;
        if !self.little {
            b.reverse();
        }
        Ok(b)
    }

    fn u32(&mut self) -> std::result::Result<u32, String> {
        self.little_endian().map(u32::from_le_bytes)
    }

    fn f64(&mut self) -> std::result::Result<f64, String> {
        self.little_endian().map(f64::from_le_bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    /// A `sensor_msgs/Imu` serialized by hand the way each encoding lays it out.
    fn encode(layout: Layout, k: u32) -> Vec<u8> {
        let mut out = Vec::new();
        let origin = match layout {
            Layout::Cdr => {
                out.extend([0, 1, 0, 0]);
                4
            }
            Layout::Ros1 => {
                out.extend(k.to_le_bytes()); // seq
                0
            }
        };
        let align = |out: &mut Vec<u8>, size: usize| {
            if origin > 0 {
                while !(out.len() - origin).is_multiple_of(size) {
                    out.push(0);
                }
            }
        };
        out.extend(100_u32.to_le_bytes());
        out.extend((k * 5_000_000).to_le_bytes());
        let frame = b"imu_link\0";
        out.extend((frame.len() as u32).to_le_bytes());
        out.extend(frame);
        let mut values = vec![0.0; 4 + 9];
        values.extend([k as f64, 2.0, 3.0]);
        values.extend([0.0; 9]);
        values.extend([4.0, 5.0, 9.81 + k as f64]);
        values.extend([0.0; 9]);
        for v in values {
            align(&mut out, 8);
            out.extend(v.to_le_bytes());
        }
        out
    }

    fn write_mcap(path: &Path, encoding: &str, layout: Layout, topics: &[&str]) {
        let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
        let mut writer = mcap::Writer::new(file).unwrap();
        let schema = writer
            .add_schema("sensor_msgs/msg/Imu", "ros2msg", b"")
            .unwrap();
        for (c, topic) in topics.iter().enumerate() {
            let channel = writer
                .add_channel(schema, topic, encoding, &BTreeMap::new())
                .unwrap();
            for k in 0..50_u32 {
                let header = mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: k,
                    log_time: 1_000 + k as u64 + c as u64,
                    publish_time: 0,
                };
                writer
                    .write_to_known_channel(&header, &encode(layout, k))
                    .unwrap();
            }
        }
        writer.finish().unwrap();
    }

    #[test]
    fn reads_ros1_and_cdr_imu_messages() {
        let dir = std::env::temp_dir().join(format!("slam-dataset-mcap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (encoding, layout) in [("ros1", Layout::Ros1), ("cdr", Layout::Cdr)] {
            let path = dir.join(format!("{encoding}.mcap"));
            write_mcap(&path, encoding, layout, &["/mavros/imu/data"]);
            let samples = read_mcap(&path).unwrap();
            assert_eq!(samples.len(), 50);
            assert!((samples[3].t - 100.015).abs() < 1e-9);
            assert_eq!(samples[7].gyro.x, 7.0);
            assert_eq!(samples[2].accel.z, 11.81);
            let dt = samples[1].t - samples[0].t;
            assert!((dt - 0.005).abs() < 1e-9);
        }
        let two = dir.join("two.mcap");
        write_mcap(&two, "cdr", Layout::Cdr, &["/a", "/b"]);
        assert!(matches!(read_mcap(&two), Err(Error::Mcap { .. })));
        assert_eq!(
            read_mcap_with(&two, Some("/b"), |_, _| {}).unwrap().len(),
            50
        );
        std::fs::write(dir.join("junk.mcap"), b"not an mcap file").unwrap();
        assert!(matches!(
            read_mcap(dir.join("junk.mcap")),
            Err(Error::Mcap { .. })
        ));
        assert!(decode(&encode(Layout::Cdr, 1)[..60], Layout::Cdr).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Fuzz finding (`fuzz/`, target `imu_mcap`): a 42-byte file whose Header record declares
    /// a 2.7 GB profile string. The mcap crate reserves the declared length before reading it
    /// (address space it never touches), then fails: an error naming the file, no abort.
    #[test]
    fn a_string_longer_than_the_file_is_an_error() {
        const INPUT: [u8; 42] = [
            137, 77, 67, 65, 80, 48, 13, 10, 1, 24, 0, 0, 0, 0, 0, 0, 0, 0, 0, 44, 161, 7, 64, 237,
            175, 77, 181, 131, 12, 109, 148, 231, 79, 133, 137, 77, 67, 65, 80, 48, 13, 10,
        ];
        mcap_error("string", &INPUT);
    }

    /// An MCAP file (no footer) of a header record and one chunk of `records` (their
    /// `uncompressed_size` bytes before `compression`, none when empty).
    fn chunk_file(compression: &str, uncompressed_size: usize, records: &[u8]) -> Vec<u8> {
        let mut chunk = Vec::new();
        chunk.extend(0_u64.to_le_bytes()); // message start time
        chunk.extend(0_u64.to_le_bytes()); // message end time
        chunk.extend((uncompressed_size as u64).to_le_bytes());
        chunk.extend(0_u32.to_le_bytes()); // uncompressed CRC (none)
        chunk.extend((compression.len() as u32).to_le_bytes());
        chunk.extend(compression.as_bytes());
        chunk.extend((records.len() as u64).to_le_bytes());
        chunk.extend(records);
        let mut file = MCAP_MAGIC.to_vec();
        for (opcode, body) in [(0x01, vec![0; 8]), (CHUNK_OPCODE, chunk)] {
            file.push(opcode);
            file.extend((body.len() as u64).to_le_bytes());
            file.extend(body);
        }
        file
    }

    const MCAP_MAGIC: [u8; 8] = [0x89, b'M', b'C', b'A', b'P', b'0', b'\r', b'\n'];

    /// Reads `bytes` as an MCAP file named after `case`; the error message, checked to name
    /// the file.
    fn mcap_error(case: &str, bytes: &[u8]) -> String {
        let path = std::env::temp_dir().join(format!(
            "slam-dataset-mcap-{case}-{}.mcap",
            std::process::id()
        ));
        std::fs::write(&path, bytes).unwrap();
        let result = read_mcap(&path);
        std::fs::remove_file(&path).unwrap();
        match result {
            Err(Error::Mcap {
                path: named,
                message,
            }) => {
                assert_eq!(named, path);
                message
            }
            other => panic!("{case}: expected an MCAP error naming the file, got {other:?}"),
        }
    }

    /// Fuzz findings (`fuzz/`, target `imu_mcap`, 2026-12-21): a record inside an uncompressed
    /// chunk declaring more bytes than the chunk has left overflowed `mcap`'s count of what
    /// remains (a panic under the fuzzer's overflow checks), in a whole file and in one cut
    /// short.
    #[test]
    fn a_record_longer_than_its_uncompressed_chunk_is_an_error() {
        let mut records = vec![0x05]; // message
        records.extend(100_u64.to_le_bytes());
        records.extend([0; 8]);
        let file = chunk_file("", records.len(), &records);
        let whole = [file.as_slice(), &MCAP_MAGIC].concat();
        // Also cut short inside the record, with the chunk's length running past the end
        // (the second finding: the reader streams the chunk and meets the record first).
        let cut = &file[..file.len() - 4];
        for (case, bytes) in [
            ("plain-chunk-whole", whole.as_slice()),
            ("plain-chunk-cut", cut),
        ] {
            let message = mcap_error(case, bytes);
            assert!(message.contains("declares 100 bytes"), "{case}: {message}");
        }
    }

    /// Fuzz finding (`fuzz/`, target `imu_mcap`): a record inside a zstd chunk declaring a
    /// length of petabytes made `mcap::MessageStream` reserve it, and the process abort. The
    /// chunk here holds a zstd frame with one raw block: a message record's opcode and length.
    #[test]
    fn a_record_longer_than_its_chunk_is_an_error() {
        let declared: u64 = 0x0013_0001_0028_0320;
        let mut inner = vec![0x05]; // message
        inner.extend(declared.to_le_bytes());
        inner.extend([0; 8]);
        let mut frame = vec![0x28, 0xb5, 0x2f, 0xfd, 0x00, 0x00]; // magic, descriptor, window
        let block = (inner.len() as u32) << 3 | 1; // last block, raw, its size
        frame.extend(&block.to_le_bytes()[..3]);
        frame.extend(&inner);
        let message = mcap_error("chunk", &chunk_file("zstd", inner.len(), &frame));
        assert!(message.contains(&declared.to_string()), "{message}");
    }
}
