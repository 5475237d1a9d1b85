//! Record framing and chunk decompression, with every size checked before it is believed.
//!
//! mcap's own chunk reader allocates whatever length a (possibly corrupt) record announces;
//! this module decompresses a chunk into a buffer that grows only with the data actually
//! produced, and slices records with bounds checks.

use std::io::Read;

use mcap::records::ChunkHeader;

use super::error::opcode_name;

/// The most a chunk may hold uncompressed. Real chunks are a few MiB.
pub const MAX_CHUNK_SIZE: u64 = 1 << 30;

/// Opcode, body and end position of the record starting at `buf[pos..]`, or why it cannot be
/// read (it runs past the end of `buf`).
pub(super) fn split_record(buf: &[u8], pos: usize) -> Result<(u8, &[u8], usize), String> {
    let rest = &buf[pos..];
    if rest.len() < 9 {
        return Err(format!(
            "the record starting here is cut off in its 9-byte opcode and length ({} bytes left)",
            rest.len()
        ));
    }
    let opcode = rest[0];
    let mut len_bytes = [0u8; 8];
    len_bytes.copy_from_slice(&rest[1..9]);
    let len = u64::from_le_bytes(len_bytes);
    let available = (rest.len() - 9) as u64;
    if len > available {
        return Err(format!(
            "the {} record starting here declares {len} bytes of content but only {available} \
             remain",
            opcode_name(opcode)
        ));
    }
    let end = pos + 9 + len as usize;
    Ok((opcode, &rest[9..9 + len as usize], end))
}

/// The uncompressed records of a chunk, checked against its declared size and CRC.
pub(super) fn decompress(header: &ChunkHeader, data: &[u8]) -> Result<Vec<u8>, String> {
    let declared = header.uncompressed_size;
    if declared > MAX_CHUNK_SIZE {
        return Err(format!(
            "its header declares {declared} bytes uncompressed, over cdpm's limit of 1 GiB per \
             chunk (corrupt header?)"
        ));
    }
    // Grow with the data, not with the declared size: a corrupt size costs nothing.
    let mut out = Vec::with_capacity(declared.min(16 << 20) as usize);
    let limit = declared + 1;
    let result = match header.compression.as_str() {
        "" => {
            out.extend_from_slice(data);
            Ok(())
        }
        "zstd" => zstd::stream::read::Decoder::new(data)
            .and_then(|d| d.take(limit).read_to_end(&mut out))
            .map(drop),
        "lz4" => lz4::Decoder::new(data)
            .and_then(|d| d.take(limit).read_to_end(&mut out))
            .map(drop),
        other => return Err(format!("unsupported chunk compression `{other}`")),
    };
    if let Err(e) = result {
        return Err(format!(
            "{} decompression failed after {} bytes: {e}",
            header.compression,
            out.len()
        ));
    }
    if out.len() as u64 != declared {
        return Err(format!(
            "it decompresses to {}{} bytes but its header declares {declared}",
            out.len(),
            if out.len() as u64 > declared { "+" } else { "" }
        ));
    }
    if header.uncompressed_crc != 0 {
        let crc = crc32fast::hash(&out);
        if crc != header.uncompressed_crc {
            return Err(format!(
                "CRC mismatch: the header says {:08x}, the data gives {crc:08x}",
                header.uncompressed_crc
            ));
        }
    }
    Ok(out)
}
