//! The mcap crate's `parse_record`, guarded. Its strings, byte arrays and maps are
//! length-prefixed, and the crate reserves the declared length before it reads: a damaged
//! prefix makes it allocate up to 4 GiB at once (found by fuzzing, docs/reliability.md).
//! Every such prefix is checked here against the bytes left in the record first, following
//! the record layouts of the MCAP specification; a record that passes is parsed by the crate.

use mcap::records::{Record, op};
use mcap::{McapError, McapResult};

/// [`mcap::parse_record`], after checking that every length prefix of the record fits in it.
pub fn parse_record(opcode: u8, body: &[u8]) -> McapResult<Record<'_>> {
    if let Err(what) = lengths_fit(opcode, body) {
        return Err(McapError::Io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            what,
        )));
    }
    mcap::parse_record(opcode, body)
}

/// A cursor over a record's body that checks each field against what is left.
struct Fields<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Fields<'a> {
    fn skip(&mut self, n: u64, what: &str) -> Result<&'a [u8], String> {
        let left = self.b.len() - self.at;
        match usize::try_from(n) {
            Ok(n) if n <= left => {
                let s = &self.b[self.at..self.at + n];
                self.at += n;
                Ok(s)
            }
            _ => Err(format!(
                "{what} of {n} bytes at byte {} of the record, which has {left} bytes left",
                self.at
            )),
        }
    }

    fn int(&mut self, n: usize) -> Result<u64, String> {
        let s = self.skip(n as u64, "a field")?;
        Ok(s.iter().rev().fold(0u64, |v, &b| (v << 8) | u64::from(b)))
    }

    /// A string or byte array with a `u32` length prefix.
    fn bytes32(&mut self, what: &str) -> Result<&'a [u8], String> {
        let n = self.int(4)?;
        self.skip(n, what)
    }

    fn bytes64(&mut self, what: &str) -> Result<(), String> {
        let n = self.int(8)?;
        self.skip(n, what).map(|_| ())
    }

    /// A `map<string, string>`: its byte length, then each key's and value's.
    fn string_map(&mut self) -> Result<(), String> {
        let map = self.bytes32("a map")?;
        let mut inner = Fields { b: map, at: 0 };
        while inner.at < map.len() {
            inner.bytes32("a map key")?;
            inner.bytes32("a map value")?;
        }
        Ok(())
    }
}

/// Whether each length prefix of a record of `opcode` fits in `body`, and if not, which.
fn lengths_fit(opcode: u8, body: &[u8]) -> Result<(), String> {
    let mut f = Fields { b: body, at: 0 };
    match opcode {
        op::HEADER => {
            f.bytes32("the profile")?;
            f.bytes32("the library")?;
        }
        op::SCHEMA => {
            f.int(2)?;
            f.bytes32("the schema name")?;
            f.bytes32("the schema encoding")?;
            f.bytes32("the schema data")?;
        }
        op::CHANNEL => {
            f.int(4)?;
            f.bytes32("the topic")?;
            f.bytes32("the message encoding")?;
            f.string_map()?;
        }
        op::CHUNK => {
            f.int(8 * 3 + 4)?;
            f.bytes32("the compression")?;
            f.bytes64("the chunk's records")?;
        }
        op::MESSAGE_INDEX => {
            f.int(2)?;
            f.bytes32("the index entries")?;
        }
        op::CHUNK_INDEX => {
            f.int(8 * 4)?;
            f.bytes32("the message index offsets")?;
            f.int(8)?;
            f.bytes32("the compression")?;
        }
        op::ATTACHMENT => {
            f.int(8 * 2)?;
            f.bytes32("the attachment name")?;
            f.bytes32("the media type")?;
            f.bytes64("the attachment data")?;
        }
        op::ATTACHMENT_INDEX => {
            f.int(8 * 5)?;
            f.bytes32("the attachment name")?;
            f.bytes32("the media type")?;
        }
        op::STATISTICS => {
            f.int(8 + 2 + 4 * 4 + 8 * 2)?;
            f.bytes32("the channel message counts")?;
        }
        op::METADATA => {
            f.bytes32("the metadata name")?;
            f.string_map()?;
        }
        op::METADATA_INDEX => {
            f.int(8 * 2)?;
            f.bytes32("the metadata name")?;
        }
        _ => {}
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn string(out: &mut Vec<u8>, s: &[u8]) {
        out.extend_from_slice(&(s.len() as u32).to_le_bytes());
        out.extend_from_slice(s);
    }

    #[test]
    fn sound_records_parse_as_the_crate_parses_them_and_long_prefixes_are_refused() {
        // An attachment index whose name claims 2.6 GB: refused before the crate reserves it.
        let mut body = vec![0u8; 40];
        body.extend_from_slice(&2_633_905_706u32.to_le_bytes());
        body.extend_from_slice(b"x");
        let e = parse_record(op::ATTACHMENT_INDEX, &body).unwrap_err();
        assert!(
            format!("{e:?}").contains("attachment name of 2633905706 bytes"),
            "{e:?}"
        );
        // The same record with a true name, and a channel with metadata, parse.
        let mut body = vec![0u8; 40];
        string(&mut body, b"calibration.yaml");
        string(&mut body, b"text/yaml");
        assert!(matches!(
            parse_record(op::ATTACHMENT_INDEX, &body),
            Ok(Record::AttachmentIndex(a)) if a.name == "calibration.yaml"
        ));
        let mut map = Vec::new();
        string(&mut map, b"offered_qos_profiles");
        string(&mut map, b"- history: 3");
        let mut body = vec![1, 0, 1, 0];
        string(&mut body, b"/joint_states");
        string(&mut body, b"cdr");
        string(&mut body, &map);
        assert!(
            matches!(parse_record(op::CHANNEL, &body), Ok(Record::Channel(c)) if c.metadata.len() == 1)
        );
        // A metadata value inside the map that claims more than the map holds.
        let mut bad = Vec::new();
        string(&mut bad, b"k");
        bad.extend_from_slice(&u32::MAX.to_le_bytes());
        let mut body = vec![1, 0, 1, 0];
        string(&mut body, b"/t");
        string(&mut body, b"cdr");
        string(&mut body, &bad);
        assert!(parse_record(op::CHANNEL, &body).is_err());
    }
}
