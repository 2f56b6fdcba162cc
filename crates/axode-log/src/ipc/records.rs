//! The two side streams beside the frames (issue 17): what a bag needs to be replayed.
//!
//! - **model** (`<service_name>/model`): one [`ModelRecord`] each time the node installs a
//!   model (or re-selects on it): the robot description text as the node got it, the
//!   mechanism hash its frames carry, the names of the frame's freedoms (in frame order)
//!   and the node's resolved input topics. The service keeps the newest record as
//!   history, so a logger started (or restarted) later still gets the current model.
//! - **inputs** (`<service_name>/inputs`): one [`InputRecord`] per JointState the node
//!   ingested, with the message's CDR bytes as the node took it (encoded again from the
//!   decoded message, so the values are those the node computed from, bit for bit) and
//!   the sequence number of the frame that is computed from it (the publisher's next).
//!
//! Both are dynamic slices of bytes with their own sequence numbers, so the logger
//! counts their losses as it counts the frames' ([`super::GapTracker`]). A record is
//! little-endian; every length is checked when it is read ([`ModelRecord::parse`],
//! [`InputRecord::parse`]): a malformed record is refused with a [`RecordError`], never
//! a panic.

/// First 8 bytes of a model record (the layout's version is in it).
pub const MODEL_MAGIC: [u8; 8] = *b"AXMODEL1";
/// First 8 bytes of an input record.
pub const INPUT_MAGIC: [u8; 8] = *b"AXINPUT1";
/// Bytes before an input record's CDR message.
pub const INPUT_HEADER_BYTES: usize = 48;

/// Why a record could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RecordError {
    /// It does not start with the expected magic (another layout, or not a record).
    #[error("not a {what} record (magic {found:02x?})")]
    Magic {
        /// `model` or `input`.
        what: &'static str,
        /// The first bytes found.
        found: Vec<u8>,
    },
    /// It ends inside a field.
    #[error("{what} record truncated at byte {at} of {len} (field `{field}`)")]
    Truncated {
        /// `model` or `input`.
        what: &'static str,
        /// The field being read.
        field: &'static str,
        /// Where it started.
        at: usize,
        /// The record's length.
        len: usize,
    },
    /// A text field is not UTF-8.
    #[error("{what} record: field `{field}` is not UTF-8")]
    Utf8 {
        /// `model` or `input`.
        what: &'static str,
        /// The field.
        field: &'static str,
    },
}

/// The model the node computes with, as it sends it to the logger.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ModelRecord {
    /// Consecutive from 0 per publisher (the publisher sets it).
    pub sequence: u64,
    /// `mechanism_hash` of the frames computed with it.
    pub mechanism_hash: u64,
    /// The node's resolved JointState topic (`/joint_states`, or where it was remapped).
    pub input_topic: String,
    /// The node's resolved robot description topic (`/robot_description` by default).
    pub description_topic: String,
    /// The robot description (URDF or MJCF text) as the node got it.
    pub description: String,
    /// The names of the frame's freedoms, in frame order: a one-freedom joint's name,
    /// `<joint>/<k>` for freedom k of a multi-freedom joint.
    pub freedoms: Vec<String>,
}

/// One JointState the node ingested.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InputRecord<'a> {
    /// Consecutive from 0 per publisher.
    pub sequence: u64,
    /// The sequence number of the frame computed next (from this input and those
    /// before it since the previous frame).
    pub frame_sequence: u64,
    /// The hash of the model that ingested it.
    pub mechanism_hash: u64,
    /// The message's `header.stamp`: seconds.
    pub stamp_sec: i32,
    /// The message's `header.stamp`: nanoseconds.
    pub stamp_nanosec: u32,
    /// When the node took it (ns since the epoch).
    pub receive_ns: u64,
    /// The message as ROS 2 CDR (encapsulation header `00 01 00 00`, then the body).
    pub cdr: &'a [u8],
}

struct Reader<'a> {
    data: &'a [u8],
    at: usize,
    what: &'static str,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, field: &'static str) -> Result<&'a [u8], RecordError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.data.len());
        let Some(end) = end else {
            return Err(RecordError::Truncated {
                what: self.what,
                field,
                at: self.at,
                len: self.data.len(),
            });
        };
        let s = &self.data[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn u32(&mut self, field: &'static str) -> Result<u32, RecordError> {
        let b = self.take(4, field)?;
        Ok(u32::from_le_bytes(b.try_into().expect("4 bytes")))
    }

    fn u64(&mut self, field: &'static str) -> Result<u64, RecordError> {
        let b = self.take(8, field)?;
        Ok(u64::from_le_bytes(b.try_into().expect("8 bytes")))
    }

    fn str(&mut self, field: &'static str) -> Result<&'a str, RecordError> {
        let n = self.u32(field)? as usize;
        let b = self.take(n, field)?;
        std::str::from_utf8(b).map_err(|_| RecordError::Utf8 {
            what: self.what,
            field,
        })
    }

    fn magic(&mut self, want: &[u8; 8]) -> Result<(), RecordError> {
        let found = &self.data[..self.data.len().min(8)];
        if found != want {
            return Err(RecordError::Magic {
                what: self.what,
                found: found.to_vec(),
            });
        }
        self.at = 8;
        Ok(())
    }
}

fn put_str(out: &mut Vec<u8>, s: &str) {
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

/// The sequence number of a record of either kind (bytes 8..16), if it has one.
pub fn record_sequence(data: &[u8]) -> Option<u64> {
    data.get(8..16)
        .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
}

impl ModelRecord {
    /// The record's bytes (the sequence as it is: the publisher overwrites it).
    pub fn to_bytes(&self) -> Vec<u8> {
        let names: usize = self.freedoms.iter().map(|n| n.len() + 4).sum();
        let mut out = Vec::with_capacity(
            40 + self.input_topic.len()
                + self.description_topic.len()
                + self.description.len()
                + names,
        );
        out.extend_from_slice(&MODEL_MAGIC);
        out.extend_from_slice(&self.sequence.to_le_bytes());
        out.extend_from_slice(&self.mechanism_hash.to_le_bytes());
        put_str(&mut out, &self.input_topic);
        put_str(&mut out, &self.description_topic);
        put_str(&mut out, &self.description);
        out.extend_from_slice(&(self.freedoms.len() as u32).to_le_bytes());
        for n in &self.freedoms {
            put_str(&mut out, n);
        }
        out
    }

    /// Reads a record written by [`ModelRecord::to_bytes`].
    pub fn parse(data: &[u8]) -> Result<ModelRecord, RecordError> {
        let mut r = Reader {
            data,
            at: 0,
            what: "model",
        };
        r.magic(&MODEL_MAGIC)?;
        let sequence = r.u64("sequence")?;
        let mechanism_hash = r.u64("mechanism_hash")?;
        let input_topic = r.str("input_topic")?.to_string();
        let description_topic = r.str("description_topic")?.to_string();
        let description = r.str("description")?.to_string();
        let n = r.u32("freedom count")? as usize;
        // Each name takes at least its 4-byte length: a count beyond that is truncated.
        if n > (data.len() - r.at) / 4 {
            return Err(RecordError::Truncated {
                what: "model",
                field: "freedoms",
                at: r.at,
                len: data.len(),
            });
        }
        let mut freedoms = Vec::with_capacity(n);
        for _ in 0..n {
            freedoms.push(r.str("freedom name")?.to_string());
        }
        Ok(ModelRecord {
            sequence,
            mechanism_hash,
            input_topic,
            description_topic,
            description,
            freedoms,
        })
    }
}

impl<'a> InputRecord<'a> {
    /// Bytes of the record of a `cdr_len`-byte message.
    pub fn len_for(cdr_len: usize) -> usize {
        INPUT_HEADER_BYTES + cdr_len
    }

    /// Writes the record into `out`, which is [`InputRecord::len_for`]`(cdr.len())` long
    /// (no allocation); the CDR bytes are the encapsulation header `00 01 00 00` and
    /// `body`. Returns false (nothing written) when `out` has another length.
    #[allow(clippy::too_many_arguments)]
    pub fn write_into(
        out: &mut [u8],
        sequence: u64,
        frame_sequence: u64,
        mechanism_hash: u64,
        stamp_sec: i32,
        stamp_nanosec: u32,
        receive_ns: u64,
        body: &[u8],
    ) -> bool {
        if out.len() != Self::len_for(body.len() + 4) {
            return false;
        }
        out[..8].copy_from_slice(&INPUT_MAGIC);
        out[8..16].copy_from_slice(&sequence.to_le_bytes());
        out[16..24].copy_from_slice(&frame_sequence.to_le_bytes());
        out[24..32].copy_from_slice(&mechanism_hash.to_le_bytes());
        out[32..36].copy_from_slice(&stamp_sec.to_le_bytes());
        out[36..40].copy_from_slice(&stamp_nanosec.to_le_bytes());
        out[40..48].copy_from_slice(&receive_ns.to_le_bytes());
        out[48..52].copy_from_slice(&[0, 1, 0, 0]);
        out[52..].copy_from_slice(body);
        true
    }

    /// Reads a record written by [`InputRecord::write_into`] (in place: the CDR bytes
    /// are borrowed).
    pub fn parse(data: &'a [u8]) -> Result<InputRecord<'a>, RecordError> {
        let mut r = Reader {
            data,
            at: 0,
            what: "input",
        };
        r.magic(&INPUT_MAGIC)?;
        let sequence = r.u64("sequence")?;
        let frame_sequence = r.u64("frame_sequence")?;
        let mechanism_hash = r.u64("mechanism_hash")?;
        let stamp_sec = r.u32("stamp_sec")? as i32;
        let stamp_nanosec = r.u32("stamp_nanosec")?;
        let receive_ns = r.u64("receive_ns")?;
        let cdr = &data[r.at..];
        if cdr.len() < 4 {
            return Err(RecordError::Truncated {
                what: "input",
                field: "cdr",
                at: r.at,
                len: data.len(),
            });
        }
        Ok(InputRecord {
            sequence,
            frame_sequence,
            mechanism_hash,
            stamp_sec,
            stamp_nanosec,
            receive_ns,
            cdr,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_records_round_trip_and_cuts_are_refused() {
        let m = ModelRecord {
            sequence: 3,
            mechanism_hash: 0xdead_beef_0123_4567,
            input_topic: "/robot1/joint_states".into(),
            description_topic: "/robot_description".into(),
            description: "<robot name=\"r\">é</robot>".into(),
            freedoms: vec!["crank_joint".into(), "ball/0".into(), String::new()],
        };
        let b = m.to_bytes();
        assert_eq!(ModelRecord::parse(&b).unwrap(), m);
        assert_eq!(record_sequence(&b), Some(3));
        for cut in 0..b.len() {
            let e = ModelRecord::parse(&b[..cut]).unwrap_err();
            assert!(
                matches!(e, RecordError::Truncated { .. } | RecordError::Magic { .. }),
                "{cut}: {e}"
            );
        }
        // A count of names that cannot fit is refused before anything is allocated.
        let mut huge = b.clone();
        let at = b.len() - (4 + 11 + 4 + 6 + 4);
        huge[at - 4..at].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(ModelRecord::parse(&huge).is_err());
        let mut bad = b.clone();
        bad[0] = b'X';
        assert!(matches!(
            ModelRecord::parse(&bad),
            Err(RecordError::Magic { .. })
        ));
    }

    #[test]
    fn input_records_round_trip() {
        let body = [9u8, 8, 7, 6, 5];
        let mut out = vec![0; InputRecord::len_for(body.len() + 4)];
        assert!(!InputRecord::write_into(
            &mut out[1..],
            0,
            0,
            0,
            0,
            0,
            0,
            &body
        ));
        assert!(InputRecord::write_into(
            &mut out, 5, 17, 0xabc, -3, 999, 12345, &body
        ));
        let r = InputRecord::parse(&out).unwrap();
        assert_eq!(
            (
                r.sequence,
                r.frame_sequence,
                r.mechanism_hash,
                r.stamp_sec,
                r.stamp_nanosec,
                r.receive_ns
            ),
            (5, 17, 0xabc, -3, 999, 12345)
        );
        assert_eq!(r.cdr, [0, 1, 0, 0, 9, 8, 7, 6, 5]);
        for cut in 0..out.len() - body.len() {
            assert!(InputRecord::parse(&out[..cut]).is_err(), "{cut}");
        }
    }
}
